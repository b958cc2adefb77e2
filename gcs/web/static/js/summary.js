// The after-flight summary panel: outcome, reason, duration, distance flown, cross-track
// RMS / max (estimate and, in simulation, ground truth) and the setpoint loop's timing.
//
// Reads guidance.summary (gcs.offboard.record.FlightSummary.to_dict()); the distance is the
// length of the estimate trail the page recorded during the flight (fly.js).

import { $, el } from "./dom.js";
import { formatDuration } from "./instruments.js";

const ms = (s) => (s === null || s === undefined ? "–" : `${(s * 1000).toFixed(1)} ms`);
const cm = (m) => (m === null || m === undefined ? "–" : `${(m * 100).toFixed(1)} cm`);

export function renderSummary(box, summary, distanceM, mission) {
  if (!summary) {
    if (!box.hidden) box.hidden = true;
    box.dataset.outcome = "";
    box.dataset.sig = "";
    return;
  }
  if (box.hidden) box.hidden = false;
  if (box.dataset.outcome !== summary.outcome) box.dataset.outcome = summary.outcome;
  const ok = summary.outcome === "completed";
  const rows = [
    ["Outcome", summary.outcome, ok ? "ok" : "bad"],
    ["Reason", summary.reason || "–"],
    ["Mission", mission || "–"],
    ["Duration", summary.duration_s === undefined ? "–" : `${formatDuration(summary.duration_s)} (${summary.duration_s.toFixed(1)} s)`],
    ["Distance", distanceM === null ? "–" : `${distanceM.toFixed(2)} m`],
    ["Cross-track RMS", cm(summary.cross_track_rms_m)],
    ["Cross-track max", cm(summary.cross_track_max_m)],
  ];
  if (summary.truth_cross_track_rms_m !== null && summary.truth_cross_track_rms_m !== undefined) {
    rows.push(["True RMS / max", `${cm(summary.truth_cross_track_rms_m)} / ${cm(summary.truth_cross_track_max_m)}`]);
  }
  rows.push(
    ["Loop rate", summary.achieved_rate_hz ? `${summary.achieved_rate_hz.toFixed(1)} Hz` : "–"],
    ["Tick interval p50 / p99", `${ms(summary.tick_interval_p50_s)} / ${ms(summary.tick_interval_p99_s)}`],
    ["Loop latency p50 / p99 / max", `${ms(summary.loop_latency_p50_s)} / ${ms(summary.loop_latency_p99_s)} / ${ms(summary.loop_latency_max_s)}`],
    ["Telemetry → setpoint p50 / p99", `${ms(summary.telemetry_latency_p50_s)} / ${ms(summary.telemetry_latency_p99_s)}`],
  );
  if (summary.landed !== null && summary.landed !== undefined) rows.push(["Landed / disarmed", `${summary.landed ? "yes" : "no"} / ${summary.disarmed ? "yes" : "no"}`]);
  const sig = JSON.stringify(rows);
  if (box.dataset.sig === sig) return; // unchanged: no relayout
  box.dataset.sig = sig;
  $("#summary-body", box).replaceChildren(
    ...rows.flatMap(([k, v, cls]) => [el("dt", {}, k), el("dd", { class: `value ${cls || ""}`, dataset: { key: k } }, v)]),
  );
}

export function pathLength(points) {
  let d = 0;
  for (let i = 1; i < points.length; i++) d += Math.hypot(points[i][0] - points[i - 1][0], points[i][1] - points[i - 1][1], points[i][2] - points[i - 1][2]);
  return d;
}

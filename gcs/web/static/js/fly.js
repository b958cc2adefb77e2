// The fly view: live telemetry on the map (vehicle, trails, x*, setpoint), link and
// pre-flight state, the command buttons (enabled only when the vehicle can take them: the
// frame's `controls`, gcs/web/controls.py, with the reason on hover), the kill switch behind
// a hold-to-confirm, instruments (instruments.js), segment progress, the strip chart and the
// after-flight summary (summary.js).

import { api, openTelemetry } from "./api.js";
import { $, confirmDialog, el, toast } from "./dom.js";
import { Instruments } from "./instruments.js";
import { StripChart } from "./plot.js";
import { renderSummary } from "./summary.js";

const KILL_HOLD_MS = 1500;

const TRAIL_S = 120;
const TRUTH_DIFFERS_M = 0.05;

// name -> [label, confirm question (null: no confirmation), body builder]
const COMMANDS = {
  arm: ["Arm", "Arm the motors?"],
  takeoff: ["Take off", "Take off now?"],
  "mission/start": ["Start mission", "Start flying the mission?"],
  "mission/pause": ["Pause", null],
  "mission/resume": ["Resume", null],
  "mission/reverse": ["Reverse", "Fly back along the path?"],
  // shown only while guidance.resumable (after a link loss, once the link is back)
  "mission/resume-after-link-loss": ["Resume after link loss", "Re-enter offboard and continue the mission from where the vehicle is?"],
  hold: ["Hold", null],
  land: ["Land", "Land here now?"],
  rtl: ["Return home", "Return to launch and land?"],
};

export class FlyView {
  constructor(map, panel, editor) {
    this.map = map;
    this.panel = panel;
    this.editor = editor;
    this.last = null;
    this.trail = []; // [{t, est: [n,e], truth: [n,e]|null}]
    this.truthDiffers = false;
    this.frames = 0;
    this.shownFlight = 0;
    this.layer = { draw: (ctx, view) => this.draw(ctx, view) };
    this.chart = new StripChart($("#plot", panel), [
      { key: "xtrack", label: "cross-track", unit: "cm", color: "#ffb74d", minSpan: 0.05, scale: 100, digits: 1 },
      { key: "alt", label: "altitude", unit: "m", color: "#4fc3f7", minSpan: 0.5, digits: 2 },
    ]);
    this.instruments = new Instruments(panel);
    this.flightDistanceM = null; // along the estimate, while a mission flies
    this.lastFlightPos = null;
    this.buildButtons();
    this.buildKill();
    this.stream = null;
  }

  // The kill switch: press and hold KILL_HOLD_MS (the bar fills); releasing early cancels.
  buildKill() {
    const button = $("#cmd-kill", this.panel);
    const bar = $("#kill-progress", this.panel);
    if (!button) return;
    let timer = null;
    let t0 = 0;
    const stop = () => {
      clearInterval(timer);
      timer = null;
      bar.value = 0;
      button.classList.remove("holding");
    };
    button.addEventListener("pointerdown", (ev) => {
      if (button.disabled || timer) return;
      ev.preventDefault();
      t0 = performance.now();
      button.classList.add("holding");
      timer = setInterval(async () => {
        const held = performance.now() - t0;
        bar.value = Math.min(1000, (held / KILL_HOLD_MS) * 1000);
        if (held < KILL_HOLD_MS) return;
        stop();
        try {
          const res = await api.command("kill", { confirm: "kill" });
          toast(`KILL: ${res.message || "motors stopped"}`, "ok", 8000);
        } catch (err) {
          toast(`kill refused: ${err.message}`, "error", 8000);
        }
      }, 50);
    });
    for (const evName of ["pointerup", "pointerleave", "pointercancel"]) button.addEventListener(evName, stop);
  }

  // Enable each command button only when the vehicle can take it; the reason goes on hover.
  applyControls(controls) {
    if (!controls || document.body.dataset.readonly === "true") return;
    const chosen = $("#fly-mission", this.panel)?.value;
    for (const [name, c] of Object.entries(controls)) {
      const button = $(`#cmd-${name.replace("/", "-")}`, this.panel);
      if (!button) continue;
      let reason = c.enabled ? null : c.reason;
      if (!reason && name === "mission/start" && !chosen) reason = "choose a stored mission to fly";
      const title = reason ? `${COMMANDS[name]?.[0] ?? name}: ${reason}` : COMMANDS[name]?.[0] ?? name;
      if (button.disabled !== !!reason) button.disabled = !!reason;
      if (button.title !== title) button.title = title;
      if (button.dataset.reason !== (reason || "")) button.dataset.reason = reason || "";
    }
    const speed = $("#cmd-speed-set", this.panel);
    if (speed && controls["mission/speed"]) {
      const off = !controls["mission/speed"].enabled;
      const title = controls["mission/speed"].reason || "set the travel speed";
      if (speed.disabled !== off) speed.disabled = off;
      if (speed.title !== title) speed.title = title;
    }
  }

  start() {
    if (this.stream) return;
    this.stream = openTelemetry({
      onMessage: (msg) => this.onTelemetry(msg),
      onState: (state, code, reason) => {
        $("#ws-state").textContent = state === "open" ? "telemetry ●" : `telemetry ○ ${reason || ""}`;
        $("#ws-state").className = state === "open" ? "pill ok" : "pill bad";
        if (state !== "open" && code === 1008) toast(`telemetry refused: ${reason || "check the token"}`, "error", 8000);
      },
    });
  }

  buildButtons() {
    const box = $("#commands", this.panel);
    const buttons = Object.entries(COMMANDS).map(([name, [label, question]]) =>
      el(
        "button",
        {
          id: `cmd-${name.replace("/", "-")}`,
          class: question ? "cmd confirm" : "cmd",
          hidden: name === "mission/resume-after-link-loss",
          onclick: () => this.command(name, question),
        },
        label,
      ),
    );
    box.replaceChildren(...buttons);
    $("#cmd-speed-set", this.panel).addEventListener("click", () => {
      const v = Number($("#cmd-speed", this.panel).value);
      if (Number.isFinite(v)) this.command("mission/speed", null, { speed_m_s: v });
    });
  }

  async refreshMissionSelect() {
    if (document.body.dataset.readonly === "true") return;
    const sel = $("#fly-mission", this.panel);
    const current = sel.value || this.editor.missionId || "";
    try {
      const list = await api.listMissions();
      sel.replaceChildren(
        el("option", { value: "" }, list.length ? "Choose a stored mission…" : "Save a mission in Plan first"),
        ...list.map((m) => el("option", { value: m.id, selected: m.id === current }, `${m.name} (${m.id})`)),
      );
    } catch (err) {
      toast(`missions: ${err.message}`, "error");
    }
  }

  async command(name, question, body) {
    const label = COMMANDS[name]?.[0] ?? name;
    const button = $(`#cmd-${name.replace("/", "-")}`, this.panel);
    if (button?.disabled) {
      toast(`${label}: ${button.dataset.reason || "not possible now"}`, "error");
      return;
    }
    if (name === "takeoff") body = { altitude_m: Number($("#takeoff-alt", this.panel).value) || 1.5 };
    if (name === "mission/start") {
      const id = $("#fly-mission", this.panel).value;
      if (!id) {
        toast("choose a stored mission to fly", "error");
        return;
      }
      body = { mission_id: id };
      const start = this.editor.missionId === id ? this.editor.mission.segments[0] : null;
      const alt = start ? -(start.start ?? start.center ?? start.position ?? [0, 0, 0])[2] : null;
      question = `Start flying “${id}”?${alt !== null && Number.isFinite(alt) && !this.last?.vehicle?.armed ? ` It takes off to the path's start altitude (${alt.toFixed(2)} m), not the take-off field.` : ""}`;
    }
    if (question && !(await confirmDialog(question, { okText: label }))) return;
    try {
      const res = await api.command(name, body);
      toast(`${label}: ${res.message || "accepted"}`, "ok");
    } catch (err) {
      toast(`${label} refused: ${err.message}`, "error", 8000);
    }
  }

  // Show the path of a flight that started (from this page, another one, or the CLI).
  async showFlownMission(flight) {
    this.shownFlight = flight;
    try {
      const out = await api.flownMission();
      const same = JSON.stringify(out.mission) === JSON.stringify(this.editor.mission);
      if (!same && !this.editor.dirty) this.editor.load(out.mission, this.editor.missionId === out.name ? out.name : null);
      else if (!same) toast(`flying “${out.name}”; the editor keeps your unsaved changes`, "info", 6000);
    } catch {
      // The map keeps what it shows; the flight goes on regardless.
    }
  }

  onTelemetry(msg) {
    if (msg.type !== "telemetry") return;
    this.frames += 1;
    this.last = msg;
    const v = msg.vehicle || {};
    const g = msg.guidance || {};
    if (g.flight && g.flight !== this.shownFlight) this.showFlownMission(g.flight);
    const t = msg.t_s ?? performance.now() / 1000;
    if (g.active && v.pos_ned_m) {
      if (this.flightDistanceM === null || this.distanceFlight !== g.flight) {
        this.flightDistanceM = 0;
        this.distanceFlight = g.flight;
        this.lastFlightPos = null;
      }
      const q = this.lastFlightPos;
      if (q) this.flightDistanceM += Math.hypot(v.pos_ned_m[0] - q[0], v.pos_ned_m[1] - q[1], v.pos_ned_m[2] - q[2]);
      this.lastFlightPos = v.pos_ned_m;
    }
    if (v.pos_ned_m) {
      const truth = v.truth_pos_ned_m || null;
      this.trail.push({ t, est: v.pos_ned_m, truth });
      while (this.trail.length && this.trail[0].t < t - TRAIL_S) this.trail.shift();
      if (truth && Math.hypot(truth[0] - v.pos_ned_m[0], truth[1] - v.pos_ned_m[1], truth[2] - v.pos_ned_m[2]) > TRUTH_DIFFERS_M) {
        this.truthDiffers = true;
      }
      this.chart.push(t, { xtrack: g.cross_track_m, alt: -v.pos_ned_m[2] });
    }
    this.renderState(msg);
    this.applyControls(msg.controls);
    this.instruments.update(msg);
    renderSummary($("#summary", this.panel), g.active ? null : g.summary, this.distanceFlight === g.flight ? this.flightDistanceM : null, g.mission);
    this.renderTravelPlanner(g.travel_planner);
    this.map.render();
  }

  // The runner's travel planner status (gcs.offboard), when it reports one.
  renderTravelPlanner(tp) {
    const node = $("#g-travel", this.panel);
    if (!node) return;
    node.hidden = !tp;
    if (!tp) return;
    const parts = [tp.state];
    if (tp.clearance_m !== null && tp.clearance_m !== undefined) parts.push(`clearance ${tp.clearance_m.toFixed(2)} m`);
    if (tp.waiting_s) parts.push(`waiting ${tp.waiting_s.toFixed(1)} s`);
    if (tp.message) parts.push(tp.message);
    $("#g-travel-text", this.panel).textContent = parts.join(" · ");
  }

  renderState(msg) {
    const link = msg.link || {};
    const v = msg.vehicle || {};
    const g = msg.guidance || {};
    const pill = $("#link-state");
    const age = link.heartbeat_age_s;
    const ageText = age === null || age === undefined ? "" : ` (${age.toFixed(1)} s)`;
    const text = { ok: "link ok", lost: "LINK LOST", connecting: "connecting…", none: "no vehicle" }[link.state] || link.state;
    pill.textContent = `${text}${link.state === "lost" || link.state === "ok" ? ageText : ""}`;
    pill.className = `pill ${link.state === "ok" ? "ok" : link.state === "lost" ? "bad" : "warn"}`;
    pill.dataset.state = link.state;

    const setText = (id, value) => {
      const node = $(`#${id}`, this.panel);
      if (node && node.textContent !== value) node.textContent = value; // no needless relayout
    };
    setText("st-armed", v.armed ? "ARMED" : "disarmed");
    const armedClass = v.armed ? "value warn" : "value";
    if ($("#st-armed", this.panel).className !== armedClass) $("#st-armed", this.panel).className = armedClass;
    setText("st-mode", v.mode ?? "–");
    setText("st-landed", v.landed_state ?? "–");
    const h = v.health || {};
    setText("st-health", ["local_position_ok", "home_position_ok", "armable"].map((k) => `${k.replace(/_ok$/, "").replace("_", " ")} ${h[k] ? "✓" : "✗"}`).join("  "));
    const b = v.battery || {};
    const pct = b.remaining_frac === null || b.remaining_frac === undefined ? null : Math.round(b.remaining_frac * 100);
    setText("st-battery", `${pct === null ? "–" : `${pct} %`}${b.voltage_v ? `  ${b.voltage_v.toFixed(1)} V` : ""}`);
    const bar = $("#battery-bar", this.panel);
    bar.value = pct ?? 0;
    setText("st-pos", v.pos_ned_m ? `N ${v.pos_ned_m[0].toFixed(2)}  E ${v.pos_ned_m[1].toFixed(2)}  alt ${(-v.pos_ned_m[2]).toFixed(2)} m` : "–");
    setText("st-heading", v.yaw_rad === null || v.yaw_rad === undefined ? "–" : `${Math.round((v.yaw_rad * 180) / Math.PI + 360) % 360}°`);
    const speed = v.vel_ned_m_s ? Math.hypot(v.vel_ned_m_s[0], v.vel_ned_m_s[1]) : null;
    setText("st-speed", speed === null ? "–" : `${speed.toFixed(2)} m/s`);

    setText("g-state", g.paused && g.active ? `${g.state} · paused` : g.state ?? "idle");
    const segText = g.segment_index === null || g.segment_index === undefined ? "–" : `${g.segment_index + 1} / ${g.segment_count} ${g.segment_type ?? ""}`;
    setText("g-segment", segText);
    $("#seg-progress", this.panel).value = Math.round((g.segment_progress ?? 0) * 1000);
    $("#mission-progress", this.panel).value = Math.round((g.mission_progress ?? 0) * 1000);
    setText("g-progress", `${((g.mission_progress ?? 0) * 100).toFixed(1)} %`);
    setText("g-xtrack", g.cross_track_m === null || g.cross_track_m === undefined ? "–" : `${(g.cross_track_m * 100).toFixed(1)} cm`);
    setText("g-speed", g.speed_m_s === null || g.speed_m_s === undefined ? "–" : `${g.speed_m_s.toFixed(2)} m/s`);
    setText("g-message", g.message || "");
    const resumeButton = $("#cmd-mission-resume-after-link-loss", this.panel);
    if (resumeButton) resumeButton.hidden = !g.resumable;

    const texts = msg.status_texts || [];
    const list = $("#status-texts", this.panel);
    const sig = texts.length ? `${texts.length}:${texts[texts.length - 1].text}` : "";
    if (list.dataset.sig !== sig) {
      list.dataset.sig = sig;
      list.replaceChildren(...texts.slice(-8).reverse().map((s) => el("li", { class: `sev-${(s.severity || "info").toLowerCase()}` }, `${s.severity}: ${s.text}`)));
    }
  }

  draw(ctx, view) {
    const msg = this.last;
    if (!msg) return;
    const v = msg.vehicle || {};
    const g = msg.guidance || {};
    const line = (pts, color, width) => {
      if (pts.length < 2) return;
      ctx.strokeStyle = color;
      ctx.lineWidth = width;
      ctx.beginPath();
      pts.forEach((p, i) => {
        const [x, y] = view.worldToScreen(p);
        if (i) ctx.lineTo(x, y);
        else ctx.moveTo(x, y);
      });
      ctx.stroke();
    };
    if (this.truthDiffers) line(this.trail.filter((s) => s.truth).map((s) => s.truth), "rgba(255,138,101,0.9)", 2);
    line(this.trail.map((s) => s.est), "rgba(224,247,250,0.85)", 2);

    if (v.pos_ned_m && g.x_star_ned_m) {
      const [x0, y0] = view.worldToScreen(v.pos_ned_m);
      const [x1, y1] = view.worldToScreen(g.x_star_ned_m);
      ctx.strokeStyle = "#ffb74d";
      ctx.lineWidth = 1.2;
      ctx.setLineDash([3, 3]);
      ctx.beginPath();
      ctx.moveTo(x0, y0);
      ctx.lineTo(x1, y1);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillStyle = "#ffb74d";
      ctx.beginPath();
      ctx.moveTo(x1, y1 - 6);
      ctx.lineTo(x1 + 6, y1);
      ctx.lineTo(x1, y1 + 6);
      ctx.lineTo(x1 - 6, y1);
      ctx.closePath();
      ctx.fill();
    }
    if (v.pos_ned_m && g.setpoint_vel_ned_m_s) {
      const sp = g.setpoint_vel_ned_m_s;
      const [x0, y0] = view.worldToScreen(v.pos_ned_m);
      const k = Math.max(view.pxPerM * 3, 120); // px per (m/s)
      const dx = sp[1] * k;
      const dy = -sp[0] * k;
      const len = Math.hypot(dx, dy);
      if (len > 2) {
        ctx.strokeStyle = "#69f0ae";
        ctx.fillStyle = "#69f0ae";
        ctx.lineWidth = 2.5;
        ctx.beginPath();
        ctx.moveTo(x0, y0);
        ctx.lineTo(x0 + dx, y0 + dy);
        ctx.stroke();
        const ux = dx / len;
        const uy = dy / len;
        ctx.beginPath();
        ctx.moveTo(x0 + dx, y0 + dy);
        ctx.lineTo(x0 + dx - 9 * ux - 5 * uy, y0 + dy - 9 * uy + 5 * ux);
        ctx.lineTo(x0 + dx - 9 * ux + 5 * uy, y0 + dy - 9 * uy - 5 * ux);
        ctx.closePath();
        ctx.fill();
      }
    }
    if (v.truth_pos_ned_m && this.truthDiffers) this.drawVehicle(ctx, view, v.truth_pos_ned_m, v.yaw_rad, "rgba(255,138,101,0.8)", 9);
    if (v.pos_ned_m) this.drawVehicle(ctx, view, v.pos_ned_m, v.yaw_rad, msg.link?.state === "lost" ? "#ef5350" : "#ffffff", 13);
  }

  drawVehicle(ctx, view, p, yawRad, color, size) {
    const [x, y] = view.worldToScreen(p);
    const yaw = yawRad ?? 0;
    // Screen angle: north up, yaw clockwise from north.
    const fx = Math.sin(yaw);
    const fy = -Math.cos(yaw);
    const rx = -fy;
    const ry = fx;
    ctx.fillStyle = color;
    ctx.strokeStyle = "#10161d";
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x + fx * size, y + fy * size);
    ctx.lineTo(x - fx * size * 0.6 + rx * size * 0.65, y - fy * size * 0.6 + ry * size * 0.65);
    ctx.lineTo(x - fx * size * 0.25, y - fy * size * 0.25);
    ctx.lineTo(x - fx * size * 0.6 - rx * size * 0.65, y - fy * size * 0.6 - ry * size * 0.65);
    ctx.closePath();
    ctx.fill();
    ctx.stroke();
  }

  // Screen position of the vehicle icon (for tests and for "follow").
  vehicleClient() {
    const p = this.last?.vehicle?.pos_ned_m;
    return p ? this.map.worldToClient(p[0], p[1]) : null;
  }

  clearTrail() {
    this.trail = [];
    this.truthDiffers = false;
    this.chart.clear();
    this.map.render();
  }
}

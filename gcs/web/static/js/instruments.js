// The fly view's instruments: an attitude indicator (roll, pitch, heading) and the readouts
// QGroundControl's instrument panel shows (altitude, climb, ground speed, heading, flight
// time, distance/bearing to home, GPS, battery, radio, position in lat/lon).
//
// Reads the telemetry frame's vehicle.instruments (gcs/web/instruments.py): radians, metres,
// m/s, up-positive altitude; degrees only here, for display.

import { $ } from "./dom.js";
import { formatLatLon, nedToGeodetic } from "./geodetic.js";

const DEG = 180 / Math.PI;
const PITCH_PX_PER_DEG = 2.2;
const COMPASS = ["N", "NE", "E", "SE", "S", "SW", "W", "NW"];

export function formatDuration(s) {
  if (s === null || s === undefined) return "–";
  const m = Math.floor(s / 60);
  return `${String(m).padStart(2, "0")}:${String(Math.floor(s % 60)).padStart(2, "0")}`;
}

const fmt = (v, digits, unit) => (v === null || v === undefined ? "–" : `${v.toFixed(digits)} ${unit}`);
const deg360 = (rad) => (rad === null || rad === undefined ? null : ((rad * DEG) % 360 + 360) % 360);
const compass = (d) => COMPASS[Math.round(d / 45) % 8];

export class Instruments {
  constructor(panel) {
    this.panel = panel;
    this.canvas = $("#attitude", panel);
    this.last = null;
    this.size = null; // [w, h] CSS px, from a ResizeObserver (no layout reads per frame)
    this.drawn = "";
    this.pending = null;
    if (this.canvas) {
      new ResizeObserver(([entry]) => {
        this.size = [entry.contentRect.width, entry.contentRect.height];
        this.drawn = "";
        if (this.pending) this.drawAttitude(...this.pending);
      }).observe(this.canvas);
    }
  }

  // Text changes only when the value does (every write invalidates the page's layout).
  set(id, text, cls) {
    const node = $(`#${id}`, this.panel);
    if (!node) return;
    if (node.textContent !== text) node.textContent = text;
    const name = cls === undefined ? null : `value ${cls}`.trim();
    if (name !== null && node.className !== name) node.className = name;
  }

  update(frame) {
    const v = frame.vehicle || {};
    const ins = v.instruments || {};
    this.last = ins;
    this.set("in-alt", fmt(ins.alt_m, 2, "m"));
    this.set("in-climb", fmt(ins.climb_m_s, 2, "m/s"));
    this.set("in-gs", fmt(ins.ground_speed_m_s, 2, "m/s"));
    const hdg = deg360(v.yaw_rad);
    this.set("in-heading", hdg === null ? "–" : `${Math.round(hdg) % 360}° ${compass(hdg)}`);
    this.set("in-time", formatDuration(ins.flight_time_s));
    const hb = deg360(ins.home_bearing_rad);
    this.set("in-home", ins.home_distance_m === null || ins.home_distance_m === undefined ? "–" : `${ins.home_distance_m.toFixed(1)} m${hb === null ? "" : ` @ ${Math.round(hb) % 360}°`}`);
    const g = ins.gps || {};
    const gpsBad = !(g.fix_type >= 3);
    this.set("in-gps", g.fix_type === undefined ? "–" : `${g.fix} · ${g.satellites ?? "?"} sats · HDOP ${g.hdop ?? "?"}`, gpsBad ? "bad" : "");
    const r = ins.radio;
    this.set("in-radio", r ? `RSSI ${r.rssi}/${r.remrssi} · noise ${r.noise}/${r.remnoise} · err ${r.rxerrors} · fixed ${r.fixed}` : "no radio (RADIO_STATUS) on this link");
    const p = v.pos_ned_m;
    const o = v.origin;
    if (p && o) {
      const [lat, lon, alt] = nedToGeodetic(o, p[0], p[1], p[2]); // the map's projection
      this.set("in-latlon", `${formatLatLon(lat, lon)} · ${alt.toFixed(1)} m AMSL`);
    } else this.set("in-latlon", o ? "–" : "no geodetic origin yet");
    const args = [ins.roll_rad ?? 0, ins.pitch_rad ?? 0, hdg, ins.roll_rad !== null && ins.roll_rad !== undefined];
    this.pending = args;
    const key = args.map((a) => (typeof a === "number" ? a.toFixed(3) : String(a))).join(",");
    if (key !== this.drawn && this.size) {
      this.drawn = key;
      requestAnimationFrame(() => this.drawAttitude(...this.pending));
    }
  }

  drawAttitude(roll, pitch, headingDeg, known) {
    const c = this.canvas;
    if (!c || !this.size || !this.size[0]) return;
    const dpr = window.devicePixelRatio || 1;
    const [w, h] = this.size;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
      c.width = Math.round(w * dpr);
      c.height = Math.round(h * dpr);
    }
    const ctx = c.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    const r = Math.min(w, h - 34) / 2 - 2; // the dial; two text lines below it
    const cx = w / 2;
    const cy = r + 2;
    ctx.clearRect(0, 0, w, h);
    ctx.save();
    ctx.beginPath();
    ctx.arc(cx, cy, r, 0, 2 * Math.PI);
    ctx.clip();
    // The horizon: rotated by -roll (the world turns the other way), moved by pitch.
    ctx.translate(cx, cy);
    ctx.rotate(-roll);
    const off = pitch * DEG * PITCH_PX_PER_DEG;
    ctx.fillStyle = known ? "#3b7fc4" : "#37424d";
    ctx.fillRect(-2 * r, -3 * r + off, 4 * r, 3 * r);
    ctx.fillStyle = known ? "#8a5a2b" : "#2a3139";
    ctx.fillRect(-2 * r, off, 4 * r, 3 * r);
    ctx.strokeStyle = "#ffffff";
    ctx.fillStyle = "#ffffff";
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.moveTo(-2 * r, off);
    ctx.lineTo(2 * r, off);
    ctx.stroke();
    ctx.font = "9px system-ui, sans-serif";
    for (const d of [-20, -10, 10, 20]) {
      const y = off - d * PITCH_PX_PER_DEG;
      const half = Math.abs(d) === 10 ? 14 : 22;
      ctx.beginPath();
      ctx.moveTo(-half, y);
      ctx.lineTo(half, y);
      ctx.stroke();
      ctx.fillText(String(d), half + 3, y + 3);
    }
    ctx.restore();
    // Roll scale and pointer, the fixed aircraft symbol.
    ctx.strokeStyle = "#ffffff";
    ctx.lineWidth = 1.5;
    for (const d of [-60, -45, -30, -20, -10, 0, 10, 20, 30, 45, 60]) {
      const a = (d / DEG) - Math.PI / 2;
      const len = d % 30 === 0 ? 9 : 5;
      ctx.beginPath();
      ctx.moveTo(cx + Math.cos(a) * r, cy + Math.sin(a) * r);
      ctx.lineTo(cx + Math.cos(a) * (r - len), cy + Math.sin(a) * (r - len));
      ctx.stroke();
    }
    const pa = -roll - Math.PI / 2;
    ctx.fillStyle = "#ffd54f";
    ctx.beginPath();
    ctx.moveTo(cx + Math.cos(pa) * (r - 10), cy + Math.sin(pa) * (r - 10));
    ctx.lineTo(cx + Math.cos(pa + 0.07) * (r - 20), cy + Math.sin(pa + 0.07) * (r - 20));
    ctx.lineTo(cx + Math.cos(pa - 0.07) * (r - 20), cy + Math.sin(pa - 0.07) * (r - 20));
    ctx.closePath();
    ctx.fill();
    ctx.strokeStyle = "#ffd54f";
    ctx.lineWidth = 3;
    ctx.beginPath();
    ctx.moveTo(cx - 34, cy);
    ctx.lineTo(cx - 12, cy);
    ctx.lineTo(cx - 6, cy + 6);
    ctx.moveTo(cx + 34, cy);
    ctx.lineTo(cx + 12, cy);
    ctx.lineTo(cx + 6, cy + 6);
    ctx.stroke();
    ctx.fillStyle = "#ffd54f";
    ctx.fillRect(cx - 2, cy - 2, 4, 4);
    ctx.strokeStyle = "#10161d";
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.arc(cx, cy, r, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.fillStyle = "#ffffff";
    ctx.font = "bold 12px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.fillText(headingDeg === null ? "HDG –" : `HDG ${String(Math.round(headingDeg) % 360).padStart(3, "0")}°`, cx, h - 19);
    ctx.font = "11px system-ui, sans-serif";
    ctx.fillText(known ? `roll ${(roll * DEG).toFixed(1)}°  pitch ${(pitch * DEG).toFixed(1)}°` : "no attitude", cx, h - 4);
    ctx.textAlign = "start";
  }
}

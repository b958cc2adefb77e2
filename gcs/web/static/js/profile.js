// The editor's altitude profile: altitude (up, m above home) over along-track distance (m,
// the path's arc length), with the geofence's ceiling and floor; drag a point up or down to
// change its altitude (a corner shared by two segments moves for both, as on the map).
//
// Points are the segments' defining points (line start/end, circle centre, hover position);
// a circle is drawn at its centre's altitude over its length. Edits go through the editor
// (undo, validation), in the mission's NED (altitude = -down).

import { samePoint, samplePath, segmentLength } from "./geometry.js";
import { COLORS } from "./editor_shared.js";

const PAD = { left: 40, right: 10, top: 10, bottom: 22 };
const HIT_PX = 10;

export class ProfileView {
  constructor(canvas, editor) {
    this.canvas = canvas;
    this.editor = editor;
    this.drag = null;
    this.handles = [];
    if (!canvas) return;
    canvas.addEventListener("pointerdown", (ev) => this.down(ev));
    canvas.addEventListener("pointermove", (ev) => this.move(ev));
    canvas.addEventListener("pointerup", () => this.up());
    canvas.addEventListener("pointercancel", () => this.up());
    new ResizeObserver(() => this.render()).observe(canvas);
  }

  // [{x: along-track m, alt: m, seg, key, point}] for every defining point, and the polyline.
  layout() {
    const handles = [];
    const line = [];
    let s0 = 0;
    this.editor.mission.segments.forEach((seg, i) => {
      const len = segmentLength(seg);
      if (seg.type === "line") {
        handles.push({ x: s0, alt: -seg.start[2], seg: i, key: "start" }, { x: s0 + len, alt: -seg.end[2], seg: i, key: "end" });
        line.push([s0, -seg.start[2], i], [s0 + len, -seg.end[2], i]);
      } else if (seg.type === "circle") {
        const alt = -seg.center[2];
        handles.push({ x: s0 + len / 2, alt, seg: i, key: "center" });
        const pts = samplePath(seg, Math.max(len / 50, 0.05));
        pts.forEach((p, k) => line.push([s0 + (len * k) / Math.max(pts.length - 1, 1), -p[2], i]));
      } else if (seg.type === "hover") {
        handles.push({ x: s0, alt: -seg.position[2], seg: i, key: "position" });
        line.push([s0, -seg.position[2], i]);
      }
      s0 += len;
    });
    return { handles, line, total: s0 };
  }

  scales(layout) {
    const w = this.canvas.clientWidth || 300;
    const h = this.canvas.clientHeight || 150;
    const f = this.editor.mission.geofence;
    const alts = [0, ...layout.handles.map((p) => p.alt)];
    if (f) alts.push(f.max_altitude_m, f.min_altitude_m ?? 0);
    let lo = Math.min(...alts);
    let hi = Math.max(...alts);
    const span = Math.max(hi - lo, 1);
    lo -= span * 0.08;
    hi += span * 0.12;
    const total = Math.max(layout.total, 1);
    const sx = (w - PAD.left - PAD.right) / total;
    const sy = (h - PAD.top - PAD.bottom) / (hi - lo);
    return {
      w,
      h,
      lo,
      hi,
      toX: (x) => PAD.left + x * sx,
      toY: (alt) => h - PAD.bottom - (alt - lo) * sy,
      altAt: (y) => lo + (h - PAD.bottom - y) / sy,
    };
  }

  render() {
    const c = this.canvas;
    if (!c || !c.clientWidth) return;
    const dpr = window.devicePixelRatio || 1;
    c.width = Math.round(c.clientWidth * dpr);
    c.height = Math.round(c.clientHeight * dpr);
    const ctx = c.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    const L = this.layout();
    const S = this.scales(L);
    this.handles = L.handles;
    this.S = S;
    ctx.clearRect(0, 0, S.w, S.h);
    ctx.font = "10px system-ui, sans-serif";
    ctx.fillStyle = "#7d8b98";
    ctx.strokeStyle = "#26323e";
    ctx.lineWidth = 1;
    const step = niceStep((S.hi - S.lo) / 4);
    for (let a = Math.ceil(S.lo / step) * step; a <= S.hi; a += step) {
      const y = Math.round(S.toY(a)) + 0.5;
      ctx.beginPath();
      ctx.moveTo(PAD.left, y);
      ctx.lineTo(S.w - PAD.right, y);
      ctx.stroke();
      ctx.fillText(`${+a.toFixed(2)} m`, 2, y + 3);
    }
    ctx.fillText(`0 … ${L.total.toFixed(1)} m along the path`, PAD.left, S.h - 6);
    const f = this.editor.mission.geofence;
    if (f) {
      ctx.setLineDash([5, 4]);
      ctx.strokeStyle = "#ef5350";
      ctx.lineWidth = 1.5;
      for (const [alt, label] of [[f.max_altitude_m, "fence ceiling"], [f.min_altitude_m ?? 0, "fence floor"]]) {
        const y = S.toY(alt);
        ctx.beginPath();
        ctx.moveTo(PAD.left, y);
        ctx.lineTo(S.w - PAD.right, y);
        ctx.stroke();
        ctx.fillStyle = "#ef5350";
        ctx.fillText(`${label} ${alt} m`, S.w - PAD.right - 100, y - 3);
      }
      ctx.setLineDash([]);
    }
    ctx.lineWidth = 2.5;
    for (let k = 1; k < L.line.length; k++) {
      const [x0, a0, i0] = L.line[k - 1];
      const [x1, a1, i1] = L.line[k];
      ctx.strokeStyle = COLORS[i1 % COLORS.length];
      if (i0 !== i1) ctx.strokeStyle = "#5d6b78";
      ctx.beginPath();
      ctx.moveTo(S.toX(x0), S.toY(a0));
      ctx.lineTo(S.toX(x1), S.toY(a1));
      ctx.stroke();
    }
    for (const p of L.handles) {
      const over = f && (p.alt > f.max_altitude_m || p.alt < (f.min_altitude_m ?? 0));
      ctx.fillStyle = over ? "#ef5350" : "#ffffff";
      ctx.strokeStyle = "#10161d";
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.arc(S.toX(p.x), S.toY(p.alt), 5, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    }
    if (!L.handles.length) {
      ctx.fillStyle = "#7d8b98";
      ctx.fillText("altitude profile: draw a path first", PAD.left + 6, S.h / 2);
    }
  }

  // Client coordinates of handle i (what a test drags).
  handleClient(i) {
    const p = this.handles[i];
    if (!p || !this.S) return null;
    const r = this.canvas.getBoundingClientRect();
    return [r.left + this.S.toX(p.x), r.top + this.S.toY(p.alt)];
  }

  local(ev) {
    const r = this.canvas.getBoundingClientRect();
    return [ev.clientX - r.left, ev.clientY - r.top];
  }

  down(ev) {
    if (this.editor.readOnly || !this.S) return;
    const [x, y] = this.local(ev);
    let best = null;
    let bestD = HIT_PX;
    this.handles.forEach((p) => {
      const d = Math.hypot(this.S.toX(p.x) - x, this.S.toY(p.alt) - y);
      if (d < bestD) [best, bestD] = [p, d];
    });
    if (!best) return;
    const seg = this.editor.mission.segments[best.seg];
    const point = seg[best.key];
    // every stored point at the same place (shared corners) moves with it
    const joined = [];
    this.editor.mission.segments.forEach((s) => {
      for (const key of ["start", "end", "center", "position"]) if (s[key] && samePoint(s[key], point)) joined.push([s, key]);
    });
    this.editor.snapshot();
    this.editor.selection = { kind: "segment", index: best.seg };
    this.drag = { joined };
    this.canvas.setPointerCapture(ev.pointerId);
  }

  move(ev) {
    if (!this.drag) return;
    const [, y] = this.local(ev);
    const alt = Math.round(this.S.altAt(y) * 100) / 100;
    for (const [s, key] of this.drag.joined) s[key] = [s[key][0], s[key][1], -alt];
    this.editor.changed({ panel: false });
  }

  up() {
    if (!this.drag) return;
    this.drag = null;
    this.editor.renderPanel();
    this.render();
  }
}

function niceStep(v) {
  const e = 10 ** Math.floor(Math.log10(Math.max(v, 1e-6)));
  for (const m of [1, 2, 5, 10]) if (m * e >= v) return m * e;
  return 10 * e;
}

// The editor's drawing on the map (segments, obstacles, fence, pending tool, handles, quiver):
// methods mixed into Editor (editor.js), `this` is the editor.

import { circlePoint, dist2d, samplePath, segmentStart } from "./geometry.js";
import { COLORS } from "./editor_shared.js";


export class EditorDrawing {
  // --- drawing --------------------------------------------------------------------------
  draw(ctx, view) {
    const m = this.mission;
    this.drawFence(ctx, view, m.geofence);
    (m.obstacles || []).forEach((o, i) => this.drawObstacle(ctx, view, o, i));
    m.segments.forEach((s, i) => this.drawSegment(ctx, view, s, i));
    this.drawPending(ctx, view);
    if (this.selection && !this.readOnly) {
      for (const h of this.handlesOf(this.selection.kind, this.selection.index)) {
        const [x, y] = view.worldToScreen(h.p);
        ctx.fillStyle = "#ffffff";
        ctx.strokeStyle = "#10161d";
        ctx.lineWidth = 2;
        ctx.beginPath();
        ctx.arc(x, y, 5.5, 0, 2 * Math.PI);
        ctx.fill();
        ctx.stroke();
      }
    }
  }

  segmentColor(i) {
    if (this.problemsFor("segment", i).length) return "#ef5350";
    return COLORS[i % COLORS.length];
  }

  drawSegment(ctx, view, s, i) {
    const selected = this.selection?.kind === "segment" && this.selection.index === i;
    const color = this.segmentColor(i);
    const pts = samplePath(s, 2 / view.pxPerM).map((p) => view.worldToScreen(p));
    ctx.strokeStyle = color;
    ctx.fillStyle = color;
    ctx.lineWidth = selected ? 4 : 2.5;
    if (s.type === "hover") {
      const [x, y] = pts[0];
      ctx.beginPath();
      ctx.arc(x, y, 9, 0, 2 * Math.PI);
      ctx.stroke();
      ctx.beginPath();
      ctx.moveTo(x, y);
      ctx.lineTo(x, y - 6);
      ctx.moveTo(x, y);
      ctx.lineTo(x + 4, y + 2);
      ctx.stroke();
      ctx.font = "11px system-ui, sans-serif";
      ctx.fillText(`${s.duration_s}s`, x + 12, y - 8);
    } else {
      ctx.beginPath();
      pts.forEach(([x, y], k) => (k ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
      ctx.stroke();
      this.drawArrows(ctx, pts);
      if (s.type === "circle") {
        const [cx, cy] = view.worldToScreen(s.center);
        ctx.lineWidth = 1.5;
        ctx.beginPath();
        ctx.moveTo(cx - 5, cy);
        ctx.lineTo(cx + 5, cy);
        ctx.moveTo(cx, cy - 5);
        ctx.lineTo(cx, cy + 5);
        ctx.stroke();
      }
    }
    // Index label at the segment's start.
    const [lx, ly] = view.worldToScreen(segmentStart(s));
    ctx.font = "bold 11px system-ui, sans-serif";
    ctx.fillStyle = color;
    if (s.type !== "hover") ctx.fillText(String(i + 1), lx + 6, ly + 14);
  }

  drawArrows(ctx, pts) {
    let acc = 0;
    for (let k = 1; k < pts.length; k++) {
      const [x0, y0] = pts[k - 1];
      const [x1, y1] = pts[k];
      const len = Math.hypot(x1 - x0, y1 - y0);
      acc += len;
      if (acc < 70 || len < 1e-6) continue;
      acc = 0;
      const ux = (x1 - x0) / len;
      const uy = (y1 - y0) / len;
      ctx.beginPath();
      ctx.moveTo(x1, y1);
      ctx.lineTo(x1 - 9 * ux - 5 * uy, y1 - 9 * uy + 5 * ux);
      ctx.lineTo(x1 - 9 * ux + 5 * uy, y1 - 9 * uy - 5 * ux);
      ctx.closePath();
      ctx.fill();
    }
    if (pts.length >= 2 && pts.length < 4) {
      const [x0, y0] = pts[0];
      const [x1, y1] = pts[pts.length - 1];
      const len = Math.hypot(x1 - x0, y1 - y0);
      if (len > 30) {
        const mx = (x0 + x1) / 2;
        const my = (y0 + y1) / 2;
        const ux = (x1 - x0) / len;
        const uy = (y1 - y0) / len;
        ctx.beginPath();
        ctx.moveTo(mx + 6 * ux, my + 6 * uy);
        ctx.lineTo(mx - 6 * ux - 5 * uy, my - 6 * uy + 5 * ux);
        ctx.lineTo(mx - 6 * ux + 5 * uy, my - 6 * uy - 5 * ux);
        ctx.closePath();
        ctx.fill();
      }
    }
  }

  drawObstacle(ctx, view, o, i) {
    const selected = this.selection?.kind === "obstacle" && this.selection.index === i;
    const bad = this.problemsFor("obstacle", i).length > 0;
    ctx.strokeStyle = bad ? "#ef5350" : "#e57373";
    ctx.fillStyle = "rgba(229,115,115,0.22)";
    ctx.lineWidth = selected ? 3 : 1.5;
    ctx.beginPath();
    if (o.type === "cylinder") {
      const [x, y] = view.worldToScreen(o.center);
      ctx.arc(x, y, o.radius * view.pxPerM, 0, 2 * Math.PI);
    } else if (o.type === "box") {
      const [x0, y0] = view.worldToScreen([o.max[0], o.min[1]]);
      const [x1, y1] = view.worldToScreen([o.min[0], o.max[1]]);
      ctx.rect(x0, y0, x1 - x0, y1 - y0);
    }
    ctx.fill();
    ctx.stroke();
  }

  drawFence(ctx, view, fence) {
    if (!fence) return;
    const selected = this.selection?.kind === "fence";
    const bad = this.problemsFor("fence", 0).length > 0;
    ctx.strokeStyle = bad ? "#ef5350" : "#ffd54f";
    ctx.lineWidth = selected ? 2.5 : 1.5;
    ctx.setLineDash([8, 6]);
    const [hx, hy] = view.worldToScreen([0, 0]);
    ctx.beginPath();
    ctx.arc(hx, hy, fence.max_horizontal_m * view.pxPerM, 0, 2 * Math.PI);
    ctx.stroke();
    if (fence.polygon?.length) {
      ctx.fillStyle = "rgba(255,213,79,0.05)";
      ctx.beginPath();
      fence.polygon.forEach((p, k) => {
        const [x, y] = view.worldToScreen(p);
        if (k) ctx.lineTo(x, y);
        else ctx.moveTo(x, y);
      });
      ctx.closePath();
      ctx.fill();
      ctx.stroke();
    }
    ctx.setLineDash([]);
  }

  drawPending(ctx, view) {
    const p = this.pending;
    const cur = view.cursorWorld;
    ctx.strokeStyle = "#ffffff";
    ctx.fillStyle = "#ffffff";
    ctx.lineWidth = 1.5;
    ctx.setLineDash([5, 4]);
    if (this.tool === "line" && cur) {
      const from = this.chainPoint() ?? p?.points[0];
      if (from) {
        const [x0, y0] = view.worldToScreen(from);
        const [x1, y1] = view.worldToScreen(cur);
        ctx.beginPath();
        ctx.moveTo(x0, y0);
        ctx.lineTo(x1, y1);
        ctx.stroke();
        ctx.setLineDash([]);
        ctx.font = "12px system-ui, sans-serif";
        ctx.fillText(`${dist2d(from, cur).toFixed(2)} m`, x1 + 10, y1 - 10);
      }
    }
    if (p && (p.kind === "circle" || p.kind === "obstacle") && cur) {
      const c = p.points[0];
      const [cx, cy] = view.worldToScreen(c);
      const r = dist2d(c, cur);
      ctx.beginPath();
      ctx.arc(cx, cy, r * view.pxPerM, 0, 2 * Math.PI);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillText(`r ${r.toFixed(2)} m`, cx + 8, cy - 8);
    }
    if (p?.kind === "fence") {
      ctx.strokeStyle = "#ffd54f";
      ctx.beginPath();
      const pts = cur ? [...p.points, cur] : p.points;
      pts.forEach((q, k) => {
        const [x, y] = view.worldToScreen(q);
        if (k) ctx.lineTo(x, y);
        else ctx.moveTo(x, y);
      });
      ctx.stroke();
    }
    if (p?.points?.[0]) {
      const [x, y] = view.worldToScreen(p.points[0]);
      ctx.setLineDash([]);
      ctx.beginPath();
      ctx.arc(x, y, 4, 0, 2 * Math.PI);
      ctx.fill();
    }
    ctx.setLineDash([]);
  }

  drawQuiver(ctx, view) {
    const q = this.quiver;
    if (!this.showQuiver || !q) return;
    let vmax = 1e-9;
    for (let k = 0; k < q.north_m.length; k++) vmax = Math.max(vmax, Math.hypot(q.vel_north_m_s[k], q.vel_east_m_s[k]));
    const spacingPx = Math.max(8, view.pxPerM * Math.abs((q.east_m[1] ?? q.east_m[0] + 1) - q.east_m[0] || 1));
    const scale = (0.85 * Math.min(spacingPx, 40)) / vmax;
    ctx.strokeStyle = "rgba(144,202,249,0.75)";
    ctx.fillStyle = "rgba(144,202,249,0.75)";
    ctx.lineWidth = 1.2;
    for (let k = 0; k < q.north_m.length; k++) {
      const [x, y] = view.worldToScreen([q.north_m[k], q.east_m[k]]);
      const dx = q.vel_east_m_s[k] * scale;
      const dy = -q.vel_north_m_s[k] * scale;
      const len = Math.hypot(dx, dy);
      if (len < 0.5) continue;
      ctx.beginPath();
      ctx.moveTo(x, y);
      ctx.lineTo(x + dx, y + dy);
      ctx.stroke();
      const ux = dx / len;
      const uy = dy / len;
      const h = Math.min(5, len * 0.4);
      ctx.beginPath();
      ctx.moveTo(x + dx, y + dy);
      ctx.lineTo(x + dx - h * ux - 0.6 * h * uy, y + dy - h * uy + 0.6 * h * ux);
      ctx.lineTo(x + dx - h * ux + 0.6 * h * uy, y + dy - h * uy - 0.6 * h * ux);
      ctx.closePath();
      ctx.fill();
    }
  }

  // --- side panel ---------------------------------------------------------------------
}

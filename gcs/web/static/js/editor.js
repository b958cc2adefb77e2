// The plan view's mission editor: tools, selection, drag, side panel, undo, validation.
//
// The mission is kept exactly in the file format (streamline.mission/1; points are
// [north, east, down] metres from home). The side panel shows altitude (up, = -down) because
// that is what people think in; everything stored is NED.

import { api, ApiError } from "./api.js";
import { $, el, toast } from "./dom.js";
import {
  bearingDeg,
  circlePoint,
  dist2d,
  distToPolyline2d,
  roundPoint,
  samePoint,
  samplePath,
  segmentEnd,
  segmentStart,
} from "./geometry.js";
import { EditorDrawing } from "./editor_draw.js";
import { EditorFiles } from "./editor_files.js";
import { EditorPanel } from "./editor_panel.js";
import { TOOLS } from "./editor_shared.js";

export { TOOLS };

const DEG = Math.PI / 180;
const HIT_PX = 9;

export function emptyMission(name = "new mission") {
  return {
    schema: "streamline.mission/1",
    name,
    defaults: { speed: 0.2, convergence_speed: 0.2, k_f: 8.0 },
    segments: [],
    obstacles: [],
    finish: "land",
  };
}

const clone = (v) => JSON.parse(JSON.stringify(v));

export class Editor {
  constructor(map, panel) {
    this.map = map;
    this.panel = panel;
    this.mission = emptyMission();
    this.missionId = null;
    this.dirty = false;
    this.tool = "select";
    this.pending = null; // tool in progress: {kind, points: [...]}
    this.selection = null; // {kind: "segment"|"obstacle"|"fence"|"vertex", index}
    this.drag = null;
    this.undoStack = [];
    this.redoStack = [];
    this.problems = []; // [{loc, location, msg}]
    this.validSummary = null;
    this.validateSeq = 0;
    this.validateTimer = null;
    this.quiver = null;
    this.showQuiver = false;
    this.quiverSeq = 0;
    this.readOnly = false;
    this.opts = { altM: 1.5, turns: 1, direction: "cw", hoverS: 5, obstacleHeightM: 3 };
    this.onMissionChange = null;
    this.layer = { draw: (ctx, view) => this.draw(ctx, view) };
    this.quiverLayer = { draw: (ctx, view) => this.drawQuiver(ctx, view) };
    this.renderPanel();
    this.scheduleValidate();
  }

  // --- model changes ----------------------------------------------------------------
  snapshot() {
    this.undoStack.push(JSON.stringify(this.mission));
    if (this.undoStack.length > 200) this.undoStack.shift();
    this.redoStack = [];
  }

  changed({ panel = true } = {}) {
    this.dirty = true;
    if (panel) this.renderPanel();
    this.map.render();
    this.scheduleValidate();
    this.onMissionChange?.(this.mission);
  }

  edit(fn, opts) {
    this.snapshot();
    fn(this.mission);
    this.changed(opts);
  }

  undo() {
    if (!this.undoStack.length) return;
    this.redoStack.push(JSON.stringify(this.mission));
    this.mission = JSON.parse(this.undoStack.pop());
    this.fixSelection();
    this.changed();
  }

  redo() {
    if (!this.redoStack.length) return;
    this.undoStack.push(JSON.stringify(this.mission));
    this.mission = JSON.parse(this.redoStack.pop());
    this.fixSelection();
    this.changed();
  }

  fixSelection() {
    const s = this.selection;
    if (!s) return;
    const list = s.kind === "segment" ? this.mission.segments : s.kind === "obstacle" ? this.mission.obstacles : null;
    if (list && s.index >= list.length) this.selection = null;
    if (s.kind === "fence" && !this.mission.geofence) this.selection = null;
  }

  load(mission, id = null) {
    this.mission = clone(mission);
    this.mission.segments ??= [];
    this.mission.obstacles ??= [];
    this.missionId = id;
    this.dirty = false;
    this.selection = null;
    this.pending = null;
    this.undoStack = [];
    this.redoStack = [];
    this.renderPanel();
    this.fitToMission();
    this.scheduleValidate();
    this.onMissionChange?.(this.mission);
  }

  // The point new segments chain from (the end of the last segment), or null.
  chainPoint() {
    const segs = this.mission.segments;
    return segs.length ? segmentEnd(segs[segs.length - 1]) : null;
  }

  newDown() {
    const c = this.chainPoint();
    return c ? c[2] : -this.opts.altM;
  }

  addSegments(...segs) {
    this.edit((m) => m.segments.push(...segs));
    this.selection = { kind: "segment", index: this.mission.segments.length - 1 };
    this.renderPanel();
  }

  // --- tools ------------------------------------------------------------------------
  setTool(tool) {
    if (this.readOnly && tool !== "select") return;
    this.tool = tool;
    this.pending = null;
    this.map.canvas.dataset.tool = tool;
    this.renderPanel();
    this.map.render();
  }

  cancel() {
    if (this.pending) {
      if (this.pending.kind === "fence" && this.pending.points.length >= 3) return this.finishFence();
      this.pending = null;
    } else if (this.tool !== "select") {
      this.tool = "select";
    } else {
      this.selection = null;
    }
    this.renderPanel();
    this.map.render();
  }

  click(world) {
    if (this.readOnly) return;
    const [n, e] = world.map((v) => Math.round(v * 100) / 100);
    const d = this.newDown();
    switch (this.tool) {
      case "select":
        this.selectAt(world);
        return;
      case "line": {
        const from = this.chainPoint() ?? this.pending?.points[0];
        if (!from) {
          this.pending = { kind: "line", points: [[n, e, d]] };
          this.map.render();
          return;
        }
        const to = [n, e, from[2]];
        if (samePoint(from, to, 0.01)) return;
        this.pending = null;
        this.addSegments({ type: "line", start: roundPoint(from), end: to });
        return;
      }
      case "circle": {
        if (!this.pending) {
          this.pending = { kind: "circle", points: [[n, e, d]] };
          this.map.render();
          return;
        }
        const center = this.pending.points[0];
        const radius = Math.round(dist2d(center, [n, e]) * 100) / 100;
        if (radius < 0.05) return;
        this.pending = null;
        const chain = this.chainPoint();
        const segs = [];
        let bearing = bearingDeg(center, [n, e]);
        if (chain) {
          center[2] = chain[2];
          if (dist2d(chain, center) > 1e-6) bearing = bearingDeg(center, chain);
          const entry = roundPoint(circlePoint(center, radius, bearing * DEG));
          if (!samePoint(chain, entry, 0.01)) segs.push({ type: "line", start: roundPoint(chain), end: entry });
        }
        segs.push({
          type: "circle",
          center: roundPoint(center),
          radius,
          start_bearing_deg: Math.round(bearing * 100) / 100,
          turns: this.opts.turns,
          direction: this.opts.direction,
        });
        this.addSegments(...segs);
        return;
      }
      case "hover": {
        const chain = this.chainPoint();
        const p = [n, e, d];
        const segs = [];
        if (chain && !samePoint(chain, p, 0.01)) segs.push({ type: "line", start: roundPoint(chain), end: p });
        segs.push({ type: "hover", position: chain && samePoint(chain, p, 0.01) ? roundPoint(chain) : p, duration_s: this.opts.hoverS });
        this.addSegments(...segs);
        return;
      }
      case "obstacle": {
        if (!this.pending) {
          this.pending = { kind: "obstacle", points: [[n, e]] };
          this.map.render();
          return;
        }
        const c = this.pending.points[0];
        const radius = Math.round(dist2d(c, [n, e]) * 100) / 100;
        if (radius < 0.05) return;
        this.pending = null;
        this.edit((m) => m.obstacles.push({ type: "cylinder", center: c, radius, height: this.opts.obstacleHeightM }));
        this.selection = { kind: "obstacle", index: this.mission.obstacles.length - 1 };
        this.renderPanel();
        return;
      }
      case "fence": {
        if (!this.pending) this.pending = { kind: "fence", points: [] };
        const pts = this.pending.points;
        if (pts.length >= 3) {
          const [fx, fy] = this.map.worldToScreen(pts[0]);
          const [cx, cy] = this.map.worldToScreen([n, e]);
          if (Math.hypot(fx - cx, fy - cy) < HIT_PX * 1.5) return this.finishFence();
        }
        pts.push([n, e]);
        this.map.render();
        return;
      }
      default:
    }
  }

  doubleClick() {
    if (this.pending?.kind === "fence" && this.pending.points.length >= 3) this.finishFence();
  }

  finishFence() {
    const pts = this.pending.points;
    this.pending = null;
    const far = Math.max(...pts.map((p) => Math.hypot(p[0], p[1])));
    this.edit((m) => {
      m.geofence = m.geofence ?? { max_horizontal_m: Math.ceil(far + 1), max_altitude_m: 10, min_altitude_m: 0 };
      m.geofence.polygon = pts;
      m.geofence.max_horizontal_m = Math.max(m.geofence.max_horizontal_m, Math.ceil(far + 1));
    });
    this.selection = { kind: "fence", index: 0 };
    this.tool = "select";
    this.renderPanel();
  }

  // --- hit testing and drag (select tool) --------------------------------------------
  handlesOf(kind, index) {
    const m = this.mission;
    if (kind === "segment") {
      const s = m.segments[index];
      if (!s) return [];
      if (s.type === "line") return [{ key: "start", p: s.start }, { key: "end", p: s.end }];
      if (s.type === "hover") return [{ key: "position", p: s.position }];
      if (s.type === "circle") return [{ key: "center", p: s.center }, { key: "rim", p: segmentStart(s) }];
    }
    if (kind === "obstacle") {
      const o = m.obstacles[index];
      if (o?.type === "cylinder") return [{ key: "center", p: o.center }, { key: "rim", p: [o.center[0] + o.radius, o.center[1]] }];
    }
    if (kind === "fence" && m.geofence?.polygon) {
      return m.geofence.polygon.map((p, i) => ({ key: `v${i}`, p }));
    }
    return [];
  }

  hitHandle(sx, sy) {
    const s = this.selection;
    if (!s) return null;
    for (const h of this.handlesOf(s.kind, s.index)) {
      const [hx, hy] = this.map.worldToScreen(h.p);
      if (Math.hypot(hx - sx, hy - sy) <= HIT_PX) return h;
    }
    return null;
  }

  hitTest(world) {
    const tol = HIT_PX / this.map.pxPerM;
    const segs = this.mission.segments;
    for (let i = segs.length - 1; i >= 0; i--) {
      const pts = samplePath(segs[i], Math.max(0.05, tol / 2));
      if (distToPolyline2d(world, pts) <= tol) return { kind: "segment", index: i };
    }
    const obs = this.mission.obstacles || [];
    for (let i = obs.length - 1; i >= 0; i--) {
      const o = obs[i];
      if (o.type === "cylinder" && dist2d(world, o.center) <= o.radius + tol) return { kind: "obstacle", index: i };
      if (o.type === "box" && world[0] >= o.min[0] - tol && world[0] <= o.max[0] + tol && world[1] >= o.min[1] - tol && world[1] <= o.max[1] + tol) return { kind: "obstacle", index: i };
    }
    const poly = this.mission.geofence?.polygon;
    if (poly) {
      if (distToPolyline2d(world, [...poly, poly[0]]) <= tol) return { kind: "fence", index: 0 };
    }
    return null;
  }

  selectAt(world) {
    this.selection = this.hitTest(world);
    this.renderPanel();
    this.map.render();
  }

  pointerDown(world, ev, [sx, sy]) {
    if (this.readOnly || this.tool !== "select" || ev.button !== 0) return false;
    let handle = this.hitHandle(sx, sy);
    if (!handle) {
      const hit = this.hitTest(world);
      if (!hit) return false;
      this.selection = hit;
      this.renderPanel();
      handle = this.hitHandle(sx, sy);
      if (!handle) {
        this.map.render();
        return true;
      }
    }
    this.drag = { handle, before: JSON.stringify(this.mission), joints: this.jointsOf(this.selection) };
    return true;
  }

  // Neighbour points joined to the selected segment's start/end when a drag begins.
  jointsOf(sel) {
    if (sel?.kind !== "segment") return {};
    const segs = this.mission.segments;
    const s = segs[sel.index];
    const prev = segs[sel.index - 1];
    const next = segs[sel.index + 1];
    return {
      prev: prev && prev.type !== "circle" && samePoint(segmentEnd(prev), segmentStart(s), 0.01),
      next: next && next.type !== "circle" && samePoint(segmentStart(next), segmentEnd(s), 0.01),
    };
  }

  reattach(sel, joints) {
    const segs = this.mission.segments;
    const s = segs[sel.index];
    const prev = segs[sel.index - 1];
    const next = segs[sel.index + 1];
    if (joints.prev) {
      const p = roundPoint(segmentStart(s));
      if (prev.type === "line") prev.end = p;
      else prev.position = p;
    }
    if (joints.next) {
      const p = roundPoint(segmentEnd(s));
      if (next.type === "line") next.start = p;
      else next.position = p;
    }
  }

  pointerMove(world) {
    if (!this.drag) return;
    const [n, e] = world.map((v) => Math.round(v * 100) / 100);
    const sel = this.selection;
    const key = this.drag.handle.key;
    const m = this.mission;
    if (sel.kind === "segment") {
      const s = m.segments[sel.index];
      if (s.type === "line") s[key] = [n, e, s[key][2]];
      else if (s.type === "hover") s.position = [n, e, s.position[2]];
      else if (s.type === "circle" && key === "center") s.center = [n, e, s.center[2]];
      else if (s.type === "circle" && key === "rim") {
        s.radius = Math.max(0.05, Math.round(dist2d(s.center, [n, e]) * 100) / 100);
        s.start_bearing_deg = Math.round(bearingDeg(s.center, [n, e]) * 100) / 100;
      }
      this.reattach(sel, this.drag.joints);
    } else if (sel.kind === "obstacle") {
      const o = m.obstacles[sel.index];
      if (key === "center") o.center = [n, e];
      else o.radius = Math.max(0.05, Math.round(dist2d(o.center, [n, e]) * 100) / 100);
    } else if (sel.kind === "fence") {
      m.geofence.polygon[Number(key.slice(1))] = [n, e];
    }
    this.drag.handle.p = null;
    this.drag.handle = this.handlesOf(sel.kind, sel.index).find((h) => h.key === key) || this.drag.handle;
    this.map.render();
  }

  pointerUp() {
    if (!this.drag) return;
    const before = this.drag.before;
    this.drag = null;
    if (before !== JSON.stringify(this.mission)) {
      this.undoStack.push(before);
      this.redoStack = [];
      this.changed();
    }
  }

  cancelDrag() {
    if (this.drag) {
      this.mission = JSON.parse(this.drag.before);
      this.drag = null;
      this.map.render();
    }
  }

  deleteSelection() {
    const s = this.selection;
    if (!s || this.readOnly) return;
    this.edit((m) => {
      if (s.kind === "segment") m.segments.splice(s.index, 1);
      else if (s.kind === "obstacle") m.obstacles.splice(s.index, 1);
      else if (s.kind === "fence") delete m.geofence;
    });
    this.selection = null;
    this.renderPanel();
  }

  move(delta) {
    const s = this.selection;
    if (!s || this.readOnly || s.kind !== "segment") return;
    const j = s.index + delta;
    if (j < 0 || j >= this.mission.segments.length) return;
    this.edit((m) => {
      const [seg] = m.segments.splice(s.index, 1);
      m.segments.splice(j, 0, seg);
    });
    this.selection = { kind: "segment", index: j };
    this.renderPanel();
  }

  fitToMission() {
    const pts = [[0, 0]];
    for (const s of this.mission.segments) pts.push(...samplePath(s, 0.5));
    for (const o of this.mission.obstacles || []) {
      if (o.type === "cylinder") pts.push([o.center[0] + o.radius, o.center[1] + o.radius], [o.center[0] - o.radius, o.center[1] - o.radius]);
    }
    const fence = this.mission.geofence;
    for (const p of fence?.polygon || []) pts.push(p);
    // The geofence is always in view: its circle around home too.
    if (fence?.max_horizontal_m) pts.push([fence.max_horizontal_m, fence.max_horizontal_m], [-fence.max_horizontal_m, -fence.max_horizontal_m]);
    const b = { nMin: Infinity, nMax: -Infinity, eMin: Infinity, eMax: -Infinity };
    for (const p of pts) {
      b.nMin = Math.min(b.nMin, p[0]);
      b.nMax = Math.max(b.nMax, p[0]);
      b.eMin = Math.min(b.eMin, p[1]);
      b.eMax = Math.max(b.eMax, p[1]);
    }
    if (pts.length === 1) Object.assign(b, { nMin: -5, nMax: 5, eMin: -5, eMax: 5 });
    this.map.fit(b, 60);
  }

  // --- validation and quiver ------------------------------------------------------------
  scheduleValidate() {
    clearTimeout(this.validateTimer);
    this.validateTimer = setTimeout(() => this.validate(), 250);
  }

  async validate() {
    if (document.body.dataset.readonly === "true") return; // watch-only viewers cannot call it
    const seq = ++this.validateSeq;
    if (!this.mission.segments.length) {
      this.problems = [];
      this.validSummary = null;
      this.renderStatus();
      this.map.render();
      return;
    }
    try {
      const rep = await api.validate(this.mission);
      if (seq !== this.validateSeq) return;
      this.problems = [];
      this.validSummary = rep;
    } catch (err) {
      if (seq !== this.validateSeq) return;
      this.validSummary = null;
      this.problems = err instanceof ApiError && err.problems.length ? err.problems : [{ loc: [], location: "", msg: err.message }];
    }
    this.renderStatus();
    this.renderList();
    this.map.render();
    if (this.showQuiver) this.refreshQuiver();
  }

  // Problems for one item: the 422 entries whose loc starts with ["body", kind, index].
  problemsFor(kind, index) {
    const key = kind === "segment" ? "segments" : kind === "obstacle" ? "obstacles" : "geofence";
    return this.problems.filter((p) => {
      const loc = (p.loc || []).filter((x) => x !== "body");
      return loc[0] === key && (key === "geofence" || loc[1] === index);
    });
  }

  setQuiver(on) {
    this.showQuiver = on;
    if (on) this.refreshQuiver();
    else this.quiver = null;
    this.map.render();
    const box = $("#quiver-toggle");
    if (box) box.checked = on;
  }

  async refreshQuiver() {
    if (!this.showQuiver || !this.mission.segments.length || this.problems.length) {
      this.quiver = null;
      this.map.render();
      return;
    }
    const b = this.map.visibleBounds();
    const spacing = Math.max((b.eMax - b.eMin) / 28, (b.nMax - b.nMin) / 28, 0.02);
    const seq = ++this.quiverSeq;
    try {
      const q = await api.fieldPreview({
        mission: this.mission,
        north_min_m: b.nMin,
        north_max_m: b.nMax,
        east_min_m: b.eMin,
        east_max_m: b.eMax,
        spacing_m: +spacing.toPrecision(3),
      });
      if (seq === this.quiverSeq) {
        this.quiver = q;
        this.map.render();
      }
    } catch (err) {
      if (seq === this.quiverSeq) {
        this.quiver = null;
        toast(`field preview: ${err.message}`, "error");
      }
    }
  }
}

// The drawing, the side panel and the server actions live in their own modules, as methods
// of the same editor.
for (const part of [EditorDrawing, EditorPanel, EditorFiles]) {
  for (const name of Object.getOwnPropertyNames(part.prototype)) {
    if (name !== "constructor") Editor.prototype[name] = part.prototype[name];
  }
}

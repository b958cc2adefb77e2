// The editor's side panel (tools, options, mission fields, segment list, properties, status):
// methods mixed into Editor (editor.js), `this` is the editor.

import { $, el, numberField, selectField } from "./dom.js";
import { formatLatLon } from "./geodetic.js";
import { segmentLength } from "./geometry.js";
import { COLORS, TOOLS } from "./editor_shared.js";

export class EditorPanel {
  renderPanel() {
    const toolBox = $("#tools", this.panel);
    toolBox.replaceChildren(
      ...Object.entries(TOOLS).map(([name, t]) =>
        el(
          "button",
          {
            class: name === this.tool ? "tool active" : "tool",
            id: `tool-${name}`,
            title: `${t.label} (${t.key.toUpperCase()}): ${t.hint}`,
            disabled: this.readOnly && name !== "select",
            onclick: () => this.setTool(name),
          },
          t.label,
          el("kbd", {}, t.key.toUpperCase()),
        ),
      ),
    );
    $("#tool-hint", this.panel).textContent = TOOLS[this.tool].hint;
    this.renderOptions();
    this.renderMissionFields();
    this.renderList();
    this.renderProps();
    this.renderStatus();
  }

  renderOptions() {
    const o = this.opts;
    const box = $("#tool-options", this.panel);
    const fields = [numberField("New alt ↑ m", o.altM, (v) => (o.altM = v), { step: 0.1, name: "opt-alt" })];
    if (this.tool === "circle") {
      fields.push(
        numberField("Turns", o.turns, (v) => (o.turns = v > 0 ? v : 1), { step: 0.25, min: 0.05, name: "opt-turns" }),
        selectField("Direction", o.direction, [["cw", "clockwise"], ["ccw", "counter-clockwise"]], (v) => (o.direction = v), { name: "opt-direction" }),
      );
    }
    if (this.tool === "hover") fields.push(numberField("Hover s", o.hoverS, (v) => (o.hoverS = Math.max(0, v)), { step: 1, min: 0, name: "opt-hover" }));
    if (this.tool === "obstacle") fields.push(numberField("Height m", o.obstacleHeightM, (v) => (o.obstacleHeightM = Math.max(0.1, v)), { step: 0.5, name: "opt-height" }));
    box.replaceChildren(...fields);
  }

  renderMissionFields() {
    const m = this.mission;
    const box = $("#mission-fields", this.panel);
    const name = el("input", { type: "text", value: m.name, name: "mission-name", disabled: this.readOnly });
    name.addEventListener("change", () => this.edit((mm) => (mm.name = name.value.trim() || "mission")));
    const d = m.defaults || {};
    const setDefault = (k) => (v) => this.edit((mm) => (mm.defaults = { ...(mm.defaults || {}), [k]: v }));
    box.replaceChildren(
      el("label", { class: "field wide" }, el("span", {}, "Name"), name),
      numberField("Speed m/s", d.speed ?? 0.2, setDefault("speed"), { step: 0.05, min: 0, name: "def-speed" }),
      numberField("Conv. m/s", d.convergence_speed ?? 0.2, setDefault("convergence_speed"), { step: 0.05, min: 0, name: "def-conv" }),
      numberField("k_f 1/m", d.k_f ?? 8, setDefault("k_f"), { step: 0.5, min: 0, name: "def-kf" }),
      selectField("Finish", m.finish || "land", [["land", "land"], ["hold", "hold"]], (v) => this.edit((mm) => (mm.finish = v)), { name: "def-finish" }),
      ...this.homeFields(),
    );
    $("#mission-id", this.panel).textContent = this.missionId ? `${this.missionId}${this.dirty ? " (modified)" : ""}` : "not saved";
  }

  // The mission's geodetic origin (home): where the local frame sits on the map while
  // planning (a .plan import brings its planned home). Blank latitude or longitude: none.
  homeFields() {
    const m = this.mission;
    const h = m.home || {};
    const setHome = (k) => (v) =>
      this.edit((mm) => {
        if (v === null && k !== "alt_m") delete mm.home;
        else mm.home = { lat_deg: mm.home?.lat_deg ?? 0, lon_deg: mm.home?.lon_deg ?? 0, alt_m: mm.home?.alt_m ?? 0, [k]: v ?? 0 };
      });
    return [
      numberField("Home lat °", h.lat_deg ?? null, setHome("lat_deg"), { step: 0.000001, allowBlank: true, name: "home-lat", digits: 8 }),
      numberField("Home lon °", h.lon_deg ?? null, setHome("lon_deg"), { step: 0.000001, allowBlank: true, name: "home-lon", digits: 8 }),
      numberField("Home alt m", h.alt_m ?? null, setHome("alt_m"), { step: 0.1, allowBlank: true, name: "home-alt" }),
      el("div", { class: "muted small wide", id: "origin-note" }, ""),
    ];
  }

  describe(s) {
    const f = (v) => (+v).toFixed(2);
    if (s.type === "line") return `line ${segmentLength(s).toFixed(2)} m → (${f(s.end[0])}, ${f(s.end[1])})`;
    if (s.type === "circle") return `circle r ${f(s.radius)} m, ${s.turns ?? (s.arc_deg ?? 360) / 360} turn ${s.direction}`;
    if (s.type === "hover") return `hover ${s.duration_s} s`;
    return s.type;
  }

  renderList() {
    const list = $("#segment-list", this.panel);
    const items = this.mission.segments.map((s, i) => {
      const probs = this.problemsFor("segment", i);
      const selected = this.selection?.kind === "segment" && this.selection.index === i;
      return el(
        "li",
        {
          class: `${selected ? "selected" : ""} ${probs.length ? "bad" : ""}`,
          dataset: { index: i },
          onclick: () => {
            this.selection = { kind: "segment", index: i };
            this.renderPanel();
            this.map.render();
          },
        },
        el("span", { class: "swatch", dataset: { color: i % COLORS.length } }),
        el("span", { class: "desc" }, `${i + 1}. ${this.describe(s)}`),
        probs.map((p) => el("div", { class: "problem" }, `${p.location || (p.loc || []).slice(1).join(".")}: ${p.msg}`)),
      );
    });
    list.replaceChildren(...items);
    if (!items.length) list.append(el("li", { class: "empty" }, "No segments yet: pick Line (L) and click on the map."));
  }

  renderProps() {
    const box = $("#props", this.panel);
    const s = this.selection;
    if (!s) {
      box.replaceChildren(el("p", { class: "muted" }, "Nothing selected."));
      return;
    }
    const m = this.mission;
    const ro = this.readOnly;
    const set = (fn) => (v) => this.edit(() => fn(v));
    const pointFields = (label, obj, key) => {
      const ll = this.map.latLonOf(obj[key][0], obj[key][1]);
      return [
        numberField(`${label} N m`, obj[key][0], set((v) => (obj[key] = [v, obj[key][1], obj[key][2]])), { name: `${key}-n` }),
        numberField(`${label} E m`, obj[key][1], set((v) => (obj[key] = [obj[key][0], v, obj[key][2]])), { name: `${key}-e` }),
        numberField(`${label} alt ↑ m`, -obj[key][2], set((v) => (obj[key] = [obj[key][0], obj[key][1], -v])), { name: `${key}-alt` }),
        ll ? el("div", { class: "muted small wide", dataset: { latlon: key } }, `${label}: ${formatLatLon(ll[0], ll[1])}`) : null,
      ];
    };
    const fields = [];
    let title = "";
    if (s.kind === "segment") {
      const seg = m.segments[s.index];
      title = `Segment ${s.index + 1}: ${seg.type}`;
      if (seg.type === "line") fields.push(...pointFields("Start", seg, "start"), ...pointFields("End", seg, "end"));
      if (seg.type === "circle") {
        fields.push(
          ...pointFields("Centre", seg, "center"),
          numberField("Radius m", seg.radius, set((v) => (seg.radius = v)), { min: 0, name: "radius" }),
          numberField("Start bearing °", seg.start_bearing_deg ?? 0, set((v) => (seg.start_bearing_deg = v)), { step: 1, name: "bearing" }),
          numberField("Turns", seg.turns ?? (seg.arc_deg ?? 360) / 360, set((v) => { seg.turns = v; delete seg.arc_deg; }), { step: 0.25, min: 0, name: "turns" }),
          selectField("Direction", seg.direction || "cw", [["cw", "clockwise"], ["ccw", "counter-clockwise"]], set((v) => (seg.direction = v)), { name: "direction" }),
        );
      }
      if (seg.type === "hover") {
        fields.push(...pointFields("Pos", seg, "position"), numberField("Duration s", seg.duration_s, set((v) => (seg.duration_s = v)), { step: 1, min: 0, name: "duration" }));
      }
      if (seg.type !== "hover") {
        fields.push(numberField("Speed m/s", seg.speed ?? null, set((v) => (v === null ? delete seg.speed : (seg.speed = v))), { step: 0.05, allowBlank: true, name: "seg-speed" }));
      }
      const probs = this.problemsFor("segment", s.index);
      fields.push(...probs.map((p) => el("div", { class: "problem wide" }, `${p.location}: ${p.msg}`)));
      fields.push(
        el(
          "div",
          { class: "row wide" },
          el("button", { onclick: () => this.move(-1), disabled: ro, title: "Move up ([)" }, "↑ Up"),
          el("button", { onclick: () => this.move(1), disabled: ro, title: "Move down (])" }, "↓ Down"),
          el("button", { class: "danger", onclick: () => this.deleteSelection(), disabled: ro, title: "Delete (Del)" }, "Delete"),
        ),
      );
    } else if (s.kind === "obstacle") {
      const o = m.obstacles[s.index];
      title = `Obstacle ${s.index + 1}: ${o.type}`;
      if (o.type === "cylinder") {
        fields.push(
          numberField("Centre N m", o.center[0], set((v) => (o.center = [v, o.center[1]])), { name: "ob-n" }),
          numberField("Centre E m", o.center[1], set((v) => (o.center = [o.center[0], v])), { name: "ob-e" }),
          numberField("Radius m", o.radius, set((v) => (o.radius = v)), { name: "ob-r" }),
          numberField("Height m", o.height, set((v) => (o.height = v)), { name: "ob-h" }),
        );
      } else {
        fields.push(el("p", { class: "muted wide" }, `box ${JSON.stringify(o.min)} → ${JSON.stringify(o.max)}`));
      }
      fields.push(el("div", { class: "row wide" }, el("button", { class: "danger", onclick: () => this.deleteSelection(), disabled: ro }, "Delete")));
    } else if (s.kind === "fence") {
      const f = m.geofence;
      title = "Geofence";
      fields.push(
        numberField("Max dist m", f.max_horizontal_m, set((v) => (f.max_horizontal_m = v)), { step: 1, name: "gf-h" }),
        numberField("Max alt m", f.max_altitude_m, set((v) => (f.max_altitude_m = v)), { step: 0.5, name: "gf-max" }),
        numberField("Min alt m", f.min_altitude_m ?? 0, set((v) => (f.min_altitude_m = v)), { step: 0.5, name: "gf-min" }),
        el("p", { class: "muted wide" }, f.polygon ? `polygon with ${f.polygon.length} corners` : "no polygon (circle around home only)"),
        el(
          "div",
          { class: "row wide" },
          f.polygon ? el("button", { onclick: () => this.edit((mm) => delete mm.geofence.polygon), disabled: ro }, "Remove polygon") : null,
          el("button", { class: "danger", onclick: () => this.deleteSelection(), disabled: ro }, "Delete fence"),
        ),
      );
      fields.push(...this.problemsFor("fence", 0).map((p) => el("div", { class: "problem wide" }, `${p.location}: ${p.msg}`)));
    }
    box.replaceChildren(el("h3", {}, title), el("div", { class: "grid" }, fields));
  }

  renderStatus() {
    const box = $("#validation", this.panel);
    if (!box) return;
    const general = this.problems.filter((p) => {
      const loc = (p.loc || []).filter((x) => x !== "body");
      return !["segments", "obstacles", "geofence"].includes(loc[0]);
    });
    if (this.validSummary) {
      const len = this.mission.segments.reduce((a, s) => a + segmentLength(s), 0);
      box.className = "status ok";
      box.textContent = `✓ valid: ${this.mission.segments.length} segments, ${len.toFixed(1)} m of path`;
    } else if (this.problems.length) {
      box.className = "status bad";
      box.replaceChildren(
        el("strong", {}, `✗ ${this.problems.length} problem${this.problems.length > 1 ? "s" : ""}`),
        ...general.map((p) => el("div", { class: "problem" }, `${p.location || "mission"}: ${p.msg}`)),
      );
    } else {
      box.className = "status";
      box.textContent = "Draw a path to validate it.";
    }
    const idBox = $("#mission-id", this.panel);
    if (idBox) idBox.textContent = this.missionId ? `${this.missionId}${this.dirty ? " (modified)" : ""}` : "not saved";
  }
}

// Parameter screen: search, groups, value with unit and range, non-default and changed-from-file
// markers, edit with confirmation (refused while armed: the server says why), diff and apply
// of a QGC .params file. Metadata is the vehicle's own (COMPONENT_METADATA); the badge says
// when the built-in table stands in. mountParams(host) renders into `host`; main.js's module
// loader calls mount() (GET /api/ui/modules), which puts the view behind the Parameters tab.

import { ApiError, request } from "./api.js";
import { $, confirmDialog, el, toast } from "./dom.js";

// One request helper for the whole page (api.js: token, JSON, ApiError with the detail).
const call = (method, path, body) => request(method, path, { body });

const paramsApi = {
  list: () => call("GET", "/api/params"),
  set: (name, value) => call("POST", "/api/params/set", { name, value }),
  diff: (text, name) => call("POST", "/api/params/diff", { text, name }),
  apply: (text, name) => call("POST", "/api/params/apply", { text, name, confirm: true }),
  reference: (vehicle) => call("POST", "/api/params/reference", { vehicle }),
};

// The reason of a refusal as one line (409 {command, reason}, 422/404 located problems).
function reasonOf(err) {
  if (err instanceof ApiError) {
    if (err.detail && typeof err.detail === "object" && err.detail.reason) return err.detail.reason;
    if (Array.isArray(err.detail)) return err.detail.map((d) => d.msg).join("; ");
  }
  return err.message || String(err);
}

function fmt(value, p) {
  if (value === null || value === undefined) return "–";
  if (p.type === "INT32") {
    const label = (p.values || []).find((v) => v.value === value);
    return label && label.description !== String(value) ? `${value} (${label.description})` : String(value);
  }
  const dp = p.decimal_places ?? 4;
  return Number(value).toFixed(Math.min(dp, 7));
}

function rangeText(p) {
  if (p.min === null && p.max === null) return "";
  const lo = p.min === null ? "−∞" : fmt(p.min, p);
  const hi = p.max === null ? "∞" : fmt(p.max, p);
  return `${lo} … ${hi}`;
}

export class ParamsView {
  constructor(host) {
    this.host = host;
    this.rows = [];
    this.byName = new Map();
    this.lastFile = null;
    this.build();
  }

  build() {
    this.search = el("input", { type: "search", id: "params-search", placeholder: "search name or description", "aria-label": "search parameters" });
    this.search.addEventListener("input", () => this.render());
    this.modifiedOnly = el("input", { type: "checkbox", id: "params-modified" });
    this.modifiedOnly.addEventListener("change", () => this.render());
    this.source = el("span", { id: "params-source", class: "pill" }, "metadata: –");
    this.refSelect = el("select", { id: "params-reference", "aria-label": "compare with a parameter file" }, el("option", { value: "" }, "Compare with…"));
    this.refSelect.addEventListener("change", () => this.onReference());
    this.fileInput = el("input", { type: "file", id: "params-file", accept: ".params,.txt,text/plain", hidden: true });
    this.fileInput.addEventListener("change", () => this.onFile());
    this.message = el("div", { id: "params-message", class: "params-message", role: "alert" });
    this.diffBox = el("div", { id: "params-diff" });
    this.groupsBox = el("div", { id: "params-groups" });
    this.host.append(
      el(
        "div",
        { class: "params-toolbar" },
        this.search,
        el("button", { id: "params-refresh", onclick: () => this.load() }, "Refresh"),
        el("button", { id: "params-diff-file", onclick: () => this.fileInput.click() }, "Diff a .params file…"),
        this.refSelect,
        el("label", { class: "check small" }, this.modifiedOnly, " modified only"),
        this.fileInput,
        this.source,
        el("span", { id: "params-count", class: "muted small" }),
      ),
      this.message,
      this.diffBox,
      this.groupsBox,
    );
  }

  say(text, kind = "error") {
    this.message.textContent = text;
    this.message.dataset.kind = kind;
  }

  async load() {
    try {
      const data = await paramsApi.list();
      this.rows = data.params;
      this.byName = new Map(this.rows.map((p) => [p.name, p]));
      this.source.textContent = `metadata: ${data.metadata.source}`;
      this.source.title = data.metadata.note;
      this.source.dataset.source = data.metadata.source;
      // The vehicle's metadata still downloading: look again shortly (values stay as read).
      clearTimeout(this.retry);
      if (data.metadata.source === "table" && /downloads/.test(data.metadata.note)) {
        this.retry = setTimeout(() => this.load(), 3000);
      }
      if (this.refSelect.options.length === 1) {
        for (const v of data.references || []) this.refSelect.append(el("option", { value: v }, `${v}.params`));
      }
      $("#params-count", this.host).textContent = `${data.count} parameters${data.reference ? ` · compared with ${data.reference}` : ""}`;
      this.render();
    } catch (err) {
      this.say(`parameters: ${reasonOf(err)}`);
    }
  }

  matches(p, q) {
    if (!q) return true;
    return p.name.toLowerCase().includes(q) || (p.short_desc || "").toLowerCase().includes(q) || (p.group || "").toLowerCase().includes(q);
  }

  render() {
    const q = this.search.value.trim().toLowerCase();
    const groups = new Map();
    for (const p of this.rows) {
      if (!this.matches(p, q)) continue;
      if (this.modifiedOnly.checked && !p.non_default && !p.changed_from_file) continue;
      if (!groups.has(p.group)) groups.set(p.group, []);
      groups.get(p.group).push(p);
    }
    const open = q.length > 0;
    this.groupsBox.replaceChildren(
      ...[...groups.entries()]
        .sort(([a], [b]) => (a === "Unknown") - (b === "Unknown") || a.localeCompare(b))
        .map(([group, params]) =>
          el(
            "details",
            { class: "params-group", open: open || groups.size <= 2, dataset: { group } },
            el("summary", {}, `${group} `, el("span", { class: "muted small" }, `(${params.length})`)),
            el(
              "table",
              { class: "params-table" },
              el("thead", {}, el("tr", {}, ["Name", "Value", "Range", "Default", "Description", ""].map((h) => el("th", {}, h)))),
              el("tbody", {}, params.map((p) => this.rowEl(p))),
            ),
          ),
        ),
    );
  }

  rowEl(p) {
    const marks = [];
    if (p.non_default) marks.push(el("span", { class: "mark nondefault", title: "differs from the firmware default" }, "●"));
    if (p.changed_from_file) marks.push(el("span", { class: "mark fromfile", title: `file: ${fmt(p.file_value, p)}` }, "≠ file"));
    if (!p.known) marks.push(el("span", { class: "mark unknown", title: "no metadata for this parameter" }, "unknown"));
    if (p.reboot_required) marks.push(el("span", { class: "mark reboot", title: "takes effect after a reboot" }, "reboot"));
    const value = el("td", { class: "value" }, fmt(p.value, p), p.units ? el("span", { class: "muted small" }, ` ${p.units}`) : null, " ", ...marks);
    const tr = el(
      "tr",
      { dataset: { name: p.name }, class: p.changed_from_file ? "changed" : "" },
      el("td", { class: "name" }, p.name),
      value,
      el("td", { class: "small" }, rangeText(p)),
      el("td", { class: "small" }, p.default === null ? "–" : fmt(p.default, p)),
      el("td", { class: "small", title: [p.long_desc, ...(p.bitmask || []).map((b) => `bit ${b.index}: ${b.description}`)].filter(Boolean).join("\n") }, p.short_desc || (p.known ? "" : "unknown parameter (the metadata does not describe it)")),
      el("td", {}, el("button", { class: "small edit", onclick: () => this.edit(p, tr) }, "Edit")),
    );
    return tr;
  }

  edit(p, tr) {
    const cell = tr.querySelector("td.value");
    let input;
    if (p.type === "INT32" && p.values && p.values.length) {
      input = el("select", { class: "param-input" }, p.values.map((v) => el("option", { value: v.value, selected: v.value === p.value }, `${v.value}: ${v.description}`)));
    } else {
      input = el("input", { type: "number", class: "param-input", value: p.value, step: p.type === "INT32" ? 1 : "any", min: p.min ?? undefined, max: p.max ?? undefined });
    }
    const save = el("button", { class: "primary small param-save", onclick: () => this.commit(p, input.value) }, "Set");
    const cancel = el("button", { class: "small", onclick: () => this.render() }, "Cancel");
    const reset =
      p.default === null
        ? null
        : el("button", { class: "small param-default", title: `firmware default ${fmt(p.default, p)}`, onclick: () => (input.value = p.default) }, "Default");
    cell.replaceChildren(input, save, cancel, ...(reset ? [reset] : []));
    input.focus();
  }

  async commit(p, text) {
    const value = Number(text);
    if (text.trim() === "" || !Number.isFinite(value)) {
      this.say(`${p.name}: ${JSON.stringify(text)} is not a number`);
      return;
    }
    const unit = p.units ? ` ${p.units}` : "";
    const ok = await confirmDialog(`Set ${p.name} from ${fmt(p.value, p)}${unit} to ${fmt(value, p)}${unit}?`, { okText: "Set", danger: true });
    if (!ok) return;
    try {
      const res = await paramsApi.set(p.name, p.type === "INT32" ? Math.trunc(value) : value);
      Object.assign(p, res.param);
      this.say(`${p.name} = ${fmt(p.value, p)}${unit}`, "ok");
      toast(`${p.name} set`, "info");
      this.render();
    } catch (err) {
      this.say(`${p.name} not set: ${reasonOf(err)}`);
      toast(`${p.name}: ${reasonOf(err)}`, "error", 6000);
    }
  }

  async onReference() {
    const vehicle = this.refSelect.value;
    if (!vehicle) return;
    try {
      await paramsApi.reference(vehicle);
      this.say("", "ok");
      await this.load();
    } catch (err) {
      this.say(`compare with ${vehicle}: ${reasonOf(err)}`);
    }
  }

  async onFile() {
    const file = this.fileInput.files[0];
    this.fileInput.value = "";
    if (!file) return;
    if (file.size > 256 * 1024) {
      this.say(`${file.name}: larger than 256 KiB, not a parameter file`);
      return;
    }
    const text = await file.text();
    try {
      const d = await paramsApi.diff(text, file.name);
      this.lastFile = { text, name: file.name };
      this.refSelect.value = "";
      this.say("", "ok");
      this.showDiff(d);
      await this.load();
    } catch (err) {
      this.say(`${file.name}: ${reasonOf(err)}`);
    }
  }

  showDiff(d) {
    const changed = d.rows.filter((r) => r.status === "changed");
    const applyBtn = el("button", { id: "params-apply", class: "danger", disabled: changed.length === 0 || changed.some((r) => r.problem), onclick: () => this.applyFile(changed.length) }, `Apply ${changed.length} change${changed.length === 1 ? "" : "s"}`);
    this.diffBox.replaceChildren(
      el(
        "section",
        { class: "params-diff" },
        el("h3", {}, `${d.file}: ${d.same} equal, ${d.rows.length} different`),
        d.rows.length
          ? el(
              "table",
              { class: "params-table" },
              el("thead", {}, el("tr", {}, ["Name", "Vehicle", "File", ""].map((h) => el("th", {}, h)))),
              el(
                "tbody",
                {},
                d.rows.map((r) =>
                  el("tr", { dataset: { name: r.name, status: r.status } }, el("td", {}, r.name), el("td", {}, r.vehicle ?? "–"), el("td", {}, `${r.file}${r.units ? ` ${r.units}` : ""}`), el("td", { class: "small" }, r.status === "changed" ? r.problem || "" : r.status === "missing" ? "not on the vehicle" : r.problem || r.status)),
                ),
              ),
            )
          : el("p", { class: "muted" }, "the vehicle matches the file"),
        el("div", { class: "row" }, applyBtn, el("button", { onclick: () => this.diffBox.replaceChildren() }, "Close")),
      ),
    );
  }

  async applyFile(n) {
    if (!this.lastFile) return;
    const ok = await confirmDialog(`Write ${n} parameter${n === 1 ? "" : "s"} from ${this.lastFile.name} to the vehicle?`, { okText: "Write", danger: true });
    if (!ok) return;
    try {
      const res = await paramsApi.apply(this.lastFile.text, this.lastFile.name);
      this.say(`${res.file}: ${res.written.length} written${res.failed.length ? `, ${res.failed.length} failed: ${res.failed.map((f) => `${f.name} (${f.reason})`).join(", ")}` : ""}`, res.ok ? "ok" : "error");
      const d = await paramsApi.diff(this.lastFile.text, this.lastFile.name);
      this.showDiff(d);
      await this.load();
    } catch (err) {
      this.say(`${this.lastFile.name} not applied: ${reasonOf(err)}`);
    }
  }
}

export function mountParams(host) {
  const view = new ParamsView(host);
  view.load();
  return view;
}

// Mounted by main.js's module loader (GET /api/ui/modules lists "params"): main.js shows the
// #tab-params tab and switches body[data-view]; this module puts a full-width view over the
// map (params.css) and loads the list when the tab is first opened.
export function mount() {
  if (window.__streamlineParams) return;
  window.__streamlineParams = true;
  document.head.append(el("link", { rel: "stylesheet", href: "/static/css/params.css" }));
  const main = $("main");
  const tab = $("#tab-params");
  if (!main || !tab) return;
  const host = el("section", { id: "params-view", class: "params-view", "aria-label": "parameters" });
  main.append(host);
  let view = null;
  tab.addEventListener("click", () => {
    if (!view) view = mountParams(host);
    else view.load();
    window.gcsParams = view;
  });
  // Keep the editor's shortcuts (on window) away while the parameter view is up; the tab
  // keys 1-4 still work. Bubbling at document runs after dialogs' own capture listeners.
  document.addEventListener("keydown", (ev) => {
    if (document.body.dataset.view === "params" && !["1", "2", "3", "4"].includes(ev.key)) {
      ev.stopPropagation();
    }
  });
}

export default mount;

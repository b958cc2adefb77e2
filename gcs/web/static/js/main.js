// Page bootstrap: token, map, editor, fly view, tabs and keyboard shortcuts.

import { api, getToken, setToken, takeTokenFromUrl } from "./api.js";
import { $, el, toast } from "./dom.js";
import { Editor, TOOLS } from "./editor.js";
import { FlyView } from "./fly.js";
import { MapView } from "./map.js";
import { ProfileView } from "./profile.js";
import { TileLayer } from "./tiles.js";

const map = new MapView($("#map"));
const editor = new Editor(map, $("#plan-panel"));
const fly = new FlyView(map, $("#fly-panel"), editor);
const profile = new ProfileView($("#profile"), editor);
editor.onMissionChange = () => {
  profile.render();
  updateOrigin();
};
map.layers = [editor.quiverLayer, editor.layer, fly.layer];
const onFrame = fly.onTelemetry.bind(fly);
fly.onTelemetry = (msg) => {
  onFrame(msg);
  updateOrigin();
};
map.handler = editor;
map.onViewChange = debounce(() => editor.showQuiver && editor.refreshQuiver(), 200);
let view = "plan";

function debounce(fn, ms) {
  let t = null;
  return (...args) => {
    clearTimeout(t);
    t = setTimeout(() => fn(...args), ms);
  };
}

// The map's geodetic origin: the vehicle's (GPS_GLOBAL_ORIGIN / home) while flying or when
// the mission names none; the mission's home (a .plan's planned home, or the one chosen in
// the panel) while planning.
function updateOrigin() {
  const vehicle = fly.last?.vehicle?.origin || null;
  const home = editor.mission.home || null;
  let changed;
  if (view === "plan" && home) changed = map.setOrigin(home, "mission");
  else if (vehicle) changed = map.setOrigin(vehicle, "vehicle");
  else changed = map.setOrigin(home, home ? "mission" : null);
  if (changed) editor.renderProps(); // the selected points' lat/lon
  const note = $("#origin-note");
  if (note) note.textContent = map.origin ? `map origin: ${map.originSource}` : "no geodetic origin: metres only";
}

async function loadMap() {
  try {
    const config = await api.mapConfig();
    if (config.tiles !== "none") map.tiles = new TileLayer(config, () => map.render());
    map.render();
  } catch {
    // no tiles: the metre grid
  }
}

// Logs and Parameters are their own modules (static/js/logs.js, params.js, added by their
// owners); each exports mount(panel, ctx) and is loaded only when the server has it.
async function loadOptionalModules() {
  let modules = [];
  try {
    modules = (await api.uiModules()).modules;
  } catch {
    return;
  }
  for (const name of modules) {
    try {
      const mod = await import(`./${name}.js`);
      const mount = mod.mount || mod.default;
      const panel = $(`#${name}-panel`);
      if (typeof mount === "function") await mount(panel, { api, toast, el, $, map, editor, fly });
      const tab = $(`#tab-${name}`);
      tab.hidden = false;
      tab.addEventListener("click", () => setView(name));
    } catch (err) {
      toast(`${name} view: ${err.message}`, "error");
    }
  }
}

function setView(name) {
  view = name;
  document.body.dataset.view = name;
  for (const tab of ["plan", "fly", "logs", "params"]) $(`#tab-${tab}`)?.classList.toggle("active", name === tab);
  editor.readOnly = name === "fly";
  if (name === "fly") {
    editor.setTool("select");
    editor.selection = null;
    fly.refreshMissionSelect();
    if (editor.mission.segments.length) editor.fitToMission();
  }
  editor.renderPanel();
  updateOrigin();
  map.render();
}

async function checkToken() {
  takeTokenFromUrl();
  let health = null;
  try {
    health = await api.health();
    $("#server-info").textContent = `v${health.version} · ${health.vehicle}`;
    await api.listMissions();
    return true;
  } catch (err) {
    if (err.status === 401 && health?.read_only_telemetry && !getToken()) {
      // Watch-only: telemetry is public on this server, everything else needs the token.
      document.body.dataset.readonly = "true";
      setView("fly");
      toast("watching telemetry read-only (open the URL with its token to plan or fly)", "info", 8000);
      fly.start();
      return false;
    }
    if (err.status === 401) {
      askToken(getToken() ? "The token was refused." : "This server needs its access token.");
      return false;
    }
    toast(`server: ${err.message}`, "error");
    return true;
  }
}

function askToken(message) {
  const input = el("input", { type: "password", id: "token-input", placeholder: "token printed by gcs serve" });
  const box = el(
    "div",
    { class: "modal-backdrop" },
    el(
      "form",
      {
        class: "modal",
        onsubmit: (ev) => {
          ev.preventDefault();
          setToken(input.value);
          box.remove();
          boot();
        },
      },
      el("p", {}, message),
      el("p", { class: "muted" }, "Open the address that `gcs serve` printed (it carries the token), or paste the token here."),
      input,
      el("div", { class: "modal-buttons" }, el("button", { class: "primary", type: "submit" }, "Use token")),
    ),
  );
  document.body.append(box);
  input.focus();
}

function wirePanel() {
  $("#tab-plan").addEventListener("click", () => setView("plan"));
  $("#tab-fly").addEventListener("click", () => setView("fly"));
  $("#btn-new").addEventListener("click", () => editor.newMission());
  $("#btn-save").addEventListener("click", () => editor.save());
  $("#btn-validate").addEventListener("click", () => editor.validate());
  $("#btn-fit").addEventListener("click", () => editor.fitToMission());
  const loadSel = $("#load-select");
  loadSel.addEventListener("focus", () => editor.refreshMissionList(loadSel));
  loadSel.addEventListener("pointerdown", () => editor.refreshMissionList(loadSel));
  loadSel.addEventListener("change", async () => {
    if (loadSel.value) await editor.open(loadSel.value);
    loadSel.value = "";
  });
  $("#btn-import").addEventListener("click", () => $("#import-file").click());
  $("#import-file").addEventListener("change", async (ev) => {
    const file = ev.target.files[0];
    if (file) await editor.importFile(file, $("#plan-speeds").checked);
    ev.target.value = "";
  });
  $("#btn-export-json").addEventListener("click", () => editor.exportAs("json"));
  $("#btn-export-plan").addEventListener("click", () => editor.exportAs("plan"));
  $("#quiver-toggle").addEventListener("change", (ev) => editor.setQuiver(ev.target.checked));
  $("#btn-clear-trail").addEventListener("click", () => fly.clearTrail());
  $("#fly-mission").addEventListener("focus", () => fly.refreshMissionSelect());
  $("#btn-help").addEventListener("click", () => toggleHelp());
  $("#help").addEventListener("click", () => toggleHelp(false));
}

function toggleHelp(show) {
  const help = $("#help");
  help.hidden = show === undefined ? !help.hidden : !show;
}

function onKey(ev) {
  const target = ev.target;
  if (target instanceof HTMLInputElement || target instanceof HTMLSelectElement || target instanceof HTMLTextAreaElement) {
    if (ev.key === "Escape") target.blur();
    return;
  }
  if (document.querySelector(".modal-backdrop:not([hidden])")) return;
  const ctrl = ev.ctrlKey || ev.metaKey;
  const key = ev.key.toLowerCase();
  if (ctrl && key === "z") {
    ev.preventDefault();
    if (ev.shiftKey) editor.redo();
    else editor.undo();
    return;
  }
  if (ctrl && key === "y") {
    ev.preventDefault();
    editor.redo();
    return;
  }
  if (ctrl && key === "s") {
    ev.preventDefault();
    editor.save();
    return;
  }
  if (ctrl || ev.altKey) return;
  if (key === "1") return setView("plan");
  if (key === "2") return setView("fly");
  if (key === "3" && !$("#tab-logs").hidden) return setView("logs");
  if (key === "4" && !$("#tab-params").hidden) return setView("params");
  if (key === "?") return toggleHelp();
  if (key === "+" || key === "=") return map.zoom(1.25);
  if (key === "-") return map.zoom(0.8);
  if (key === "f") return editor.fitToMission();
  if (key === "q") return editor.setQuiver(!editor.showQuiver);
  if (view === "plan") {
    for (const [name, t] of Object.entries(TOOLS)) {
      if (key === t.key) return editor.setTool(name);
    }
    if (key === "escape") return editor.cancel();
    if (key === "enter") return editor.cancel();
    if (key === "delete" || key === "backspace") {
      ev.preventDefault();
      return editor.deleteSelection();
    }
    if (key === "[") return editor.move(-1);
    if (key === "]") return editor.move(1);
  } else {
    if (key === "p") return fly.command("mission/pause", null);
    if (key === "r") return fly.command("mission/resume", null);
    if (key === "h") return fly.command("hold", null);
    if (key === "l") return fly.command("land", "Land here now?");
  }
}

async function boot() {
  loadMap();
  if (!(await checkToken())) return;
  fly.start();
  loadOptionalModules();
  editor.refreshMissionList($("#load-select"));
}

wirePanel();
window.addEventListener("keydown", onKey);
setView("plan");
editor.fitToMission();
boot();

// Handles for the browser tests and the console (no globals are needed by the app itself).
window.gcs = { map, editor, fly, profile, setView };

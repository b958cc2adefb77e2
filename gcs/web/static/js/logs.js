// Logs view: the flights this server recorded (CSV record, .tlog, summary) and the vehicle's
// own ULog files (MAVSDK LogFiles), each with a download. Loaded by main.js, which calls
// mount(panel, ctx) when the server has this module (GET /api/ui/modules).
//
// Downloads go through fetch with the bearer token (a plain link cannot carry it), then a
// blob: URL clicked as an <a download>; the server names the file (Content-Disposition).

import { getToken } from "./api.js";

const KIND_LABEL = { csv: "record (CSV)", tlog: "MAVLink (.tlog)", json: "summary" };

function bytes(n) {
  if (n >= 1e6) return `${(n / 1e6).toFixed(1)} MB`;
  if (n >= 1e3) return `${(n / 1e3).toFixed(1)} kB`;
  return `${n} B`;
}

function fileName(resp, fallback) {
  const cd = resp.headers.get("content-disposition") || "";
  const m = /filename\*?=(?:UTF-8'')?"?([^";]+)"?/i.exec(cd);
  return m ? decodeURIComponent(m[1]) : fallback;
}

function authorized(path) {
  const headers = { Accept: "application/json" };
  const token = getToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  return fetch(path, { headers });
}

// The server's reason for a refused request: located problems, {reason}, or the status.
async function reason(resp) {
  try {
    const d = (await resp.json()).detail;
    if (Array.isArray(d)) return d.map((p) => `${(p.loc || []).join(".")}: ${p.msg}`).join("; ");
    return d?.reason || (typeof d === "string" ? d : JSON.stringify(d));
  } catch {
    return `${resp.status}`;
  }
}

async function getJSON(path) {
  const resp = await authorized(path);
  if (!resp.ok) throw new Error(await reason(resp));
  return resp.json();
}

async function download(path, fallback, toast) {
  const resp = await authorized(path);
  if (!resp.ok) {
    toast(`download failed: ${await reason(resp)}`, "error");
    return;
  }
  const blob = await resp.blob();
  const url = URL.createObjectURL(blob);
  const a = document.createElement("a");
  a.href = url;
  a.download = fileName(resp, fallback);
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

export async function mount(panel, { toast, el }) {
  const flightsBox = el("div", { id: "logs-flights" });
  const vehicleBox = el("div", { id: "logs-vehicle" }, el("p", { class: "muted" }, "not listed yet"));
  const refresh = el("button", { id: "logs-refresh", type: "button", onclick: () => loadFlights() }, "Refresh");
  const listVehicle = el("button", { id: "logs-vehicle-list", type: "button", onclick: () => loadVehicle() }, "List vehicle logs");
  panel.replaceChildren(
    el("h2", {}, "Flights"),
    el("div", { class: "row" }, refresh),
    flightsBox,
    el("h2", {}, "Vehicle logs (ULog)"),
    el("div", { class: "row" }, listVehicle),
    vehicleBox,
  );

  async function loadFlights() {
    let body;
    try {
      body = await getJSON("/api/logs/flights");
    } catch (err) {
      flightsBox.replaceChildren(el("p", { class: "error" }, err.message));
      return;
    }
    if (!body.recording) {
      flightsBox.replaceChildren(el("p", { class: "muted" }, "this server records no flights (gcs serve --flights DIR)"));
      return;
    }
    if (!body.flights.length) {
      flightsBox.replaceChildren(el("p", { class: "muted" }, "no flights yet"));
      return;
    }
    flightsBox.replaceChildren(
      el(
        "ul",
        { class: "log-list" },
        body.flights.map((f) =>
          el(
            "li",
            { class: "log-flight", dataset: { flight: f.id } },
            el("div", { class: "log-title" }, f.id),
            el(
              "div",
              { class: "muted" },
              [f.outcome, f.duration_s != null ? `${f.duration_s.toFixed(1)} s` : null, f.reason].filter(Boolean).join(" · "),
            ),
            el(
              "div",
              { class: "row" },
              Object.entries(f.files).map(([kind, size]) =>
                el(
                  "button",
                  {
                    type: "button",
                    class: "log-download",
                    dataset: { kind },
                    title: `${KIND_LABEL[kind] || kind}, ${bytes(size)}`,
                    onclick: () => download(`/api/logs/flights/${encodeURIComponent(f.id)}/${kind}`, `${f.id}.${kind}`, toast),
                  },
                  `${kind} (${bytes(size)})`,
                ),
              ),
            ),
          ),
        ),
      ),
    );
  }

  async function loadVehicle() {
    vehicleBox.replaceChildren(el("p", { class: "muted" }, "asking the vehicle..."));
    let body;
    try {
      body = await getJSON("/api/logs/vehicle");
    } catch (err) {
      vehicleBox.replaceChildren(el("p", { class: "error" }, err.message));
      return;
    }
    if (!body.logs.length) {
      vehicleBox.replaceChildren(el("p", { class: "muted" }, "the vehicle has no logs"));
      return;
    }
    vehicleBox.replaceChildren(
      el(
        "ul",
        { class: "log-list" },
        body.logs.map((l) =>
          el(
            "li",
            { class: "log-vehicle", dataset: { log: String(l.id) } },
            `#${l.id} ${l.date} · ${bytes(l.size_bytes)} `,
            el(
              "button",
              {
                type: "button",
                class: "log-download",
                onclick: async (ev) => {
                  ev.target.disabled = true;
                  ev.target.textContent = "downloading...";
                  await download(`/api/logs/vehicle/${l.id}`, `vehicle_log_${l.id}.ulg`, toast);
                  ev.target.disabled = false;
                  ev.target.textContent = "download";
                },
              },
              "download",
            ),
          ),
        ),
      ),
    );
  }

  await loadFlights();
  return { refresh: loadFlights };
}

export default mount;

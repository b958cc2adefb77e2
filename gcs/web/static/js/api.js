// HTTP + WebSocket client for the Streamline GCS server (same origin only).
//
// The access token arrives in the page URL fragment (#token=...), is kept in sessionStorage
// for this tab, and is removed from the address bar. HTTP calls send it as a bearer token;
// the telemetry WebSocket sends it as a "bearer.<token>" subprotocol (browsers cannot set
// headers on WebSockets), so it never appears in a URL the server logs.

const TOKEN_KEY = "streamline.token";
export const WS_SUBPROTOCOL = "streamline.telemetry.v1";

export class ApiError extends Error {
  constructor(status, detail) {
    super(ApiError.describe(status, detail));
    this.status = status;
    this.detail = detail;
  }

  // Problems of a 422 as [{loc, location, msg}] (empty for other errors).
  get problems() {
    return Array.isArray(this.detail) ? this.detail : [];
  }

  static describe(status, detail) {
    if (Array.isArray(detail)) {
      return detail.map((d) => `${d.location ?? (d.loc || []).join(".")}: ${d.msg}`).join("; ");
    }
    if (detail && typeof detail === "object") {
      return detail.reason ? `${detail.command}: ${detail.reason}` : JSON.stringify(detail);
    }
    return `${status}: ${detail ?? "request failed"}`;
  }
}

export function takeTokenFromUrl() {
  const hash = new URLSearchParams(window.location.hash.slice(1));
  const token = hash.get("token");
  if (token) {
    sessionStorage.setItem(TOKEN_KEY, token);
    hash.delete("token");
    const rest = hash.toString();
    const url = window.location.pathname + window.location.search + (rest ? `#${rest}` : "");
    history.replaceState(null, "", url);
  }
  return getToken();
}

export function getToken() {
  return sessionStorage.getItem(TOKEN_KEY) || "";
}

export function setToken(token) {
  sessionStorage.setItem(TOKEN_KEY, token.trim());
}

export async function request(method, path, { body, query, raw } = {}) {
  const url = new URL(path, window.location.origin);
  for (const [k, v] of Object.entries(query || {})) {
    if (v !== undefined && v !== null) url.searchParams.set(k, String(v));
  }
  const headers = { Accept: "application/json" };
  const token = getToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  const init = { method, headers };
  if (body !== undefined) {
    headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  const resp = await fetch(url, init);
  if (resp.status === 204) return null;
  const text = await resp.text();
  let data = null;
  try {
    data = text ? JSON.parse(text) : null;
  } catch {
    data = text;
  }
  if (!resp.ok) throw new ApiError(resp.status, data && data.detail !== undefined ? data.detail : data);
  return raw ? { data, text, headers: resp.headers } : data;
}

export const api = {
  health: () => request("GET", "/api/health"),
  listMissions: () => request("GET", "/api/missions"),
  getMission: (id) => request("GET", `/api/missions/${encodeURIComponent(id)}`),
  putMission: (id, mission) => request("PUT", `/api/missions/${encodeURIComponent(id)}`, { body: mission }),
  createMission: (mission) => request("POST", "/api/missions", { body: mission }),
  deleteMission: (id) => request("DELETE", `/api/missions/${encodeURIComponent(id)}`),
  validate: (mission) => request("POST", "/api/missions/validate", { body: mission }),
  importFile: (doc, query) => request("POST", "/api/missions/import", { body: doc, query }),
  exportText: (id, format) =>
    request("GET", `/api/missions/${encodeURIComponent(id)}/export`, { query: { format }, raw: true }),
  fieldPreview: (req) => request("POST", "/api/field/preview", { body: req }),
  vehicleState: () => request("GET", "/api/vehicle/state"),
  flownMission: () => request("GET", "/api/vehicle/mission"),
  command: (name, body) => request("POST", `/api/vehicle/${name}`, { body: body ?? {} }),
  mapConfig: () => request("GET", "/api/map/config"),
  uiModules: () => request("GET", "/api/ui/modules"),
  request,
};

// Telemetry stream with automatic reconnect. onMessage(msg) per frame; onState("open"|"closed").
export function openTelemetry({ onMessage, onState, hz = 10 }) {
  let ws = null;
  let stopped = false;
  let retryMs = 500;
  const connect = () => {
    const scheme = window.location.protocol === "https:" ? "wss" : "ws";
    const url = `${scheme}://${window.location.host}/api/telemetry?hz=${hz}`;
    const protocols = [WS_SUBPROTOCOL];
    const token = getToken();
    if (token) protocols.push(`bearer.${token}`);
    ws = new WebSocket(url, protocols);
    ws.onopen = () => {
      retryMs = 500;
      onState?.("open");
    };
    ws.onmessage = (ev) => {
      try {
        onMessage(JSON.parse(ev.data));
      } catch (err) {
        console.warn("bad telemetry frame", err);
      }
    };
    ws.onclose = (ev) => {
      onState?.("closed", ev.code, ev.reason);
      if (!stopped) {
        setTimeout(connect, retryMs);
        retryMs = Math.min(retryMs * 2, 5000);
      }
    };
  };
  connect();
  return {
    close() {
      stopped = true;
      ws?.close();
    },
  };
}

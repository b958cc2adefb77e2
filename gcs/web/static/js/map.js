// A local-metres map on a canvas: north up, east right, home at the origin.
//
// With a geodetic origin (`origin`: the vehicle's GPS_GLOBAL_ORIGIN / home, or the mission's
// home while planning) the cursor also shows latitude/longitude, and with a tile source
// (`tiles`, tiles.js: `gcs serve --tiles`) a map is drawn under the grid.
//
// World coordinates are [north_m, east_m]. The view keeps the world point shown at the
// canvas centre and a scale in CSS pixels per metre. Layers draw themselves with the view's
// transforms; the active tool (a "handler") gets pointer events first, and whatever it does
// not consume pans (drag) and zooms (wheel, pinch, +/-).

import { formatLatLon, nedToGeodetic } from "./geodetic.js";

const NICE_STEPS = [1, 2, 5];

export function niceStep(minValue) {
  const exp = Math.floor(Math.log10(minValue));
  for (let e = exp; e <= exp + 1; e++) {
    for (const m of NICE_STEPS) {
      const v = m * 10 ** e;
      if (v >= minValue) return v;
    }
  }
  return 10 ** (exp + 1);
}

function formatMetres(v) {
  if (Math.abs(v) >= 1000) return `${(v / 1000).toFixed(v % 1000 === 0 ? 0 : 1)} km`;
  if (Math.abs(v) >= 1 || v === 0) return `${+v.toFixed(2)} m`;
  return `${Math.round(v * 100)} cm`;
}

export class MapView {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.center = [0, 0];
    this.pxPerM = 60;
    this.layers = [];
    this.handler = null;
    this.onViewChange = null;
    this.cursorWorld = null;
    this.origin = null; // {lat_deg, lon_deg, alt_m} at local (0, 0, 0), or null
    this.originSource = null; // "vehicle" | "mission" | null
    this.tiles = null; // a TileLayer, or null (metre grid only)
    this._pending = false;
    this._pointers = new Map();
    this._pan = null;
    this._pinch = null;
    this._spaceDown = false;
    this._resize();
    new ResizeObserver(() => this._resize()).observe(canvas);
    this._bindEvents();
  }

  // --- transforms -------------------------------------------------------------------
  get widthPx() {
    return this.canvas.clientWidth;
  }

  get heightPx() {
    return this.canvas.clientHeight;
  }

  worldToScreen(p) {
    return [
      this.widthPx / 2 + (p[1] - this.center[1]) * this.pxPerM,
      this.heightPx / 2 - (p[0] - this.center[0]) * this.pxPerM,
    ];
  }

  screenToWorld(x, y) {
    return [
      this.center[0] - (y - this.heightPx / 2) / this.pxPerM,
      this.center[1] + (x - this.widthPx / 2) / this.pxPerM,
    ];
  }

  // Page (client) coordinates of a world point: what a test clicks.
  worldToClient(n, e) {
    const r = this.canvas.getBoundingClientRect();
    const [x, y] = this.worldToScreen([n, e]);
    return [r.left + x, r.top + y];
  }

  visibleBounds() {
    const [nMax, eMin] = this.screenToWorld(0, 0);
    const [nMin, eMax] = this.screenToWorld(this.widthPx, this.heightPx);
    return { nMin, nMax, eMin, eMax };
  }

  zoomAt(factor, sx, sy) {
    const before = this.screenToWorld(sx, sy);
    this.pxPerM = Math.min(2000, Math.max(0.5, this.pxPerM * factor));
    const after = this.screenToWorld(sx, sy);
    this.center = [this.center[0] + before[0] - after[0], this.center[1] + before[1] - after[1]];
    this._viewChanged();
  }

  zoom(factor) {
    this.zoomAt(factor, this.widthPx / 2, this.heightPx / 2);
  }

  // Show a world box {nMin, nMax, eMin, eMax} with a margin.
  fit(b, marginPx = 40) {
    const spanN = Math.max(b.nMax - b.nMin, 1);
    const spanE = Math.max(b.eMax - b.eMin, 1);
    const sx = (this.widthPx - 2 * marginPx) / spanE;
    const sy = (this.heightPx - 2 * marginPx) / spanN;
    this.pxPerM = Math.min(2000, Math.max(0.5, Math.min(sx, sy)));
    this.center = [(b.nMin + b.nMax) / 2, (b.eMin + b.eMax) / 2];
    this._viewChanged();
  }

  _viewChanged() {
    this.render();
    this.onViewChange?.();
  }

  // --- rendering ----------------------------------------------------------------------
  render() {
    if (this._pending) return;
    this._pending = true;
    requestAnimationFrame(() => {
      this._pending = false;
      this._draw();
    });
  }

  _resize() {
    const dpr = window.devicePixelRatio || 1;
    const w = Math.max(1, Math.round(this.canvas.clientWidth * dpr));
    const h = Math.max(1, Math.round(this.canvas.clientHeight * dpr));
    if (this.canvas.width !== w || this.canvas.height !== h) {
      this.canvas.width = w;
      this.canvas.height = h;
    }
    this._viewChanged();
  }

  _draw() {
    const ctx = this.ctx;
    const dpr = window.devicePixelRatio || 1;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, this.widthPx, this.heightPx);
    ctx.fillStyle = "#10161d";
    ctx.fillRect(0, 0, this.widthPx, this.heightPx);
    if (this.tiles && this.origin) {
      ctx.save();
      this.tiles.draw(ctx, this, this.origin);
      ctx.restore();
    }
    ctx.save();
    if (this.tiles?.drawn) ctx.globalAlpha = 0.45; // the grid over a map: visible, not loud
    this._drawGrid(ctx);
    ctx.restore();
    this._drawHome(ctx);
    for (const layer of this.layers) {
      ctx.save();
      layer.draw(ctx, this);
      ctx.restore();
    }
    this._drawScaleBar(ctx);
    this._drawNorthArrow(ctx);
    this._drawCursor(ctx);
    this.tiles?.drawAttribution(ctx, this);
  }

  setOrigin(origin, source) {
    const same = JSON.stringify(origin) === JSON.stringify(this.origin);
    this.origin = origin || null;
    this.originSource = origin ? source : null;
    if (!same) this.render();
    return !same;
  }

  latLonOf(n, e) {
    return this.origin ? nedToGeodetic(this.origin, n, e, 0) : null;
  }

  _drawGrid(ctx) {
    const step = niceStep(40 / this.pxPerM);
    const b = this.visibleBounds();
    ctx.lineWidth = 1;
    ctx.font = "11px system-ui, sans-serif";
    ctx.fillStyle = "#5d6b78";
    for (let e = Math.ceil(b.eMin / step) * step; e <= b.eMax; e += step) {
      const [x] = this.worldToScreen([0, e]);
      ctx.strokeStyle = Math.abs(e) < step / 2 ? "#3b4d5e" : "#1e2a35";
      ctx.beginPath();
      ctx.moveTo(Math.round(x) + 0.5, 0);
      ctx.lineTo(Math.round(x) + 0.5, this.heightPx);
      ctx.stroke();
      ctx.fillText(formatMetres(+e.toFixed(6)), x + 3, this.heightPx - 6);
    }
    for (let n = Math.ceil(b.nMin / step) * step; n <= b.nMax; n += step) {
      const [, y] = this.worldToScreen([n, 0]);
      ctx.strokeStyle = Math.abs(n) < step / 2 ? "#3b4d5e" : "#1e2a35";
      ctx.beginPath();
      ctx.moveTo(0, Math.round(y) + 0.5);
      ctx.lineTo(this.widthPx, Math.round(y) + 0.5);
      ctx.stroke();
      ctx.fillText(formatMetres(+n.toFixed(6)), 4, y - 3);
    }
  }

  _drawHome(ctx) {
    const [x, y] = this.worldToScreen([0, 0]);
    ctx.strokeStyle = "#e0b44c";
    ctx.fillStyle = "rgba(224,180,76,0.2)";
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x, y - 10);
    ctx.lineTo(x + 9, y - 2);
    ctx.lineTo(x + 6, y - 2);
    ctx.lineTo(x + 6, y + 8);
    ctx.lineTo(x - 6, y + 8);
    ctx.lineTo(x - 6, y - 2);
    ctx.lineTo(x - 9, y - 2);
    ctx.closePath();
    ctx.fill();
    ctx.stroke();
    ctx.fillStyle = "#e0b44c";
    ctx.font = "bold 11px system-ui, sans-serif";
    ctx.fillText("home", x + 11, y + 12);
  }

  _drawScaleBar(ctx) {
    const len = niceStep(100 / this.pxPerM);
    const px = len * this.pxPerM;
    const x0 = 16;
    const y0 = this.heightPx - 26;
    ctx.fillStyle = "rgba(16,22,29,0.75)";
    ctx.fillRect(x0 - 6, y0 - 18, px + 12, 28);
    ctx.strokeStyle = "#d8e1ea";
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x0, y0 - 5);
    ctx.lineTo(x0, y0);
    ctx.lineTo(x0 + px, y0);
    ctx.lineTo(x0 + px, y0 - 5);
    ctx.stroke();
    ctx.fillStyle = "#d8e1ea";
    ctx.font = "12px system-ui, sans-serif";
    ctx.fillText(formatMetres(len), x0 + 2, y0 - 7);
  }

  _drawNorthArrow(ctx) {
    const x = this.widthPx - 26;
    const y = 34;
    ctx.fillStyle = "#d8e1ea";
    ctx.beginPath();
    ctx.moveTo(x, y - 16);
    ctx.lineTo(x + 7, y + 4);
    ctx.lineTo(x, y);
    ctx.lineTo(x - 7, y + 4);
    ctx.closePath();
    ctx.fill();
    ctx.font = "bold 12px system-ui, sans-serif";
    ctx.textAlign = "center";
    ctx.fillText("N", x, y + 18);
    ctx.textAlign = "start";
  }

  _drawCursor(ctx) {
    if (!this.cursorWorld) return;
    const [n, e] = this.cursorWorld;
    const ll = this.latLonOf(n, e);
    const text = `N ${n.toFixed(2)}  E ${e.toFixed(2)} m${ll ? `  ·  ${formatLatLon(ll[0], ll[1])}` : ""}`;
    ctx.font = "12px ui-monospace, monospace";
    const w = ctx.measureText(text).width;
    ctx.fillStyle = "rgba(16,22,29,0.75)";
    ctx.fillRect(this.widthPx - w - 18, this.heightPx - 26, w + 12, 20);
    ctx.fillStyle = "#a9b8c6";
    ctx.fillText(text, this.widthPx - w - 12, this.heightPx - 12);
  }

  // --- input --------------------------------------------------------------------------
  _local(ev) {
    const r = this.canvas.getBoundingClientRect();
    return [ev.clientX - r.left, ev.clientY - r.top];
  }

  _bindEvents() {
    const c = this.canvas;
    c.addEventListener("contextmenu", (ev) => ev.preventDefault());
    c.addEventListener("pointerdown", (ev) => this._down(ev));
    c.addEventListener("pointermove", (ev) => this._move(ev));
    c.addEventListener("pointerup", (ev) => this._up(ev));
    c.addEventListener("pointercancel", (ev) => this._up(ev));
    c.addEventListener("pointerleave", () => {
      this.cursorWorld = null;
      this.render();
    });
    c.addEventListener("dblclick", (ev) => {
      const [x, y] = this._local(ev);
      this.handler?.doubleClick?.(this.screenToWorld(x, y), ev);
    });
    c.addEventListener(
      "wheel",
      (ev) => {
        ev.preventDefault();
        const [x, y] = this._local(ev);
        this.zoomAt(Math.pow(1.0015, -ev.deltaY), x, y);
      },
      { passive: false },
    );
    window.addEventListener("keydown", (ev) => {
      if (ev.code === "Space" && ev.target === document.body) this._spaceDown = true;
    });
    window.addEventListener("keyup", (ev) => {
      if (ev.code === "Space") this._spaceDown = false;
    });
  }

  _down(ev) {
    const [x, y] = this._local(ev);
    this.canvas.setPointerCapture(ev.pointerId);
    this._pointers.set(ev.pointerId, [x, y]);
    if (this._pointers.size === 2) {
      const [a, b] = [...this._pointers.values()];
      this._pan = null;
      this.handler?.cancelDrag?.();
      this._pinch = { dist: Math.hypot(a[0] - b[0], a[1] - b[1]), mid: [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2] };
      return;
    }
    const panButton = ev.button === 1 || ev.button === 2 || this._spaceDown;
    if (!panButton && this.handler?.pointerDown?.(this.screenToWorld(x, y), ev, [x, y])) return;
    this._pan = { last: [x, y], moved: 0, world: this.screenToWorld(x, y), plain: !panButton };
  }

  _move(ev) {
    const [x, y] = this._local(ev);
    this.cursorWorld = this.screenToWorld(x, y);
    if (this._pointers.has(ev.pointerId)) this._pointers.set(ev.pointerId, [x, y]);
    if (this._pinch && this._pointers.size === 2) {
      const [a, b] = [...this._pointers.values()];
      const dist = Math.hypot(a[0] - b[0], a[1] - b[1]);
      const mid = [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2];
      this.center = [
        this.center[0] + (mid[1] - this._pinch.mid[1]) / this.pxPerM,
        this.center[1] - (mid[0] - this._pinch.mid[0]) / this.pxPerM,
      ];
      if (this._pinch.dist > 0) this.zoomAt(dist / this._pinch.dist, mid[0], mid[1]);
      this._pinch = { dist, mid };
      return;
    }
    if (this._pan) {
      const dx = x - this._pan.last[0];
      const dy = y - this._pan.last[1];
      this._pan.moved += Math.abs(dx) + Math.abs(dy);
      this._pan.last = [x, y];
      this.center = [this.center[0] + dy / this.pxPerM, this.center[1] - dx / this.pxPerM];
      this._viewChanged();
      return;
    }
    this.handler?.pointerMove?.(this.cursorWorld, ev, [x, y]);
    this.render();
  }

  _up(ev) {
    const [x, y] = this._local(ev);
    this._pointers.delete(ev.pointerId);
    if (this._pinch) {
      if (this._pointers.size < 2) this._pinch = null;
      return;
    }
    if (this._pan) {
      const pan = this._pan;
      this._pan = null;
      // A plain click on empty space (no drag) is a click for the tool (e.g. deselect).
      if (pan.plain && pan.moved < 4) this.handler?.click?.(pan.world, ev);
      return;
    }
    this.handler?.pointerUp?.(this.screenToWorld(x, y), ev, [x, y]);
  }
}

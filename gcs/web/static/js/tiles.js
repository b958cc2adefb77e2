// Web Mercator tiles drawn under the local-metres map (the canvas map keeps its NED frame).
//
// Each visible tile's corners go through the same projection as everything else
// (geodetic.js: PX4's azimuthal equidistant around the origin) and the image is drawn into
// the box they span. Tile edges are lines of constant latitude/longitude, which the local
// frame shows nearly axis-aligned near the origin: the box differs from the true quadrilateral
// by (distance from origin) x (meridian convergence), about 1.7 cm per 100 m of tile at 1 km
// from the origin at 47° N, well under a pixel at the zooms a mission is planned at.
// Zoom: the level whose metres per pixel matches the view's; beyond the set's deepest level
// its tiles are stretched (over-zoom); at most MAX_TILES are drawn per frame.

import { geodeticToNed, nedToGeodetic } from "./geodetic.js";

const TILE_PX = 256;
const MERCATOR_R = 6378137; // the tiles' sphere (EPSG:3857)
const MAX_TILES = 120;
const CACHE_SIZE = 400;

export function lonToTileX(lon, z) {
  return ((lon + 180) / 360) * 2 ** z;
}

export function latToTileY(lat, z) {
  const r = (lat * Math.PI) / 180;
  return ((1 - Math.log(Math.tan(r) + 1 / Math.cos(r)) / Math.PI) / 2) * 2 ** z;
}

export function tileXToLon(x, z) {
  return (x / 2 ** z) * 360 - 180;
}

export function tileYToLat(y, z) {
  return (Math.atan(Math.sinh(Math.PI * (1 - (2 * y) / 2 ** z))) * 180) / Math.PI;
}

export class TileLayer {
  constructor(config, onLoad) {
    this.config = config; // {tiles, url_template, min_zoom, max_zoom, attribution}
    this.onLoad = onLoad;
    this.cache = new Map(); // "z/x/y" -> {img, ok}
    this.drawn = 0;
    this.loaded = 0;
  }

  get enabled() {
    return !!this.config?.url_template;
  }

  url(z, x, y) {
    return this.config.url_template.replace("{z}", z).replace("{x}", x).replace("{y}", y);
  }

  image(z, x, y) {
    const key = `${z}/${x}/${y}`;
    let entry = this.cache.get(key);
    if (!entry) {
      const img = new Image();
      entry = { img, ok: false };
      img.onload = () => {
        entry.ok = true;
        this.loaded += 1;
        this.onLoad?.();
      };
      img.src = this.url(z, x, y);
      this.cache.set(key, entry);
      if (this.cache.size > CACHE_SIZE) this.cache.delete(this.cache.keys().next().value);
    }
    return entry;
  }

  zoomFor(view, latDeg) {
    const metresPerPxAtZ0 = (2 * Math.PI * MERCATOR_R * Math.cos((latDeg * Math.PI) / 180)) / TILE_PX;
    const z = Math.round(Math.log2(metresPerPxAtZ0 * view.pxPerM));
    return Math.max(this.config.min_zoom ?? 0, Math.min(this.config.max_zoom ?? 19, z));
  }

  draw(ctx, view, origin) {
    this.drawn = 0;
    if (!this.enabled || !origin) return;
    const z = this.zoomFor(view, origin.lat_deg);
    const b = view.visibleBounds();
    const corners = [
      [b.nMax, b.eMin],
      [b.nMax, b.eMax],
      [b.nMin, b.eMin],
      [b.nMin, b.eMax],
    ].map(([n, e]) => nedToGeodetic(origin, n, e, 0));
    const lats = corners.map((c) => c[0]);
    const lons = corners.map((c) => c[1]);
    const n = 2 ** z;
    const x0 = Math.max(0, Math.floor(lonToTileX(Math.min(...lons), z)));
    const x1 = Math.min(n - 1, Math.floor(lonToTileX(Math.max(...lons), z)));
    const y0 = Math.max(0, Math.floor(latToTileY(Math.max(...lats), z)));
    const y1 = Math.min(n - 1, Math.floor(latToTileY(Math.min(...lats), z)));
    if ((x1 - x0 + 1) * (y1 - y0 + 1) > MAX_TILES) return;
    ctx.imageSmoothingEnabled = true;
    for (let x = x0; x <= x1; x++) {
      for (let y = y0; y <= y1; y++) {
        const entry = this.image(z, x, y);
        if (!entry.ok) continue;
        const nw = geodeticToNed(origin, tileYToLat(y, z), tileXToLon(x, z), origin.alt_m);
        const se = geodeticToNed(origin, tileYToLat(y + 1, z), tileXToLon(x + 1, z), origin.alt_m);
        const [sx0, sy0] = view.worldToScreen(nw);
        const [sx1, sy1] = view.worldToScreen(se);
        // +0.5 px overlap hides the seams between neighbours
        ctx.drawImage(entry.img, sx0, sy0, sx1 - sx0 + 0.5, sy1 - sy0 + 0.5);
        this.drawn += 1;
      }
    }
  }

  drawAttribution(ctx, view) {
    const text = this.config?.attribution;
    if (!this.enabled || !text) return;
    ctx.font = "10px system-ui, sans-serif";
    const w = ctx.measureText(text).width;
    ctx.fillStyle = "rgba(16,22,29,0.7)";
    ctx.fillRect(view.widthPx - w - 10, 0, w + 10, 15);
    ctx.fillStyle = "#c0ccd8";
    ctx.fillText(text, view.widthPx - w - 5, 11);
  }
}

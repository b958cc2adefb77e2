// Geodetic <-> local NED, ported line for line from contract/geodetic.py (PX4's MapProjection:
// azimuthal equidistant on a 6,371 km sphere, origin first, longitude differences wrapped).
// tests/test_web_geodetic_js.py runs this file in node and checks it against the Python.
//
// origin: {lat_deg, lon_deg, alt_m}; local points are [north_m, east_m, down_m].

export const EARTH_RADIUS_M = 6371000.0;
const RAD = Math.PI / 180;

export function wrapDeg(a) {
  return ((((a + 180) % 360) + 360) % 360) - 180;
}

export function geodeticToNed(origin, latDeg, lonDeg, altM = origin.alt_m ?? 0) {
  const lat0 = origin.lat_deg * RAD;
  const lat = latDeg * RAD;
  const dLon = wrapDeg(lonDeg - origin.lon_deg) * RAD;
  const sinLat0 = Math.sin(lat0);
  const cosLat0 = Math.cos(lat0);
  const sinLat = Math.sin(lat);
  const cosLat = Math.cos(lat);
  const cosDLon = Math.cos(dLon);
  const c = Math.acos(Math.min(1, Math.max(-1, sinLat0 * sinLat + cosLat0 * cosLat * cosDLon)));
  const k = c > 1e-12 ? c / Math.sin(c) : 1.0;
  const north = k * (cosLat0 * sinLat - sinLat0 * cosLat * cosDLon) * EARTH_RADIUS_M;
  const east = k * cosLat * Math.sin(dLon) * EARTH_RADIUS_M;
  return [north, east, (origin.alt_m ?? 0) - altM];
}

export function nedToGeodetic(origin, north, east, down = 0) {
  const x = north / EARTH_RADIUS_M;
  const y = east / EARTH_RADIUS_M;
  const c = Math.hypot(x, y);
  const alt = (origin.alt_m ?? 0) - down;
  if (c < 1e-15) return [origin.lat_deg, origin.lon_deg, alt];
  const lat0 = origin.lat_deg * RAD;
  const sinC = Math.sin(c);
  const cosC = Math.cos(c);
  const sinLat0 = Math.sin(lat0);
  const cosLat0 = Math.cos(lat0);
  const lat = Math.asin(Math.max(-1, Math.min(1, cosC * sinLat0 + (x * sinC * cosLat0) / c)));
  const dLon = Math.atan2(y * sinC, c * cosLat0 * cosC - x * sinLat0 * sinC);
  return [lat / RAD, wrapDeg(origin.lon_deg + dLon / RAD), alt];
}

// "47.397742° N, 8.545594° E" (7 decimals: ~1 cm).
export function formatLatLon(lat, lon, digits = 7) {
  return `${Math.abs(lat).toFixed(digits)}° ${lat >= 0 ? "N" : "S"}, ${Math.abs(lon).toFixed(digits)}° ${lon >= 0 ? "E" : "W"}`;
}

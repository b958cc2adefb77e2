"""The plan view over an offline map, in real headless Chromium (no simulator):
`gcs serve --tiles DIR` with a tile set this test makes, a chosen origin, lat/lon at the
cursor through the same projection as contract.geodetic, a .plan import keeping its place,
the geofence in view, and altitude edited in the profile view.

With GCS_SCREENSHOT_DIR=docs/screenshots the editor screenshot is written there (the
committed documentation image; see docs/web.md), else to the test's tmp directory.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from contract.geodetic import GeodeticOrigin, geodetic_to_ned, ned_to_geodetic
from tests.browser_kit import CHROMIUM, Server
from tests.browser_kit import launch_chromium as _launch
from tests.web_tiles_fixture import make_tiles

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium not installed "
                       "(make test runs scripts/system-deps.sh)"),
]
LAT, LON, ALT = 46.5191, 6.5668, 372.0  # a field on the shore of Lake Geneva


def screenshot_dir(tmp_path: Path) -> Path:
    """Where screenshots go: $GCS_SCREENSHOT_DIR (docs/screenshots) or the tmp directory."""
    out = Path(os.environ.get("GCS_SCREENSHOT_DIR") or tmp_path / "screenshots")
    out.mkdir(parents=True, exist_ok=True)
    return out


def save_screenshot(page, path: Path) -> Path:
    """A screenshot as a small palette PNG (documentation images stay ~50 KB)."""
    from PIL import Image

    page.evaluate("document.querySelectorAll('#toasts > *').forEach(t => t.remove())")
    page.screenshot(path=str(path))
    Image.open(path).convert("RGB").quantize(colors=128).save(path, optimize=True)
    return path


def _plan(path: Path) -> Path:
    """A QGC .plan at LAT/LON: two waypoints 6 m apart (north, then east), a 4 m circle
    fence around home."""
    dlat = 6.0 / 6_371_000.0 * 57.29577951308232
    item = {"AMSLAltAboveTerrain": None, "Altitude": 2, "AltitudeMode": 1,
            "autoContinue": True, "frame": 3, "type": "SimpleItem"}
    plan = {
        "fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
        "geoFence": {"circles": [{"circle": {"center": [LAT, LON], "radius": 12.0},
                                  "inclusion": True, "version": 1}],
                     "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
        "mission": {
            "version": 2, "firmwareType": 12, "vehicleType": 2, "globalPlanAltitudeMode": 1,
            "cruiseSpeed": 15, "hoverSpeed": 5, "plannedHomePosition": [LAT, LON, ALT],
            "items": [
                {**item, "command": 22, "doJumpId": 1, "params": [0, 0, 0, None, 0, 0, 2]},
                {**item, "command": 16, "doJumpId": 2, "params": [0, 0, 0, None, LAT, LON, 2]},
                {**item, "command": 16, "doJumpId": 3,
                 "params": [0, 0, 0, None, LAT + dlat, LON, 2]},
                {**item, "command": 21, "doJumpId": 4,
                 "params": [0, 0, 0, None, LAT + dlat, LON, 0]},
            ],
        },
    }
    path.write_text(json.dumps(plan))
    return path


@pytest.fixture
def tile_server(tmp_path: Path):
    made = make_tiles(tmp_path / "tiles", LAT, LON, zooms=range(16, 21), half_size_m=120.0)
    srv = Server(tmp_path / "missions", "--tiles", str(tmp_path / "tiles"),
                 "--tile-attribution", "test tiles")
    try:
        yield srv, made
    finally:
        if srv.proc.poll() is None:
            srv.proc.kill()
            srv.proc.wait(10)


def test_plan_over_an_offline_map_with_profile_editing_in_chromium(tile_server, tmp_path):
    from playwright.sync_api import sync_playwright

    srv, made = tile_server
    shots = screenshot_dir(tmp_path)
    requests: list[str] = []
    with sync_playwright() as p:
        ctx = _launch(p, tmp_path, {"width": 1366, "height": 860})
        page = ctx.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("request", lambda r: requests.append(r.url))
        page.goto(srv.url)
        page.wait_for_function("() => window.gcs !== undefined && window.gcs.map.tiles")

        # The JS projection is the Python one (contract.geodetic, PX4's), to well under 1 mm.
        origin = GeodeticOrigin(LAT, LON, ALT)
        for n, e, d in [(0.0, 0.0, 0.0), (25.0, -40.0, -3.0), (-310.5, 120.25, 2.0),
                        (1500.0, 2200.0, -50.0)]:
            lat, lon, alt = page.evaluate(
                "([o, n, e, d]) => import('/static/js/geodetic.js').then("
                "g => g.nedToGeodetic(o, n, e, d))",
                [{"lat_deg": LAT, "lon_deg": LON, "alt_m": ALT}, n, e, d])
            want = ned_to_geodetic(origin, n, e, d)
            back = geodetic_to_ned(origin, lat, lon, alt)
            assert abs(lat - want[0]) < 1e-10 and abs(lon - want[1]) < 1e-10
            assert max(abs(a - b) for a, b in zip(back, (n, e, d), strict=True)) < 1e-4
            js_back = page.evaluate(
                "([o, la, lo, al]) => import('/static/js/geodetic.js').then("
                "g => g.geodeticToNed(o, la, lo, al))",
                [{"lat_deg": LAT, "lon_deg": LON, "alt_m": ALT}, *want])
            assert max(abs(a - b) for a, b in zip(js_back, (n, e, d), strict=True)) < 1e-4

        # No origin yet: the metre grid only, no tile drawn.
        assert page.evaluate("window.gcs.map.origin") is None
        # Choose the origin in the panel: the map sits there and tiles load from our server.
        page.fill("input[name='home-lat']", str(LAT))
        page.keyboard.press("Tab")
        page.fill("input[name='home-lon']", str(LON))
        page.keyboard.press("Tab")
        page.wait_for_function("() => window.gcs.map.origin && window.gcs.map.tiles.drawn > 0",
                               timeout=10_000)
        origin_js = page.evaluate("window.gcs.map.origin")
        assert (origin_js["lat_deg"], origin_js["lon_deg"]) == (LAT, LON)
        tile_hits = [u for u in requests if "/tiles/" in u]
        assert tile_hits and all(u.startswith(srv.base + "/tiles/") for u in tile_hits)
        served = {tuple(int(v) for v in u.rsplit("/tiles/", 1)[1].split("/")) for u in tile_hits}
        assert served & set(made), "the page asked for tiles the set does not have only"

        # The cursor shows lat/lon: the map's latLonOf is the projection above.
        lat, lon, _ = page.evaluate("window.gcs.map.latLonOf(10, -5)")
        want = ned_to_geodetic(origin, 10.0, -5.0, 0.0)
        assert abs(lat - want[0]) < 1e-10 and abs(lon - want[1]) < 1e-10

        # Import a .plan: its planned home becomes the mission's home (the map's origin),
        # its waypoints land where PX4 flies them, and the 12 m fence circle is in view.
        page.set_input_files("#import-file", str(_plan(tmp_path / "lake.plan")))
        page.wait_for_function("() => window.gcs.editor.mission.segments.length >= 1",
                               timeout=10_000)
        mission = page.evaluate("window.gcs.editor.mission")
        assert mission["home"] == pytest.approx({"lat_deg": LAT, "lon_deg": LON, "alt_m": ALT})
        line = mission["segments"][0]
        assert line["start"] == pytest.approx([0, 0, -2], abs=1e-3)
        assert line["end"] == pytest.approx([6, 0, -2], abs=1e-3)
        assert mission["geofence"]["max_horizontal_m"] == pytest.approx(12.0)
        b = page.evaluate("window.gcs.map.visibleBounds()")
        assert b["nMin"] <= -12 and b["nMax"] >= 12 and b["eMin"] <= -12 and b["eMax"] >= 12
        page.wait_for_function("() => window.gcs.map.tiles.drawn > 0")

        # Profile: drag the line's end up; the end (and nothing else) climbs, then undo.
        page.evaluate("window.gcs.editor.edit(m => { m.geofence.max_altitude_m = 3; })")
        page.evaluate("window.gcs.profile.render()")
        handles = page.evaluate("window.gcs.profile.handles.map(h => [h.key, h.alt])")
        assert handles[:2] == [["start", 2.0], ["end", 2.0]]
        x, y = page.evaluate("window.gcs.profile.handleClient(1)")
        page.mouse.move(x, y)
        page.mouse.down()
        page.mouse.move(x, y - 25, steps=5)
        page.mouse.up()
        end_alt = -page.evaluate("window.gcs.editor.mission.segments[0].end[2]")
        start_alt = -page.evaluate("window.gcs.editor.mission.segments[0].start[2]")
        assert start_alt == 2.0 and end_alt > 2.3, f"end altitude {end_alt} after the drag"
        # the side panel shows the new altitude of the selected segment
        assert float(page.input_value("input[name='end-alt']")) == pytest.approx(end_alt)
        # ... and where its points are on the globe (the 6 m north end)
        lat6 = ned_to_geodetic(origin, 6.0, 0.0, 0.0)[0]
        assert f"{lat6:.7f}° N" in page.inner_text("[data-latlon='end']")
        page.wait_for_selector("#validation.ok", timeout=10_000)
        page.mouse.move(*page.evaluate("window.gcs.map.worldToClient(3, 4)"))
        save_screenshot(page, shots / "editor.png")
        page.keyboard.press("Control+z")
        assert -page.evaluate("window.gcs.editor.mission.segments[0].end[2]") == 2.0

        # Save and read it back: the home is kept with the mission.
        page.click("#btn-save")
        page.wait_for_function("() => window.gcs.editor.missionId !== null")
        mid = page.evaluate("window.gcs.editor.missionId")
        stored = srv.http.get(f"/api/missions/{mid}").json()["mission"]
        assert stored["home"] == pytest.approx({"lat_deg": LAT, "lon_deg": LON, "alt_m": ALT})
        ctx.close()
        assert errors == []
    foreign = [u for u in requests if not u.startswith(srv.base + "/")]
    assert requests and foreign == []
    assert srv.interrupt() == 0

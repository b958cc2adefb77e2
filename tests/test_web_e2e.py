"""End to end: `gcs serve --sim` (real uvicorn, real simulator child, real MAVSDK) driven by
real headless Chromium through Playwright. Draw a line and a circle by clicking, save, fly
on the embedded simulator, pause/resume, land; then Ctrl-C leaves nothing running.

Screenshots go to the test's tmp directory (printed at the end)."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path
from urllib.parse import urlsplit

import pytest

from tests.browser_kit import Server, alive, needs_chromium, open_gcs_page, serve

pytestmark = [pytest.mark.browser, pytest.mark.mavlink, pytest.mark.slow, needs_chromium]


@pytest.fixture
def server(tmp_path: Path):
    yield from serve(tmp_path, "--sim")


@pytest.fixture
def editor_server(tmp_path: Path):
    yield from serve(tmp_path)


def test_draw_save_fly_pause_resume_land_in_chromium(server: Server, tmp_path: Path):
    from playwright.sync_api import sync_playwright

    shots = tmp_path / "screenshots"
    shots.mkdir()
    server.wait_for(lambda f: f["link"]["state"] == "ok", 30, "the simulator link")
    sim_pids = server.children()
    assert sim_pids, "the simulator child is not running"
    # Refusals come back with the vehicle's or the runner's reason.
    r = server.http.post("/api/vehicle/takeoff", json={"altitude_m": 2.0})
    assert r.status_code == 409 and "not armed" in r.json()["detail"]["reason"]
    r = server.http.post("/api/vehicle/mission/pause")
    assert r.status_code == 409 and r.json()["detail"]["reason"] == "no mission is running"

    with sync_playwright() as p:
        opened = open_gcs_page(p, tmp_path, server.url, {"width": 1366, "height": 800})
        ctx, page, errors = opened.ctx, opened.page, opened.errors
        requests, sockets = opened.requests, opened.sockets
        page.wait_for_selector("#link-state[data-state='ok']", timeout=20_000)
        assert "token=" not in page.url  # the token left the address bar

        # Freeze the simulator: no heartbeat for > 3.5 s is "link lost" (QGC's rule) on the
        # page; when it comes back the link is ok again.
        for pid in sim_pids:
            os.kill(pid, signal.SIGSTOP)
        try:
            page.wait_for_selector("#link-state[data-state='lost']", timeout=10_000)
            lost = server.state()["link"]
            assert lost["state"] == "lost" and lost["heartbeat_age_s"] > 3.5
            assert page.inner_text("#link-state").startswith("LINK LOST")
            page.screenshot(path=str(shots / "0-link-lost.png"))
        finally:
            for pid in sim_pids:
                os.kill(pid, signal.SIGCONT)
        page.wait_for_selector("#link-state[data-state='ok']", timeout=15_000)

        def click(n: float, e: float) -> None:
            x, y = page.evaluate(f"window.gcs.map.worldToClient({n}, {e})")
            page.mouse.click(x, y)

        # Draw: a 3 m line north, then a half circle (centre 1 m east of the line end).
        page.fill("input[name='mission-name']", "e2e flight")
        page.keyboard.press("Tab")
        page.evaluate("document.activeElement.blur()")  # shortcuts go to the page, not a field
        page.keyboard.press("l")
        click(0.0, 0.0)
        click(3.0, 0.0)
        page.keyboard.press("c")
        page.fill("input[name='opt-turns']", "0.5")
        page.keyboard.press("Tab")
        click(3.0, 1.0)
        click(3.0, 2.0)
        page.wait_for_selector("#validation.ok", timeout=10_000)
        page.screenshot(path=str(shots / "1-plan.png"))
        page.click("#btn-save")
        page.wait_for_function("() => window.gcs.editor.missionId === 'e2e-flight'")

        stored = server.http.get("/api/missions/e2e-flight").json()["mission"]
        line, circle = stored["segments"]
        assert line["type"] == "line" and circle["type"] == "circle"
        assert line["start"] == pytest.approx([0, 0, -1.5], abs=0.02)
        assert line["end"] == pytest.approx([3, 0, -1.5], abs=0.02)
        assert circle["center"] == pytest.approx([3, 1, -1.5], abs=0.02)
        assert circle["radius"] == pytest.approx(1.0, abs=0.02)
        assert circle["turns"] == 0.5 and circle["direction"] == "cw"

        # Fly it from the fly view.
        page.click("#tab-fly")
        page.click("#fly-mission")
        page.wait_for_selector("#fly-mission option[value='e2e-flight']", state="attached")
        page.select_option("#fly-mission", "e2e-flight")
        page.click("#cmd-mission-start")
        page.click("#confirm-ok")
        page.wait_for_function(
            "() => document.querySelector('#g-state').textContent === 'follow'", timeout=60_000)
        flown = server.http.get("/api/vehicle/mission").json()
        assert flown["name"] == "e2e-flight" and flown["mission"]["segments"] == stored["segments"]
        icon0 = page.evaluate("window.gcs.fly.vehicleClient()")
        prog0 = page.evaluate("document.querySelector('#mission-progress').value")
        page.wait_for_timeout(4000)
        icon1 = page.evaluate("window.gcs.fly.vehicleClient()")
        prog1 = page.evaluate("document.querySelector('#mission-progress').value")
        page.screenshot(path=str(shots / "2-flying.png"))
        moved_px = ((icon1[0] - icon0[0]) ** 2 + (icon1[1] - icon0[1]) ** 2) ** 0.5
        # 4 s at 0.2 m/s is 0.8 m of a 4.57 m path: ~48 px on this map and ~17 % progress.
        assert moved_px > 20, f"vehicle icon moved only {moved_px:.1f} px"
        assert prog1 - prog0 > 60, f"progress went from {prog0} to {prog1} (of 1000)"

        page.click("#cmd-mission-pause")
        page.wait_for_timeout(2500)  # the 1 s ramp to zero speed, then holding
        held0 = server.state()
        page.wait_for_timeout(2000)
        held1 = server.state()
        page.screenshot(path=str(shots / "3-paused.png"))
        drift_m = sum((a - b) ** 2 for a, b in zip(held0["vehicle"]["pos_ned_m"],
                                                   held1["vehicle"]["pos_ned_m"],
                                                   strict=True)) ** 0.5
        assert held1["guidance"]["paused"] is True
        assert drift_m < 0.1, f"drifted {drift_m:.3f} m in 2 s while paused"
        assert abs(held1["guidance"]["mission_progress"]
                   - held0["guidance"]["mission_progress"]) < 0.02

        page.click("#cmd-mission-resume")
        page.wait_for_timeout(4000)
        resumed = server.state()
        assert resumed["guidance"]["mission_progress"] > held1["guidance"]["mission_progress"] \
            + 0.05

        page.click("#cmd-land")
        page.click("#confirm-ok")
        landed = server.wait_for(
            lambda f: f["vehicle"]["landed_state"] == "ON_GROUND"
            and -f["vehicle"]["pos_ned_m"][2] < 0.15, 60, "landing")
        assert landed["guidance"]["state"] in ("landing", "done")
        page.wait_for_timeout(1500)
        page.screenshot(path=str(shots / "4-landed.png"))
        ctx.close()
        assert errors == []

    # Everything the page loaded came from this server (no CDN, no third party).
    assert requests, "no requests recorded"
    foreign = [u for u in requests if not u.startswith(server.base + "/")]
    assert foreign == []
    host = urlsplit(server.base).netloc
    assert sockets and all(urlsplit(u).netloc == host for u in sockets)

    # Ctrl-C: the server stops cleanly and takes the simulator with it.
    assert server.interrupt() == 0
    assert not [pid for pid in sim_pids if alive(pid)]
    print(f"\nscreenshots: {shots}")


def _plan_file(path: Path) -> Path:
    """A small QGC .plan: take off, two waypoints 5 m apart, a 3 s loiter, land."""
    lat0, lon0 = 47.3977419, 8.5455938
    dlat = 5.0 / 6_371_000.0 * 57.29577951308232
    item = {"AMSLAltAboveTerrain": None, "Altitude": 2, "AltitudeMode": 1,
            "autoContinue": True, "frame": 3, "type": "SimpleItem"}
    plan = {
        "fileType": "Plan", "groundStation": "QGroundControl", "version": 1,
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "rallyPoints": {"points": [], "version": 2},
        "mission": {
            "version": 2, "firmwareType": 12, "vehicleType": 2, "globalPlanAltitudeMode": 1,
            "cruiseSpeed": 15, "hoverSpeed": 5, "plannedHomePosition": [lat0, lon0, 488.0],
            "items": [
                {**item, "command": 22, "doJumpId": 1, "params": [0, 0, 0, None, 0, 0, 2]},
                {**item, "command": 16, "doJumpId": 2,
                 "params": [0, 0, 0, None, lat0, lon0, 2]},
                {**item, "command": 16, "doJumpId": 3,
                 "params": [0, 0, 0, None, lat0 + dlat, lon0, 2]},
                {**item, "command": 19, "doJumpId": 4,
                 "params": [3, 0, 0, None, lat0 + dlat, lon0, 2]},
                {**item, "command": 21, "doJumpId": 5,
                 "params": [0, 0, 0, None, lat0 + dlat, lon0, 0]},
            ],
        },
    }
    path.write_text(json.dumps(plan))
    return path


def test_editor_tools_edits_undo_errors_import_in_chromium(editor_server: Server,
                                                           tmp_path: Path):
    from playwright.sync_api import sync_playwright

    shots = tmp_path / "screenshots"
    shots.mkdir()
    srv = editor_server
    with sync_playwright() as p:
        opened = open_gcs_page(p, tmp_path, srv.url, {"width": 1366, "height": 800})
        ctx, page, errors, requests = opened.ctx, opened.page, opened.errors, opened.requests

        def screen(n: float, e: float) -> tuple[float, float]:
            return tuple(page.evaluate(f"window.gcs.map.worldToClient({n}, {e})"))

        def click(n: float, e: float) -> None:
            page.mouse.click(*screen(n, e))

        def segs() -> list[dict]:
            return page.evaluate("window.gcs.editor.mission.segments")

        # Two chained lines.
        page.keyboard.press("l")
        click(0, 0)
        click(2, 0)
        click(2, 2)
        assert [s["end"][:2] for s in segs()] == [[2, 0], [2, 2]]
        assert segs()[1]["start"] == segs()[0]["end"]

        # Drag the shared corner: both lines follow it.
        page.keyboard.press("v")
        page.mouse.move(*screen(2, 0))
        page.mouse.down()
        page.mouse.move(*screen(3, 0), steps=6)
        page.mouse.up()
        assert segs()[0]["end"][:2] == [3, 0] and segs()[1]["start"][:2] == [3, 0]
        page.keyboard.press("Control+z")
        assert segs()[0]["end"][:2] == [2, 0] and segs()[1]["start"][:2] == [2, 0]
        page.keyboard.press("Control+y")
        assert segs()[0]["end"][:2] == [3, 0]

        # Edit a number in the side panel (segment 2 is selected after the drag).
        page.fill("input[name='end-alt']", "2.5")
        page.keyboard.press("Tab")
        assert segs()[1]["end"][2] == -2.5

        # Reorder: the server reports the gap on the moved segment, shown in its list row.
        page.evaluate("document.activeElement.blur()")
        page.keyboard.press("[")
        page.wait_for_selector("#segment-list li.bad", timeout=5000)
        bad = page.inner_text("#segment-list li.bad")
        assert "away from the end of segments[0]" in bad
        assert page.evaluate("window.gcs.editor.problemsFor('segment', 1).length") == 1
        page.screenshot(path=str(shots / "editor-gap-error.png"))
        page.keyboard.press("Control+z")
        page.wait_for_selector("#validation.ok", timeout=5000)

        # Delete the selected segment, then undo it back.
        page.keyboard.press("Delete")
        assert len(segs()) == 1
        page.keyboard.press("Control+z")
        assert len(segs()) == 2

        # A hover chained at the end, an obstacle and a geofence.
        page.keyboard.press("h")
        click(3, 2.5)
        # Away from the chain end, so a joining line comes first (from the raised end).
        assert [s["type"] for s in segs()[-2:]] == ["line", "hover"]
        assert segs()[-2]["start"] == [2, 2, -2.5] and segs()[-1]["position"] == [3, 2.5, -2.5]
        page.keyboard.press("o")
        click(1, 1)
        click(1, 1.5)
        obstacles = page.evaluate("window.gcs.editor.mission.obstacles")
        assert obstacles == [{"type": "cylinder", "center": [1, 1], "radius": 0.5,
                              "height": 3}]
        page.keyboard.press("g")
        for n, e in [(-1, -1), (4, -1), (4, 4), (-1, 4)]:
            click(n, e)
        page.keyboard.press("Enter")
        fence = page.evaluate("window.gcs.editor.mission.geofence")
        assert fence["polygon"] == [[-1, -1], [4, -1], [4, 4], [-1, 4]]
        assert fence["max_horizontal_m"] >= 4 * 2 ** 0.5
        page.wait_for_selector("#validation.ok", timeout=5000)

        # Field arrows come from the server's batch evaluator.
        with page.expect_response("**/api/field/preview") as resp:
            page.keyboard.press("q")
        assert resp.value.status == 200
        page.wait_for_function("() => window.gcs.editor.quiver !== null")
        page.screenshot(path=str(shots / "editor-laptop.png"))

        # Save (Ctrl+S): stored under an id from the name.
        page.keyboard.press("Control+s")
        page.wait_for_function("() => window.gcs.editor.missionId === 'new-mission'")
        assert len(srv.http.get("/api/missions/new-mission").json()["mission"]["segments"]) == 4

        # Import a QGroundControl .plan through the file picker.
        page.set_input_files("#import-file", str(_plan_file(tmp_path / "survey.plan")))
        page.wait_for_function("() => window.gcs.editor.mission.name === 'survey'")
        imported = segs()
        assert [s["type"] for s in imported] == ["line", "hover"]
        assert imported[0]["end"] == pytest.approx([5.0, 0.0, -2.0], abs=1e-6)

        # Tablet, portrait: map above, panel below; still drawable.
        page.set_viewport_size({"width": 820, "height": 1180})
        page.wait_for_timeout(300)
        box_map = page.locator("#map").bounding_box()
        box_panel = page.locator("#plan-panel").bounding_box()
        assert box_panel["y"] >= box_map["y"] + box_map["height"] - 1
        page.keyboard.press("f")
        page.screenshot(path=str(shots / "editor-tablet.png"))
        ctx.close()
        assert errors == []
    foreign = [u for u in requests if not u.startswith(srv.base + "/")]
    assert requests and foreign == []
    print(f"\nscreenshots: {shots}")

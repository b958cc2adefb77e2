"""The fly view as an operator uses it, in real headless Chromium against `gcs serve --sim`
(real uvicorn, simulator child, MAVSDK) over an offline map made by the test: buttons that
follow the vehicle (a disabled one says why on hover), the take-off altitude flown as asked,
instruments moving during a mission, the after-flight summary, and the kill switch's
hold-to-confirm (a short press does nothing, a 1.5 s hold disarms).

With GCS_SCREENSHOT_DIR=docs/screenshots the fly-view screenshot is written there (the
committed documentation image; see docs/web.md), else to the test's tmp directory.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from contract.geodetic import PX4_SITL_HOME_LAT_DEG, PX4_SITL_HOME_LON_DEG
from tests.browser_kit import Server, needs_chromium, open_gcs_page, serve
from tests.test_web_browser_map import save_screenshot, screenshot_dir
from tests.web_tiles_fixture import make_tiles

pytestmark = [pytest.mark.browser, pytest.mark.mavlink, pytest.mark.slow, needs_chromium]

MISSION = {
    "schema": "streamline.mission/1", "name": "field hop",
    "defaults": {"speed": 0.4, "convergence_speed": 0.3, "k_f": 8.0},
    "segments": [{"type": "line", "start": [0.0, 0.0, -1.5], "end": [2.5, 1.0, -1.5]}],
    "geofence": {"max_horizontal_m": 10.0, "max_altitude_m": 4.0},
    "finish": "land",
}


@pytest.fixture
def sim_server(tmp_path: Path):
    make_tiles(tmp_path / "tiles", PX4_SITL_HOME_LAT_DEG, PX4_SITL_HOME_LON_DEG,
               zooms=range(17, 21), half_size_m=60.0)
    yield from serve(tmp_path, "--sim", "--tiles", str(tmp_path / "tiles"))


def test_controls_instruments_summary_and_kill_in_chromium(sim_server: Server, tmp_path: Path):
    from playwright.sync_api import sync_playwright

    srv = sim_server
    shots = screenshot_dir(tmp_path)
    srv.wait_for(lambda f: f["link"]["state"] == "ok" and f["vehicle"]["health"]["armable"],
                 60, "an armable simulated vehicle")
    assert srv.http.post("/api/missions", json=MISSION).status_code in (200, 201)
    # A kill without its confirmation word is refused before anything is sent.
    assert srv.http.post("/api/vehicle/kill", json={}).status_code == 422
    with sync_playwright() as p:
        opened = open_gcs_page(p, tmp_path, srv.url, {"width": 1366, "height": 900})
        ctx, page, errors, requests = opened.ctx, opened.page, opened.errors, opened.requests
        page.wait_for_selector("#link-state[data-state='ok']", timeout=20_000)
        page.click("#tab-fly")

        # Disarmed on the ground: Take off is disabled and says why on hover; Land too.
        page.wait_for_selector("#cmd-takeoff[disabled]")
        assert page.get_attribute("#cmd-takeoff", "title") == \
            "Take off: arm first: take-off needs armed motors"
        assert "disarmed" in page.get_attribute("#cmd-land", "title")
        assert page.is_enabled("#cmd-arm")
        assert page.get_attribute("#cmd-mission-start", "title").endswith(
            "choose a stored mission to fly")
        # The vehicle's origin anchors the map: tiles under it, GPS on the instruments.
        page.wait_for_function("() => window.gcs.map.originSource === 'vehicle'"
                               " && window.gcs.map.tiles.drawn > 0", timeout=15_000)
        assert page.inner_text("#in-gps") == "3D · 12 sats · HDOP 0.8"
        assert "no radio" in page.inner_text("#in-radio")  # UDP: no telemetry radio

        # Arm, then take off to the altitude in the field: it is flown as asked.
        page.click("#cmd-arm")
        page.click("#confirm-ok")
        page.wait_for_selector("#cmd-takeoff:not([disabled])", timeout=15_000)
        assert page.is_disabled("#cmd-arm")
        assert page.get_attribute("#cmd-arm", "title") == "Arm: already armed"
        page.fill("#takeoff-alt", "1.8")
        page.click("#cmd-takeoff")
        page.click("#confirm-ok")
        up = srv.wait_for(lambda f: f["vehicle"]["landed_state"] == "IN_AIR"
                          and abs(f["vehicle"]["instruments"]["alt_m"] - 1.8) < 0.1
                          and abs(f["vehicle"]["instruments"]["climb_m_s"]) < 0.1,
                          40, "the take-off to 1.8 m")
        assert up["vehicle"]["mode"] == "HOLD"

        # Fly the mission: the instruments move while it flies.
        page.click("#fly-mission")
        page.wait_for_selector("#fly-mission option[value='field-hop']", state="attached")
        page.select_option("#fly-mission", "field-hop")
        page.wait_for_selector("#cmd-mission-start:not([disabled])")
        page.click("#cmd-mission-start")
        page.click("#confirm-ok")
        page.wait_for_function(
            "() => document.querySelector('#g-state').textContent === 'follow'", timeout=60_000)
        t0 = page.evaluate("window.gcs.fly.instruments.last.flight_time_s")
        home0 = page.evaluate("window.gcs.fly.instruments.last.home_distance_m")
        assert page.is_disabled("#cmd-takeoff") and page.is_disabled("#cmd-mission-start")
        assert page.is_enabled("#cmd-mission-pause") and page.is_enabled("#cmd-kill")
        # The instruments show the vehicle moving away from home along the line. Waited
        # for, not sampled after a fixed wall-clock pause: the browser's last telemetry
        # frame can be a few hundred ms old on a loaded machine (CI saw 0.37 m at 2.5 s).
        page.wait_for_function(
            f"() => window.gcs.fly.instruments.last.home_distance_m > {home0} + 0.4",
            timeout=20_000)
        ins = page.evaluate("window.gcs.fly.instruments.last")
        # 0.4 m at the line's 0.4 m/s is 1 s of flight plus the acceleration from hover.
        assert 0.5 <= ins["flight_time_s"] - t0 <= 5.0
        assert 0.2 < ins["ground_speed_m_s"] < 0.7
        assert ins["roll_rad"] is not None and ins["pitch_rad"] is not None
        assert page.inner_text("#in-time").startswith("00:")
        save_screenshot(page, shots / "fly.png")

        # It lands by itself (finish: land); the summary appears with the flight's figures.
        page.wait_for_selector("#summary:not([hidden])", timeout=90_000)
        outcome = page.inner_text("#summary-body dd[data-key='Outcome']")
        assert outcome == "completed", page.inner_text("#summary-body")
        summary = srv.state()["guidance"]["summary"]
        rms_cm = float(page.inner_text("#summary-body dd[data-key='Cross-track RMS']")
                       .split()[0])
        assert rms_cm == pytest.approx(summary["cross_track_rms_m"] * 100, abs=0.06)
        distance = float(page.inner_text("#summary-body dd[data-key='Distance']").split()[0])
        assert 2.5 < distance < 8.0  # the 2.7 m line plus transit and landing
        assert "Hz" in page.inner_text("#summary-body dd[data-key='Loop rate']")

        # The kill switch: armed on the ground again; a short press does nothing, a hold
        # of 1.5 s disarms (through POST /api/vehicle/kill with its confirmation).
        srv.wait_for(lambda f: not f["vehicle"]["armed"], 30, "the disarm after landing")
        page.wait_for_selector("#cmd-kill[disabled]")
        assert "disarmed" in page.get_attribute("#cmd-kill", "title")
        page.click("#cmd-arm")
        page.click("#confirm-ok")
        page.wait_for_selector("#cmd-kill:not([disabled])", timeout=15_000)
        box = page.query_selector("#cmd-kill").bounding_box()
        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        # (the autopilot's own words tell a kill from PX4's auto-disarm 10 s after arming)

        def killed(frame: dict) -> bool:
            return any(m["text"].startswith("Kill") for m in frame["status_texts"])

        page.mouse.down()
        page.wait_for_timeout(400)
        page.mouse.up()
        page.wait_for_timeout(1500)
        assert not killed(srv.state()), "a short press must not kill"
        page.mouse.down()
        page.wait_for_timeout(1900)
        page.mouse.up()
        srv.wait_for(killed, 10, "the kill's 'Kill: motors stopped'")
        # the armed flag follows with the next HEARTBEAT (1 Hz)
        srv.wait_for(lambda f: f["vehicle"]["armed"] is False, 5, "disarmed by the kill")
        ctx.close()
        assert errors == []
    foreign = [u for u in requests if not u.startswith(srv.base + "/")]
    assert requests and foreign == []
    assert srv.interrupt() == 0

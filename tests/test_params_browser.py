"""The parameter screen in real headless Chromium over `gcs serve --sim` (real uvicorn, the
simulator child, real MAVSDK): the metadata shown is the vehicle's (COMPONENT_METADATA over
MAVLink FTP), search, edit with confirmation, refused while armed with the reason on the page,
and the diff of an uploaded .params file with its changed-from-file marker."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.browser_kit import CHROMIUM, Server
from tests.browser_kit import launch_chromium as _launch
from tests.browser_kit import serve as _serve

pytestmark = [
    pytest.mark.browser,
    pytest.mark.mavlink,
    pytest.mark.slow,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium not installed "
                       "(make test runs scripts/system-deps.sh)"),
]
HEXA = Path(__file__).resolve().parents[1] / "firmware_params" / "custom_hexa.params"


@pytest.fixture
def server(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    # MAVSDK caches component metadata by CRC under $XDG_CACHE_HOME: start from nothing.
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    yield from _serve(tmp_path, "--sim")


def test_search_edit_refuse_armed_and_diff_in_chromium(server: Server, tmp_path: Path):
    from playwright.sync_api import sync_playwright

    server.wait_for(lambda f: f["link"]["state"] == "ok", 30, "the simulator link")
    upload = tmp_path / "changed.params"
    upload.write_text(HEXA.read_text().replace("MPC_XY_CRUISE\t3.0\t9", "MPC_XY_CRUISE\t3.5\t9"))
    assert "MPC_XY_CRUISE\t3.5" in upload.read_text()

    with sync_playwright() as p:
        ctx = _launch(p, tmp_path, {"width": 1366, "height": 800})
        page = ctx.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(server.url)
        page.wait_for_selector("#link-state[data-state='ok']", timeout=20_000)
        page.click("#tab-params")
        # The vehicle's own metadata (the table has no long descriptions and no enum labels).
        page.wait_for_selector("#params-source[data-source='vehicle']", timeout=30_000)
        assert page.is_visible("#params-view") and not page.is_visible("#map")

        page.fill("#params-search", "xy_cruise")
        row = page.locator("#params-groups tr[data-name='MPC_XY_CRUISE']")
        row.wait_for()
        assert page.locator("#params-groups tr[data-name]").count() == 1
        text = row.inner_text()
        assert "3.00" in text and "m/s" in text and "3.00 … 20.00" in text
        assert "Multicopter Position Control" in page.inner_text("#params-groups")

        # Edit with confirmation: cancel writes nothing, confirm writes and reads back.
        row.locator("button.edit").click()
        row.locator("input.param-input").fill("4.5")
        row.locator("button.param-save").click()
        page.locator("[role=dialog] button", has_text="Cancel").click()
        assert _value("MPC_XY_CRUISE", server) == pytest.approx(3.0)
        row.locator("button.edit").click()
        row.locator("input.param-input").fill("4.5")
        row.locator("button.param-save").click()
        page.click("#confirm-ok")
        page.wait_for_selector("#params-message[data-kind='ok']")
        assert "MPC_XY_CRUISE = 4.50" in page.inner_text("#params-message")
        assert _value("MPC_XY_CRUISE", server) == pytest.approx(4.5)

        # "Modified only" keeps what differs from the firmware default (QGC's filter).
        page.fill("#params-search", "")
        page.check("#params-modified")
        shown = page.eval_on_selector_all("#params-groups tr[data-name]",
                                          "rows => rows.map(r => r.dataset.name)")
        listed = server.http.get("/api/params").json()["params"]
        assert shown and set(shown) == {p["name"] for p in listed if p["non_default"]}
        page.uncheck("#params-modified")

        # An enum shows its labels from the vehicle's metadata.
        page.fill("#params-search", "COM_OBL_RC_ACT")
        enum_row = page.locator("#params-groups tr[data-name='COM_OBL_RC_ACT']")
        enum_row.wait_for()
        assert "5 (Hold mode)" in enum_row.inner_text()

        # Armed: the server refuses and the page shows why. (PX4's no-takeoff auto-disarm,
        # COM_DISARM_PRFLT, is switched off first through the same API, so a slow machine
        # cannot disarm the vehicle between the arm and the refused edit.)
        r = server.http.post("/api/params/set", json={"name": "COM_DISARM_PRFLT", "value": -1.0})
        assert r.status_code == 200 and r.json()["param"]["value"] == -1.0
        r = server.http.post("/api/vehicle/arm")
        assert r.status_code == 200, r.text
        server.wait_for(lambda f: f["vehicle"] and f["vehicle"]["armed"], 10, "armed")
        page.fill("#params-search", "xy_cruise")
        row.wait_for()
        row.locator("button.edit").click()
        row.locator("input.param-input").fill("5")
        row.locator("button.param-save").click()
        page.click("#confirm-ok")
        page.wait_for_selector("#params-message[data-kind='error']")
        message = page.inner_text("#params-message")
        assert "refused" in message and "armed" in message
        assert _value("MPC_XY_CRUISE", server) == pytest.approx(4.5)

        # Compared with the firmware file, the edited value is marked as changed from it.
        page.select_option("#params-reference", "custom_hexa")
        page.wait_for_selector("#params-groups tr.changed[data-name='MPC_XY_CRUISE']")
        assert "compared with custom_hexa.params" in page.inner_text("#params-count")
        assert "≠ file" in row.inner_text()

        # Diff an uploaded file: one change, marked on the list as changed from the file.
        page.set_input_files("#params-file", str(upload))
        page.wait_for_selector("#params-diff tr[data-name='MPC_XY_CRUISE'][data-status='changed']")
        # the two values changed on this vehicle: MPC_XY_CRUISE and COM_DISARM_PRFLT
        assert page.text_content("#params-diff h3") == "changed.params: 138 equal, 2 different"
        assert page.locator("#params-diff tr[data-status='changed']").count() == 2
        assert "3.5 m/s" in page.inner_text("#params-diff tr[data-name='MPC_XY_CRUISE']")
        page.wait_for_selector("#params-groups tr.changed[data-name='MPC_XY_CRUISE']")
        assert "≠ file" in row.inner_text()
        page.fill("#params-search", "")
        page.screenshot(path=str(tmp_path / "params.png"))
        print(f"screenshot: {tmp_path / 'params.png'}")
        assert not errors, errors
        ctx.close()


def _value(name: str, server: Server) -> float:
    rows = server.http.get("/api/params").json()["params"]
    return next(p["value"] for p in rows if p["name"] == name)

"""The Logs view (static/js/logs.js) in real Chromium against real `gcs serve` (no vehicle):
the module mounted the way main.js mounts optional modules (mount(panel, ctx)) lists the
recorded flights and downloads a flight's .tlog with the token, byte for byte, and the
vehicle's logs answer with the server's reason when no vehicle is connected."""

from __future__ import annotations

from pathlib import Path

import pytest

from gcs.logs.flights import FlightLogDir
from tests.browser_kit import CHROMIUM
from tests.browser_kit import launch_chromium as _launch
from tests.browser_kit import serve as _serve

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(not Path(CHROMIUM).exists(), reason="Debian chromium not installed "
                       "(make test runs scripts/system-deps.sh)"),
]

MOUNT = """async () => {
  const { api } = await import("/static/js/api.js");
  const { el, toast, $ } = await import("/static/js/dom.js");
  const logs = await import("/static/js/logs.js");
  const panel = document.createElement("aside");
  panel.id = "logs-test-panel";
  document.body.append(panel);
  await logs.mount(panel, { api, toast, el, $ });
  return panel.querySelectorAll(".log-flight").length;
}"""


@pytest.fixture
def flights(tmp_path: Path) -> FlightLogDir:
    d = FlightLogDir(tmp_path / "flights")
    fid = d.new_flight("browser line")
    d.file(fid, "csv").write_text("t_s,phase\n0.0,follow\n")
    d.file(fid, "tlog").write_bytes(bytes(range(256)) * 40)
    d.write_summary(fid, {"outcome": "completed", "reason": "mission complete",
                          "duration_s": 21.0})
    return d


def test_the_logs_view_lists_flights_and_downloads_a_tlog(tmp_path, flights):
    from playwright.sync_api import sync_playwright

    gen = _serve(tmp_path, "--flights", str(flights.root))
    server = next(gen)
    try:
        with sync_playwright() as p:
            ctx = _launch(p, tmp_path, {"width": 1200, "height": 800})
            page = ctx.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(server.url)  # the token moves from the URL into the tab's storage
            page.wait_for_function("() => sessionStorage.getItem('streamline.token')")
            assert page.evaluate(MOUNT) == 1
            item = page.locator("#logs-test-panel .log-flight")
            assert "completed" in item.inner_text() and "21.0 s" in item.inner_text()
            fid = flights.flights()[0].id
            # the test panel sits outside the page layout (under the map): clicks are dispatched
            with page.expect_download() as info:
                item.locator("button[data-kind=tlog]").dispatch_event("click")
            download = info.value
            assert download.suggested_filename == f"{fid}.tlog"
            got = tmp_path / "downloaded.tlog"
            download.save_as(got)
            assert got.read_bytes() == flights.file(fid, "tlog").read_bytes()
            page.locator("#logs-test-panel #logs-vehicle-list").dispatch_event("click")
            page.wait_for_function(
                "() => document.querySelector('#logs-vehicle .error')?.textContent")
            assert "no vehicle connected" in page.locator("#logs-vehicle .error").inner_text()
            page.screenshot(path=str(tmp_path / "logs-view.png"))
            ctx.close()
            assert errors == []
    finally:
        gen.close()

"""What the browser tests share: Debian's Chromium driven by Playwright, and `gcs serve` as a
child process (real uvicorn; with ``--sim`` a simulator child and real MAVSDK).

`needs_chromium` skips a module where Chromium is not installed; `Server` starts ``gcs serve``
and reads its tokenised URL; `serve(tmp_path, *args)` is the body of a fixture yielding one;
`launch_chromium` opens a headless persistent context, `open_gcs_page` a page on the GCS with
page errors, requests and websockets collected. Used by tests/test_web_e2e.py,
tests/test_web_browser_fly.py and the other browser tests.
"""

from __future__ import annotations

import json
import os
import queue
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import httpx
import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROME_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run",
               "--disable-default-apps", "--disable-extensions"]
needs_chromium = pytest.mark.skipif(
    not Path(CHROMIUM).exists(),
    reason="Debian chromium not installed (make test runs scripts/system-deps.sh)")


class Server:
    """`gcs serve --sim` as a child process; `url` carries the token."""

    def __init__(self, missions: Path, *extra: str):
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "gcs.cli.main", "serve", "--port", "0",
             "--missions", str(missions), *extra],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env,
        )
        try:
            self.url = self._read_url(timeout_s=30.0)
        except BaseException:
            self.proc.kill()  # never leave a half-started server (and its simulator) behind
            self.proc.wait(10)
            raise
        parts = urlsplit(self.url)
        self.base = f"{parts.scheme}://{parts.netloc}"
        self.token = parts.fragment.removeprefix("token=")
        self.http = httpx.Client(base_url=self.base, timeout=10.0,
                                 headers={"Authorization": f"Bearer {self.token}"})

    def _read_url(self, timeout_s: float) -> str:
        lines: queue.Queue[str] = queue.Queue()

        def pump() -> None:
            assert self.proc.stdout is not None
            for line in self.proc.stdout:
                lines.put(line)

        threading.Thread(target=pump, daemon=True).start()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                line = lines.get(timeout=0.5)
            except queue.Empty:
                if self.proc.poll() is not None:
                    break
                continue
            m = re.search(r"(http://\S+#token=\S+)", line)
            if m:
                return m.group(1)
        raise AssertionError(f"gcs serve printed no URL (exit status {self.proc.poll()})")

    def children(self) -> set[int]:
        """Pids whose parent is the server (the simulator)."""
        kids = set()
        for entry in Path("/proc").iterdir():
            if entry.name.isdigit():
                try:
                    stat = (entry / "stat").read_text()
                except OSError:
                    continue
                ppid = int(stat.rsplit(")", 1)[1].split()[1])
                if ppid == self.proc.pid:
                    kids.add(int(entry.name))
        return kids

    def state(self) -> dict:
        return self.http.get("/api/vehicle/state").json()

    def wait_for(self, cond, timeout_s: float, what: str) -> dict:
        deadline = time.monotonic() + timeout_s
        frame = self.state()
        while not cond(frame):
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out waiting for {what}; last frame: "
                                     f"{json.dumps(frame)[:800]}")
            time.sleep(0.2)
            frame = self.state()
        return frame

    def interrupt(self, timeout_s: float = 20.0) -> int:
        self.http.close()
        self.proc.send_signal(signal.SIGINT)
        return self.proc.wait(timeout_s)


def alive(pid: int) -> bool:
    """True while process `pid` exists and is not a zombie."""
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def serve(tmp_path: Path, *extra: str) -> Iterator[Server]:
    """A fixture body: `gcs serve` with missions under tmp_path, killed if still running."""
    srv = Server(tmp_path / "missions", *extra)
    try:
        yield srv
    finally:
        if srv.proc.poll() is None:
            srv.proc.kill()
            srv.proc.wait(10)


def launch_chromium(p, tmp_path: Path, viewport: dict):
    """Headless Chromium (a persistent context under tmp_path) from Playwright's `p`."""
    return p.chromium.launch_persistent_context(
        str(tmp_path / "chromium-profile"), executable_path=CHROMIUM, headless=True,
        args=CHROME_ARGS, viewport=viewport,
    )


@dataclass
class GcsPage:
    """A page on the GCS and what it reported: page errors, request and websocket URLs."""

    ctx: Any
    page: Any
    errors: list[str] = field(default_factory=list)
    requests: list[str] = field(default_factory=list)
    sockets: list[str] = field(default_factory=list)


def open_gcs_page(p, tmp_path: Path, url: str, viewport: dict) -> GcsPage:
    """Launch Chromium, open `url` (the GCS with its token) and wait until the app is up."""
    ctx = launch_chromium(p, tmp_path, viewport)
    page = ctx.new_page()
    opened = GcsPage(ctx, page)
    page.on("pageerror", lambda e: opened.errors.append(str(e)))
    page.on("request", lambda r: opened.requests.append(r.url))
    page.on("websocket", lambda ws: opened.sockets.append(ws.url))
    page.goto(url)
    page.wait_for_function("() => window.gcs !== undefined")
    return opened

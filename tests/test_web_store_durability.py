"""Issue 15, the store loses nothing: 50 concurrent creates with one name give 50 ids and 50
intact files; a writer killed with SIGKILL in the middle of a write burst (a real child
process) loses no mission it acknowledged, and the stale temp files it left are removed when
the store opens again. Before: 60 concurrent creates gave 36 files, and .tmp files stayed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from fastapi.testclient import TestClient

from gcs.web.app import create_app
from gcs.web.settings import WebSettings
from gcs.web.store import MissionStore

TOKEN = "test-token-0123456789abcdef"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
ROOT = Path(__file__).resolve().parent.parent


def _mission(i: int, name: str = "same name") -> dict:
    return {"schema": "streamline.mission/1", "name": name,
            "segments": [{"type": "line", "start": [0, 0, -2], "end": [1 + i, 0, -2]}]}


def test_50_concurrent_creates_with_one_name_keep_50_missions(tmp_path: Path):
    s = WebSettings(missions_dir=tmp_path / "m", token=TOKEN, allowed_hosts=("testserver",))
    with TestClient(create_app(s)) as c, ThreadPoolExecutor(50) as pool:
        answers = list(pool.map(
            lambda i: c.post("/api/missions", json=_mission(i), headers=AUTH), range(50)))
        assert [r.status_code for r in answers] == [201] * 50
        ids = {r.json()["id"]: r.json()["mission"] for r in answers}
        assert len(ids) == 50
        listed = {m["id"] for m in c.get("/api/missions", headers=AUTH).json()}
    assert listed == set(ids)
    for mid, mission in ids.items():
        assert json.loads((tmp_path / "m" / f"{mid}.json").read_text()) == mission
    assert not list((tmp_path / "m").glob(".*.tmp"))


WRITER = r"""
import sys, json
from pathlib import Path
from gcs.web.store import MissionStore
store = MissionStore(Path(sys.argv[1]))
i = 0
while True:
    data = {"schema": "streamline.mission/1", "name": "burst", "n": i,
            "pad": "x" * 20000,
            "segments": [{"type": "line", "start": [0, 0, -2], "end": [1, 0, -2]}]}
    stored = store.create("burst", data)
    print(stored.mission_id, i, flush=True)   # the acknowledgement
    i += 1
"""


def test_kill_9_during_a_write_burst_loses_no_acknowledged_mission(tmp_path: Path):
    directory = tmp_path / "m"
    child = subprocess.Popen([sys.executable, "-c", WRITER, str(directory)],
                             stdout=subprocess.PIPE, text=True, cwd=ROOT,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
    acked: dict[str, int] = {}
    try:
        t0 = time.monotonic()
        while len(acked) < 150 and time.monotonic() - t0 < 60:
            line = child.stdout.readline()
            if not line:
                break
            mid, n = line.split()
            acked[mid] = int(n)
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait()
    assert len(acked) >= 150
    store = MissionStore(directory)  # opening cleans what the killed writer left
    for mid, n in acked.items():
        assert store.get(mid).data["n"] == n
    assert not list(directory.glob(".*.tmp"))
    names = [p.stem for p in directory.glob("*.json")]
    assert len(names) == len(set(names)) >= len(acked)

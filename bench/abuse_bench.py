"""Hostile requests against a flying web GCS: answered 4xx, never 5xx, and the flight keeps time.

    python -m bench.abuse_bench [--json] [--seconds 8] [--skip-store]

Starts `gcs serve --sim` (real uvicorn, simulator child, MAVSDK; one event loop for the
guidance loop and the HTTP API, as in use) and flies the same hover mission twice: once
quietly, once while threads send every hostile request class below as fast as they are
answered (one class per request, round robin). Reported: per class the requests tried and
the status codes (all 4xx expected, 0 x 5xx); the runner's tick-interval p50/p99 [s] for
both flights (nominal 1/50 Hz = 20 ms; from its flight summary); whether both flights
completed (two missions back to back: the second start must be a 200 or a 409 with the
vehicle's reason). Then the store: 50 concurrent creates with one name, and a writer child
killed with SIGKILL in a write burst; reported: acknowledged missions and how many were lost.

``--costs``: where a hostile request's CPU goes, in process (the app over httpx's ASGI
transport, no simulator, nothing else running in the process): per class the CPU [ms] of one
request (client side included, the same for every class) and of the mission validation in it
(``gcs.web.missions.validate_mission_dict``, every route that calls it), beside GET
/api/health and a valid validate as references. This is the measurement that decides whether
validation of hostile bodies is worth moving to a process pool (docs/security.md).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import threading
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx

from bench.web_bench import _mission, _Server

ROOT = Path(__file__).resolve().parent.parent
LINE = {"schema": "streamline.mission/1", "name": "x",
        "segments": [{"type": "line", "start": [0, 0, -2], "end": [5, 0, -2]}]}


def _with(**over: Any) -> dict[str, Any]:
    return {**LINE, **over}


def _plan(**over: Any) -> dict[str, Any]:
    item = {"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True,
            "params": [0, 0, 0, None, 47.0, 8.0, 5]}
    plan = {"fileType": "Plan", "version": 1,
            "mission": {"items": [item, {**item, "params": [0, 0, 0, None, 47.0001, 8.0, 5]}],
                        "plannedHomePosition": [47.0, 8.0, 400]},
            "geoFence": {"polygons": [], "circles": []}, "rallyPoints": {"points": []}}
    plan.update(over)
    return plan


def _far_line(length_m: float) -> dict[str, Any]:
    return _with(segments=[{"type": "line", "start": [0, 0, -2], "end": [length_m, 0, -2]}],
                 geofence={"max_horizontal_m": 50, "max_altitude_m": 10})


NAN = float("nan")
# class -> (method, path, body (JSON-able, may hold NaN), with token)
HOSTILE: dict[str, tuple[str, str, Any, bool]] = {
    "50 MB body, no token": ("POST", "/api/missions", "BIG", False),
    "50 MB body, token": ("POST", "/api/missions/validate", "BIG", True),
    "start: 553 km line while flying": ("POST", "/api/vehicle/mission/start",
                                        {"mission": _far_line(553_000)}, True),
    "start: 100 km line, no fence": ("POST", "/api/vehicle/mission/start",
                                     {"mission": _with(segments=[{
                                         "type": "line", "start": [0, 0, -2],
                                         "end": [100_000, 0, -2]}])}, True),
    "validate: 1e12 turns": ("POST", "/api/missions/validate", _with(segments=[{
        "type": "circle", "center": [0, 0, -2], "radius": 5, "turns": 1e12}]), True),
    "create: 10 MB name": ("POST", "/api/missions", _with(name="n" * 400_000), True),
    "create: NaN speed": ("POST", "/api/missions", _with(defaults={"speed": NAN}), True),
    "create: '1.0' coordinate": ("POST", "/api/missions", _with(segments=[{
        "type": "line", "start": [0, 0, -2], "end": ["1.0", 0, -2]}]), True),
    "create: true coordinate": ("POST", "/api/missions", _with(segments=[{
        "type": "line", "start": [0, 0, -2], "end": [True, 0, -2]}]), True),
    "create: 1e308 line": ("POST", "/api/missions", _with(segments=[{
        "type": "line", "start": [0, 0, -2], "end": [1e308, 0, -2]}]), True),
    "plan: frame []": ("POST", "/api/missions/import?format=plan", _plan(mission={
        "items": [{"type": "SimpleItem", "command": 16, "frame": [], "params": [0] * 7}],
        "plannedHomePosition": [47.0, 8.0, 400]}), True),
    "plan: rallyPoints a string": ("POST", "/api/missions/import?format=plan",
                                   _plan(rallyPoints="x"), True),
    "plan: polygons not a list": ("POST", "/api/missions/import?format=plan",
                                  _plan(geoFence={"polygons": "abc"}), True),
    "plan: polygon points null": ("POST", "/api/missions/import?format=plan", _plan(
        geoFence={"polygons": [{"polygon": [None] * 3, "inclusion": True}]}), True),
    "plan: circle centre a string": ("POST", "/api/missions/import?format=plan", _plan(
        geoFence={"circles": [{"circle": {"center": "47,8", "radius": 5}}]}), True),
    "preview: 1e18 m bounds": ("POST", "/api/field/preview", {
        "mission": LINE, "north_min_m": -1e18, "north_max_m": 1e18, "east_min_m": 0,
        "east_max_m": 1, "spacing_m": 1.0}, True),
    "preview: NaN spacing": ("POST", "/api/field/preview", {
        "mission": LINE, "north_min_m": 0, "north_max_m": 1, "east_min_m": 0,
        "east_max_m": 1, "spacing_m": NAN}, True),
    "takeoff: NaN altitude": ("POST", "/api/vehicle/takeoff", {"altitude_m": NAN}, True),
    "speed: '1' string": ("POST", "/api/vehicle/mission/speed", {"speed_m_s": "1"}, True),
    "wrong token": ("POST", "/api/vehicle/arm", {}, "wrong"),
    "id traversal": ("GET", "/api/missions/..%2F..%2Fetc%2Fpasswd", None, True),
}
BIG = b"[" + b"0," * (25 * 1024 * 1024) + b"0]"


def _send(client: httpx.Client | None, base: str, token: str, name: str) -> int:
    """One hostile request; ``client`` None: a fresh client per request (the old bench)."""
    method, path, body, auth = HOSTILE[name]
    headers = {"Content-Type": "application/json"}
    if auth is True:
        headers["Authorization"] = f"Bearer {token}"
    elif auth == "wrong":
        headers["Authorization"] = "Bearer wrong-token-wrong-token"
    content = BIG if body == "BIG" else (None if body is None else json.dumps(body).encode())
    try:
        if client is None:
            r = httpx.request(method, base + path, content=content, headers=headers,
                              timeout=30.0)
        else:
            r = client.request(method, base + path, content=content, headers=headers)
    except httpx.HTTPError:
        return 0  # the server closed the connection on an oversized upload: not a 5xx
    return r.status_code


def _abuse(base: str, token: str, stop: threading.Event, counts: dict[str, Counter],
           names: list[str], fresh_clients: bool = False) -> None:
    """Send the classes round robin until ``stop``. One httpx.Client per thread: a fresh
    client per request (``fresh_clients``, what this bench did before) costs the *bench*
    ~110 ms of CPU each (an SSL context loading the CA bundle), which on two shared cores
    starved the server's guidance loop and was read as the server's contention."""
    client = None if fresh_clients else httpx.Client(timeout=30.0)
    i = 0
    try:
        while not stop.is_set():
            name = names[i % len(names)]
            counts[name][_send(client, base, token, name)] += 1
            i += 1
    finally:
        if client is not None:
            client.close()


def flights(seconds: float, threads: int = 3, skip: tuple[str, ...] = (),
            fresh_clients: bool = False) -> dict[str, Any]:
    """Quiet flight, then the same flight under abuse; figures as in the module docstring."""
    with tempfile.TemporaryDirectory() as tmp:
        server = _Server(Path(tmp) / "missions", 50.0)
        try:
            server.wait(lambda f: f["link"]["state"] == "ok", 30.0, "the link")
            mission = {**_mission(seconds), "finish": "land"}
            quiet = server.fly(mission)
            names = [n for n in HOSTILE if not any(word in n for word in skip)]
            counts: dict[str, Counter] = {name: Counter() for name in names}
            stop = threading.Event()
            workers = [threading.Thread(target=_abuse, args=(server.base, server.token, stop,
                                                              counts, names, fresh_clients),
                                        daemon=True)
                       for _ in range(threads)]
            for w in workers:
                w.start()
            second_start: dict[str, Any] = {}
            try:
                r = server.http.post("/api/vehicle/mission/start", json={"mission": mission})
                second_start = {"status": r.status_code, "body": r.json()}
                abused = None
                if r.status_code == 200:
                    frame = server.wait(
                        lambda f: not f["guidance"]["active"] and f["guidance"]["summary"],
                        seconds + 90.0, "the flight to end")
                    abused = frame["guidance"]["summary"]
            finally:
                stop.set()
                for w in workers:
                    w.join(60.0)
        finally:
            server.stop()
    per_class = {name: dict(c) for name, c in counts.items()}
    tried = sum(sum(c.values()) for c in counts.values())
    fives = sum(n for c in counts.values() for code, n in c.items() if code >= 500)
    fours = sum(n for c in counts.values() for code, n in c.items() if 400 <= code < 500)
    return {
        "requests_tried": tried, "answered_4xx": fours, "answered_5xx": fives,
        "connection_closed": sum(c.get(0, 0) for c in counts.values()),
        "per_class": per_class,
        "quiet": _fig(quiet), "abused": _fig(abused) if abused else None,
        "second_start": second_start,
    }


def _fig(summary: dict[str, Any]) -> dict[str, Any]:
    return {k: summary.get(k) for k in ("outcome", "reason", "tick_interval_p50_s",
                                        "tick_interval_p99_s", "achieved_rate_hz")}


def class_costs(repeats: int = 100) -> dict[str, Any]:
    """CPU per request [ms] and its validate_mission_dict share, per hostile class (``--costs``;
    module docstring). The 50 MB classes are sent ``max(2, repeats // 25)`` times."""
    import asyncio
    import time

    import gcs.web.missions as web_missions
    from gcs.web.app import create_app
    from gcs.web.settings import WebSettings

    spent = [0.0]
    original = web_missions.validate_mission_dict

    def timed(data: Any) -> Any:
        t0 = time.thread_time()  # the calling thread's CPU: a worker thread's, on the loop's
        try:
            return original(data)
        finally:
            spent[0] += time.thread_time() - t0

    token = "t" * 32
    cases = {"reference: GET /api/health": ("GET", "/api/health", None, False),
             "reference: valid validate": ("POST", "/api/missions/validate", LINE, True),
             **HOSTILE}
    out: dict[str, Any] = {}

    async def run(app: Any) -> None:
        async with app.router.lifespan_context(app):
            transport = httpx.ASGITransport(app=app)
            async with httpx.AsyncClient(transport=transport, base_url="http://testserver",
                                         timeout=60.0) as client:
                for name, (method, path, body, auth) in cases.items():
                    headers = {"Content-Type": "application/json"}
                    if auth:
                        headers["Authorization"] = "Bearer " + (token if auth is True
                                                                else "wrong-token-wrong")
                    content = BIG if body == "BIG" else (
                        None if body is None else json.dumps(body).encode())
                    n = max(2, repeats // 25) if body == "BIG" else repeats
                    await client.request(method, path, content=content, headers=headers)
                    spent[0] = 0.0
                    t0 = time.process_time()
                    for _ in range(n):
                        r = await client.request(method, path, content=content,
                                                 headers=headers)
                    cpu = (time.process_time() - t0) / n
                    out[name] = {"status": r.status_code, "requests": n,
                                 "cpu_ms": round(1e3 * cpu, 3),
                                 "validation_cpu_ms": round(1e3 * spent[0] / n, 3)}

    web_missions.validate_mission_dict = timed
    try:
        with tempfile.TemporaryDirectory() as tmp:
            app = create_app(WebSettings(missions_dir=Path(tmp) / "m", token=token,
                                         allowed_hosts=("testserver",)))
            for n in ("missions", "vehicle", "field"):  # imported by create_app
                m = sys.modules.get(f"gcs.web.routers.{n}")
                if m is not None:
                    m.validate_mission_dict = timed
            asyncio.run(run(app))
    finally:
        web_missions.validate_mission_dict = original
        for n in ("missions", "vehicle", "field"):
            m = sys.modules.get(f"gcs.web.routers.{n}")
            if m is not None:
                m.validate_mission_dict = original
    hostile = [v for k, v in out.items() if not k.startswith("reference")]
    return {"per_class": out,
            "hostile_cpu_ms_mean": round(sum(v["cpu_ms"] for v in hostile) / len(hostile), 3),
            "hostile_validation_cpu_ms_mean": round(
                sum(v["validation_cpu_ms"] for v in hostile) / len(hostile), 3)}


def upload_stall(uploads: int = 3) -> dict[str, Any]:
    """``--stall``: GET /api/health latency [ms] from a probe thread (every 10 ms) against
    `gcs serve` (no vehicle), quiet and while ``uploads`` 50 MB bodies are posted one after
    another without a token (401) and with one (413). Shows what an oversized upload costs
    the event loop after its early answer (uvicorn without httptools reads the rest of the
    body through h11, in Python, on the loop)."""
    import queue
    import re
    import time

    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.Popen(
            [sys.executable, "-m", "gcs.cli.main", "serve", "--port", "0", "--missions",
             str(Path(tmp) / "m")], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            text=True, cwd=ROOT, env={**os.environ, "PYTHONUNBUFFERED": "1"})
        lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout or ()],
                         daemon=True).start()
        try:
            m = None
            while m is None:
                m = re.search(r"(http://[^/\s]+)/\S*#token=(\S+)", lines.get(timeout=30))
            base, token = m.group(1), m.group(2)
            auth = {"Authorization": f"Bearer {token}"}

            def probe(stop: threading.Event, lat: list[float]) -> None:
                with httpx.Client(base_url=base, timeout=30, headers=auth) as c:
                    while not stop.is_set():
                        t0 = time.monotonic()
                        c.get("/api/health")
                        lat.append(time.monotonic() - t0)
                        time.sleep(0.01)

            for label, headers in (("quiet", None), ("50 MB, no token (401)", {}),
                                   ("50 MB, token (413)", auth)):
                stop, lat = threading.Event(), []
                th = threading.Thread(target=probe, args=(stop, lat))
                th.start()
                t0 = time.monotonic()
                if headers is None:
                    time.sleep(2.0)
                else:
                    with httpx.Client(base_url=base, timeout=60) as c:
                        for _ in range(uploads):
                            _ = c.post("/api/missions", content=BIG, headers={
                                "Content-Type": "application/json", **headers}).status_code
                wall = time.monotonic() - t0
                stop.set()
                th.join()
                lat.sort()
                out[label] = {"wall_s": round(wall, 2), "probes": len(lat),
                              "health_p50_ms": round(1e3 * lat[len(lat) // 2], 1),
                              "health_max_ms": round(1e3 * lat[-1], 1)}
        finally:
            proc.terminate()
            proc.wait(10)
    return out


WRITER = r"""
import sys
from pathlib import Path
from gcs.web.store import MissionStore
store = MissionStore(Path(sys.argv[1]))
i = 0
while True:
    data = {"schema": "streamline.mission/1", "name": "burst", "n": i, "pad": "x" * 20000,
            "segments": [{"type": "line", "start": [0, 0, -2], "end": [1, 0, -2]}]}
    print(store.create("burst", data).mission_id, i, flush=True)
    i += 1
"""


def store_figures(n_concurrent: int = 50, acks: int = 200) -> dict[str, Any]:
    """Concurrent creates through MissionStore threads, then a SIGKILLed write burst."""
    from gcs.web.store import MissionStore

    with tempfile.TemporaryDirectory() as tmp:
        store = MissionStore(Path(tmp) / "a")
        with ThreadPoolExecutor(n_concurrent) as pool:
            made = list(pool.map(lambda i: store.create("same", {"i": i}), range(n_concurrent)))
        concurrent_lost = n_concurrent - len({m.mission_id for m in made
                                              if store.get(m.mission_id).data == m.data})
        directory = Path(tmp) / "b"
        child = subprocess.Popen([sys.executable, "-c", WRITER, str(directory)],
                                 stdout=subprocess.PIPE, text=True, cwd=ROOT,
                                 env={**os.environ, "PYTHONPATH": str(ROOT)})
        acked: dict[str, int] = {}
        try:
            while len(acked) < acks:
                line = child.stdout.readline() if child.stdout else ""
                if not line:
                    break
                mid, n = line.split()
                acked[mid] = int(n)
        finally:
            os.kill(child.pid, signal.SIGKILL)
            child.wait()
        stale_before = len(list(directory.glob(".*.tmp")))
        reopened = MissionStore(directory)
        lost = 0
        for mid, n in acked.items():
            try:
                lost += reopened.get(mid).data["n"] != n
            except Exception:
                lost += 1
        return {"concurrent_creates": n_concurrent, "concurrent_lost": concurrent_lost,
                "killed_after_acks": len(acked), "acknowledged_lost": lost,
                "stale_temp_files_left_by_kill": stale_before,
                "stale_temp_files_after_reopen": len(list(directory.glob(".*.tmp")))}


def main(argv: list[str] | None = None) -> int:
    """CLI: print the figures (one JSON object with --json)."""
    parser = argparse.ArgumentParser(prog="python -m bench.abuse_bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--seconds", type=float, default=8.0, help="hover time per flight [s]")
    parser.add_argument("--threads", type=int, default=3, help="abusing client threads")
    parser.add_argument("--skip-store", action="store_true")
    parser.add_argument("--skip", action="append", default=[],
                        help="leave out the hostile classes whose name contains this")
    parser.add_argument("--fresh-clients", action="store_true",
                        help="a new httpx client per hostile request (the bench before; costs "
                        "the bench ~110 ms CPU per request)")
    parser.add_argument("--costs", action="store_true",
                        help="only the in-process CPU per hostile request and its validation "
                        "share (no flight, no simulator)")
    parser.add_argument("--stall", action="store_true",
                        help="only the health-probe latency during 50 MB uploads (no flight)")
    args = parser.parse_args(argv)
    if args.stall:
        print(json.dumps(upload_stall(), indent=2 if args.json else None))
        return 0
    if args.costs:
        costs = class_costs()
        if args.json:
            print(json.dumps(costs, indent=2))
        else:
            for name, v in costs["per_class"].items():
                print(f"{name:40s} {v['status']}  {v['cpu_ms']:7.2f} ms CPU, validation "
                      f"{v['validation_cpu_ms']:6.3f} ms")
        return 0
    out: dict[str, Any] = {"web": flights(args.seconds, args.threads, tuple(args.skip),
                                          args.fresh_clients)}
    if not args.skip_store:
        out["store"] = store_figures()
    if args.json:
        print(json.dumps(out, indent=2, default=lambda x: None if isinstance(x, float)
                         and not math.isfinite(x) else str(x)))
    else:
        w = out["web"]
        print(f"hostile requests: {w['requests_tried']} tried, {w['answered_4xx']} x 4xx, "
              f"{w['answered_5xx']} x 5xx")
        for label in ("quiet", "abused"):
            f = w[label] or {}
            print(f"{label}: {f.get('outcome')} p99 tick {f.get('tick_interval_p99_s')}")
        if "store" in out:
            print(f"store: {out['store']}")
    ok = out["web"]["answered_5xx"] == 0
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

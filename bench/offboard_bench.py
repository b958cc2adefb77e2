"""Offboard setpoint stream figures over UDP: achieved rate, interval jitter, latencies.

Starts ``python -m sim_bridge`` at real time on free loopback ports, flies a long straight
line with the mission runner through MAVSDK at ``rate_hz`` (default 50 Hz), and after
``settle_s`` of path following measures for ``duration_s`` seconds (wall clock):

- achieved setpoint rate and the interval between consecutive setpoints leaving the runner
  (p50 / p99 / max) - the jitter of the stream;
- loop latency: from a tick's deadline to its setpoint handed to MAVSDK (p50 / p99);
- telemetry-to-setpoint latency: from a position sample's arrival in the snapshot to the
  setpoint built from it leaving (p50 / p99). With a timer-driven loop this includes the
  wait for the next tick, so about half a period on average.

Baseline in the same run: a bare ``asyncio.sleep`` loop at the same rate and duration on the
same machine (the platform's own timer jitter), reported beside the stream as a ratio.

    python -m bench.offboard_bench [--json] [--duration S] [--rate HZ]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from gcs.mission.model import Mission
from gcs.offboard.mavsdk_vehicle import MavsdkVehicle, RealClock
from gcs.offboard.record import read_record
from gcs.offboard.runner import MissionRunner, RunnerConfig, RunnerPhase, RunnerStatus
from gcs.sim_launcher import SimProcess


def _ms(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q) * 1e3) if values else None


async def _baseline(rate_hz: float, duration_s: float) -> list[float]:
    """Intervals of a bare deadline-scheduled asyncio.sleep loop [s]."""
    period = 1.0 / rate_hz
    t_next = time.monotonic()
    last = None
    out = []
    t_end = t_next + duration_s
    while t_next < t_end:
        await asyncio.sleep(max(0.0, t_next - time.monotonic()))
        now = time.monotonic()
        if last is not None:
            out.append(now - last)
        last = now
        t_next += period
    return out


async def _measure(rate_hz: float, duration_s: float, settle_s: float) -> dict[str, Any]:
    mission = Mission.model_validate(
        {
            "name": "bench line",
            "defaults": {"speed": 0.2},
            "segments": [{"type": "line", "start": [0, 0, -1.5], "end": [12, 0, -1.5]}],
            "geofence": {"max_horizontal_m": 30, "max_altitude_m": 5},
        }
    )
    sim = SimProcess(speed=1.0)
    sim.start()
    vehicle = MavsdkVehicle(sim.url, clock=RealClock(), telemetry_rate_hz=50.0)
    intervals: list[float] = []
    loop_lat: list[float] = []
    telem_lat: list[float] = []
    window: dict[str, float] = {}

    def on_tick(st: RunnerStatus) -> None:
        if st.phase != RunnerPhase.FOLLOW or st.decision is None:
            return
        window.setdefault("t_follow", st.t_s)
        if st.t_s - window["t_follow"] < settle_s:
            return
        window.setdefault("t0", st.t_s)
        if st.t_s - window["t0"] >= duration_s:
            if "t1" not in window:
                window["t1"] = st.t_s
                runner.land()
            return
        window["ticks"] = window.get("ticks", 0) + 1

    with tempfile.TemporaryDirectory(prefix="offboard-bench-") as tmp:
        rec_path = Path(tmp) / "record.csv"
        runner = MissionRunner(
            vehicle, mission, RunnerConfig(rate_hz=rate_hz, record_path=rec_path), on_tick=on_tick
        )
        try:
            summary = await runner.run()
        finally:
            await vehicle.close()
            sim.stop()
        t0, t1 = window.get("t0"), window.get("t1")
        if t0 is None or t1 is None:
            raise RuntimeError(
                f"flight ended before the window: {summary.outcome} ({summary.reason})"
            )
        rows = read_record(rec_path)

    def cell(r: dict[str, str], name: str) -> float | None:
        return float(r[name]) if r[name] != "" else None

    for r in rows:
        t = float(r["t_s"])
        if not (t0 <= t < t1 and r["phase"] == "follow"):
            continue
        for out, name in (
            (intervals, "tick_interval_s"),
            (loop_lat, "loop_latency_s"),
            (telem_lat, "telemetry_latency_s"),
        ):
            v = cell(r, name)
            if v is not None:
                out.append(v)
    base = await _baseline(rate_hz, duration_s)
    p99 = _ms(intervals, 99)
    base_p99 = _ms(base, 99)
    return {
        "rate_hz_requested": rate_hz,
        "window_s": t1 - t0,
        "setpoints": len(intervals) + 1,
        "achieved_rate_hz": len(intervals) / sum(intervals) if intervals else None,
        "interval_p50_ms": _ms(intervals, 50),
        "interval_p99_ms": p99,
        "interval_max_ms": max(intervals) * 1e3 if intervals else None,
        "loop_latency_p50_ms": _ms(loop_lat, 50),
        "loop_latency_p99_ms": _ms(loop_lat, 99),
        "telemetry_to_setpoint_p50_ms": _ms(telem_lat, 50),
        "telemetry_to_setpoint_p99_ms": _ms(telem_lat, 99),
        "baseline_sleep_interval_p50_ms": _ms(base, 50),
        "baseline_sleep_interval_p99_ms": base_p99,
        "interval_p99_vs_baseline": (p99 / base_p99) if p99 and base_p99 else None,
        "outcome": summary.outcome,
    }


def run(duration_s: float = 20.0, rate_hz: float = 50.0, settle_s: float = 3.0) -> dict:
    """Fly and measure (see the module docstring); returns the figures."""
    return asyncio.run(_measure(rate_hz, duration_s, settle_s))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m bench.offboard_bench",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--duration", type=float, default=20.0, metavar="S")
    p.add_argument("--rate", type=float, default=50.0, metavar="HZ")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    args = p.parse_args(argv)
    figures = run(duration_s=args.duration, rate_hz=args.rate)
    if args.json:
        sys.stdout.write(json.dumps(figures) + "\n")
    else:
        for k, v in figures.items():
            sys.stdout.write(f"{k:34s} {v:.4g}\n" if isinstance(v, float) else f"{k:34s} {v}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

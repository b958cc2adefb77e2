"""What the mission-flight tests share: the example missions, the on_tick script that runs
actions at simulated times after path following began, and the runner settings for a MAVLink
simulator running faster than real time.

Used by tests/test_fly_inprocess.py (SimVehicle), tests/test_fly_mavlink.py and
tests/test_signing_flight.py (MAVSDK against ``python -m sim_bridge``). Times are simulated
seconds; positions local NED [m].
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from pathlib import Path

from gcs.mission.model import Mission
from gcs.offboard.runner import RunnerConfig, RunnerPhase, RunnerStatus
from gcs.offboard.runner_config import timing_at_sim_speed

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "line-hover-circle-hover-line.json"


# A line and a 3 m circle that leave a 5 m geofence: refused before take-off (segment 1).
LEAVES_FENCE = {
    "name": "leaves the fence",
    "segments": [
        {"type": "line", "start": [0, 0, -1.5], "end": [3, 0, -1.5]},
        {
            "type": "circle",
            "center": [3, 3, -1.5],
            "radius": 3.0,
            "turns": 1.0,
            "start_bearing_deg": 180,
        },
    ],
    "geofence": {"max_horizontal_m": 5.0, "max_altitude_m": 5.0},
}


def example_at(speed: float) -> Mission:
    """The line-hover-circle-hover-line example with every travelling segment at `speed` [m/s]."""
    raw = json.loads(EXAMPLE.read_text())
    raw["defaults"]["speed"] = speed
    for seg in raw["segments"]:
        if seg["type"] != "hover" and "speed" in seg:
            seg["speed"] = speed
    return Mission.model_validate(raw)


def short_line() -> Mission:
    """An 8 m line north at 1.5 m altitude, 0.5 m/s."""
    return Mission.model_validate(
        {
            "name": "short line",
            "defaults": {"speed": 0.5},
            "segments": [{"type": "line", "start": [0, 0, -1.5], "end": [8, 0, -1.5]}],
            "geofence": {"max_horizontal_m": 20, "max_altitude_m": 5},
        }
    )


class Script:
    """on_tick callback running actions at simulated times after path following began.

    actions: (t_s after the first FOLLOW tick, action(status)); every status seen is kept in
    `log`."""

    def __init__(self, actions: Iterable[tuple[float, Callable[[RunnerStatus], object]]]):
        self.actions = sorted(actions, key=lambda a: a[0])
        self.t_follow: float | None = None
        self.log: list[RunnerStatus] = []

    def __call__(self, st: RunnerStatus) -> None:
        self.log.append(st)
        if st.phase == RunnerPhase.FOLLOW and self.t_follow is None:
            self.t_follow = st.t_s
        if self.t_follow is None:
            return
        while self.actions and st.t_s - self.t_follow >= self.actions[0][0]:
            self.actions.pop(0)[1](st)


def speed_scaled_config(
    tmp_path: Path, speed: float, relaxed: bool = True, **kw
) -> RunnerConfig:
    """Runner settings for a MAVLink simulator at `speed` x real time (the simulator's own
    speed: 2 in the MAVLink mission tests, where the 50 Hz loop needs 100 Hz of wall clock).

    The simulator's link timers run on wall clock, so the offboard pre-stream, its timeout
    and the heartbeat link-loss limit are scaled (``timing_at_sim_speed``). With `relaxed`,
    the stall-sensitive thresholds (watchdog margin, stale telemetry) get 1 s / 1 s / 2 s of
    *wall-clock* time: this shared 2-core machine stalls processes for 0.5 s under load, and
    only the watchdog test (real time, defaults) is about those thresholds.
    """
    return RunnerConfig(
        **{**timing_at_sim_speed(speed, stall_s=1.0 if relaxed else None), **kw},
        record_path=tmp_path / "rec.csv",
        connect_timeout_s=10.0,
    )

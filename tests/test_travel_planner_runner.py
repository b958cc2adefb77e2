"""The coefficient planner as a live control of the mission runner (SimVehicle, lockstep:
simulated time): the runner status carries ``travel_planner`` with the operator's message,
the vehicle stops short of a box on the path and waits, and the operator lands it."""

from __future__ import annotations

import math

from gcs.mission.model import Mission
from gcs.offboard.guidance.travel_planner import PlannerConfig
from gcs.offboard.runner import MissionRunner, RunnerConfig, RunnerPhase, RunnerStatus
from gcs.offboard.sim_vehicle import SimVehicle
from sim_bridge.world import load_world

WORLD = {
    "obstacles": [{"type": "box", "name": "box", "min_ned_m": [6.0, -0.5, -2.0],
                   "max_ned_m": [7.0, 0.5, 0.0]}],
    "sensors": {"rangefinder": {"noise_m": 0.0}, "scanner": {"noise_m": 0.0}},
}
MISSION = Mission.model_validate({
    "name": "line through a box", "defaults": {"speed": 0.8},
    "segments": [{"type": "line", "start": [0, 0, -1.5], "end": [12, 0, -1.5]}],
    "geofence": {"max_horizontal_m": 20, "max_altitude_m": 5}})


async def test_runner_status_shows_the_planner_and_the_operator_lands(tmp_path):
    vehicle = SimVehicle("typhoon_h480", world=load_world(WORLD), seed=1)
    log: list[RunnerStatus] = []
    landed = []

    def on_tick(st: RunnerStatus) -> None:
        log.append(st)
        tp = st.travel_planner
        if tp and tp["state"] == "waiting" and tp["waiting_s"] >= 4.0 and not landed:
            landed.append(st.t_s)
            runner.controls.planner_override("land")

    runner = MissionRunner(vehicle, MISSION, RunnerConfig(record_path=tmp_path / "r.csv"),
                           on_tick=on_tick)
    runner.controls.enable_travel_planner(PlannerConfig(response_s=1.0 / 3.0),
                                          vehicle.range_scans)
    try:
        summary = await runner.run()
    finally:
        await vehicle.close()
    follow = [s for s in log if s.phase == RunnerPhase.FOLLOW and s.travel_planner]
    assert follow, "the status carries the planner while following"
    states = {s.travel_planner["state"] for s in follow}
    assert {"clear", "slowing", "blocked", "waiting"} <= states
    waiting = [s.travel_planner for s in follow if s.travel_planner["state"] == "waiting"]
    msg = waiting[-1]["message"]
    assert msg.startswith("blocked: obstacle ") and " ahead, waiting 4 s" in msg, msg
    assert set(waiting[-1]) == {"state", "clearance_m", "waiting_s", "message"}
    assert landed and summary.outcome.value == "aborted", summary.reason
    assert vehicle.core is not None and vehicle.core.collisions == 0
    # it stopped keep_m (0.5 m) short of where its corridor (0.55 m) meets the box face
    north = vehicle.core.truth.pos_ned_m[0]
    assert 6.0 - north > 0.5 + 0.55 - 0.2
    assert not math.isnan(north)

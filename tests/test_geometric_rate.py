"""The attitude-rate controller for the mission runner (companion-computer path): its
setpoints, its use of the feed-forward and guards, and the thesis circle flown by the real
runner: in-process (SimVehicle) and over MAVLink (MAVSDK against python -m sim_bridge)."""

from __future__ import annotations

import json
import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from airframe.spec import GRAVITY_M_S2, load_vehicle_spec
from contract.setpoints import RateSetpoint
from contract.telemetry import VehicleSnapshot
from gcs.mission.geometry import compile_path
from gcs.mission.io import load_mission
from gcs.mission.model import Mission
from gcs.mission.sequencer import Sequencer
from gcs.offboard.controllers.attitude_rate import (
    AttitudeRateTelemetryError,
    GeometricRateController,
    attitude_rate_factory,
)
from gcs.offboard.guidance.guards import SafetyLimits
from gcs.offboard.runner import MissionRunner, RunnerConfig
from gcs.offboard.runner_config import timing_at_sim_speed
from gcs.offboard.sim_vehicle import SimVehicle

ROOT = Path(__file__).resolve().parents[1]
CIRCLE = load_mission(ROOT / "examples" / "thesis-circle.json")
SPEC = load_vehicle_spec("typhoon_h480")


def snapshot(pos=(0.0, 0.0, -1.2), vel=(0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0),
             omega=(0.0, 0.0, 0.0), t=0.0) -> VehicleSnapshot:  # fmt: skip
    return VehicleSnapshot(t_s=t, pos_ned_m=pos, vel_ned_m_s=vel, q_wxyz=q, omega_frd_rad_s=omega)


def controller(**kw) -> tuple[GeometricRateController, Sequencer]:
    path = compile_path(CIRCLE)
    return GeometricRateController(path, SPEC, **kw), Sequencer(path)


def test_hover_on_the_path_gives_hover_thrust_and_zero_rates() -> None:
    ctrl, seq = controller(drag_feed_forward=False)
    snap = snapshot()
    g = seq.step(np.array(snap.pos_ned_m), 0.0)  # at the start, eta_trav still ramping from 0
    ctrl.start(0.0, snap)
    sp = ctrl.control(0.0, snap, g, np.zeros(3), 0.0)
    assert isinstance(sp, RateSetpoint)
    assert sp.thrust_norm == pytest.approx(SPEC.hover_thrust_norm)
    assert np.allclose(sp.rates_frd_rad_s, 0.0, atol=1e-12)
    assert ctrl.last_output.thrust_n == pytest.approx(SPEC.mass_kg * GRAVITY_M_S2)


def test_on_the_circle_the_field_rate_is_fed_forward() -> None:
    """Flying the circle at 1 m/s on the path, level: the field's rate (centripetal,
    |V|^2 / r = 0.5 m/s^2 towards the centre) is fed forward, and only while the command is
    the field's own velocity."""
    ctrl, seq = controller(drag_feed_forward=False)
    seq.set_speed(1.0, 0.0, t_s=0.0)
    pos = np.array([0.0, 0.0, -1.2])
    g = seq.step(pos, 0.0)
    g = seq.step(pos, 5.0)  # past the start ramp
    v = np.asarray(g.vel_ned_m_s)
    assert np.linalg.norm(v) == pytest.approx(1.0)
    snap = snapshot(pos=tuple(pos), vel=tuple(v))
    ctrl.control(5.0, snap, g, v, 0.0)
    acc = ctrl.last_output.force_des_ned_n / SPEC.mass_kg + GRAVITY_M_S2 * np.array([0, 0, 1])
    to_centre = np.array([2.0, 0.0, 0.0])  # centre (2, 0) from the start point (0, 0)
    assert acc @ to_centre / 2.0 == pytest.approx(0.5, rel=0.02)
    # A command other than the field's velocity (e.g. the finish hover) gets no field rate.
    ctrl.control(5.01, snap, g, v + 0.1, 0.0)
    acc2 = ctrl.last_output.force_des_ned_n / SPEC.mass_kg + GRAVITY_M_S2 * np.array([0, 0, 1])
    k_v = ctrl.ctrl.gains.k_v
    assert acc2 @ to_centre / 2.0 == pytest.approx(k_v * 0.1 / SPEC.mass_kg, rel=0.1)


def test_velocity_guards_apply_before_the_controller() -> None:
    limits = replace(SafetyLimits(), max_speed_m_s=0.5)
    ctrl, seq = controller(limits=limits, drag_feed_forward=False)
    snap = snapshot()
    g = seq.step(np.array(snap.pos_ned_m), 0.0)
    ctrl.control(0.0, snap, g, np.array([3.0, 0.0, 0.0]), 0.0)
    assert np.allclose(ctrl.last_output.e_v, [-0.5, 0.0, 0.0])


def test_missing_attitude_telemetry_is_a_clear_error() -> None:
    ctrl, seq = controller()
    snap = VehicleSnapshot(t_s=0.0, pos_ned_m=(0.0, 0.0, -1.2), vel_ned_m_s=(0.0, 0.0, 0.0))
    g = seq.step(np.array(snap.pos_ned_m), 0.0)
    with pytest.raises(AttitudeRateTelemetryError, match="needs q_wxyz, omega_frd_rad_s"):
        ctrl.control(0.0, snap, g, np.zeros(3), 0.0)


def circle_at(speed: float) -> Mission:
    raw = json.loads((ROOT / "examples" / "thesis-circle.json").read_text())
    raw["defaults"]["speed"] = speed
    return Mission.model_validate(raw)


@pytest.mark.slow
async def test_runner_flies_the_thesis_circle_attitude_rate_in_process() -> None:
    """The real runner at 100 Hz with the in-process vehicle (same Autopilot as behind the
    MAVLink bridge, telemetry at 100 Hz): body rates + thrust into the PX4-like rate loop.
    Measured 0.07 cm RMS at 0.5 m/s (the velocity controller: 4.4 cm)."""
    vehicle = SimVehicle("typhoon_h480", telemetry_rate_hz=100.0, seed=1)
    runner = MissionRunner(
        vehicle,
        circle_at(0.5),
        RunnerConfig(rate_hz=100.0, controller=attitude_rate_factory(SPEC)),
    )
    try:
        summary = await runner.run()
    finally:
        await vehicle.close()
    assert summary.outcome == "completed", summary.reason
    assert summary.truth_cross_track_rms_m < 0.15
    assert summary.landed and summary.disarmed
    assert summary.achieved_rate_hz == pytest.approx(100.0, rel=0.02)


@pytest.mark.slow
@pytest.mark.mavlink
async def test_thesis_circle_attitude_rate_over_mavsdk(tmp_path) -> None:
    """SET_ATTITUDE_TARGET body rates + thrust through MAVSDK at 100 Hz to the MAVLink
    simulator at 2x real time. Measured 0.3 cm RMS, 1.6 cm max at 0.5 m/s."""
    os.environ.setdefault("MAVLINK20", "1")
    from gcs.offboard.mavsdk_vehicle import MavsdkVehicle, RealClock
    from gcs.sim_launcher import SimProcess

    speed = 2.0
    sim = SimProcess(speed=speed, extra_args=("--vehicle", "typhoon_h480"))
    sim.start()
    vehicle = MavsdkVehicle(sim.url, clock=RealClock(speed=speed), telemetry_rate_hz=100.0)
    # Stall-sensitive thresholds in wall-clock terms (shared 2-core machine), as the other
    # MAVLink flight tests do; the link timers of the simulator run on wall clock.
    config = RunnerConfig(
        rate_hz=100.0,
        controller=attitude_rate_factory(SPEC),
        **timing_at_sim_speed(speed, stall_s=1.0),
        connect_timeout_s=10.0,
        record_path=tmp_path / "rec.csv",
    )
    runner = MissionRunner(vehicle, circle_at(0.5), config)
    try:
        summary = await runner.run()
    finally:
        await vehicle.close()
        sim.stop()
    assert summary.outcome == "completed", (summary.reason, sim.log_text()[-2000:])
    assert summary.truth_cross_track_rms_m is not None
    assert summary.truth_cross_track_rms_m < 0.15
    assert summary.landed and summary.disarmed
    circle_s = 2 * 2 * math.pi * 2.0 / 0.5
    follow = [s for s in summary.segments if s.kind == "circle"]
    assert follow and follow[0].duration_s == pytest.approx(circle_s, rel=0.1)

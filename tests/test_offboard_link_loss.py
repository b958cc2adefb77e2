"""Link loss end to end in-process: the runner over SimVehicle with a whole-link outage.

SimVehicle's ``link_outages`` cut both directions (no telemetry or heartbeat down, no setpoint
or GCS heartbeat up), so the simulated PX4 runs its own failsafes from custom_hexa.params
(COM_OF_LOSS_T 0.5 s -> COM_OBL_RC_ACT 5 = Hold; COM_DL_LOSS_T 10 s -> NAV_DLL_ACT). Times
are simulated seconds; the real-radio version is tests/test_radio_link_loss.py.
"""

from __future__ import annotations

import asyncio

import numpy as np
import pytest

from airframe.params import load_vehicle_params
from contract.telemetry import VehicleSnapshot
from gcs.mission.model import Mission
from gcs.offboard.guidance.guards import SafetyLimits
from gcs.offboard.guidance.guidance_loop import (
    GuidanceConfig,
    GuidanceLoop,
    Phase,
    VelocityController,
)
from gcs.offboard.runner import LinkLostError, MissionRunner, RunnerConfig, RunnerPhase
from gcs.offboard.sim_vehicle import SimVehicle
from gcs.offboard.vehicle import VehicleError

OUTAGE_S = 5.0


def line_mission() -> Mission:
    return Mission.model_validate(
        {
            "name": "line for link loss",
            "defaults": {"speed": 0.5},
            "segments": [{"type": "line", "start": [0, 0, -2], "end": [6, 0, -2]}],
            "geofence": {"max_horizontal_m": 20, "max_altitude_m": 5},
        }
    )


class Outage:
    """on_tick: cuts the link `after_s` into path following, logs every status, and runs
    `on_restored(runner)` once the runner offers to resume."""

    def __init__(self, after_s: float, duration_s: float, on_restored=None, on_lost=None):
        self.after_s, self.duration_s = after_s, duration_s
        self.on_restored, self.on_lost = on_restored, on_lost
        self.t_follow: float | None = None
        self.t_down: float | None = None
        self.pos_down: np.ndarray | None = None
        self.statuses = []
        self.runner: MissionRunner | None = None
        self.vehicle: SimVehicle | None = None

    def __call__(self, st) -> None:
        self.statuses.append(st)
        if st.phase == RunnerPhase.FOLLOW and self.t_follow is None:
            self.t_follow = st.t_s
        if (
            self.t_follow is not None
            and self.t_down is None
            and st.t_s - self.t_follow > self.after_s
        ):
            self.t_down = st.t_s
            self.pos_down = self.vehicle.core.truth.pos_ned_m.copy()
            self.vehicle.link_outages.append((st.t_s, st.t_s + self.duration_s))
        if st.link == "lost" and self.on_lost is not None:
            self.on_lost(self.runner, self.vehicle)
            self.on_lost = None
        if st.phase == RunnerPhase.LINK_RESTORED and self.on_restored is not None:
            self.on_restored(self.runner)
            self.on_restored = None

    def first(self, pred):
        return next((s for s in self.statuses if pred(s)), None)


async def fly(script: Outage, params=None, **cfg):
    vehicle = SimVehicle(seed=2, params=params)
    runner = MissionRunner(vehicle, line_mission(), RunnerConfig(**cfg), on_tick=script)
    script.runner, script.vehicle = runner, vehicle
    try:
        summary = await runner.run()
    finally:
        await vehicle.close()
    return summary, vehicle


async def test_outage_mid_mission_failsafe_holds_link_lost_reported_then_resume_completes():
    script = Outage(3.0, OUTAGE_S, on_restored=lambda r: r.resume_after_link_loss())
    summary, vehicle = await fly(script)
    assert summary.outcome == "completed", summary.reason
    assert summary.landed and summary.disarmed
    # the vehicle's own failsafe engaged as configured: offboard loss after COM_OF_LOSS_T
    # (0.5 s) -> COM_OBL_RC_ACT 5 = Hold; the 5 s outage is shorter than COM_DL_LOSS_T (10 s)
    texts = [(m.t_s, m.text) for m in summary_texts(vehicle)]
    fs = [t for t, text in texts if "offboard setpoints lost for 0.5 s, action hold" in text]
    assert fs, texts
    assert not any("Data link lost" in text for _, text in texts)
    # status: link-lost (guidance suspended) as soon as the position stopped, "lost" by the
    # heartbeat rule after 3.5 s without one, within 4 s of the outage
    suspended = script.first(lambda s: s.phase == RunnerPhase.LINK_LOST)
    lost = script.first(lambda s: s.link == "lost")
    restored = script.first(lambda s: s.phase == RunnerPhase.LINK_RESTORED)
    assert suspended is not None and lost is not None and restored is not None
    assert suspended.message.startswith("link-lost: no position estimate")
    assert 2.5 < lost.t_s - script.t_down <= 4.0
    assert "no HEARTBEAT from the autopilot" in lost.message
    # restored after the outage, resumable, with the vehicle in the failsafe's Hold
    assert restored.message.startswith("link-restored: resumable (vehicle HOLD, armed, in air")
    assert restored.resumable and "segment 0 (line)" in restored.message
    assert OUTAGE_S <= restored.t_s - script.t_down <= OUTAGE_S + 1.5
    # it held where the link went (0.5 m/s brakes within ~0.3 m), not flying on 2.5 m
    assert abs(restored.pos_ned_m[0] - script.pos_down[0]) < 0.5
    # nothing was sent into the dead link but the setpoints MAVSDK would re-send: no command
    assert vehicle.commands_timed_out == 0
    resumed = [d for _, k, d in summary.events if k == "link" and d.startswith("resumed")]
    assert len(resumed) == 1
    # the path was flown to its end after the resume, on the same mission progress
    assert summary.segments[-1].index == 0 and summary.truth_cross_track_rms_m < 0.1


def summary_texts(vehicle: SimVehicle):
    return vehicle.snapshot().status_texts


async def test_outage_then_land_lands_and_disarms_and_commands_meanwhile_are_refused():
    refused = {}

    def while_lost(runner, vehicle):
        for name, call in (("runner land", runner.land), ("runner resume", runner.resume)):
            try:
                call()
            except LinkLostError as e:
                refused[name] = str(e)
        refused["vehicle land"] = asyncio.ensure_future(vehicle.land())

    script = Outage(3.0, OUTAGE_S, on_restored=lambda r: r.land(), on_lost=while_lost)
    summary, vehicle = await fly(script)
    assert summary.outcome == "aborted" and "land after the link loss" in summary.reason
    assert summary.landed and summary.disarmed and not vehicle.autopilot.armed
    assert "not queued" in refused["runner land"] and "not queued" in refused["runner resume"]
    task = refused["vehicle land"]
    assert task.done() and isinstance(task.exception(), VehicleError)
    assert "link lost: no HEARTBEAT" in str(task.exception()) and "not sent" in str(
        task.exception()
    )
    # the refused land never went out: the vehicle was still holding when the link returned
    restored = script.first(lambda s: s.phase == RunnerPhase.LINK_RESTORED)
    assert "vehicle HOLD" in restored.message
    assert vehicle.commands_timed_out == 0


async def test_a_long_outage_lets_nav_dll_act_land_the_vehicle_and_the_flight_ends_failsafe():
    params = load_vehicle_params("custom_hexa")
    params.set("NAV_DLL_ACT", 3)  # Land after COM_DL_LOSS_T (10 s)
    script = Outage(2.0, 40.0)
    summary, vehicle = await fly(script, params=params, link_wait_s=120.0)
    assert summary.outcome == "failsafe", summary.reason
    assert "on reconnection the vehicle" in summary.reason and "disarmed" in summary.reason
    texts = [m.text for m in vehicle.snapshot().status_texts]
    assert any("GCS data link lost, action land" in t for t in texts), texts
    assert not vehicle.autopilot.armed


async def test_heartbeats_back_without_positions_is_a_lost_estimate_not_a_link():
    script = Outage(2.0, OUTAGE_S)

    def no_positions_after(st):
        script(st)
        if script.t_down is not None and not script.vehicle.telemetry_outages:
            script.vehicle.telemetry_outages.append((script.t_down, script.t_down + 30.0))

    vehicle = SimVehicle(seed=2)
    runner = MissionRunner(vehicle, line_mission(), RunnerConfig(), on_tick=no_positions_after)
    script.runner, script.vehicle = runner, vehicle
    try:
        summary = await runner.run()
    finally:
        await vehicle.close()
    assert summary.outcome == "failsafe"
    assert "heartbeats arrive but positions do not" in summary.reason
    assert script.first(lambda s: s.phase == RunnerPhase.LINK_RESTORED) is None
    assert vehicle.autopilot.mode.name == "HOLD"


async def test_no_decision_within_link_wait_s_ends_link_lost_with_the_vehicle_in_its_failsafe():
    script = Outage(2.0, OUTAGE_S)
    summary, vehicle = await fly(script, link_wait_s=12.0)
    assert summary.outcome == "link-lost"
    assert "no decision within 12 s" in summary.reason and "HOLD" in summary.reason
    assert vehicle.autopilot.mode.name == "HOLD" and vehicle.autopilot.armed


async def test_after_link_restored_resume_needs_no_operator():
    script = Outage(2.0, OUTAGE_S)
    summary, _ = await fly(script, after_link_restored="resume")
    assert summary.outcome == "completed", summary.reason
    assert script.first(lambda s: s.phase == RunnerPhase.LINK_RESTORED) is not None


def test_resume_after_link_loss_is_refused_without_a_link_loss():
    runner = MissionRunner(SimVehicle(), line_mission())
    with pytest.raises(LinkLostError, match="nothing to resume"):
        runner.resume_after_link_loss()
    with pytest.raises(ValueError, match="after_link_restored"):
        RunnerConfig(after_link_restored="pray")


class _Seq:
    """Records the times the loop steps the sequencer with."""

    def __init__(self):
        self.times = []

    def step(self, pos, t_s):
        self.times.append(t_s)
        z = np.zeros(3)
        return type(
            "G",
            (),
            dict(
                vel_ned_m_s=np.array([0.5, 0, 0]),
                x_star=pos,
                d_vec=z,
                tangent=np.array([1, 0, 0]),
                distance_m=0.0,
                segment_index=0,
                segment_kind="line",
                segment_progress=0.5,
                mission_progress=0.5,
                eta_trav=0.5,
                eta_conv=0.2,
                complete=False,
            ),
        )()

    def request_reacquire(self, reason):
        raise AssertionError("resume keeps the sequencer's segment")


def test_a_suspended_loop_resumes_on_mission_time_without_the_gap():
    seq = _Seq()
    loop = GuidanceLoop(seq, VelocityController(), SafetyLimits(), GuidanceConfig())
    snap = lambda t: VehicleSnapshot(  # noqa: E731
        t_s=t,
        pos_ned_m=(1, 0, -2),
        vel_ned_m_s=(0.5, 0, 0),
        pos_t_s=t,
        position_samples=int(t * 10),
        armed=True,
        mode_t_s=t - 0.5,
        heartbeat_t_s=t - 0.5,
    )
    loop.start(0.0, snap(0.0))
    loop.tick(0.1, snap(0.1))
    d = loop.suspend(0.2, "no HEARTBEAT")
    assert d.stale == "link" and loop.resumable and loop.state.ended_from == Phase.FOLLOW
    loop.resume_after_suspend(10.2, snap(10.2))
    assert not loop.resumable and loop.state.phase == Phase.FOLLOW
    loop.tick(10.3, snap(10.3))
    assert seq.times == pytest.approx([0.1, 0.3])  # the 10 s gap is not mission time
    with pytest.raises(RuntimeError, match="not suspended"):
        loop.resume_after_suspend(11.0, snap(11.0))


def test_timing_at_sim_speed_scales_every_wall_clock_limit():
    """At 3x real time the 1 Hz wall-clock heartbeat is one per 3 s of the vehicle clock:
    the link-loss limit (3.5 s at 1x) becomes 10.5 s, as the offboard pre-stream and the stall
    limits do; unscaled, one late heartbeat declared the link lost mid-flight (test_fly_mavlink
    failed 3 of 7 runs at load 2-5 so)."""
    from gcs.offboard.runner_config import timing_at_sim_speed

    cfg = RunnerConfig(**timing_at_sim_speed(3.0, stall_s=1.0))
    assert cfg.link_lost_after_s == pytest.approx(10.5)
    assert cfg.offboard_stream_s == pytest.approx(4.5)
    assert cfg.offboard_timeout_s == pytest.approx(18.0)
    assert cfg.watchdog_margin_s == pytest.approx(3.0)
    assert (cfg.guidance.stale_after_s, cfg.guidance.hold_after_s) == pytest.approx((3.0, 6.0))
    at_1x = RunnerConfig(**timing_at_sim_speed(1.0, stall_s=None))
    assert at_1x.link_lost_after_s == RunnerConfig().link_lost_after_s
    assert at_1x.watchdog_margin_s == RunnerConfig().watchdog_margin_s
    with pytest.raises(ValueError, match="speed"):
        timing_at_sim_speed(0.0)

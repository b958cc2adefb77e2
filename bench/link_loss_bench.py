"""Link-loss figures over the emulated 57600 radio: a 5 s outage in the middle of a mission.

`outage_flight(decision)` flies a 5 m line at 0.5 m/s with the mission runner on MavsdkVehicle
(10 Hz loop, the link budget plus 5 Hz ground truth) to `python -m sim_bridge --serial` over
the pty radio (5 % loss, 100 ms latency), takes the link down for `outage_s` seconds 3 s into
path following, and once the runner offers to resume either resumes ("resume") or lands
("land"). While the link is down it tries a runner land and a vehicle land (both must be
refused at once). It reports when the snapshot (autopilot heartbeats) and the runner declared
the link lost, how many RADIO_STATUS frames the ground radio injected meanwhile, what the
simulator received while the link was lost (flight commands, setpoints: decoded from the radio's
vehicle side), the mode and drift of the vehicle across the outage (ground truth), how long
the re-synchronisation and the re-entry into offboard took, and the outcome.

    python -m bench.link_loss_bench [--json] [--outage S] [--loss P] [--decision resume|land]

About 40 s of real time per flight; `run()` flies both decisions.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from airframe.params import load_param_file
from bench.radio_kit import SerialSimulator
from gcs.mission.model import Mission
from gcs.offboard.link_budget import DEFAULT_DOWNLINK, SIM_TRUTH_REQUEST, link_budget
from gcs.offboard.link_budget_mavsdk import apply_stream_plan
from gcs.offboard.mavsdk_vehicle import MavsdkVehicle
from gcs.offboard.runner import LinkLostError, MissionRunner, RunnerConfig, RunnerPhase
from gcs.offboard.vehicle import VehicleError
from sim_bridge.radio_link import RadioLinkConfig
from sim_bridge.radio_process import RadioEmulatorProcess

PARAMS = Path(__file__).resolve().parents[1] / "firmware_params" / "custom_hexa.params"
FAILSAFE_PARAMS = ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "COM_DL_LOSS_T", "NAV_DLL_ACT")
FLIGHT_COMMANDS = {176: "DO_SET_MODE", 21: "NAV_LAND", 20: "NAV_RETURN_TO_LAUNCH",
                   22: "NAV_TAKEOFF", 400: "COMPONENT_ARM_DISARM"}  # fmt: skip


class VehicleSideTap:
    """Decodes commands and setpoints the simulator receives (radio side a), stamped with
    time.monotonic(); built in the emulator's process (RadioEmulatorProcess(..., tap=
    VehicleSideTap)), runs on its link thread, read through `emu.tap`."""

    def __init__(self) -> None:
        self._parser = mavlink2.MAVLink(None)
        self._parser.robust_parsing = True
        self._lock = threading.Lock()
        self.messages: list[tuple[float, str, int | None]] = []

    def __call__(self, side: str, data: bytes) -> None:
        if side != "a":
            return
        now = time.monotonic()
        for m in self._parser.parse_buffer(data) or []:
            kind = m.get_type()
            if kind in ("COMMAND_LONG", "COMMAND_INT", "SET_POSITION_TARGET_LOCAL_NED"):
                with self._lock:
                    self.messages.append((now, kind, getattr(m, "command", None)))

    def between(self, t0: float, t1: float) -> list[tuple[float, str, int | None]]:
        """Messages received in [t0, t1) [monotonic s]."""
        with self._lock:
            return [m for m in self.messages if t0 <= m[0] < t1]


def line_mission(length_m: float = 5.0, speed_m_s: float = 0.5) -> Mission:
    """A straight line north at 2 m altitude."""
    return Mission.model_validate(
        {
            "name": "line over the radio",
            "defaults": {"speed": speed_m_s},
            "segments": [{"type": "line", "start": [0, 0, -2], "end": [length_m, 0, -2]}],
            "geofence": {"max_horizontal_m": 20, "max_altitude_m": 5},
        }
    )


class _Watch:
    """on_tick plus a 20 Hz poller: cuts the link 3 s into path following and notes what
    happens until the operator's decision."""

    def __init__(
        self, emu: RadioEmulatorProcess, vehicle: MavsdkVehicle, decision: str, outage_s: float
    ):
        self.emu, self.vehicle, self.decision, self.outage_s = emu, vehicle, decision, outage_s
        self.runner: MissionRunner | None = None
        self.t: dict[str, float] = {}
        self.truth: dict[str, Any] = {}
        self.radio_status: dict[str, int] = {}
        self.restored_message = ""
        self.restored_mode = ""
        self.while_lost: dict[str, Any] = {}
        self.heartbeat_age: dict[str, float | None] = {}
        # the age each watcher saw at its check before the one that declared the link lost
        self.heartbeat_age_before: dict[str, float | None] = {}
        self._last_age: dict[str, float | None] = {}

    def _mark(self, name: str) -> None:
        self.t.setdefault(name, time.monotonic())

    def on_tick(self, st) -> None:
        if st.phase == RunnerPhase.FOLLOW:
            self._mark("follow")
            if "decided" in self.t:
                self._mark("following_again")
        if "down" not in self.t and time.monotonic() - self.t.get("follow", math.inf) > 3.0:
            self.truth["down"] = self.vehicle.snapshot().truth_pos_ned_m
            self.radio_status["down"] = self.emu.counters()["radio_status"]["b"]["frames"]
            self.emu.link_down(self.outage_s)
            self._mark("down")
        if st.phase == RunnerPhase.LINK_LOST:
            self._mark("suspended")
        if st.link == "lost" and "runner_lost" not in self.t:
            self._mark("runner_lost")
            self.heartbeat_age["runner"] = st.heartbeat_age_s
            self.heartbeat_age_before["runner"] = self._last_age.get("runner")
        elif "runner_lost" not in self.t:
            self._last_age["runner"] = st.heartbeat_age_s
        if st.phase == RunnerPhase.LINK_RESTORED and "restored" not in self.t:
            self._mark("restored")
            self.restored_message = st.message
            self.restored_mode = st.mode
            self.truth["restored"] = self.vehicle.snapshot().truth_pos_ned_m
            self._mark("decided")
            assert self.runner is not None
            if self.decision == "resume":
                self.runner.resume_after_link_loss()
            else:
                self.runner.land()

    async def poll(self) -> None:
        while True:
            snap = self.vehicle.snapshot()
            if "down" in self.t and "snapshot_lost" not in self.t and not snap.link_ok():
                self._mark("snapshot_lost")
                self.heartbeat_age["snapshot"] = snap.heartbeat_age_s()
                self.heartbeat_age_before["snapshot"] = self._last_age.get("snapshot")
                self.radio_status["lost"] = self.emu.counters()["radio_status"]["b"]["frames"]
                await self._try_commands()
            elif "snapshot_lost" not in self.t and snap.heartbeat_t_s is not None:
                self._last_age["snapshot"] = snap.heartbeat_age_s()
            await asyncio.sleep(0.05)

    async def _try_commands(self) -> None:
        assert self.runner is not None
        try:
            self.runner.land()
            self.while_lost["runner_land"] = "accepted"
        except LinkLostError as e:
            self.while_lost["runner_land"] = str(e)
        t0 = time.monotonic()
        try:
            await self.vehicle.land()
            self.while_lost["vehicle_land"] = "accepted"
        except VehicleError as e:
            self.while_lost["vehicle_land"] = str(e)
        self.while_lost["vehicle_land_s"] = time.monotonic() - t0


async def _fly(path_ground: str, decision: str, outage_s: float, emu, tap) -> dict[str, Any]:
    budget = link_budget(
        setpoint_rate_hz=10.0,
        resend_floor_hz=20.0,
        downlink_requests=(*DEFAULT_DOWNLINK, SIM_TRUTH_REQUEST),
    )
    vehicle = MavsdkVehicle(f"serial://{path_ground}:57600", telemetry_rate_hz=None)
    await vehicle.connect(timeout_s=30)
    watch = _Watch(emu, vehicle, decision, outage_s)
    poller = asyncio.create_task(watch.poll())
    try:
        await apply_stream_plan(vehicle.system, budget.downlink)
        # watchdog margin 1 s: this shared 2-core machine stalls processes for ~0.7 s under
        # load; the stale-position thresholds (0.5 s brake, 1 s suspend) stay the defaults
        config = RunnerConfig(
            rate_hz=10.0, connect_timeout_s=30.0, link_wait_s=60.0, watchdog_margin_s=1.0
        )
        runner = MissionRunner(vehicle, line_mission(), config, on_tick=watch.on_tick)
        watch.runner = runner
        summary = await runner.run()
    finally:
        poller.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await poller
        await vehicle.close()
    t = watch.t
    after = {k: round(v - t["down"], 3) for k, v in t.items() if "down" in t and k != "down"}
    sent = tap.between(t.get("down", math.inf), t.get("decided", math.inf))
    drift = None
    if watch.truth.get("down") and watch.truth.get("restored"):
        a, b = watch.truth["down"], watch.truth["restored"]
        drift = math.dist(a, b)
    return {
        "outcome": summary.outcome,
        "reason": summary.reason,
        "landed": summary.landed,
        "disarmed": summary.disarmed,
        "truth_cross_track_rms_m": summary.truth_cross_track_rms_m,
        "seconds_after_link_down": after,
        "heartbeat_age_when_declared_lost_s": watch.heartbeat_age,
        "heartbeat_age_at_the_check_before_s": watch.heartbeat_age_before,
        "radio_status_frames_until_declared_lost": (
            watch.radio_status["lost"] - watch.radio_status["down"]
            if "lost" in watch.radio_status
            else None
        ),
        "restored_message": watch.restored_message,
        "mode_on_reconnection": watch.restored_mode,
        "truth_drift_across_outage_m": drift,
        "flight_commands_received_while_lost": [
            FLIGHT_COMMANDS[c]
            for _, kind, c in sent
            if kind != "SET_POSITION_TARGET_LOCAL_NED" and c in FLIGHT_COMMANDS
        ],
        "setpoints_received_after_the_outage_before_the_decision": sum(
            1
            for tt, kind, _ in sent
            if kind == "SET_POSITION_TARGET_LOCAL_NED" and tt > t["down"] + outage_s
        ),
        "while_lost": watch.while_lost,
        "resumed_events": [d for _, k, d in summary.events if k == "link" and "resumed" in d],
    }


def outage_flight(
    decision: str = "resume",
    outage_s: float = 5.0,
    loss: float = 0.05,
    latency_ms: float = 100.0,
    seed: int = 11,
) -> dict[str, Any]:
    """One mission with a link outage, decided by `decision` ("resume" | "land") once the
    runner offers to resume; the figures described in the module docstring."""
    if decision not in ("resume", "land"):
        raise ValueError(f"decision must be 'resume' or 'land', got {decision!r}")
    params = load_param_file(PARAMS)
    config = RadioLinkConfig(loss=loss, latency_s=latency_ms / 1000.0, seed=seed)
    with tempfile.TemporaryDirectory() as tmp:
        link_a, link_b = str(Path(tmp) / "ttyVehicle"), str(Path(tmp) / "ttyGcs")
        with (
            RadioEmulatorProcess(config, link_a, link_b, tap=VehicleSideTap) as emu,
            SerialSimulator(link_a),
        ):
            figures = asyncio.run(_fly(link_b, decision, outage_s, emu, emu.tap))
            counters = emu.counters()
    return {
        "config": {
            "decision": decision,
            "outage_s": outage_s,
            "loss": loss,
            "latency_ms": latency_ms,
            "seed": seed,
        },
        "failsafe_params": {name: params.get(name) for name in FAILSAFE_PARAMS},
        **figures,
        "air_packets_lost_down": counters["a_to_b"]["air_packets_lost_down"],
        "max_loop_gap_s": counters["max_loop_gap_s"],
    }


def run(outage_s: float = 5.0, loss: float = 0.05) -> dict[str, Any]:
    """Both decisions after the same outage (about 80 s of real time)."""
    return {d: outage_flight(d, outage_s=outage_s, loss=loss) for d in ("resume", "land")}


def main(argv: list[str] | None = None) -> int:
    """CLI entry: a summary, or one JSON object with --json."""
    parser = argparse.ArgumentParser(prog="python -m bench.link_loss_bench", description=__doc__)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--outage", type=float, default=5.0, metavar="S", help="outage [s]")
    parser.add_argument("--loss", type=float, default=0.05, help="random air-packet loss")
    parser.add_argument("--decision", choices=("resume", "land"), default=None,
                        help="fly only this decision (default: both)")  # fmt: skip
    args = parser.parse_args(argv)
    from gcs.cli.output import Progress, emit_json

    decisions = (args.decision,) if args.decision else ("resume", "land")
    result: dict[str, Any] = {}
    progress = Progress(len(decisions), "link-loss flights")
    for k, d in enumerate(decisions):
        progress.update(k, d)
        result[d] = outage_flight(d, outage_s=args.outage, loss=args.loss)
    progress.update(len(decisions))
    progress.close()
    if args.json:
        emit_json(result)
        return 0
    for d, r in result.items():
        after = r["seconds_after_link_down"]
        print(
            f"{d}: {r['outcome']} ({r['reason']}); link lost by heartbeats after "
            f"{after.get('snapshot_lost')} s (runner {after.get('runner_lost')} s, streaming "
            f"stopped {after.get('suspended')} s), RADIO_STATUS meanwhile "
            f"{r['radio_status_frames_until_declared_lost']}; restored after "
            f"{after.get('restored')} s in {r['mode_on_reconnection']}, drift "
            f"{r['truth_drift_across_outage_m']:.2f} m; following again after "
            f"{after.get('following_again')} s; commands received while lost "
            f"{r['flight_commands_received_while_lost']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

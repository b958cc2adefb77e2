"""`gcs fly MISSION.json`: fly a mission through MAVSDK (or the in-process simulator).

    gcs fly examples/line-hover-circle-hover-line.json --sim
    gcs fly mission.json --connect udpin://0.0.0.0:14540 --record out.csv
    gcs fly mission.json --connect serial:///dev/ttyUSB0:57600 --rate 10
    gcs fly examples/thesis-circle.json --sim --controller attitude-rate   # thesis eq. 3.5

--controller attitude-rate flies the geometric velocity-tracking controller (thesis eq. 3.5)
on this computer and sends body rates + collective thrust (SET_ATTITUDE_TARGET) at 100 Hz;
PX4's rate loop closes the inner loop. That stream belongs on the companion computer's wired
link to the FCU: over a serial link at radio baud rates (<= 115200) it is refused.

Exit status (the `gcs` convention, gcs.cli.output): 0 completed; 1 the flight did not complete
(failed, refused by the vehicle or nothing answering, pilot took over, failsafe, aborted by
the operator: the summary's `outcome` says which); 2 bad input (a missing or invalid mission,
world or gains file, an unknown vehicle, a bad option), before anything is flown. Ctrl-C once:
abort to Hold; twice: stop the runner.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import logging
import math
import signal
import sys
import time
from pathlib import Path
from typing import Any

from gcs.cli.output import (
    EXIT_FAILED,
    EXIT_OK,
    Progress,
    emit_json,
    emit_problems,
    fail,
    format_length_m,
    input_file_problem,
    unknown_vehicle_problem,
)
from gcs.logs.tlog import TlogWriter
from gcs.offboard.guidance.guards import SafetyLimits
from gcs.offboard.guidance.guidance_loop import YawPolicy
from gcs.offboard.link_budget import (
    ATTITUDE_RATE_SETPOINT_MESSAGE,
    frame_bytes,
    plan_uplink,
)
from gcs.offboard.mavlink_relay import relayable
from gcs.offboard.runner import (
    MissionRunner,
    RunnerConfig,
    RunnerPhase,
    RunnerStatus,
    limits_from_mission,
)
from gcs.offboard.runner_config import timing_at_sim_speed
from gcs.offboard.signing_proxy import (
    SigningProxy,
    add_signing_argument,
    signing_link_problem,
    start_signing_link,
)
from gcs.offboard.vehicle import Vehicle
from gcs.sim_launcher import SimLaunchError, SimProcess

log = logging.getLogger(__name__)

# Runner outcome -> exit status: every outcome but "completed" is a flight that did not
# complete (1); bad input is refused before the runner starts (2).
EXIT_CODES = {
    "completed": EXIT_OK,
    "failed": EXIT_FAILED,
    "refused": EXIT_FAILED,
    "pilot-takeover": EXIT_FAILED,
    "failsafe": EXIT_FAILED,
    "aborted": EXIT_FAILED,
}
DEFAULT_URL = "udpin://0.0.0.0:14540"
DEFAULT_VEHICLE = "custom_hexa"
CONTROLLERS = ("velocity", "trajectory", "attitude-rate")
ATTITUDE_RATE_HZ = 100.0  # guidance and telemetry rate of --controller attitude-rate
# Telemetry radios (SiK) run their serial side at up to 115200 baud; a companion computer's
# wired link to the FCU (PX4 TELEM2, "Onboard" profile) runs 921600.
RADIO_MAX_BAUD = 115200
SERIAL_DEFAULT_BAUD = 57600  # a serial URL without a baud rate: assume the radio default
SERIAL_SCHEMES = ("serial", "serial_flowcontrol")


def serial_baud(url: str) -> int | None:
    """The baud rate of a MAVSDK serial URL (``serial:///dev/ttyUSB0:57600``;
    SERIAL_DEFAULT_BAUD when none is given); None for any other URL."""
    scheme, sep, rest = url.partition("://")
    if not sep or scheme.lower() not in SERIAL_SCHEMES:
        return None
    _, colon, baud = rest.rpartition(":")
    if colon and baud.isdigit():
        return int(baud)
    return SERIAL_DEFAULT_BAUD


def attitude_rate_link_problem(url: str, rate_hz: float) -> str | None:
    """Why ``url`` cannot carry the attitude-rate stream at ``rate_hz`` [Hz] (None: it can).

    A serial link at <= RADIO_MAX_BAUD is a telemetry radio: refused whatever the rate. On a
    faster serial link the SET_ATTITUDE_TARGET uplink must fit gcs.offboard.link_budget's
    plan (half the line's capacity, a 10 % reserve). Network URLs (UDP/TCP) are not checked.
    """
    baud = serial_baud(url)
    if baud is None:
        return None
    plan = plan_uplink(
        baud=baud, setpoint_rate_hz=rate_hz, setpoint_message=ATTITUDE_RATE_SETPOINT_MESSAGE
    )
    if baud > RADIO_MAX_BAUD and plan.fits:
        return None
    setpoint_bytes_s = rate_hz * frame_bytes(ATTITUDE_RATE_SETPOINT_MESSAGE)
    telemetry_bytes_s = rate_hz * (
        frame_bytes("LOCAL_POSITION_NED") + frame_bytes("ATTITUDE_QUATERNION")
    )
    return (
        f"attitude-rate over {url}: attitude-rate needs the companion's wired "
        f"link; {rate_hz:g} Hz of SET_ATTITUDE_TARGET does not fit a {baud} radio "
        f"({setpoint_bytes_s:.0f} B/s of setpoints, {plan.total_bytes_s:.0f} B/s uplink "
        f"against a {plan.budget_bytes_s:.0f} B/s budget at {baud} baud; the "
        f"{rate_hz:g} Hz position and attitude telemetry adds {telemetry_bytes_s:.0f} B/s "
        "downlink). Over a radio fly --controller velocity --rate 10, or run gcs fly on the "
        "companion computer"
    )


def register(sub: argparse._SubParsersAction) -> None:
    """Add `gcs fly` to the `gcs` parser."""
    p = sub.add_parser(
        "fly",
        help="fly a mission (velocity-field path following) through MAVSDK",
        description="Fly MISSION.json: preflight, arm, take off, fly to the path start, "
        "offboard path following, finish (land or hold per the mission).",
        epilog="exit status: 0 completed; 1 the flight did not complete (failed, refused by "
        "the vehicle, pilot took over, failsafe, aborted: the summary's outcome says which); "
        "2 bad input (missing or invalid files, unknown vehicle, bad options). Ctrl-C once "
        "aborts to Hold; twice stops the runner.",
    )
    p.add_argument("mission", type=Path, help="mission file (streamline.mission/1 JSON)")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--connect",
        metavar="URL",
        default=None,
        help=f"MAVSDK connection URL (default {DEFAULT_URL})",
    )
    where.add_argument(
        "--sim",
        action="store_true",
        help="start the MAVLink simulator (python -m sim_bridge) as a child "
        "process on free ports, fly it, stop it",
    )
    where.add_argument(
        "--in-process",
        action="store_true",
        help="fly the simulator in-process on a lockstep clock (no MAVLink; "
        "as fast as it computes)",
    )
    p.add_argument(
        "--rate",
        type=float,
        default=None,
        metavar="HZ",
        help="guidance loop rate (default 50, 100 with --controller attitude-rate; use 10 on "
        "a telemetry radio)",
    )
    p.add_argument(
        "--controller",
        choices=list(CONTROLLERS),
        default="velocity",
        help="velocity: the field's velocity setpoints (default); trajectory: the "
        "trajectory-tracking baseline; attitude-rate: thesis eq. 3.5 on this computer, body "
        "rates + thrust at 100 Hz (the companion computer's wired link only)",
    )
    p.add_argument(
        "--vehicle",
        default=DEFAULT_VEHICLE,
        metavar="NAME",
        help=f"vehicle (default {DEFAULT_VEHICLE}): the simulated airframe with --sim / "
        "--in-process; for attitude-rate the spec (mass, inertia, drag) of the controller "
        "and firmware_params/NAME.params for MPC_THR_HOVER (the thrust curve)",
    )
    p.add_argument(
        "--gains",
        type=Path,
        default=None,
        metavar="FILE",
        help="attitude-rate: gains JSON overriding the vehicle's thesis Table 4.1 preset",
    )
    p.add_argument(
        "--yaw",
        choices=[y.value for y in YawPolicy],
        default=YawPolicy.HOLD.value,
        help="hold the initial heading (default) or face along the path",
    )
    p.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="CSV",
        help="write the flight record (docs/flight-record.md) to this file",
    )
    p.add_argument(
        "--tlog", type=Path, default=None, metavar="FILE",
        help="write the flight's MAVLink traffic (pymavlink .tlog, docs/logs.md) here "
             "(default: beside --record, same name with .tlog; not with --in-process)",
    )
    p.add_argument(
        "--sim-speed",
        type=float,
        default=1.0,
        metavar="K",
        help="with --sim: simulated seconds per wall-clock second (default 1)",
    )
    p.add_argument(
        "--world",
        type=Path,
        default=None,
        metavar="FILE",
        help="with --sim / --in-process: world JSON (wind, faults)",
    )
    p.add_argument(
        "--travel-planner", nargs="?", const="", default=None, metavar="FILE",
        help="fly with the coefficient planner (docs/results/coefficient-planner.md): the "
             "vehicle's range sensors (DISTANCE_SENSOR, OBSTACLE_DISTANCE) scale eta_trav to "
             "stop short of what blocks the path; FILE: a JSON object of PlannerConfig "
             "settings (default: the built-in ones)",
    )
    p.add_argument(
        "--connect-timeout",
        type=float,
        default=5.0,
        metavar="S",
        help="seconds to wait for the autopilot to answer (default 5)",
    )
    p.add_argument(
        "--json", action="store_true", help="print one JSON object (the flight summary) on stdout"
    )
    add_signing_argument(p)
    p.set_defaults(func=handler)


def _progress_line(st: RunnerStatus) -> str:
    seg = "-"
    if st.segment_index is not None:
        seg = f"{st.segment_index + 1}/{st.segment_count} {st.segment_kind}"
    xt = f"{st.cross_track_m:.3f} m" if st.cross_track_m is not None else "-"
    tp = f"  {st.travel_planner['message']}" if st.travel_planner else ""
    return f"{st.phase.value:9s} seg {seg:12s} xt {xt:9s} {st.mode}{tp}"


def handler(args: argparse.Namespace) -> int:
    """Run `gcs fly`; returns the exit status."""
    problems = _input_problems(args)
    if problems:
        return emit_problems("fly", problems, json_mode=args.json)
    controller: Any = args.controller
    if args.controller == "attitude-rate":
        if not (args.sim or args.in_process):
            problem = attitude_rate_link_problem(args.connect or DEFAULT_URL, _loop_rate_hz(args))
            if problem is not None:
                return fail("fly", "--controller", problem, json_mode=args.json)
        try:
            controller = attitude_rate_controller(args.vehicle, args.gains)
        except ValueError as e:  # VehicleSpecError, GainsError, ParamError
            return fail("fly", "--gains" if args.gains else "--vehicle", str(e),
                        json_mode=args.json)
    try:
        summary = asyncio.run(_fly(args, controller))
    except KeyboardInterrupt:
        return fail("fly", "flight", "interrupted", json_mode=args.json,
                    code=EXIT_CODES["aborted"], outcome="aborted")
    except SimLaunchError as e:
        return fail("fly", "--sim", f"the simulator did not start: {e}", json_mode=args.json,
                    code=EXIT_CODES["refused"], outcome="refused")
    if args.json:
        emit_json(summary)
    else:
        _print_summary(summary)
    return EXIT_CODES.get(summary["outcome"], EXIT_FAILED)


def _input_problems(args: argparse.Namespace) -> list[dict[str, str]]:
    """Everything wrong with the arguments and input files, located (exit 2 if any)."""
    from gcs.cli.output import as_problems, problem
    from gcs.mission.io import load_mission
    from gcs.mission.validation import MissionError

    out: list[dict[str, str]] = []
    if args.rate is not None and not (math.isfinite(args.rate) and 1.0 <= args.rate <= 500.0):
        out.append(problem("--rate", f"must be within 1..500 Hz, got {args.rate}"))
    if not (math.isfinite(args.sim_speed) and args.sim_speed > 0.0):
        out.append(problem("--sim-speed", f"must be > 0, got {args.sim_speed}"))
    if args.gains is not None and args.controller != "attitude-rate":
        out.append(problem("--gains", "needs --controller attitude-rate"))
    for path, loc in ((args.mission, "mission"), (args.world, "--world"),
                      (args.gains, "--gains")):
        if path is not None and (missing := input_file_problem(path, loc)) is not None:
            out.append(missing)
    if (vehicle := unknown_vehicle_problem(args.vehicle)) is not None:
        out.append(vehicle)
    signing_problem = signing_link_problem(
        None if args.in_process else (args.connect or DEFAULT_URL), args.signing_key)
    if signing_problem is not None:
        out.append(problem("--signing-key", signing_problem))
    if args.travel_planner is not None:
        try:
            args.planner_config = _planner_config(args.travel_planner)
        except ValueError as exc:
            out.append(problem("--travel-planner", str(exc)))
    if args.tlog is not None and (args.in_process or not (
            args.sim or relayable(args.connect or DEFAULT_URL))):
        out.append(problem("--tlog", "needs a UDP MAVLink link (udpin:// or udpout://, "
                                     "or --sim)"))
    if not out:
        try:
            load_mission(args.mission)
        except MissionError as exc:
            out.extend(as_problems(exc.problems, str(args.mission)))
    return out


def _planner_config(path: str) -> Any:
    """The coefficient planner's settings: the defaults ("" given), else FILE's JSON object
    (gcs.offboard.guidance.travel_planner.PlannerConfig.from_dict). ValueError says why not."""
    import json

    from gcs.offboard.guidance.travel_planner import PlannerConfig

    if not path:
        return PlannerConfig()
    try:
        raw = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path}: cannot read planner settings: {exc}") from exc
    if not isinstance(raw, dict):
        raise ValueError(f"{path}: planner settings must be a JSON object")
    try:
        return PlannerConfig.from_dict(raw)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{path}: {exc}") from exc


def _loop_rate_hz(args: argparse.Namespace) -> float:
    """--rate, else 100 Hz for attitude-rate and 50 Hz otherwise."""
    if args.rate is not None:
        return float(args.rate)
    return ATTITUDE_RATE_HZ if args.controller == "attitude-rate" else 50.0


def attitude_rate_controller(vehicle: str, gains_path: Path | None = None) -> Any:
    """The RunnerConfig.controller factory for --controller attitude-rate on ``vehicle``.

    Mass, inertia and drag from the vehicle spec; gains: the thesis Table 4.1 preset, with
    ``gains_path`` (JSON) overriding it; thrust curve: MPC_THR_HOVER (and THR_MDL_FAC, 0 when
    absent) from firmware_params/<vehicle>.params, as on the real PX4; velocity guards: the
    mission's geofence and altitude band with the runner's default speed limits (rate
    setpoints pass the runner's setpoint guards unchanged, so the controller applies them
    to V first). Raises VehicleSpecError / GainsError / ParamError (all ValueError), each
    naming the file and what is wrong.
    """
    from airframe.params import ParamError, default_param_path, load_vehicle_params
    from airframe.spec import load_vehicle_spec
    from gcs.offboard.controllers.attitude_rate import GeometricRateController
    from gcs.offboard.controllers.gains import gains_for_vehicle
    from gcs.offboard.controllers.thrust_model import ThrustModel

    spec = load_vehicle_spec(vehicle)
    gains = gains_for_vehicle(vehicle, gains_path)
    params = load_vehicle_params(vehicle)
    where = default_param_path(vehicle)
    if "MPC_THR_HOVER" not in params.names():
        raise ParamError(f"{where}: no MPC_THR_HOVER (attitude-rate needs the hover thrust)")
    try:
        thrust_model = ThrustModel.from_hover(
            spec.mass_kg,
            params.get_float("MPC_THR_HOVER"),
            params.get_float("THR_MDL_FAC", 0.0),
        )
    except ValueError as e:
        raise ParamError(f"{where}: {e}") from None
    base = SafetyLimits()

    def make(path: Any, mission: Any) -> GeometricRateController:
        limits = limits_from_mission(mission, base)
        return GeometricRateController(path, spec, gains, thrust_model, limits)

    return make


async def _fly(args: argparse.Namespace, controller: Any) -> dict[str, Any]:
    child: SimProcess | None = None
    signing_proxy: Any = None
    tlog: TlogWriter | None = None
    vehicle: Vehicle
    rate = _loop_rate_hz(args)
    attitude_rate = args.controller == "attitude-rate"
    if args.in_process:
        from gcs.offboard.sim_vehicle import SimVehicle
        from sim_bridge.world import load_world

        world = load_world(args.world) if args.world is not None else None
        vehicle = SimVehicle(
            args.vehicle,
            world=world,
            telemetry_rate_hz=ATTITUDE_RATE_HZ if attitude_rate else 50.0,
        )
    else:
        from gcs.offboard.mavsdk_vehicle import MavsdkVehicle, RealClock

        url = args.connect or DEFAULT_URL
        clock = RealClock()
        if args.sim:
            signed = ("--signing-key", str(args.signing_key)) if args.signing_key else ()
            child = SimProcess(speed=args.sim_speed, world=args.world, vehicle=args.vehicle,
                               extra_args=signed)
            try:
                url = await child.start_async()
            except SimLaunchError:
                child.cleanup()
                raise
            clock = RealClock(speed=args.sim_speed)
        tlog_path = args.tlog or (args.record.with_suffix(".tlog")
                                  if args.record and relayable(url) else None)
        tlog = TlogWriter(tlog_path).start() if tlog_path is not None else None
        url, signing_proxy = start_signing_link(url, args.signing_key,
                                                tap=tlog.record if tlog else None)
        if attitude_rate:
            telemetry = ATTITUDE_RATE_HZ
        else:
            telemetry = 50.0 if rate > 20.0 else 10.0
        vehicle = MavsdkVehicle(url, clock=clock, telemetry_rate_hz=telemetry)
    progress = Progress(1.0, "gcs fly", enabled=not args.json)
    last_phase: list[RunnerPhase] = []

    def on_tick(st: RunnerStatus) -> None:
        if not last_phase or st.phase != last_phase[-1]:
            last_phase.append(st.phase)
            if not args.json and st.message:
                sys.stderr.write(f"\r\x1b[K{st.phase.value}: {st.message}\n")
        progress.update(st.mission_progress or 0.0, _progress_line(st))

    # The simulator's link timers and process stalls run on the wall clock: at K x real time
    # every such limit is K x its wall-clock value (timing_at_sim_speed).
    k = args.sim_speed if args.sim else 1.0
    config = RunnerConfig(
        **timing_at_sim_speed(k),
        rate_hz=rate,
        controller=controller,
        yaw_policy=YawPolicy(args.yaw),
        record_path=args.record,
        connect_timeout_s=args.connect_timeout,
    )
    runner = MissionRunner(vehicle, args.mission, config, on_tick=on_tick)
    if args.travel_planner is not None:  # both vehicles have range_scans() (a RangeSource)
        runner.controls.enable_travel_planner(args.planner_config, vehicle.range_scans)
    loop = asyncio.get_running_loop()
    task = asyncio.current_task()
    interrupts = [0]

    def on_sigint() -> None:
        interrupts[0] += 1
        if interrupts[0] == 1:
            sys.stderr.write("\ngcs fly: aborting to Hold (Ctrl-C again to stop the runner)\n")
            runner.hold()
        elif task is not None:
            task.cancel()

    with contextlib.suppress(NotImplementedError, RuntimeError):
        loop.add_signal_handler(signal.SIGINT, on_sigint)
    t0 = time.monotonic()
    try:
        summary = await runner.run()
    except asyncio.CancelledError:
        summary = runner.summarize("aborted", "runner stopped by the operator (Ctrl-C twice)")
    finally:
        progress.close()
        with contextlib.suppress(NotImplementedError, RuntimeError):
            loop.remove_signal_handler(signal.SIGINT)
        with contextlib.suppress(Exception):
            await vehicle.close()
        if signing_proxy is not None:
            signing_proxy.stop()
        if tlog is not None:
            tlog.close()
        if child is not None:
            alive = child.alive()
            child.stop()
            if not alive:
                log.error("the simulator exited early; its log:\n%s", child.log_text()[-4000:])
            child.cleanup()
    out = summary.to_dict()
    out["url"] = vehicle.url
    out["wall_s"] = time.monotonic() - t0
    out["controller"] = args.controller
    out["rate_hz"] = rate
    out["vehicle"] = args.vehicle
    if isinstance(signing_proxy, SigningProxy):
        out["signing"] = signing_proxy.counters()
    if tlog is not None:
        out["tlog"] = {"path": str(tlog.path), **tlog.counters()}
    if attitude_rate:
        out["gains"] = str(args.gains) if args.gains is not None else f"preset {args.vehicle}"
    return out


def _print_summary(s: dict[str, Any]) -> None:
    def fmt(v: float | None, unit: str, scale: float = 1.0) -> str:
        return "-" if v is None else f"{v * scale:.3g} {unit}"

    lines = [
        f"outcome: {s['outcome']} ({s['reason']})",
        f"flight: {s['duration_s']:.1f} s, {s['ticks']} ticks, rate "
        f"{fmt(s['achieved_rate_hz'], 'Hz')}, loop latency p50/p99 "
        f"{fmt(s['loop_latency_p50_s'], 'ms', 1e3)} / {fmt(s['loop_latency_p99_s'], 'ms', 1e3)}",
        f"cross-track RMS/max: estimate {format_length_m(s['cross_track_rms_m'])} / "
        f"{format_length_m(s['cross_track_max_m'])}; truth "
        f"{format_length_m(s['truth_cross_track_rms_m'])} / "
        f"{format_length_m(s['truth_cross_track_max_m'])}",
    ]
    for seg in s["segments"]:
        lines.append(f"  segment {seg['index']} {seg['kind']:6s} {seg['duration_s']:7.2f} s")
    if s.get("record_path"):
        lines.append(f"record: {s['record_path']}")
    sys.stdout.write("\n".join(lines) + "\n")

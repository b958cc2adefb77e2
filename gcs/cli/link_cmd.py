"""`gcs radio-sim` (SiK-like radio emulator on two ptys), `gcs link budget` (bandwidth plan) and
`gcs link keygen` (a MAVLink 2 signing key file)."""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

from gcs.cli.output import EXIT_FAILED, emit_json, emit_problems, fail, problem
from gcs.offboard.link_budget import (
    ATTITUDE_RATE_SETPOINT_MESSAGE,
    DEFAULT_SHARE,
    PAYLOAD_BYTES,
    VELOCITY_SETPOINT_MESSAGE,
    LinkBudgetError,
    link_budget,
)

# MAVSDK's offboard plugin re-sends the last setpoint on its own timer: SEND_INTERVAL_S = 0.05
# (20 Hz) in src/mavsdk/plugins/offboard/offboard_impl.h, armed by add_call_every in every
# set_*() of offboard_impl.cpp. A set_*() of the same kind calls reset_call_every, yet over the
# emulated radio the GCS's 10 Hz stream measured 1470-1870 B/s on the air (22-29 Hz x 65 B,
# docs/radio.md), more than max(10, 20) Hz: the budget counts controller rate + 20 Hz, the
# bound that covers what was measured.
MAVSDK_OFFBOARD_RESEND_HZ = 20.0

SETPOINT_KINDS = {
    "velocity": VELOCITY_SETPOINT_MESSAGE,
    "attitude-rate": ATTITUDE_RATE_SETPOINT_MESSAGE,
}


def register(sub: argparse._SubParsersAction) -> None:
    """Add `radio-sim` and `link budget` to the `gcs` parser."""
    p = sub.add_parser(
        "radio-sim",
        help="emulate a SiK telemetry radio pair between two pseudo-terminals",
        description="Two ptys joined by a simulated SiK radio link (serial rate, air rate, "
        "buffers, latency, loss, bursts, outages, RADIO_STATUS). Side A is the vehicle, "
        "side B the ground station. Runs until Ctrl-C or --duration.",
    )
    p.add_argument("--baud", type=_positive_int, default=57600, help="serial baud (8N1)")
    p.add_argument("--air-rate", type=_positive_float, default=64.0, help="air rate [kbit/s]")
    p.add_argument("--ecc", action="store_true", help="Golay ECC on (halves air throughput)")
    p.add_argument("--loss", type=_probability, default=0.0, help="random air-packet loss [0..1]")
    p.add_argument(
        "--burst",
        type=_burst,
        default=None,
        metavar="P_GB:P_BG[:LOSS_BAD]",
        help="Gilbert-Elliott burst loss per air packet, e.g. 0.01:0.2 (mean burst 5 packets)",
    )
    p.add_argument("--latency-ms", type=_non_negative_float, default=100.0, help="air latency")
    p.add_argument(
        "--down",
        type=_down_windows,
        default=(),
        metavar="T0:T1,...",
        help="link-down windows [s from start], e.g. 30:35,60:61.5",
    )
    p.add_argument("--link-a", default=None, help="symlink to create for the vehicle-side device")
    p.add_argument("--link-b", default=None, help="symlink to create for the ground-side device")
    p.add_argument("--seed", type=int, default=0, help="loss random seed")
    p.add_argument("--no-radio-status", action="store_true", help="do not inject RADIO_STATUS")
    p.add_argument(
        "--no-mavlink-framing", action="store_true", help="packetise bytes, ignore frames"
    )
    p.add_argument("--duration", type=_positive_float, default=None, help="stop after [s]")
    p.add_argument("--json", action="store_true", help="print counters as one JSON object")
    p.set_defaults(func=_radio_sim)

    link = sub.add_parser("link", help="telemetry link tools")
    link_sub = link.add_subparsers(dest="link_command", metavar="LINK_COMMAND")
    b = link_sub.add_parser(
        "budget",
        help="bytes/s per message up and down vs the radio's capacity",
        description="The telemetry rate plan (SET_MESSAGE_INTERVAL rates) that keeps the "
        "downlink under --share of baud/10, and the uplink cost of the setpoint stream. The "
        "uplink counts MAVSDK's offboard re-send by default: MAVSDK (the GCS's transport) "
        "sends every new setpoint at once and re-sends the last one on its own "
        f"{MAVSDK_OFFBOARD_RESEND_HZ:g} Hz timer, so the air carries --setpoint-rate + "
        f"--resend-floor (default {MAVSDK_OFFBOARD_RESEND_HZ:g} Hz; measured over the emulated "
        "radio at 10 Hz: 22-29 Hz, 1470-1870 B/s). Give --resend-floor 0 for a transport "
        "that sends only what the controller sends.",
        epilog="exit status: 0 the plan fits, 1 it does not fit, 2 bad input (the budget "
        "cannot hold even the floor rates).",
    )
    b.add_argument("--baud", type=_positive_int, default=57600, help="serial baud (8N1)")
    b.add_argument("--share", type=_share, default=DEFAULT_SHARE, help="max share of capacity")
    b.add_argument("--setpoint-rate", type=_positive_float, default=10.0, help="setpoints [Hz]")
    b.add_argument(
        "--setpoint-kind", choices=sorted(SETPOINT_KINDS), default="velocity", help="setpoint type"
    )
    b.add_argument(
        "--resend-floor",
        type=_non_negative_float,
        default=MAVSDK_OFFBOARD_RESEND_HZ,
        metavar="HZ",
        help="rate at which the transport re-sends the last setpoint on top of "
        f"--setpoint-rate [Hz] (default {MAVSDK_OFFBOARD_RESEND_HZ:g}: MAVSDK offboard's "
        "timer, counted by default; 0: no re-send)",
    )
    b.add_argument("--air-rate", type=_positive_float, default=64.0, help="air rate [kbit/s]")
    b.add_argument("--ecc", action="store_true", help="Golay ECC on (halves air throughput)")
    b.add_argument("--wired", action="store_true", help="a wired link: no shared air channel")
    b.add_argument("--json", action="store_true", help="print the budget as one JSON object")
    b.set_defaults(func=_budget)
    k = link_sub.add_parser(
        "keygen",
        help="create a MAVLink 2 signing key file (32 random bytes, mode 0600)",
        description="Create FILE with a new random signing key, readable by its owner only. "
        "Give it to `gcs fly/serve/params --signing-key FILE` and to the vehicle "
        "(`gcs sim --signing-key FILE`, or PX4's mavlink/mavlink-signing-key.bin). The key is "
        "never printed; its id (first 8 hex digits of its SHA-256) is.",
    )
    k.add_argument("file", type=Path, metavar="FILE", help="key file to create (not overwritten)")
    k.add_argument("--json", action="store_true", help="print {file, key_id} as JSON")
    k.set_defaults(func=_keygen)
    link.set_defaults(func=lambda args: _missing_subcommand(link))


def _keygen(args: argparse.Namespace) -> int:
    from common.mavlink_signing import SigningKeyError, create_key_file, key_id

    try:
        key = create_key_file(args.file)
    except (SigningKeyError, OSError) as e:
        return fail("link keygen", "FILE", str(e), json_mode=args.json)
    if args.json:
        emit_json({"ok": True, "file": str(args.file), "key_id": key_id(key)})
    else:
        print(f"{args.file}: new signing key {key_id(key)} (mode 0600)")
    return 0


def _missing_subcommand(parser: argparse.ArgumentParser) -> int:
    parser.print_help(sys.stderr)
    return 2


# --- argument types ---------------------------------------------------------------------------
def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {v}")
    return v


def _float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return v


def _positive_float(text: str) -> float:
    v = _float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {v:g}")
    return v


def _non_negative_float(text: str) -> float:
    v = _float(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {v:g}")
    return v


def _probability(text: str) -> float:
    v = _float(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a probability in [0, 1], got {v:g}")
    return v


def _share(text: str) -> float:
    v = _float(text)
    if not 0.0 < v <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in (0, 1], got {v:g}")
    return v


def _burst(text: str):
    from sim_bridge.radio_link import BurstLoss

    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise argparse.ArgumentTypeError(
            f"expected P_GB:P_BG or P_GB:P_BG:LOSS_BAD (e.g. 0.01:0.2), got {text!r}"
        )
    values = [_probability(x) for x in parts]
    try:
        return BurstLoss(*values)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _down_windows(text: str) -> tuple[tuple[float, float], ...]:
    windows = []
    for i, item in enumerate(x for x in text.split(",") if x.strip()):
        parts = item.split(":")
        if len(parts) != 2:
            raise argparse.ArgumentTypeError(
                f"window {i + 1} {item!r}: expected T0:T1 in seconds, e.g. 30:35"
            )
        t0, t1 = (_non_negative_float(x) for x in parts)
        if t1 <= t0:
            raise argparse.ArgumentTypeError(f"window {i + 1} {item!r}: end must be after start")
        windows.append((t0, t1))
    return tuple(windows)


# --- handlers ---------------------------------------------------------------------------------
def _pymavlink_payload_sizes() -> dict[str, int]:
    """Payload lengths straight from pymavlink's MAVLink 2 message classes."""
    from pymavlink.dialects.v20 import common as mavlink2

    return {
        name: getattr(mavlink2, f"MAVLink_{name.lower()}_message").unpacker.size
        for name in PAYLOAD_BYTES
    }


def _budget(args: argparse.Namespace) -> int:
    try:
        budget = link_budget(
            baud=args.baud,
            share=args.share,
            setpoint_rate_hz=args.setpoint_rate,
            setpoint_message=SETPOINT_KINDS[args.setpoint_kind],
            resend_floor_hz=args.resend_floor,
            air_rate_kbps=None if args.wired else args.air_rate,
            ecc=args.ecc,
            payload_bytes=_pymavlink_payload_sizes(),
        )
    except LinkBudgetError as exc:
        return fail("link budget", "--baud/--share", str(exc), json_mode=args.json)
    if args.json:
        emit_json({"ok": True, "resend_floor_hz": args.resend_floor, **budget.as_dict()})
        return 0 if budget.fits else EXIT_FAILED
    for plan in (budget.downlink, budget.uplink):
        print(
            f"{plan.direction}: {plan.total_bytes_s:.0f} B/s of {plan.capacity_bytes_s:.0f} B/s "
            f"({plan.utilisation:.1%}; budget {plan.share:.0%} = {plan.budget_bytes_s:.0f} B/s) "
            f"{'fits' if plan.fits else 'DOES NOT FIT'}"
        )
        print(f"  {'message':<32}{'Hz':>8}{'frame B':>9}{'B/s':>9}")
        for s in plan.streams:
            note = f"  ({s.note})" if s.note else ""
            print(f"  {s.message:<32}{s.rate_hz:>8.2f}{s.frame_bytes:>9d}{s.bytes_s:>9.1f}{note}")
        print(f"  {'reserve (acks, text, params)':<32}{'':>8}{'':>9}{plan.reserve_bytes_s:>9.1f}")
    if budget.air_capacity_bytes_s is not None:
        print(
            f"air: {budget.air_bytes_s:.0f} B/s of {budget.air_capacity_bytes_s:.0f} B/s shared "
            f"({budget.air_utilisation:.1%})"
        )
    if args.resend_floor > 0:
        print(f"(uplink setpoints: {args.setpoint_rate:g} Hz from the controller + "
              f"{args.resend_floor:g} Hz MAVSDK offboard re-send; --resend-floor 0 to leave "
              "it out)")
    return 0 if budget.fits else EXIT_FAILED


def _radio_sim(args: argparse.Namespace) -> int:
    from sim_bridge.radio import RadioEmulator
    from sim_bridge.radio_link import RadioLinkConfig

    # SIGTERM stops cleanly from the moment the ptys exist (a SIGTERM right after the symlinks
    # appeared used to kill the process before the handler was installed)
    done = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: done.set())
    try:
        config = RadioLinkConfig(
            baud=args.baud,
            air_rate_kbps=args.air_rate,
            ecc=args.ecc,
            latency_s=args.latency_ms / 1000.0,
            loss=args.loss,
            burst=args.burst,
            down_windows_s=args.down,
            seed=args.seed,
            mavlink_framing=not args.no_mavlink_framing,
            radio_status=not args.no_radio_status,
        )
        emulator = RadioEmulator(config, args.link_a, args.link_b)
        emulator.start()
    except (ValueError, OSError) as exc:
        signal.signal(signal.SIGTERM, previous)
        return fail("radio-sim", "radio", str(exc), json_mode=args.json)
    paths = f"vehicle (A): {emulator.path_a}\nground  (B): {emulator.path_b}"
    print(paths, file=sys.stderr if args.json else sys.stdout, flush=True)
    try:
        while args.duration is None or emulator.elapsed_s < args.duration:
            if emulator.error is not None or done.wait(0.1):
                break
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        emulator.stop()
    counters = emulator.counters()
    failed = emulator.error is not None
    if args.json:
        if failed:  # the figures so far, in the one error shape
            return emit_problems("radio-sim", [problem("radio", repr(emulator.error))],
                                 json_mode=True, code=EXIT_FAILED, **counters)
        emit_json({"ok": True, **counters})
    else:
        for key in ("a_to_b", "b_to_a"):
            c = counters[key]
            print(
                f"{key}: delivered {c['bytes_delivered']} B ({c['throughput_bytes_s']:.0f} B/s), "
                f"air packets {c['air_packets']} lost {c['air_packets_lost_random']} random "
                f"{c['air_packets_lost_burst']} burst {c['air_packets_lost_down']} down, "
                f"overflow in {c['serial_in_overflow_bytes']} B out "
                f"{c['serial_out_overflow_bytes']} B"
            )
        if failed:
            print(f"gcs radio-sim: radio: {emulator.error!r}", file=sys.stderr)
    return EXIT_FAILED if failed else 0

"""Telemetry radio figures: bytes/s up and down by message at the default link budget.

`measure_mavsdk()` is the real thing: the MAVLink simulator on `--serial` at one end of the pty
radio emulator (5 % loss, 100 ms latency by default), MAVSDK on `serial://` at the other,
the budget applied with SET_MESSAGE_INTERVAL, the vehicle armed and flown in offboard with
10 Hz velocity setpoints; the bytes each host receives are decoded per message.

`model_traffic()` drives the pure SiK link model (`sim_bridge.radio_link`) in model time with the
traffic the budget plans: the vehicle streams every downlink message at its planned rate, the
ground sends its heartbeat and the setpoint stream. It decodes what arrives at each far end and
reports bytes/s per message, totals and the share of the 57600-baud capacity they use, next to
the planned figures. Frames are filled with non-zero fields, so MAVLink 2 payload trimming
cannot make them smaller than planned: measured = planned is the no-loss check.

`mission_flight()` flies the line-hover-circle-hover-line example at 0.5 m/s with the mission
runner on MavsdkVehicle over the radio; `cross_track_sweeps()` repeats it per loss rate
(0-30 %) and per setpoint rate (5, 10, 20 Hz). `sweep_over_radio(flight, ...)` runs any flight
function once per loss rate over a fresh emulator; `heartbeat_flight` is the cheap one
(heartbeat delivery and the longest gap the ground sees).

The traffic model lives in `bench.radio_traffic`, the flights in `bench.radio_flights`, what
they share in `bench.radio_kit`; this module composes the figures and prints them.

    python -m bench.radio_bench [--json] [--duration S] [--loss P] [--mavsdk S]
                                [--heartbeats] [--no-missions]
"""


from __future__ import annotations

import argparse
import sys
from typing import Any

from bench.radio_flights import (
    cross_track_sweeps,
    heartbeat_flight,
    measure_mavsdk,
    mission_at_speed,
    mission_flight,
    sweep_over_radio,
)
from bench.radio_kit import ReceivedTap
from bench.radio_traffic import model_traffic

__all__ = [
    "ReceivedTap",
    "cross_track_sweeps",
    "heartbeat_flight",
    "main",
    "measure_mavsdk",
    "mission_at_speed",
    "mission_flight",
    "model_traffic",
    "run",
    "sweep_over_radio",
]


def run(
    model_s: float = 60.0, mavsdk_s: float = 20.0, loss: float = 0.05, missions: bool = True
) -> dict[str, Any]:
    """The figures: budgeted traffic through the link model (no loss and `loss`); MAVSDK in
    offboard over the pty radio for mavsdk_s seconds (0 skips it); with missions the
    cross-track sweeps (8 real-time flights, about 11 minutes)."""
    out: dict[str, Any] = {
        "model": model_traffic(duration_s=model_s, loss=0.0),
        "model_lossy": model_traffic(duration_s=model_s, loss=loss),
    }
    if mavsdk_s > 0:
        out["mavsdk"] = measure_mavsdk(seconds=mavsdk_s, loss=loss)
    if missions:
        out["cross_track"] = cross_track_sweeps()
    return out


def _print_direction(name: str, d: dict, planned: dict | None = None) -> None:
    print(
        f"  {name}: {d['total_bytes_s']:.0f} B/s"
        + (f" ({d['share_of_capacity']:.1%} of capacity)" if "share_of_capacity" in d else "")
    )
    for msg, bps in d["bytes_s"].items():
        p = planned.get(msg) if planned else None
        shown = f"  planned {p:7.1f}" if p is not None else ""
        print(f"    {msg:<32}{bps:8.1f} B/s{shown}")


def main(argv: list[str] | None = None) -> int:
    """CLI entry: a table, or one JSON object with --json."""
    parser = argparse.ArgumentParser(prog="python -m bench.radio_bench", description=__doc__)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--duration", type=float, default=60.0, help="model time [s]")
    parser.add_argument("--loss", type=float, default=0.05, help="random air-packet loss")
    parser.add_argument(
        "--mavsdk",
        type=float,
        default=20.0,
        metavar="S",
        help="seconds of MAVSDK offboard over the pty radio (0: skip)",
    )
    parser.add_argument("--heartbeats", action="store_true", help="heartbeat sweep over ptys")
    parser.add_argument(
        "--no-missions", action="store_true", help="skip the cross-track sweeps (~11 min)"
    )
    args = parser.parse_args(argv)
    result = run(
        model_s=args.duration, mavsdk_s=args.mavsdk, loss=args.loss, missions=not args.no_missions
    )
    if args.heartbeats:
        result["heartbeat_sweep"] = sweep_over_radio(heartbeat_flight)
    if args.json:
        from gcs.cli.output import emit_json

        emit_json(result)
        return 0
    for key in ("model", "model_lossy"):
        r = result[key]
        print(f"link model, loss {r['config']['loss']:.0%}:")
        for direction in ("downlink", "uplink"):
            d = r[direction]
            shown = {
                "total_bytes_s": d["measured_total_bytes_s"],
                "bytes_s": d["measured_bytes_s"],
                "share_of_capacity": d["measured_share"],
            }
            _print_direction(direction, shown, d["planned_bytes_s"])
    if "mavsdk" in result:
        m = result["mavsdk"]
        print(
            f"MAVSDK <-> simulator over the pty radio, loss {m['config']['loss']:.0%}, "
            f"{m['window_s']:.1f} s window (discovered {m['flight']['discovered_s']:.2f} s, "
            f"armed {m['flight']['armed_s']:.2f} s):"
        )
        _print_direction("downlink", m["downlink"])
        _print_direction("uplink", m["uplink"])
    for row in result.get("heartbeat_sweep", []):
        print(
            f"loss {row['loss']:.2f}: heartbeats down {row['heartbeats_delivered_down']:.0%} "
            f"up {row['heartbeats_delivered_up']:.0%}, "
            f"longest gap {row['longest_ground_gap_s']:.1f} s"
        )
    sweeps = result.get("cross_track", {})
    for name, rows in sweeps.items():
        print(f"cross-track {name.replace('_', ' ')}:")
        for row in rows:
            rms = row.get("truth_cross_track_rms_m")
            print(
                f"  loss {row['loss']:.2f} rate {row.get('rate_hz', 0):g} Hz: {row['outcome']}, "
                f"truth RMS {rms if rms is None else round(rms, 3)} m, "
                f"down {row.get('downlink_bytes_s', 0):.0f} B/s up "
                f"{row.get('uplink_bytes_s', 0):.0f} B/s, emulator gap "
                f"{row['max_loop_gap_s']:.2f} s"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())

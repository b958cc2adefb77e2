"""Budgeted telemetry traffic through the pure SiK link model (`sim_bridge.radio_link`), in
model time: planned vs measured bytes/s per message in both directions (`model_traffic`).

The vehicle streams every downlink message at its planned rate, the ground sends its heartbeat
and the setpoint stream. Frames are filled with non-zero fields, so MAVLink 2 payload trimming
cannot make them smaller than planned: measured = planned is the no-loss check.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from bench.radio_kit import measure_frames
from gcs.offboard.link_budget import DEFAULT_SHARE, LinkPlan, link_budget
from sim_bridge.radio import RadioStatusEncoder
from sim_bridge.radio_link import RadioLinkConfig, RadioLinkModel

# every byte non-zero, so MAVLink 2 cannot trim a trailing zero byte off the payload
_FILL = {
    "float": 1.5,
    "double": 1.5,
    "uint8": 0x71,
    "int8": 0x71,
    "uint16": 0x7171,
    "int16": 0x7171,
    "uint32": 0x71717171,
    "int32": 0x71717171,
    "uint64": 0x7171717171717171,
    "int64": 0x7171717171717171,
}


def _message_factory(name: str, sysid: int) -> Callable[[], bytes]:
    """A packer producing one frame of `name` with every field non-zero."""
    cls = getattr(mavlink2, f"MAVLink_{name.lower()}_message")
    mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=1 if sysid == 1 else 190)
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    args = []
    for field, ftype in zip(cls.fieldnames, cls.fieldtypes, strict=True):
        base = ftype.replace("_t", "").replace("_mavlink_version", "")
        n = lengths[field]
        value = _FILL.get(base, 0x71)
        if base == "char":
            args.append(b"x" * max(n, 1))
        elif n:
            args.append([value] * n)
        else:
            args.append(value)

    def pack() -> bytes:
        frame = bytes(cls(*args).pack(mav))
        mav.seq = (mav.seq + 1) % 256
        return frame

    return pack


def _schedule(plan: LinkPlan, skip: Iterable[str]) -> list[tuple[str, float]]:
    return [(s.message, s.rate_hz) for s in plan.streams if s.rate_hz > 0 and s.message not in skip]


def model_traffic(
    duration_s: float = 60.0,
    loss: float = 0.0,
    latency_ms: float = 100.0,
    baud: int = 57600,
    share: float = DEFAULT_SHARE,
    setpoint_rate_hz: float = 10.0,
    resend_floor_hz: float = 20.0,
    seed: int = 0,
) -> dict[str, Any]:
    """Planned vs measured bytes/s per message in both directions over the link model (in
    model time, deterministic).

    resend_floor_hz 20 is MAVSDK's offboard re-send rate: the uplink carries 20 Hz of
    setpoints even when the controller runs at 10 Hz.
    """
    budget = link_budget(
        baud=baud, share=share, setpoint_rate_hz=setpoint_rate_hz, resend_floor_hz=resend_floor_hz
    )
    config = RadioLinkConfig(baud=baud, loss=loss, latency_s=latency_ms / 1000.0, seed=seed)
    model = RadioLinkModel(config, RadioStatusEncoder())
    streams = {
        "a": [
            (_message_factory(m, 1), hz) for m, hz in _schedule(budget.downlink, {"RADIO_STATUS"})
        ],
        "b": [
            (_message_factory(m, 255), hz) for m, hz in _schedule(budget.uplink, {"RADIO_STATUS"})
        ],
    }
    owed = {side: [0.0] * len(s) for side, s in streams.items()}
    received = {"a": bytearray(), "b": bytearray()}
    refused = {"a": 0, "b": 0}
    dt = 0.01
    steps = round(duration_s / dt)
    for k in range(steps):
        for side, side_streams in streams.items():
            for i, (pack, hz) in enumerate(side_streams):
                owed[side][i] += hz * dt
                while owed[side][i] >= 1.0 - 1e-9:
                    owed[side][i] -= 1.0
                    frame = pack()
                    if model.write(side, frame) < len(frame):
                        refused[side] += 1
        model.advance((k + 1) * dt)
        for side in received:
            received[side] += model.read(side)
    model.advance(duration_s + 1.0)  # drain: what is on the wire at the end still counts
    for side in received:
        received[side] += model.read(side)
    counters = model.counters()
    capacity = config.serial_bytes_s
    result: dict[str, Any] = {
        "config": {
            "duration_s": duration_s,
            "baud": baud,
            "share": share,
            "loss": loss,
            "latency_ms": latency_ms,
            "setpoint_rate_hz": setpoint_rate_hz,
            "resend_floor_hz": resend_floor_hz,
            "seed": seed,
        },
        "capacity_bytes_s": capacity,
    }
    for direction, plan, far in (
        ("downlink", budget.downlink, "b"),
        ("uplink", budget.uplink, "a"),
    ):
        measured = measure_frames(bytes(received[far]), duration_s)
        total = sum(v["bytes_s"] for v in measured.values())
        result[direction] = {
            "planned_bytes_s": {s.message: s.bytes_s for s in plan.streams},
            "planned_total_bytes_s": plan.streams_bytes_s,
            "measured_bytes_s": {name: v["bytes_s"] for name, v in measured.items()},
            "measured_rate_hz": {name: v["rate_hz"] for name, v in measured.items()},
            "measured_total_bytes_s": total,
            "measured_share": total / capacity,
            "under_share": total <= share * capacity,
            "frames_refused_by_full_uart": refused["a" if far == "b" else "b"],
        }
    result["link"] = {k: counters[k] for k in ("a_to_b", "b_to_a", "radio_status")}
    return result

"""One way to build a ``VehicleSnapshot`` from the parts a vehicle has heard so far.

Vehicles keep the latest telemetry as a dict of parts named like the snapshot's fields
(``pos_ned_m``, ``flight_mode``, ``heartbeat_t_s``, ...), each written when its message
arrives; ``snapshot_from_parts`` stamps them with the clock time and the recent status texts.
Parts never heard keep the snapshot's defaults (None / 0 / UNKNOWN); other keys in the dict
(a vehicle's private bookkeeping) are ignored. Units and frames: see ``VehicleSnapshot``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import fields
from typing import Any

from contract.telemetry import GpsStatus, RadioStatus, StatusMessage, VehicleSnapshot

SNAPSHOT_PARTS: frozenset[str] = frozenset(
    f.name for f in fields(VehicleSnapshot) if f.name not in ("t_s", "status_texts")
)
"""The snapshot fields a vehicle fills from telemetry (all but the time and status texts)."""


def snapshot_from_parts(
    t_s: float, parts: Mapping[str, Any], status_texts: Iterable[StatusMessage] = ()
) -> VehicleSnapshot:
    """The snapshot at clock time t_s [s] of the parts heard so far (see the module docstring)."""
    return VehicleSnapshot(
        t_s=t_s,
        status_texts=tuple(status_texts),
        **{k: v for k, v in parts.items() if k in SNAPSHOT_PARTS},
    )


UINT16_UNKNOWN = 65535
"""GPS_RAW_INT's value for an unknown eph / epv (and 255 for satellites_visible)."""


def gps_from_fields(fields: Mapping[str, Any]) -> GpsStatus:
    """GpsStatus from a GPS_RAW_INT message's fields (MAVLink names: fix_type,
    satellites_visible, eph, epv; eph/epv are DOP x 100, 65535 unknown)."""

    def dop(v: Any) -> float | None:
        return None if v is None or int(v) >= UINT16_UNKNOWN else int(v) / 100.0

    sats = fields.get("satellites_visible")
    return GpsStatus(
        fix_type=int(fields.get("fix_type") or 0),
        satellites=None if sats is None or int(sats) >= 255 else int(sats),
        hdop=dop(fields.get("eph")),
        vdop=dop(fields.get("epv")),
    )


def radio_from_fields(fields: Mapping[str, Any]) -> RadioStatus:
    """RadioStatus from a RADIO_STATUS message's fields (MAVLink names)."""
    return RadioStatus(
        rssi=int(fields.get("rssi", 255)), remrssi=int(fields.get("remrssi", 255)),
        noise=int(fields.get("noise", 255)), remnoise=int(fields.get("remnoise", 255)),
        rxerrors=int(fields.get("rxerrors", 0)), fixed=int(fields.get("fixed", 0)),
        txbuf=int(fields.get("txbuf", 100)),
    )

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

from contract.telemetry import StatusMessage, VehicleSnapshot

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

"""snapshot_from_parts: the one VehicleSnapshot builder the vehicles share."""

from __future__ import annotations

from dataclasses import fields

from contract.modes import FlightMode, LandedState
from contract.telemetry import Health, StatusMessage, VehicleSnapshot
from gcs.offboard.snapshot_parts import SNAPSHOT_PARTS, snapshot_from_parts


def test_no_parts_gives_the_snapshot_defaults():
    assert snapshot_from_parts(2.5, {}) == VehicleSnapshot(t_s=2.5)


def test_parts_fill_their_fields_and_other_keys_are_ignored():
    msg = StatusMessage(1.0, "INFO", "ready")
    parts = {
        "pos_ned_m": (1.0, 2.0, -3.0),
        "position_samples": 4,
        "flight_mode": FlightMode.OFFBOARD,
        "landed_state": LandedState.IN_AIR,
        "health": Health(local_position_ok=True),
        "heartbeat_t_s": 1.5,
        "vehicle_time_s": 99.0,  # a vehicle's own bookkeeping, not a snapshot field
    }
    snap = snapshot_from_parts(2.0, parts, [msg])
    assert snap.t_s == 2.0
    assert snap.pos_ned_m == (1.0, 2.0, -3.0)
    assert snap.position_samples == 4
    assert snap.flight_mode == FlightMode.OFFBOARD
    assert snap.landed_state == LandedState.IN_AIR
    assert snap.health.local_position_ok
    assert snap.heartbeat_age_s() == 0.5
    assert snap.status_texts == (msg,)
    assert snap.vel_ned_m_s is None and snap.armed is False


def test_every_field_but_time_and_texts_is_a_part():
    names = {f.name for f in fields(VehicleSnapshot)}
    assert names - {"t_s", "status_texts"} == SNAPSHOT_PARTS

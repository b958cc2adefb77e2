"""contract.modes and contract.setpoints: PX4's custom_mode encoding, MAVSDK's labels, kinds."""

from __future__ import annotations

import pytest

from contract.modes import FlightMode, LandedState
from contract.setpoints import (
    SETPOINT_KINDS,
    AttitudeSetpoint,
    PositionSetpoint,
    RateSetpoint,
    ThrustMomentSetpoint,
    VelocitySetpoint,
    setpoint_kind,
)

# HEARTBEAT.custom_mode values PX4 sends ((main << 16) | (sub << 24), px4_custom_mode.h).
PX4_CUSTOM_MODES = {
    FlightMode.OFFBOARD: 393216,
    FlightMode.HOLD: 50593792,
    FlightMode.TAKEOFF: 33816576,
    FlightMode.LAND: 100925440,
    FlightMode.RTL: 84148224,
    FlightMode.MISSION: 67371008,
    FlightMode.POSCTL: 196608,
    FlightMode.ORBIT: 16973824,
}


@pytest.mark.parametrize("mode, custom", list(PX4_CUSTOM_MODES.items()), ids=lambda x: str(x))
def test_custom_mode_encoding_is_px4s(mode: FlightMode, custom: int) -> None:
    assert mode.custom_mode == custom
    assert FlightMode.from_custom_mode(custom) is mode


def test_every_mode_round_trips_through_its_encoding_and_its_label() -> None:
    for mode in FlightMode:
        assert FlightMode.from_custom_mode(mode.custom_mode) is mode
        assert FlightMode.from_label(mode.label) is mode
        assert FlightMode.from_label(mode.name) is mode


def test_unknown_modes_decode_to_unknown_and_from_px4_says_none() -> None:
    assert FlightMode.from_custom_mode((4 << 16) | (200 << 24)) is FlightMode.UNKNOWN
    assert FlightMode.from_px4(99) is None
    assert FlightMode.from_px4(0, 0) is None
    # sub modes count only under AUTO and POSCTL
    assert FlightMode.from_px4(6, 3) is FlightMode.OFFBOARD
    assert FlightMode.from_px4(4, 3) is FlightMode.HOLD


def test_labels_are_mavsdks_spelling() -> None:
    assert FlightMode.RTL.label == "RETURN_TO_LAUNCH"
    assert FlightMode.OFFBOARD.label == "OFFBOARD"
    assert FlightMode.from_label("nonsense") is FlightMode.UNKNOWN
    assert LandedState.TAKEOFF.label == "TAKING_OFF"
    assert LandedState.UNDEFINED.label == "UNKNOWN"
    assert LandedState.from_label("TAKING_OFF") is LandedState.TAKEOFF
    assert [int(s) for s in LandedState] == [0, 1, 2, 3, 4]  # MAV_LANDED_STATE


def test_setpoint_kind_names_every_kind_once() -> None:
    v = (0.0, 0.0, 0.0)
    sps = [
        VelocitySetpoint(v),
        PositionSetpoint(v),
        AttitudeSetpoint((1.0, 0.0, 0.0, 0.0), 0.5),
        RateSetpoint(v, 0.5),
        ThrustMomentSetpoint(10.0, v),
        None,
    ]
    kinds = [setpoint_kind(sp) for sp in sps]
    assert tuple(kinds) == SETPOINT_KINDS
    assert len(set(kinds)) == len(kinds)
    with pytest.raises(TypeError):
        setpoint_kind(object())  # type: ignore[arg-type]

"""PX4 flight modes and MAVLink landed states, in the encodings the autopilot sends.

``FlightMode`` values are PX4's (main mode, sub mode) pairs: HEARTBEAT.custom_mode is
``(main << 16) | (sub << 24)`` (PX4 ``px4_custom_mode.h``). ``label`` is the name MAVSDK's
``Telemetry.FlightMode`` and the user interfaces show. ``LandedState`` is MAVLink's
``MAV_LANDED_STATE`` (EXTENDED_SYS_STATE.landed_state) with MAVSDK's labels.
"""

from __future__ import annotations

from enum import Enum, IntEnum

PX4_MAIN_AUTO = 4
PX4_MAIN_POSCTL = 3


class FlightMode(Enum):
    """A PX4 flight mode as (main mode, sub mode) of PX4's custom_mode; UNKNOWN is (0, 0)."""

    UNKNOWN = (0, 0)
    MANUAL = (1, 0)
    ALTCTL = (2, 0)
    POSCTL = (3, 0)
    ORBIT = (3, 1)
    READY = (4, 1)
    TAKEOFF = (4, 2)
    HOLD = (4, 3)
    MISSION = (4, 4)
    RTL = (4, 5)
    LAND = (4, 6)
    FOLLOW_ME = (4, 8)
    PRECLAND = (4, 9)
    ACRO = (5, 0)
    OFFBOARD = (6, 0)
    STABILIZED = (7, 0)
    RATTITUDE = (8, 0)
    TERMINATION = (10, 0)

    @property
    def main_mode(self) -> int:
        """PX4 main mode number."""
        return self.value[0]

    @property
    def sub_mode(self) -> int:
        """PX4 sub mode number (AUTO and POSCTL sub modes; 0 otherwise)."""
        return self.value[1]

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT custom_mode: (main << 16) | (sub << 24)."""
        return (self.main_mode << 16) | (self.sub_mode << 24)

    @property
    def label(self) -> str:
        """The mode's name as MAVSDK spells it (RTL is RETURN_TO_LAUNCH)."""
        return _LABELS.get(self, self.name)

    @classmethod
    def from_px4(cls, main_mode: int, sub_mode: int = 0) -> FlightMode | None:
        """The mode PX4 means by (main, sub); None if PX4 has no such mode. Sub modes count
        only under AUTO and POSCTL, as in PX4's custom_mode decoding."""
        main_mode = int(main_mode)
        sub_mode = int(sub_mode) if main_mode in (PX4_MAIN_AUTO, PX4_MAIN_POSCTL) else 0
        mode = _BY_VALUE.get((main_mode, sub_mode))
        return None if mode is FlightMode.UNKNOWN else mode

    @classmethod
    def from_custom_mode(cls, custom_mode: int) -> FlightMode:
        """Decode a HEARTBEAT custom_mode; UNKNOWN for a mode PX4 does not define."""
        custom_mode = int(custom_mode)
        mode = cls.from_px4((custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF)
        return FlightMode.UNKNOWN if mode is None else mode

    @classmethod
    def from_label(cls, label: str) -> FlightMode:
        """The mode with this MAVSDK label (or enum name); UNKNOWN if there is none."""
        return _BY_LABEL.get(str(label), FlightMode.UNKNOWN)


_LABELS = {FlightMode.RTL: "RETURN_TO_LAUNCH"}
_BY_VALUE = {m.value: m for m in FlightMode}
_BY_LABEL = {**{m.name: m for m in FlightMode}, **{m.label: m for m in FlightMode}}


class LandedState(IntEnum):
    """MAVLink MAV_LANDED_STATE (EXTENDED_SYS_STATE.landed_state)."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4

    @property
    def label(self) -> str:
        """The state's name as MAVSDK spells it (UNKNOWN, ON_GROUND, IN_AIR, TAKING_OFF,
        LANDING)."""
        return _LANDED_LABELS.get(self, self.name)

    @classmethod
    def from_label(cls, label: str) -> LandedState:
        """The state with this MAVSDK label (or enum name); UNDEFINED if there is none."""
        return _LANDED_BY_LABEL.get(str(label), LandedState.UNDEFINED)


_LANDED_LABELS = {LandedState.UNDEFINED: "UNKNOWN", LandedState.TAKEOFF: "TAKING_OFF"}
_LANDED_BY_LABEL = {
    **{s.name: s for s in LandedState},
    **{s.label: s for s in LandedState},
}

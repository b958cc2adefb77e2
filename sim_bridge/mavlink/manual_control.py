"""MANUAL_CONTROL (a joystick over MAVLink) -> the autopilot's manual control input.

PX4 ``mavlink_receiver.cpp`` takes MANUAL_CONTROL as a manual control source when
COM_RC_IN_MODE allows MAVLink (1, 2 or 3); x, y, r are -1000..1000, z 0..1000. No reply.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from sim_bridge.autopilot import Autopilot
from sim_bridge.mavlink.dialect import mavlink
from sim_bridge.mavlink.links import Link

Handler = Callable[[Link, Any, float], None]


class ManualControlInput:
    """Feeds MANUAL_CONTROL to ``autopilot.manual_control``; counts refused messages."""

    def __init__(self, autopilot: Autopilot):
        self.autopilot = autopilot
        self.refused = 0

    def handlers(self) -> dict[int, Handler]:
        """Message id -> handler for MANUAL_CONTROL."""
        return {mavlink.MAVLINK_MSG_ID_MANUAL_CONTROL: self.on_manual_control}

    def on_manual_control(self, link: Link, msg: Any, now: float) -> None:
        """One joystick sample (wall-clock ``now`` for its freshness)."""
        if not self.autopilot.manual_control(now, msg.x, msg.y, msg.z, msg.r):
            self.refused += 1

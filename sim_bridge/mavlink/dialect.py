"""The MAVLink 2 dialect the endpoint speaks (pymavlink ``common``) and its own identity.

Importing this module sets ``MAVLINK20=1`` (pymavlink: MAVLink 2 framing and extension fields)
before pymavlink is imported, so every module of the endpoint takes ``mavlink`` from here.
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import common as mavlink  # noqa: E402

COMP_ID = mavlink.MAV_COMP_ID_AUTOPILOT1
"""The vehicle's component id (MAV_COMP_ID_AUTOPILOT1); its system id is 1 + instance."""

__all__ = ["COMP_ID", "mavlink"]

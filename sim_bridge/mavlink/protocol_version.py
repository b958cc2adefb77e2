"""PROTOCOL_VERSION (#300), which PX4 sends for MAV_CMD_REQUEST_PROTOCOL_VERSION.

The pymavlink dialect the endpoint uses lacks the message, so it is defined here from the
MAVLink definition: version, min_version, max_version (uint16: 200, 100, 200 for MAVLink 2),
spec_version_hash and library_version_hash (uint8[8]); CRC extra 217.
"""

from __future__ import annotations

import struct

from sim_bridge.mavlink.dialect import mavlink

MSG_ID_PROTOCOL_VERSION = 300
_CRC_EXTRA = 217
_PACKER = struct.Struct("<HHH8s8s")


class ProtocolVersionMessage(mavlink.MAVLink_message):
    """PROTOCOL_VERSION, packable by a pymavlink ``MAVLink`` like the dialect's own messages."""

    id = MSG_ID_PROTOCOL_VERSION
    msgname = "PROTOCOL_VERSION"
    fieldnames = ["version", "min_version", "max_version", "spec_version_hash",
                  "library_version_hash"]
    crc_extra = _CRC_EXTRA

    def __init__(self, version: int, min_version: int, max_version: int,
                 spec_version_hash: bytes, library_version_hash: bytes):
        mavlink.MAVLink_message.__init__(self, MSG_ID_PROTOCOL_VERSION, self.msgname)
        self._fieldnames = self.fieldnames
        self.version = version
        self.min_version = min_version
        self.max_version = max_version
        self.spec_version_hash = bytes(spec_version_hash)
        self.library_version_hash = bytes(library_version_hash)

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        """The MAVLink 2 frame (this message does not exist in MAVLink 1)."""
        payload = _PACKER.pack(self.version, self.min_version, self.max_version,
                               self.spec_version_hash, self.library_version_hash)
        return self._pack(mav, _CRC_EXTRA, payload, force_mavlink1=False)

"""MAVLink FTP (FILE_TRANSFER_PROTOCOL) as PX4 SITL answers it for files this vehicle lacks.

The simulator has no file system to offer (no logs, no component metadata, no param.pck), so
every request is answered at once, the way PX4's ``mavlink_ftp.cpp`` answers for a missing
file, instead of letting the client wait for its timeout (MAVProxy's parameter fetch asks for
``@PARAM/param.pck`` first and falls back to PARAM_REQUEST_LIST on the NAK):
ResetSessions and TerminateSession -> ACK; ListDirectory, OpenFileRO/WO, CreateFile,
RemoveFile/Directory, CalcFileCRC32, Rename, Truncate -> NAK FileNotFound; ReadFile,
BurstReadFile, WriteFile (no session can be open) -> NAK InvalidSession; anything else -> NAK
UnknownCommand. Payload layout (MAVLink FTP spec): seq u16, session u8, opcode u8, size u8,
req_opcode u8, burst_complete u8, padding u8, offset u32, data[239].
"""

from __future__ import annotations

import logging
import struct
from collections.abc import Callable
from typing import Any

from sim_bridge.mavlink.dialect import mavlink
from sim_bridge.mavlink.links import Link

log = logging.getLogger("sim_bridge.mavlink")

Handler = Callable[[Link, Any, float], None]

HEADER = struct.Struct("<HBBBBBBI")
PAYLOAD_LEN = 251

# opcodes
TERMINATE_SESSION, RESET_SESSIONS, LIST_DIRECTORY, OPEN_FILE_RO, READ_FILE = 1, 2, 3, 4, 5
CREATE_FILE, WRITE_FILE, REMOVE_FILE, CREATE_DIRECTORY, REMOVE_DIRECTORY = 6, 7, 8, 9, 10
OPEN_FILE_WO, TRUNCATE_FILE, RENAME, CALC_FILE_CRC32, BURST_READ_FILE = 11, 12, 13, 14, 15
ACK, NAK = 128, 129
# NAK error codes
ERR_INVALID_SESSION, ERR_UNKNOWN_COMMAND, ERR_FILE_NOT_FOUND = 4, 7, 10

_NOT_FOUND = frozenset({LIST_DIRECTORY, OPEN_FILE_RO, OPEN_FILE_WO, CREATE_FILE, REMOVE_FILE,
                        CREATE_DIRECTORY, REMOVE_DIRECTORY, TRUNCATE_FILE, RENAME,
                        CALC_FILE_CRC32})
_NEEDS_SESSION = frozenset({READ_FILE, BURST_READ_FILE, WRITE_FILE})


def reply_payload(request: bytes) -> bytes:
    """The 251-byte FTP payload answering ``request`` (the request's payload bytes)."""
    seq, session, opcode, _size, _req, _burst, _pad, offset = HEADER.unpack_from(
        bytes(request).ljust(HEADER.size, b"\0"))
    if opcode in (TERMINATE_SESSION, RESET_SESSIONS):
        out_op, data = ACK, b""
    elif opcode in _NOT_FOUND:
        out_op, data = NAK, bytes([ERR_FILE_NOT_FOUND])
    elif opcode in _NEEDS_SESSION:
        out_op, data = NAK, bytes([ERR_INVALID_SESSION])
    else:
        out_op, data = NAK, bytes([ERR_UNKNOWN_COMMAND])
    head = HEADER.pack((seq + 1) & 0xFFFF, session, out_op, len(data), opcode, 0, 0, offset)
    return (head + data).ljust(PAYLOAD_LEN, b"\0")


class FtpServer:
    """Answers FILE_TRANSFER_PROTOCOL requests on the link they came from."""

    def handlers(self) -> dict[int, Handler]:
        """Message id -> handler for FILE_TRANSFER_PROTOCOL."""
        return {mavlink.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL: self.on_ftp}

    def on_ftp(self, link: Link, msg: Any, now: float) -> None:
        """One FTP request: reply at once (see the module docstring for what)."""
        payload = reply_payload(bytes(msg.payload))
        log.debug("%s: FTP opcode %d -> %d", link.name, bytes(msg.payload)[3], payload[3])
        link.send(mavlink.MAVLink_file_transfer_protocol_message(
            0, msg.get_srcSystem(), msg.get_srcComponent(), list(payload)))

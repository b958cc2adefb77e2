"""MAVLink FTP (FILE_TRANSFER_PROTOCOL) as PX4 answers it, for a few read-only files in memory.

The files are what the vehicle serves (``files``: path -> bytes, e.g. the component metadata
``etc/extras/*.json.xz``); everything else is answered at once the way PX4's
``mavlink_ftp.cpp`` answers for a missing file, instead of letting the client wait for its
timeout (MAVProxy's parameter fetch asks for ``@PARAM/param.pck`` first and falls back to
PARAM_REQUEST_LIST on the NAK).

Opcodes: OpenFileRO on a served file -> ACK with the file size (u32) and a session; ReadFile
-> ACK with up to ``size`` bytes at ``offset`` (NAK EOF past the end); BurstReadFile -> ACKs
of 239 bytes from ``offset`` with sequence numbers counting up, the last marked
``burst_complete`` (at the end of the file, after ``BURST_MAX_PACKETS`` or when the link's
budget runs out: MAVSDK then asks for the next burst from where it got to); TerminateSession
-> ACK; ResetSessions -> ACK (all closed); CalcFileCRC32 on a served file -> ACK with PX4's
CRC32; ListDirectory of a served directory -> ACK with ``F<name>\\t<size>`` / ``D<name>``
entries, NAK EOF past them. Any other path -> NAK FileNotFound; a read on a session that is
not open -> NAK InvalidSession; writing opcodes -> NAK FileNotFound (nothing is writable);
unknown opcodes -> NAK UnknownCommand. Like PX4 there is one session, id 0 (MAVSDK's client
sends session 0 whatever the open returned); an open while it is in use takes it over,
where PX4 would NAK NoSessionsAvailable until it closes (a client that died must not lock
the files out of a simulator that never reboots).

Payload layout (MAVLink FTP spec): seq u16, session u8, opcode u8, size u8, req_opcode u8,
burst_complete u8, padding u8, offset u32, data[239].
"""

from __future__ import annotations

import logging
import struct
from collections.abc import Callable, Mapping
from typing import Any

from sim_bridge.mavlink.dialect import mavlink
from sim_bridge.mavlink.links import Link

log = logging.getLogger("sim_bridge.mavlink")

Handler = Callable[[Link, Any, float], None]

HEADER = struct.Struct("<HBBBBBBI")
PAYLOAD_LEN = 251
DATA_LEN = PAYLOAD_LEN - HEADER.size  # 239
FRAME_BYTES = PAYLOAD_LEN + 3 + 12  # target fields + MAVLink 2 header/CRC
BURST_MAX_PACKETS = 64
SESSION_ID = 0

# opcodes
TERMINATE_SESSION, RESET_SESSIONS, LIST_DIRECTORY, OPEN_FILE_RO, READ_FILE = 1, 2, 3, 4, 5
CREATE_FILE, WRITE_FILE, REMOVE_FILE, CREATE_DIRECTORY, REMOVE_DIRECTORY = 6, 7, 8, 9, 10
OPEN_FILE_WO, TRUNCATE_FILE, RENAME, CALC_FILE_CRC32, BURST_READ_FILE = 11, 12, 13, 14, 15
ACK, NAK = 128, 129
# NAK error codes
ERR_FAIL, ERR_INVALID_SESSION, ERR_EOF, ERR_UNKNOWN_COMMAND, ERR_FILE_NOT_FOUND = 1, 4, 6, 7, 10

_NOT_FOUND = frozenset({OPEN_FILE_WO, CREATE_FILE, REMOVE_FILE, CREATE_DIRECTORY,
                        REMOVE_DIRECTORY, TRUNCATE_FILE, RENAME})


def _crc_table() -> list[int]:
    table = []
    for i in range(256):
        k = i
        for _ in range(8):
            k = (k >> 1) ^ 0xEDB88320 if k & 1 else k >> 1
        table.append(k)
    return table


_CRC_TABLE = _crc_table()


def px4_crc32(data: bytes, crc: int = 0) -> int:
    """PX4's CRC32: MAVLink's table, started at 0, no final inversion (mavlink_ftp.cpp
    CalcFileCRC32 via crc32part; src/lib/component_information/generate_crc.py)."""
    for b in data:
        crc = (crc >> 8) ^ _CRC_TABLE[(crc ^ b) & 0xFF]
    return crc


def _path(data: bytes) -> str:
    """The request's path: up to the first NUL, without a leading slash."""
    return data.split(b"\0", 1)[0].decode("utf-8", "replace").lstrip("/")


def pack(seq: int, session: int, opcode: int, req_opcode: int, offset: int = 0,
         data: bytes = b"", burst_complete: int = 0) -> bytes:
    """One 251-byte FTP payload."""
    head = HEADER.pack(seq & 0xFFFF, session, opcode, len(data), req_opcode, burst_complete, 0,
                       offset & 0xFFFFFFFF)
    return (head + data).ljust(PAYLOAD_LEN, b"\0")


class FtpServer:
    """Answers FILE_TRANSFER_PROTOCOL requests on the link they came from.

    files: returns the served files (path without leading slash -> bytes); None serves none.
    crc32: the CRC CalcFileCRC32 reports (``px4_crc32`` by default).
    """

    def __init__(self, files: Callable[[], Mapping[str, bytes]] | None = None,
                 crc32: Callable[[bytes], int] | None = None):
        self._files = files or (lambda: {})
        self._crc32 = crc32 or px4_crc32
        self._sessions: dict[int, str] = {}

    def handlers(self) -> dict[int, Handler]:
        """Message id -> handler for FILE_TRANSFER_PROTOCOL."""
        return {mavlink.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL: self.on_ftp}

    def on_ftp(self, link: Link, msg: Any, now: float) -> None:
        """One FTP request: one reply, or a burst of them (see the module docstring)."""
        request = bytes(msg.payload).ljust(HEADER.size, b"\0")
        replies = self.replies(request, budget=link.has_budget)
        log.debug("%s: FTP opcode %d -> %d replies", link.name, request[3], len(replies))
        for payload in replies:
            link.send(mavlink.MAVLink_file_transfer_protocol_message(
                0, msg.get_srcSystem(), msg.get_srcComponent(), list(payload)))

    def replies(self, request: bytes, budget: Callable[[int], bool] = lambda n: True
                ) -> list[bytes]:
        """The payloads answering one request payload (``budget(nbytes)``: room on the link)."""
        seq, session, opcode, size, _req, _burst, _pad, offset = HEADER.unpack_from(
            request.ljust(HEADER.size, b"\0"))
        data = request[HEADER.size:HEADER.size + min(size, DATA_LEN)]
        reply_seq = seq + 1

        def ack(body: bytes = b"", sess: int = session, off: int = offset) -> list[bytes]:
            return [pack(reply_seq, sess, ACK, opcode, off, body)]

        def nak(code: int) -> list[bytes]:
            return [pack(reply_seq, session, NAK, opcode, offset, bytes([code]))]

        files = self._files()
        if opcode == TERMINATE_SESSION:
            self._sessions.pop(session, None)
            return ack()
        if opcode == RESET_SESSIONS:
            self._sessions.clear()
            return ack()
        if opcode == OPEN_FILE_RO:
            path = _path(data)
            if path not in files:
                return nak(ERR_FILE_NOT_FOUND)
            sess = self._open(path)
            return ack(struct.pack("<I", len(files[path])), sess, 0)
        if opcode in (READ_FILE, BURST_READ_FILE):
            path = self._sessions.get(session)
            if path is None or path not in files:
                return nak(ERR_INVALID_SESSION)
            content = files[path]
            if offset >= len(content):
                return nak(ERR_EOF)
            if opcode == READ_FILE:
                return ack(content[offset:offset + min(size or DATA_LEN, DATA_LEN)])
            return self._burst(content, offset, reply_seq, session, budget)
        if opcode == CALC_FILE_CRC32:
            path = _path(data)
            if path not in files:
                return nak(ERR_FILE_NOT_FOUND)
            return ack(struct.pack("<I", self._crc32(files[path])), off=0)
        if opcode == LIST_DIRECTORY:
            return self._list(files, _path(data).rstrip("/"), offset, ack, nak)
        if opcode in _NOT_FOUND:
            return nak(ERR_FILE_NOT_FOUND)
        if opcode == WRITE_FILE:
            return nak(ERR_INVALID_SESSION)
        return nak(ERR_UNKNOWN_COMMAND)

    def _open(self, path: str) -> int:
        self._sessions = {SESSION_ID: path}
        return SESSION_ID

    @staticmethod
    def _burst(content: bytes, offset: int, seq: int, session: int,
               budget: Callable[[int], bool]) -> list[bytes]:
        out: list[bytes] = []
        while offset < len(content):
            chunk = content[offset:offset + DATA_LEN]
            last = (offset + len(chunk) >= len(content) or len(out) + 1 >= BURST_MAX_PACKETS
                    or not budget(2 * FRAME_BYTES * (len(out) + 2)))
            out.append(pack(seq, session, ACK, BURST_READ_FILE, offset, chunk, int(last)))
            seq += 1
            offset += len(chunk)
            if last:
                break
        return out

    @staticmethod
    def _list(files: Mapping[str, bytes], directory: str, offset: int,
              ack: Callable[..., list[bytes]], nak: Callable[[int], list[bytes]]) -> list[bytes]:
        prefix = f"{directory}/" if directory else ""
        entries: list[bytes] = []
        seen_dirs: set[str] = set()
        for path in sorted(files):
            if not path.startswith(prefix):
                continue
            rest = path[len(prefix):]
            if "/" in rest:
                sub = rest.split("/", 1)[0]
                if sub not in seen_dirs:
                    seen_dirs.add(sub)
                    entries.append(f"D{sub}".encode() + b"\0")
            else:
                entries.append(f"F{rest}\t{len(files[path])}".encode() + b"\0")
        if not entries and not any(p.startswith(prefix) for p in files):
            return nak(ERR_FILE_NOT_FOUND)
        entries = entries[offset:]
        if not entries:
            return nak(ERR_EOF)
        body = b""
        for entry in entries:
            if len(body) + len(entry) > DATA_LEN:
                break
            body += entry
        return ack(body)


def reply_payload(request: bytes) -> bytes:
    """The (first) 251-byte FTP payload a server without files answers ``request`` with."""
    return FtpServer().replies(bytes(request))[0]

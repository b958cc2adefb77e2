"""The simulator's component information, as PX4 serves it, at the room level (no sockets):
MAV_CMD_REQUEST_MESSAGE(COMPONENT_METADATA) -> an mftp:// URI and CRC; the MAVLink FTP
download (open, burst and plain reads, terminate) of the general file and of the parameter
file it lists gives xz-compressed JSON in PX4's parameter metadata shape, covering every
parameter the vehicle has; the CRCs are PX4's over the bytes served. Also the messages'
MAVLink 2 frames and the FTP error answers."""

from __future__ import annotations

import json
import lzma
import struct
import types
import zlib

import jsonschema
import pytest

from airframe.param_meta import PARAM_META
from gcs.params.metadata import parse_px4_metadata
from sim_bridge.mavlink import ftp
from sim_bridge.mavlink.component_metadata import (
    GENERAL_URI,
    ComponentMetadataMessage,
    load_metadata_source,
)
from sim_bridge.mavlink.config import BridgeConfig
from sim_bridge.mavlink.dialect import mavlink
from sim_bridge.mavlink.endpoint import MavlinkBridge

# The shape of PX4's parameter metadata (mavlink component_metadata parameter schema, written
# out here): required name + type, no keys beyond the documented ones.
PARAM_ITEM = {
    "type": "object",
    "required": ["name", "type"],
    "additionalProperties": False,
    "properties": {
        "name": {"type": "string", "pattern": r"^[\.\-a-zA-Z0-9_\{\}]{1,16}$"},
        "type": {"enum": ["Uint8", "Int8", "Uint16", "Int16", "Uint32", "Int32", "Float"]},
        "shortDesc": {"type": "string"}, "longDesc": {"type": "string"},
        "units": {"type": "string"}, "default": {"type": "number"},
        "decimalPlaces": {"type": "integer", "minimum": 0}, "min": {"type": "number"},
        "max": {"type": "number"}, "increment": {"type": "number"},
        "rebootRequired": {"type": "boolean"}, "group": {"type": "string"},
        "category": {"type": "string"}, "volatile": {"type": "boolean"},
        "values": {"type": "array", "items": {
            "type": "object", "required": ["value", "description"],
            "properties": {"value": {"type": "number"}, "description": {"type": "string"}}}},
        "bitmask": {"type": "array", "items": {
            "type": "object", "required": ["index", "description"],
            "properties": {"index": {"type": "integer"}, "description": {"type": "string"}}}},
    },
}
PARAM_SCHEMA = {"type": "object", "required": ["version", "parameters"],
                "properties": {"version": {"type": "integer"},
                               "parameters": {"type": "array", "items": PARAM_ITEM}}}
GENERAL_SCHEMA = {
    "type": "object", "required": ["version", "metadataTypes"],
    "properties": {"version": {"const": 1}, "metadataTypes": {"type": "array", "items": {
        "type": "object", "required": ["type", "uri"],
        "properties": {"type": {"type": "integer"}, "uri": {"type": "string"},
                       "fileCrc": {"type": "integer", "minimum": 0,
                                   "maximum": 0xFFFFFFFF}}}}},
}


class FakeLink:
    """Collects what a room sends (a Link with unlimited budget)."""

    name = "test"

    def __init__(self):
        self.sent: list = []
        self.stats = types.SimpleNamespace(commands=0)

    def send(self, msg) -> None:
        self.sent.append(msg)

    def has_budget(self, nbytes: int) -> bool:
        return True


@pytest.fixture(scope="module")
def bridge():
    b = MavlinkBridge(BridgeConfig())
    yield b
    b.close()


def _request(seq: int, session: int, opcode: int, offset: int = 0, data: bytes = b"",
             size: int | None = None) -> bytes:
    head = ftp.HEADER.pack(seq, session, opcode, len(data) if size is None else size, 0, 0, 0,
                           offset)
    return (head + data).ljust(ftp.PAYLOAD_LEN, b"\0")


def _fields(payload: bytes) -> tuple:
    return ftp.HEADER.unpack_from(payload)


def download(server: ftp.FtpServer, path: str, burst: bool = True) -> bytes:
    """A client as MAVSDK's: open, bursts (or plain reads) to the size, terminate."""
    (opened,) = server.replies(_request(1, 0, ftp.OPEN_FILE_RO, data=path.encode() + b"\0"))
    seq_r, session, op, size, req, *_ = _fields(opened)
    assert (seq_r, op, req, size) == (2, ftp.ACK, ftp.OPEN_FILE_RO, 4)
    total = struct.unpack_from("<I", opened, ftp.HEADER.size)[0]
    out, seq = b"", 2
    while len(out) < total:
        opcode = ftp.BURST_READ_FILE if burst else ftp.READ_FILE
        replies = server.replies(_request(seq, session, opcode, len(out), size=239))
        seqs = [_fields(r)[0] for r in replies]
        assert seqs == list(range(seq + 1, seq + 1 + len(replies)))  # distinct, counting up
        for r in replies:
            _s, _sess, op, n, req, complete, _p, offset = _fields(r)
            assert (op, req, offset) == (ftp.ACK, opcode, len(out))
            out += r[ftp.HEADER.size:ftp.HEADER.size + n]
        if burst:
            assert [_fields(r)[5] for r in replies][-1] == 1  # the last one completes it
        seq += 1
    (end,) = server.replies(_request(seq, session, ftp.TERMINATE_SESSION))
    assert _fields(end)[2] == ftp.ACK
    return out


def test_component_metadata_answers_the_request_with_an_mftp_uri(bridge):
    link = FakeLink()
    cmd = mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
                                               397, 0, 0, 0, 0, 0, 0)
    cmd._header = mavlink.MAVLink_header(cmd.id, srcSystem=255, srcComponent=190)
    bridge.component_metadata.on_command_long(link, cmd, 0.0)
    meta, ack = link.sent
    assert meta.msgname == "COMPONENT_METADATA" and meta.uri == GENERAL_URI
    assert meta.uri == "mftp://etc/extras/component_general.json.xz"  # PX4's own URI
    assert ack.command == mavlink.MAV_CMD_REQUEST_MESSAGE and ack.result == 0
    assert ack.target_system == 255 and ack.target_component == 190
    general = bridge.component_metadata.files()["etc/extras/component_general.json.xz"]
    assert meta.file_crc == ftp.px4_crc32(general)
    # The older COMPONENT_INFORMATION points at the same file.
    link.sent.clear()
    cmd.param1 = 395
    bridge.component_metadata.on_command_long(link, cmd, 0.0)
    info = link.sent[0]
    assert info.general_metadata_uri == GENERAL_URI
    assert info.general_metadata_file_crc == meta.file_crc
    # Other requests still reach the command room (AUTOPILOT_VERSION).
    link.sent.clear()
    cmd.param1 = mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION
    bridge.component_metadata.on_command_long(link, cmd, 0.0)
    assert [m.get_type() for m in link.sent] == ["AUTOPILOT_VERSION", "COMMAND_ACK"]
    assert link.stats.commands == 3


def test_the_message_frames_are_mavlink2_with_the_definition_crc_extra():
    mav = mavlink.MAVLink(None, 1, 1)
    frame = ComponentMetadataMessage(1234, 0xDEADBEEF, GENERAL_URI).pack(mav)
    assert frame[0] == 0xFD and int.from_bytes(frame[7:10], "little") == 397
    n = frame[1]
    payload = frame[10:10 + n].ljust(108, b"\0")
    boot, crc, uri = struct.unpack("<II100s", payload)
    assert (boot, crc, uri.rstrip(b"\0").decode()) == (1234, 0xDEADBEEF, GENERAL_URI)
    # X.25 over header + payload + crc_extra 182 (the MAVLink definition's) checks out.
    from pymavlink.generator.mavcrc import x25crc
    c = x25crc(frame[1:10 + n])
    c.accumulate(bytes([182]))
    assert int.from_bytes(frame[10 + n:12 + n], "little") == c.crc


def test_ftp_download_gives_px4_shaped_metadata_for_every_vehicle_parameter(bridge):
    server = bridge.ftp
    general_xz = download(server, "etc/extras/component_general.json.xz")
    assert general_xz[:6] == b"\xfd7zXZ\x00"  # an xz stream, as PX4's .json.xz
    general = json.loads(lzma.decompress(general_xz))
    jsonschema.validate(general, GENERAL_SCHEMA)
    (ptype,) = general["metadataTypes"]
    assert ptype["type"] == 1 and ptype["uri"] == "mftp://etc/extras/parameters.json.xz"
    param_xz = download(server, ptype["uri"].removeprefix("mftp://"))
    assert ptype["fileCrc"] == ftp.px4_crc32(param_xz)
    # the plain ReadFile path gives the same bytes
    assert download(server, "/etc/extras/parameters.json.xz", burst=False) == param_xz
    doc = json.loads(lzma.decompress(param_xz))
    jsonschema.validate(doc, PARAM_SCHEMA)
    names = [p["name"] for p in doc["parameters"]]
    assert names == bridge.params.names()  # every parameter, in the vehicle's index order
    by = {p["name"]: p for p in doc["parameters"]}
    assert by["MPC_XY_CRUISE"]["units"] == "m/s" and by["MPC_XY_CRUISE"]["min"] == 3.0
    assert {"value": 5, "description": "Hold mode"} in by["COM_OBL_RC_ACT"]["values"]
    assert by["COM_DLL_EXCEPT"]["bitmask"][2] == {"index": 2, "description": "Offboard"}
    assert parse_px4_metadata(lzma.decompress(param_xz))["MPC_XY_CRUISE"].max == 20.0


def test_px4_crc32_is_the_inverse_free_ieee_crc():
    data = b"123456789"
    # zlib's CRC-32 starts from all ones and inverts at the end; PX4's does neither.
    assert (~ftp.px4_crc32(data, 0xFFFFFFFF)) & 0xFFFFFFFF == zlib.crc32(data) == 0xCBF43926
    assert ftp.px4_crc32(b"") == 0


def test_the_metadata_file_agrees_with_the_built_in_table():
    source = load_metadata_source()
    assert set(source) == set(PARAM_META)
    for name, meta in PARAM_META.items():
        entry = source[name]
        assert entry["type"] == ("Int32" if meta.is_int else "Float"), name
        assert entry["default"] == meta.default, name
        assert entry.get("min") == meta.min and entry.get("max") == meta.max, name
        assert entry.get("units", "") == meta.unit, name
        if meta.values is not None and "values" in entry:
            assert {v["value"] for v in entry["values"]} == set(meta.values), name


def test_ftp_errors_are_answered_at_once():
    server = ftp.FtpServer(lambda: {"a/b.txt": b"x" * 500})

    def one(req: bytes) -> tuple:
        (r,) = server.replies(req)
        return _fields(r)[2], r[ftp.HEADER.size]

    assert one(_request(1, 0, ftp.OPEN_FILE_RO, data=b"@PARAM/param.pck\0")) == (
        ftp.NAK, ftp.ERR_FILE_NOT_FOUND)
    assert one(_request(1, 0, ftp.READ_FILE, size=10)) == (ftp.NAK, ftp.ERR_INVALID_SESSION)
    assert one(_request(1, 0, ftp.CREATE_FILE, data=b"x\0")) == (ftp.NAK, ftp.ERR_FILE_NOT_FOUND)
    assert one(_request(1, 0, 99)) == (ftp.NAK, ftp.ERR_UNKNOWN_COMMAND)
    (opened,) = server.replies(_request(1, 0, ftp.OPEN_FILE_RO, data=b"a/b.txt\0"))
    assert one(_request(2, 0, ftp.READ_FILE, offset=500, size=10)) == (ftp.NAK, ftp.ERR_EOF)
    (crc,) = server.replies(_request(3, 0, ftp.CALC_FILE_CRC32, data=b"a/b.txt\0"))
    assert struct.unpack_from("<I", crc, ftp.HEADER.size)[0] == ftp.px4_crc32(b"x" * 500)
    (listing,) = server.replies(_request(4, 0, ftp.LIST_DIRECTORY, data=b"a\0"))
    assert listing[ftp.HEADER.size:ftp.HEADER.size + _fields(listing)[3]] == b"Fb.txt\t500\0"
    assert one(_request(5, 0, ftp.LIST_DIRECTORY, offset=1, data=b"a\0")) == (
        ftp.NAK, ftp.ERR_EOF)
    # a burst stops where the link's budget ends, marked complete; the client asks again
    replies = server.replies(_request(6, 0, ftp.BURST_READ_FILE, size=239),
                             budget=lambda n: n <= 4 * ftp.FRAME_BYTES)
    assert [_fields(r)[5] for r in replies] == [0, 1]
    # without files: the old answers (MAVProxy's param.pck probe gets its NAK at once)
    assert _fields(ftp.reply_payload(_request(1, 0, ftp.OPEN_FILE_RO, data=b"x\0")))[2] == ftp.NAK

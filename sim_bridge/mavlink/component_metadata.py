"""Component information as PX4 serves it: COMPONENT_METADATA -> an mftp:// general file.

PX4 (src/modules/mavlink/streams/COMPONENT_METADATA.hpp) answers MAV_CMD_REQUEST_MESSAGE for
COMPONENT_METADATA (#397) with ``uri = "mftp://etc/extras/component_general.json.xz"`` and the
file's CRC; the general file (src/lib/component_information/generate_component_general.py) is
``{"version": 1, "metadataTypes": [{"type": 1, "uri": "mftp://etc/extras/parameters.json.xz",
"fileCrc": ...}]}`` and the parameter file is PX4's parameter metadata JSON
(``{"version": 1, "parameters": [{"name", "type", "default", "group", "shortDesc", ...}]}``),
both xz-compressed and downloaded over MAVLink FTP (``ftp.FtpServer`` serves ``files()``).
CRCs are PX4's (MAVLink's CRC32 table from 0, no final inversion) of the bytes served.
MAVSDK's component_metadata plugin and QGroundControl read exactly this.

The older COMPONENT_INFORMATION (#395, what QGC asked for before #397) carries the same
general-file URI and CRC. Neither message is in the pymavlink dialect the endpoint uses, so
both are defined here from the MAVLink definitions (CRC extra 182 and 0).

The parameter facts come from ``firmware_params/parameters.json`` (PX4's format, groups,
enum labels and bounds as PX4 defines them); the file served lists exactly the parameters
this vehicle has, in its parameter order, and a parameter the JSON lacks is served with its
name and type only (as a PX4 build without its description would).
"""

from __future__ import annotations

import json
import logging
import lzma
import struct
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from airframe.params import ParamType
from sim_bridge.autopilot import CommandResult
from sim_bridge.mavlink.dialect import COMP_ID, mavlink
from sim_bridge.mavlink.ftp import px4_crc32
from sim_bridge.mavlink.links import Link

log = logging.getLogger("sim_bridge.mavlink")

Handler = Callable[[Link, Any, float], None]

MSG_ID_COMPONENT_INFORMATION = 395
MSG_ID_COMPONENT_METADATA = 397
COMP_METADATA_TYPE_PARAMETER = 1

GENERAL_PATH = "etc/extras/component_general.json.xz"
PARAMETERS_PATH = "etc/extras/parameters.json.xz"
GENERAL_URI = f"mftp://{GENERAL_PATH}"
PARAMETERS_URI = f"mftp://{PARAMETERS_PATH}"
METADATA_SOURCE = Path(__file__).resolve().parents[2] / "firmware_params" / "parameters.json"


class _UriMessage(mavlink.MAVLink_message):
    """Base for the two messages pymavlink lacks; ``pack`` gives the MAVLink 2 frame of the
    payload each subclass's ``_body()`` packs."""

    crc_extra = 0

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        """The MAVLink 2 frame (neither message exists in MAVLink 1)."""
        return self._pack(mav, self.crc_extra, self._body(),  # type: ignore[attr-defined]
                          force_mavlink1=False)


class ComponentMetadataMessage(_UriMessage):
    """COMPONENT_METADATA (#397): time_boot_ms, file_crc, uri[100]; CRC extra 182."""

    id = MSG_ID_COMPONENT_METADATA
    msgname = "COMPONENT_METADATA"
    fieldnames = ["time_boot_ms", "file_crc", "uri"]
    crc_extra = 182

    def __init__(self, time_boot_ms: int, file_crc: int, uri: str):
        mavlink.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self.time_boot_ms, self.file_crc, self.uri = time_boot_ms, file_crc, uri

    def _body(self) -> bytes:
        return struct.pack("<II100s", self.time_boot_ms & 0xFFFFFFFF, self.file_crc,
                           self.uri.encode("ascii")[:99])


class ComponentInformationMessage(_UriMessage):
    """COMPONENT_INFORMATION (#395): time_boot_ms, general_metadata_file_crc,
    peripherals_metadata_file_crc, general_metadata_uri[100], peripherals_metadata_uri[100];
    CRC extra 0."""

    id = MSG_ID_COMPONENT_INFORMATION
    msgname = "COMPONENT_INFORMATION"
    fieldnames = ["time_boot_ms", "general_metadata_file_crc", "peripherals_metadata_file_crc",
                  "general_metadata_uri", "peripherals_metadata_uri"]
    crc_extra = 0

    def __init__(self, time_boot_ms: int, general_crc: int, general_uri: str):
        mavlink.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self.time_boot_ms = time_boot_ms
        self.general_metadata_file_crc = general_crc
        self.peripherals_metadata_file_crc = 0
        self.general_metadata_uri = general_uri
        self.peripherals_metadata_uri = ""

    def _body(self) -> bytes:
        return struct.pack("<III100s100s", self.time_boot_ms & 0xFFFFFFFF,
                           self.general_metadata_file_crc, 0,
                           self.general_metadata_uri.encode("ascii")[:99], b"")


def load_metadata_source(path: Path = METADATA_SOURCE) -> dict[str, dict[str, Any]]:
    """firmware_params/parameters.json as name -> PX4 parameter entry."""
    doc = json.loads(path.read_text(encoding="utf-8"))
    return {p["name"]: p for p in doc["parameters"]}


def parameter_metadata(params: Any, source: Mapping[str, dict[str, Any]]) -> dict[str, Any]:
    """PX4's parameter metadata document for the parameters in ``params`` (a ParamSet)."""
    entries = []
    for name, _value, ptype in params.entries():
        entry = source.get(name)
        if entry is None:
            entry = {"name": name, "type": "Int32" if ptype is ParamType.INT32 else "Float"}
        entries.append(dict(entry))
    return {"version": 1, "parameters": entries}


def _xz(doc: dict[str, Any]) -> bytes:
    text = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    return lzma.compress(text, format=lzma.FORMAT_XZ, preset=6)


class ComponentMetadataServer:
    """Serves COMPONENT_METADATA / COMPONENT_INFORMATION and the files they point at.

    params: the vehicle's ParamSet (its names and types decide the parameter file, built
    once: PX4's metadata is static from boot); boot_ms: the vehicle's boot clock [ms];
    commands: the command room, which handles every other COMMAND_LONG / COMMAND_INT.
    """

    def __init__(self, params: Any, boot_ms: Callable[[], int], commands: Any,
                 source: Mapping[str, dict[str, Any]] | None = None):
        self.commands = commands
        self.boot_ms = boot_ms
        meta = parameter_metadata(params, source if source is not None
                                  else load_metadata_source())
        param_file = _xz(meta)
        general = {"version": 1, "metadataTypes": [{
            "type": COMP_METADATA_TYPE_PARAMETER, "uri": PARAMETERS_URI,
            "fileCrc": px4_crc32(param_file)}]}
        general_file = _xz(general)
        self.general_crc = px4_crc32(general_file)
        self._files = {GENERAL_PATH: general_file, PARAMETERS_PATH: param_file}
        self.requests = 0

    def files(self) -> Mapping[str, bytes]:
        """Path (no leading slash) -> file bytes, for the FTP server."""
        return self._files

    def handlers(self) -> dict[int, Handler]:
        """COMMAND_LONG / COMMAND_INT: the two message requests here, the rest to commands."""
        return {
            mavlink.MAVLINK_MSG_ID_COMMAND_LONG: self.on_command_long,
            mavlink.MAVLINK_MSG_ID_COMMAND_INT: self.on_command_int,
        }

    def message(self, msg_id: int) -> _UriMessage | None:
        """The message answering a request for ``msg_id`` (None for other messages)."""
        if msg_id == MSG_ID_COMPONENT_METADATA:
            return ComponentMetadataMessage(self.boot_ms(), self.general_crc, GENERAL_URI)
        if msg_id == MSG_ID_COMPONENT_INFORMATION:
            return ComponentInformationMessage(self.boot_ms(), self.general_crc, GENERAL_URI)
        return None

    def _maybe_answer(self, link: Link, msg: Any, param1: float) -> bool:
        if msg.command != mavlink.MAV_CMD_REQUEST_MESSAGE:
            return False
        reply = self.message(int(param1))
        if reply is None:
            return False
        self.requests += 1
        link.stats.commands += 1
        link.send(reply)  # the message, then the ACK, as PX4's request_message() does
        link.send(mavlink.MAVLink_command_ack_message(
            msg.command, int(CommandResult.ACCEPTED), 0, 0, msg.get_srcSystem(),
            msg.get_srcComponent()))
        log.info("%s: %s sent (uri %s)", link.name, reply.msgname, GENERAL_URI)
        return True

    def on_command_long(self, link: Link, msg: Any, now: float) -> None:
        """COMMAND_LONG: ours if it requests #395/#397, else the command room's."""
        if msg.target_component in (0, COMP_ID) and self._maybe_answer(link, msg, msg.param1):
            return
        self.commands.on_command_long(link, msg, now)

    def on_command_int(self, link: Link, msg: Any, now: float) -> None:
        """COMMAND_INT: as COMMAND_LONG."""
        if msg.target_component in (0, COMP_ID) and self._maybe_answer(link, msg, msg.param1):
            return
        self.commands.on_command_int(link, msg, now)

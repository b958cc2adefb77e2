"""Parameter metadata as a ground station shows it: PX4's parameter metadata JSON, or the table.

The vehicle's own metadata (COMP_METADATA_TYPE_PARAMETER, the file PX4 generates from its
module.yaml / params.c definitions: ``{"version", "parameters": [{"name", "type", "default",
"group", "shortDesc", "longDesc", "units", "min", "max", "decimalPlaces", "increment",
"rebootRequired", "values": [{"value", "description"}], "bitmask": [{"index",
"description"}]}]}``, see mavlink/component_metadata/parameter.schema.json) is what QGC shows.
``parse_px4_metadata`` reads it strictly (bounded: a hostile file is refused with a located
reason, never half-read); ``table_metadata`` is the built-in fallback (airframe.param_meta)
used only when no vehicle metadata is available. A parameter neither knows is "unknown":
shown with its value and type, never hidden.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any

from airframe.param_meta import PARAM_META, ParamType

MAX_METADATA_BYTES = 8 * 1024 * 1024
"""A parameter metadata file larger than this is refused (PX4's full file is about 1 MB)."""
MAX_PARAMETERS = 20_000
_TYPES = {"Int32": ParamType.INT32, "Float": ParamType.REAL32, "Uint8": ParamType.INT32,
          "Int8": ParamType.INT32, "Uint16": ParamType.INT32, "Int16": ParamType.INT32,
          "Uint32": ParamType.INT32}
_GROUP_BY_PREFIX = (
    ("MPC_", "Multicopter Position Control"), ("MC_", "Multicopter Attitude/Rate Control"),
    ("COM_", "Commander"), ("NAV_", "Commander"), ("GF_", "Geofence"), ("RTL_", "Return Mode"),
    ("MIS_", "Mission"), ("LNDMC_", "Land Detector"), ("CA_", "Geometry"),
    ("PWM_", "Actuator Outputs"), ("BAT", "Battery Calibration"), ("MAV_", "MAVLink"),
    ("SDLOG_", "SD Logging"), ("SYS_", "System"), ("IMU_", "Sensors"),
)


class MetadataError(ValueError):
    """A metadata file that is not PX4's parameter metadata; the message says where."""


@dataclass(frozen=True)
class ParamInfo:
    """What the screen shows about one parameter besides its value.

    type: MAV_PARAM_TYPE (INT32 / REAL32); default/min/max in the parameter's units (None where
    the metadata gives none); values: enum codes -> label; bitmask: bit index -> label.
    """

    name: str
    type: ParamType | None
    group: str = "Unknown"
    short_desc: str = ""
    long_desc: str = ""
    units: str = ""
    default: float | int | None = None
    min: float | None = None
    max: float | None = None
    decimal_places: int | None = None
    increment: float | None = None
    reboot_required: bool = False
    values: dict[int, str] = field(default_factory=dict)
    bitmask: dict[int, str] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready (type by name, enum/bitmask as lists)."""
        out = asdict(self)
        out["type"] = None if self.type is None else self.type.name
        out["values"] = [{"value": k, "description": v} for k, v in self.values.items()]
        out["bitmask"] = [{"index": k, "description": v} for k, v in self.bitmask.items()]
        return out


@dataclass(frozen=True)
class MetadataSet:
    """Metadata by name and where it came from ('vehicle' or 'table'), with a note why."""

    params: dict[str, ParamInfo]
    source: str
    note: str = ""

    def get(self, name: str) -> ParamInfo | None:
        """The metadata of ``name`` (None: unknown to this source)."""
        return self.params.get(name)


def _num(entry: dict[str, Any], key: str, where: str) -> float | None:
    v = entry.get(key)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise MetadataError(f"{where}.{key}: not a finite number")
    return float(v)


def _text(entry: dict[str, Any], key: str, where: str, limit: int = 4000) -> str:
    v = entry.get(key, "")
    if not isinstance(v, str):
        raise MetadataError(f"{where}.{key}: not a string")
    return v[:limit]


def _labels(entry: dict[str, Any], key: str, index_key: str, where: str) -> dict[int, str]:
    items = entry.get(key) or []
    if not isinstance(items, list) or len(items) > 1024:
        raise MetadataError(f"{where}.{key}: not a list (of at most 1024 entries)")
    out: dict[int, str] = {}
    for i, item in enumerate(items):
        if not isinstance(item, dict):
            raise MetadataError(f"{where}.{key}[{i}]: not an object")
        code = _num(item, index_key, f"{where}.{key}[{i}]")
        if code is None or not code.is_integer():
            raise MetadataError(f"{where}.{key}[{i}].{index_key}: not an integer")
        out[int(code)] = _text(item, "description", f"{where}.{key}[{i}]", 200)
    return out


def parse_px4_metadata(raw: bytes | str) -> dict[str, ParamInfo]:
    """PX4's parameter metadata JSON -> name -> ParamInfo; MetadataError names the fault."""
    if len(raw) > MAX_METADATA_BYTES:
        raise MetadataError(f"metadata file over {MAX_METADATA_BYTES} bytes")
    try:
        doc = json.loads(raw)
    except (ValueError, RecursionError) as exc:
        raise MetadataError(f"not JSON: {exc}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("parameters"), list):
        raise MetadataError("parameters: missing (not PX4 parameter metadata)")
    entries = doc["parameters"]
    if len(entries) > MAX_PARAMETERS:
        raise MetadataError(f"parameters: more than {MAX_PARAMETERS}")
    out: dict[str, ParamInfo] = {}
    for i, e in enumerate(entries):
        where = f"parameters[{i}]"
        if not isinstance(e, dict):
            raise MetadataError(f"{where}: not an object")
        name = e.get("name")
        if not isinstance(name, str) or not 0 < len(name) <= 16:
            raise MetadataError(f"{where}.name: not a parameter name")
        ptype = _TYPES.get(e.get("type"))  # type: ignore[arg-type]
        if ptype is None:
            raise MetadataError(f"{where}.type: {str(e.get('type'))[:20]!r} is not a PX4 type")
        default = _num(e, "default", where)
        dp = _num(e, "decimalPlaces", where)
        out[name] = ParamInfo(
            name=name, type=ptype, group=_text(e, "group", where, 100) or "Other",
            short_desc=_text(e, "shortDesc", where, 300), long_desc=_text(e, "longDesc", where),
            units=_text(e, "units", where, 40),
            default=(int(default) if ptype is ParamType.INT32 and default is not None
                     else default),
            min=_num(e, "min", where), max=_num(e, "max", where),
            decimal_places=None if dp is None else int(max(0, min(dp, 9))),
            increment=_num(e, "increment", where),
            reboot_required=bool(e.get("rebootRequired", False)),
            values=_labels(e, "values", "value", where),
            bitmask=_labels(e, "bitmask", "index", where),
        )
    return out


def table_group(name: str) -> str:
    """A group for a table parameter, from its PX4 prefix."""
    for prefix, group in _GROUP_BY_PREFIX:
        if name.startswith(prefix):
            return group
    return "Other"


def table_metadata(note: str = "built-in table (no vehicle metadata)") -> MetadataSet:
    """airframe.param_meta as a MetadataSet (the offline fallback)."""
    out = {}
    for name, m in PARAM_META.items():
        out[name] = ParamInfo(
            name=name, type=m.type, group=table_group(name), short_desc=m.description,
            units=m.unit, default=m.default, min=m.min, max=m.max,
            values={v: str(v) for v in (m.values or ())},
        )
    return MetadataSet(out, "table", note)


def check_value(info: ParamInfo | None, name: str, value: Any,
                vehicle_type: ParamType) -> float | int:
    """``value`` for ``name`` as it may be written, or MetadataError with the reason.

    The type is the vehicle's (PARAM_VALUE's); INT32 needs an integer that fits; REAL32 a
    finite number; the metadata's min/max and enum codes bound it where it gives them.
    """
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MetadataError(f"{name}: {str(value)[:40]!r} is not a number")
    if not math.isfinite(value):
        raise MetadataError(f"{name}: {value} is not finite")
    out: float | int
    if vehicle_type is ParamType.INT32:
        if not float(value).is_integer():
            raise MetadataError(f"{name} is an integer parameter (INT32); {value} is not")
        out = int(value)
        if not -(2**31) <= out < 2**31:
            raise MetadataError(f"{name}: {out} does not fit in INT32")
    else:
        out = float(value)
    if info is None:
        return out
    unit = f" {info.units}" if info.units else ""
    tol = 1e-6
    if info.min is not None and out < info.min - tol * max(1.0, abs(info.min)):
        raise MetadataError(f"{name}: {out}{unit} is below the minimum {info.min:g}{unit}")
    if info.max is not None and out > info.max + tol * max(1.0, abs(info.max)):
        raise MetadataError(f"{name}: {out}{unit} is above the maximum {info.max:g}{unit}")
    if info.values and vehicle_type is ParamType.INT32 and int(out) not in info.values:
        allowed = ", ".join(f"{k} ({v})" if v != str(k) else str(k)
                            for k, v in info.values.items())
        raise MetadataError(f"{name}: {out} is not one of {allowed}")
    return out

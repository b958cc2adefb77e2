"""PX4 parameter sets and the QGroundControl tab-separated .params file format.

A file line is `vehicle_id<TAB>component_id<TAB>NAME<TAB>value<TAB>type` where type is the
MAVLink MAV_PARAM_TYPE (6 INT32, 9 REAL32); lines starting with `#` are comments. The same
files drive the simulator (sim_bridge) and a real PX4 (gcs params upload).
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from airframe.param_meta import PARAM_META, ParamMeta, ParamType
from common.atomic_write import atomic_write_text

__all__ = [
    "ParamDiff",
    "ParamError",
    "ParamFileError",
    "ParamSet",
    "ParamType",
    "available_param_vehicles",
    "default_param_path",
    "diff_params",
    "float_bits_to_int32",
    "int32_to_float_bits",
    "load_param_file",
    "load_vehicle_params",
    "save_param_file",
    "to_float32",
    "values_equal",
]

PARAM_DIR = Path(__file__).resolve().parents[1] / "firmware_params"
MAX_NAME_LEN = 16  # MAVLink param_id is char[16]
_NAME_RE = re.compile(r"^[A-Za-z0-9_]+$")
_INT32_MIN, _INT32_MAX = -(2**31), 2**31 - 1


class ParamError(ValueError):
    """A parameter name, value or type is invalid; the message says which and why."""


class ParamFileError(ParamError):
    """A .params file has problems; `.problems` is a list of (line_number, message)."""

    def __init__(self, path: Path | str, problems: list[tuple[int, str]]):
        self.path = Path(path)
        self.problems = list(problems)
        lines = [f"{self.path}:{ln}: {msg}" for ln, msg in self.problems]
        n = len(self.problems)
        super().__init__(f"{n} problem{'s' if n != 1 else ''} in {self.path}:\n" + "\n".join(lines))


# ---------------------------------------------------------------------------------------------
# PX4 wire encoding helpers


def int32_to_float_bits(i: int) -> float:
    """The float whose IEEE-754 single bits equal the int32 `i` (PX4 bytewise PARAM_VALUE)."""
    if not (_INT32_MIN <= int(i) <= _INT32_MAX):
        raise ParamError(f"{i} does not fit in INT32")
    return struct.unpack("<f", struct.pack("<i", int(i)))[0]


def float_bits_to_int32(f: float) -> int:
    """The int32 whose bits are those of the single-precision float `f` (inverse of above)."""
    return struct.unpack("<i", struct.pack("<f", f))[0]


def to_float32(x: float) -> float:
    """`x` rounded to IEEE-754 single precision (what a REAL32 parameter can hold)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def values_equal(a: float | int, b: float | int, param_type: ParamType) -> bool:
    """True if two parameter values are the same once stored as `param_type`."""
    if param_type is ParamType.INT32:
        return int(a) == int(b)
    return to_float32(float(a)) == to_float32(float(b))


# ---------------------------------------------------------------------------------------------
# Validation


def _range_tol(bound: float) -> float:
    # Values read back as float32 may sit a hair outside a decimal bound (0.01 -> 0.0099999998).
    return 1e-6 * max(1.0, abs(bound))


def check_value(
    name: str, value: object, param_type: ParamType | None = None, meta: ParamMeta | None = None,
    *, check_range: bool = True,
) -> tuple[float | int, ParamType]:
    """Validate one value; returns (normalised value, type) or raises ParamError.

    `param_type` is the type the caller claims (file column, vehicle report); it must match the
    metadata's type when both are known. INT32 values must be integral and fit in 32 bits; REAL32
    values must be finite; known ranges and enum codes are enforced unless `check_range` is
    False (then any finite value of the right type is accepted).
    """
    meta = meta if meta is not None else PARAM_META.get(name)
    if not check_range:
        if param_type is None and meta is not None:
            param_type = meta.type
        meta = None
    if meta is not None and param_type is not None and param_type is not meta.type:
        raise ParamError(
            f"{name}: type {param_type.name} ({int(param_type)}) but PX4 defines it as "
            f"{meta.type.name} ({int(meta.type)})"
        )
    ptype = meta.type if meta is not None else param_type
    if ptype is None:
        raise ParamError(f"{name}: unknown parameter and no type given")
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParamError(f"{name}: value {value!r} is not a number")
    if ptype is ParamType.INT32:
        if isinstance(value, float):
            if not (math.isfinite(value) and value.is_integer()):
                raise ParamError(f"{name}: INT32 parameter needs an integer, got {value!r}")
            value = int(value)
        if not (_INT32_MIN <= value <= _INT32_MAX):
            raise ParamError(f"{name}: {value} does not fit in INT32")
        out: float | int = int(value)
    else:
        out = float(value)
        if not math.isfinite(out):
            raise ParamError(f"{name}: value {value!r} is not finite")
    if meta is not None:
        unit = f" {meta.unit}" if meta.unit else ""
        if meta.min is not None and out < meta.min - _range_tol(meta.min):
            raise ParamError(
                f"{name}: {out}{unit} is below the PX4 minimum {meta.min}{unit} "
                f"(range {_fmt_range(meta)})"
            )
        if meta.max is not None and out > meta.max + _range_tol(meta.max):
            raise ParamError(
                f"{name}: {out}{unit} is above the PX4 maximum {meta.max}{unit} "
                f"(range {_fmt_range(meta)})"
            )
        if meta.values is not None and int(out) not in meta.values:
            allowed = ", ".join(str(v) for v in meta.values)
            raise ParamError(f"{name}: {out} is not one of the allowed values {allowed}")
    return out, ptype


def _fmt_range(meta: ParamMeta) -> str:
    lo = "-inf" if meta.min is None else f"{meta.min:g}"
    hi = "inf" if meta.max is None else f"{meta.max:g}"
    return f"{lo} .. {hi}"


def check_name(name: str) -> None:
    """Raise ParamError unless `name` is a syntactically valid MAVLink parameter id."""
    if not name or len(name) > MAX_NAME_LEN or not _NAME_RE.match(name):
        raise ParamError(
            f"invalid parameter name {name!r}: 1-{MAX_NAME_LEN} characters of A-Z, 0-9, _"
        )


# ---------------------------------------------------------------------------------------------
# ParamSet


class ParamSet:
    """Ordered mapping parameter name -> (value, MAVLink type), validated against metadata.

    Order is insertion order (file order), which is also the index order served over the
    MAVLink parameter protocol. With `allow_unknown=False` (the default) every name must be in
    airframe.param_meta; with `allow_unknown=True` an unknown name needs an explicit type.
    `validate=False` records what a vehicle reports as it is (its type, any finite value, even
    outside PX4's documented range) so a diff can show the discrepancy, and lets tests use the
    values PX4's own unit tests use; it implies `allow_unknown`.
    """

    def __init__(
        self,
        entries: Iterable[tuple[str, float | int, ParamType | int | None]] = (),
        *,
        allow_unknown: bool = False,
        validate: bool = True,
    ):
        self.allow_unknown = allow_unknown or not validate
        self.validate = validate
        self._values: dict[str, float | int] = {}
        self._types: dict[str, ParamType] = {}
        self._order: list[str] = []
        for name, value, ptype in entries:
            self.set(name, value, ptype)

    # -- mapping interface
    def __contains__(self, name: object) -> bool:
        return name in self._values

    def __len__(self) -> int:
        return len(self._order)

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._order))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ParamSet):
            return NotImplemented
        return self._order == other._order and all(
            self._types[n] is other._types[n]
            and values_equal(self._values[n], other._values[n], self._types[n])
            for n in self._order
        )

    def __repr__(self) -> str:
        return f"ParamSet({len(self)} parameters)"

    def names(self) -> list[str]:
        """Parameter names in index order."""
        return list(self._order)

    def items(self) -> list[tuple[str, float | int]]:
        """(name, value) pairs in index order."""
        return [(n, self._values[n]) for n in self._order]

    def entries(self) -> list[tuple[str, float | int, ParamType]]:
        """(name, value, type) triples in index order."""
        return [(n, self._values[n], self._types[n]) for n in self._order]

    def copy(self) -> ParamSet:
        """An independent copy with the same order, values and strictness."""
        out = ParamSet(allow_unknown=self.allow_unknown, validate=self.validate)
        out._values = dict(self._values)
        out._types = dict(self._types)
        out._order = list(self._order)
        return out

    # -- access
    def get(self, name: str) -> float | int:
        """Value of `name` (int for INT32, float for REAL32); KeyError naming it if absent."""
        try:
            return self._values[name]
        except KeyError:
            raise KeyError(f"parameter {name!r} is not in this parameter set") from None

    def get_float(self, name: str, default: float | None = None) -> float:
        """Value of `name` as float; `default` if absent (KeyError if absent and no default)."""
        if name in self._values:
            return float(self._values[name])
        if default is None:
            raise KeyError(f"parameter {name!r} is not in this parameter set")
        return float(default)

    def type_of(self, name: str) -> ParamType:
        """MAVLink type of `name`; KeyError naming it if absent."""
        try:
            return self._types[name]
        except KeyError:
            raise KeyError(f"parameter {name!r} is not in this parameter set") from None

    def index_of(self, name: str) -> int:
        """Position of `name` in index order (MAVLink param_index); KeyError if absent."""
        try:
            return self._order.index(name)
        except ValueError:
            raise KeyError(f"parameter {name!r} is not in this parameter set") from None

    def by_index(self, i: int) -> tuple[str, float | int, ParamType]:
        """(name, value, type) at param_index `i`; IndexError if out of range."""
        if not (0 <= i < len(self._order)):
            raise IndexError(f"parameter index {i} out of range 0..{len(self._order) - 1}")
        name = self._order[i]
        return name, self._values[name], self._types[name]

    # -- mutation
    def set(self, name: str, value: float | int, param_type: ParamType | int | None = None) -> None:
        """Set `name` to `value` after checking name, type and range; raises ParamError.

        `param_type` (optional for known names) must agree with the metadata. A new name is
        appended at the end of the index order.
        """
        check_name(name)
        ptype = None if param_type is None else _as_type(name, param_type)
        meta = PARAM_META.get(name) if self.validate else None
        if meta is None:
            if not self.allow_unknown:
                raise ParamError(f"unknown parameter {name!r} (not in airframe.param_meta)")
            if ptype is None:
                ptype = self._types.get(name)
        norm, ptype = check_value(name, value, ptype, meta, check_range=self.validate)
        if name in self._types and self._types[name] is not ptype:
            raise ParamError(
                f"{name}: already {self._types[name].name}, cannot become {ptype.name}"
            )
        if name not in self._values:
            self._order.append(name)
        self._values[name] = norm
        self._types[name] = ptype

    def remove(self, name: str) -> None:
        """Drop `name` (KeyError if absent); later indices shift down by one."""
        if name not in self._values:
            raise KeyError(f"parameter {name!r} is not in this parameter set")
        self._order.remove(name)
        del self._values[name]
        del self._types[name]

    def non_default(self) -> list[tuple[str, float | int, float | int]]:
        """(name, value, PX4 default) for every known parameter whose value differs from PX4's."""
        out = []
        for name in self._order:
            meta = PARAM_META.get(name)
            if meta is not None and not values_equal(self._values[name], meta.default, meta.type):
                out.append((name, self._values[name], meta.default))
        return out


def _as_type(name: str, t: ParamType | int) -> ParamType:
    try:
        return ParamType(int(t))
    except ValueError:
        raise ParamError(
            f"{name}: unsupported parameter type {t} (PX4 uses 6 INT32 and 9 REAL32)"
        ) from None


# ---------------------------------------------------------------------------------------------
# Files


def _parse_number(text: str) -> float | int:
    try:
        return int(text)
    except ValueError:
        return float(text)


def load_param_file(path: Path | str, *, allow_unknown: bool = False) -> ParamSet:
    """Read a QGC .params file; raises ParamFileError listing every problem with its line."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ParamFileError(path, [(0, "file not found")]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParamFileError(path, [(0, f"cannot read: {exc}")]) from None
    return parse_param_text(text, path, allow_unknown=allow_unknown)


def parse_param_text(text: str, source: Path | str = "<text>", *,
                     allow_unknown: bool = False) -> ParamSet:
    """A QGC .params file's text (``source`` names it in errors); as ``load_param_file``."""
    path = source
    problems: list[tuple[int, str]] = []
    out = ParamSet(allow_unknown=allow_unknown)
    seen: dict[str, int] = {}
    vehicle_id: tuple[int, int] | None = None
    for ln, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = line.split()
        if len(fields) != 5:
            problems.append(
                (ln, f"expected 5 columns 'vehicle component NAME value type', got {len(fields)}")
            )
            continue
        vid_s, cid_s, name, value_s, type_s = fields
        try:
            vid, _cid = int(vid_s), int(cid_s)
        except ValueError:
            problems.append((ln, f"vehicle/component id must be integers, got {vid_s!r} {cid_s!r}"))
            continue
        if vehicle_id is None:
            vehicle_id = (vid, ln)
        elif vid != vehicle_id[0]:
            problems.append(
                (ln, f"vehicle id {vid} differs from {vehicle_id[0]} on line {vehicle_id[1]}")
            )
        try:
            check_name(name)
        except ParamError as exc:
            problems.append((ln, str(exc)))
            continue
        if name in seen:
            problems.append((ln, f"duplicate parameter {name} (first set on line {seen[name]})"))
            continue
        seen[name] = ln
        try:
            ptype_raw = int(type_s)
        except ValueError:
            problems.append((ln, f"{name}: type column must be an integer, got {type_s!r}"))
            continue
        try:
            value = _parse_number(value_s)
        except ValueError:
            problems.append((ln, f"{name}: value {value_s!r} is not a number"))
            continue
        if name not in PARAM_META and not allow_unknown:
            problems.append((ln, f"unknown parameter {name} (not in airframe.param_meta)"))
            continue
        try:
            ptype = _as_type(name, ptype_raw)
            if ptype is ParamType.INT32 and not _is_int_literal(value_s):
                raise ParamError(f"{name}: INT32 parameter needs an integer, got {value_s!r}")
            out.set(name, value, ptype)
        except ParamError as exc:
            problems.append((ln, str(exc)))
    if problems:
        raise ParamFileError(path, problems)
    return out


def _is_int_literal(text: str) -> bool:
    try:
        int(text)
    except ValueError:
        return False
    return True


def format_value(value: float | int, param_type: ParamType) -> str:
    """Text for a value column: integers plain, floats with float32 precision (9 digits)."""
    if param_type is ParamType.INT32:
        return str(int(value))
    text = f"{float(value):.9g}"
    return text if any(c in text for c in ".eEn") else text + ".0"


def save_param_file(
    path: Path | str,
    params: ParamSet,
    *,
    vehicle_id: int = 1,
    component_id: int = 1,
    comment: str | None = None,
) -> Path:
    """Write `params` in QGC format (header + one line per parameter), atomically."""
    path = Path(path)
    lines = [f"# Onboard parameters for Vehicle {vehicle_id}", "#"]
    if comment:
        lines += [f"# {c}" if c else "#" for c in comment.splitlines()] + ["#"]
    lines.append("# Vehicle-Id Component-Id Name Value Type")
    for name, value, ptype in params.entries():
        lines.append(
            f"{vehicle_id}\t{component_id}\t{name}\t{format_value(value, ptype)}\t{int(ptype)}"
        )
    data = "\n".join(lines) + "\n"
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write_text(path, data)


def available_param_vehicles() -> list[str]:
    """Vehicles with a firmware_params/<vehicle>.params file."""
    return sorted(p.stem for p in PARAM_DIR.glob("*.params"))


def default_param_path(vehicle: str) -> Path:
    """<repo>/firmware_params/<vehicle>.params (the file may not exist)."""
    return PARAM_DIR / f"{vehicle}.params"


def load_vehicle_params(vehicle: str) -> ParamSet:
    """Load firmware_params/<vehicle>.params; ParamError names known vehicles if missing."""
    path = default_param_path(vehicle)
    if not path.is_file():
        known = ", ".join(available_param_vehicles()) or "none"
        raise ParamError(f"no parameter file for vehicle {vehicle!r} ({path}); known: {known}")
    return load_param_file(path)


# ---------------------------------------------------------------------------------------------
# Diff


@dataclass
class ParamDiff:
    """Differences between a wanted set (file) and an actual set (vehicle).

    changed: (name, file value, vehicle value); missing: names in the file the vehicle lacks;
    type_mismatch: (name, file type, vehicle type); extra: vehicle names absent from the file;
    same: count of equal parameters.
    """

    changed: list[tuple[str, float | int, float | int]] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    type_mismatch: list[tuple[str, ParamType, ParamType]] = field(default_factory=list)
    extra: list[str] = field(default_factory=list)
    same: int = 0

    @property
    def clean(self) -> bool:
        """True when the vehicle holds every file parameter with the file's value and type."""
        return not (self.changed or self.missing or self.type_mismatch)

    def to_dict(self) -> dict:
        """JSON-friendly summary (types by name)."""
        return {
            "clean": self.clean,
            "same": self.same,
            "changed": [{"name": n, "file": a, "vehicle": b} for n, a, b in self.changed],
            "missing": list(self.missing),
            "type_mismatch": [
                {"name": n, "file": a.name, "vehicle": b.name} for n, a, b in self.type_mismatch
            ],
            "extra_count": len(self.extra),
        }


def diff_params(wanted: ParamSet, actual: ParamSet) -> ParamDiff:
    """Compare `wanted` (e.g. a file) with `actual` (e.g. downloaded from the vehicle)."""
    d = ParamDiff()
    for name, value, ptype in wanted.entries():
        if name not in actual:
            d.missing.append(name)
            continue
        atype = actual.type_of(name)
        if atype is not ptype:
            d.type_mismatch.append((name, ptype, atype))
        elif values_equal(value, actual.get(name), ptype):
            d.same += 1
        else:
            d.changed.append((name, value, actual.get(name)))
    d.extra = [n for n in actual.names() if n not in wanted]
    return d

"""The parameter screen's logic, between the web router and the vehicle: list, set, diff, apply.

Values travel over MAVSDK's Param plugin (PARAM_REQUEST_LIST / PARAM_SET / PARAM_VALUE;
``MavsdkParams``); metadata comes from the vehicle (``vehicle_metadata.MetadataCache``) and
the built-in table only while none is available. Every refusal is a ``ScreenError`` with an
HTTP status, a location and a reason: 422 for a value outside the metadata's type/range, 404
for a name the vehicle lacks, 409 while the vehicle is armed (PX4 itself accepts PARAM_SET in
flight, mavlink_parameters.cpp; a ground station that changes gains mid-air by a slip of the
mouse is worse, so this one refuses and says so), 503 without a vehicle. Parsing an uploaded
.params file runs in a worker thread (``asyncio.to_thread``), never on the event loop.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from airframe.params import (
    ParamError,
    ParamFileError,
    ParamSet,
    ParamType,
    parse_param_text,
    values_equal,
)
from gcs.params.metadata import MetadataError, MetadataSet, ParamInfo, check_value
from gcs.params.vehicle_metadata import MetadataCache

log = logging.getLogger(__name__)

MAX_FILE_CHARS = 256 * 1024
"""An uploaded .params text longer than this is refused (PX4's full set is about 40 KB)."""
READ_TIMEOUT_S = 30.0


class ScreenError(Exception):
    """A refused request: HTTP ``status``, ``location`` (e.g. 'value', 'text:12') and reason."""

    def __init__(self, status: int, location: str, reason: str):
        super().__init__(reason)
        self.status = status
        self.location = location
        self.reason = reason


class ParamBackend(Protocol):
    """Reads and writes a vehicle's parameters."""

    async def read_all(self) -> ParamSet:
        """Every parameter as the vehicle reports it (types kept, no range checks)."""
        ...

    async def write(self, name: str, value: float | int, ptype: ParamType) -> float | int:
        """Write one value; returns the value read back."""
        ...


class MavsdkParams:
    """ParamBackend over a connected mavsdk System (ParamAsync)."""

    def __init__(self, system: Any):
        from mavsdk.asyncio.plugins.param import ParamAsync

        self.param = ParamAsync(system)

    def close(self) -> None:
        """Destroy the MAVSDK plugin on this (the loop's) thread: gcs.offboard.mavsdk_lifetime."""
        self.param.destroy()

    async def read_all(self) -> ParamSet:
        from mavsdk.plugins.param import ParamError as MavsdkParamError

        try:
            allp = await self.param.get_all_params()
        except MavsdkParamError as exc:
            raise ScreenError(503, "vehicle", f"parameter download failed: {exc.result.name}"
                              ) from None
        entries: list[tuple[str, float | int, ParamType]] = []
        entries += [(p.name, int(p.value), ParamType.INT32) for p in allp.int_params]
        entries += [(p.name, float(p.value), ParamType.REAL32) for p in allp.float_params]
        entries.sort(key=lambda e: e[0])
        return ParamSet(entries, validate=False)

    async def write(self, name: str, value: float | int, ptype: ParamType) -> float | int:
        from mavsdk.plugins.param import ParamError as MavsdkParamError

        try:
            if ptype is ParamType.INT32:
                await self.param.set_param_int(name, int(value))
                return int(await self.param.get_param_int(name))
            await self.param.set_param_float(name, float(value))
            return float(await self.param.get_param_float(name))
        except MavsdkParamError as exc:
            raise ScreenError(409, "value", f"the vehicle refused {name}: {exc.result.name}"
                              ) from None


@dataclass
class VehicleLink:
    """What the screen needs from the web's vehicle: its MAVSDK system and armed state."""

    system: Callable[[], Any]
    armed: Callable[[], bool | None]


class ParamScreen:
    """List / set / diff / apply for one vehicle link (``link``), metadata cached per system.

    backend_factory builds the ParamBackend for a system (MavsdkParams by default).
    """

    def __init__(self, link: VehicleLink,
                 backend_factory: Callable[[Any], ParamBackend] = MavsdkParams,
                 metadata: MetadataCache | None = None):
        self.link = link
        self.backend_factory = backend_factory
        self.metadata = metadata or MetadataCache()
        self._backend: tuple[Any, ParamBackend] | None = None
        self.values: ParamSet | None = None
        self.reference: tuple[str, ParamSet] | None = None

    # -- plumbing
    def _system(self) -> Any:
        system = self.link.system()
        if system is None:
            raise ScreenError(503, "vehicle", "no vehicle connected (start the server with "
                              "--sim or --connect URL and wait for the link)")
        return system

    def backend(self) -> ParamBackend:
        """The backend of the current system (rebuilt after a reconnect)."""
        system = self._system()
        if self._backend is None or self._backend[0] is not system:
            if self._backend is not None and hasattr(self._backend[1], "close"):
                self._backend[1].close()  # the former system's plugin
            self._backend = (system, self.backend_factory(system))
            self.values = None
        return self._backend[1]

    async def meta(self, wait_s: float = 0.0) -> MetadataSet:
        """The vehicle's metadata (or the table, with the reason)."""
        return await self.metadata.get(self.link.system(), wait_s)

    async def refresh(self) -> ParamSet:
        """Read every value from the vehicle."""
        backend = self.backend()
        try:
            self.values = await asyncio.wait_for(backend.read_all(), READ_TIMEOUT_S)
        except TimeoutError:
            raise ScreenError(504, "vehicle", "parameter download timed out") from None
        return self.values

    def _refuse_if_armed(self, action: str) -> None:
        armed = self.link.armed()
        if armed is None:
            raise ScreenError(409, "vehicle", f"{action} refused: the vehicle's armed state "
                              "is not known (no telemetry yet)")
        if armed:
            raise ScreenError(409, "vehicle", f"{action} refused: the vehicle is armed; "
                              "parameters are changed on the ground, disarmed")

    # -- list
    async def listing(self, refresh: bool = True, wait_meta_s: float = 5.0) -> dict[str, Any]:
        """Every vehicle parameter with its metadata, groups and markers (JSON-ready)."""
        values = await self.refresh() if refresh or self.values is None else self.values
        meta = await self.meta(wait_meta_s)
        ref_name, ref = self.reference or (None, None)
        rows = [row(name, v, t, meta.get(name), ref) for name, v, t in values.entries()]
        groups: dict[str, int] = {}
        for r in rows:
            groups[r["group"]] = groups.get(r["group"], 0) + 1
        return {
            "ok": True, "count": len(rows), "metadata": {"source": meta.source,
                                                        "note": meta.note},
            "reference": ref_name, "groups": dict(sorted(groups.items())), "params": rows,
        }

    # -- set
    async def set(self, name: str, value: Any) -> dict[str, Any]:
        """Validate and write one value; returns the row as read back."""
        backend = self.backend()
        values = self.values
        if values is None or name not in values:
            values = await self.refresh()
        if name not in values:
            raise ScreenError(404, "name", f"the vehicle has no parameter {name[:20]!r}")
        ptype = values.type_of(name)
        meta = await self.meta()
        try:
            out = check_value(meta.get(name), name, value, ptype)
        except MetadataError as exc:
            raise ScreenError(422, "value", str(exc)) from None
        self._refuse_if_armed(f"setting {name}")
        back = await backend.write(name, out, ptype)
        values.set(name, back, ptype)
        if not values_equal(back, out, ptype):
            raise ScreenError(409, "value", f"{name}: wrote {out}, the vehicle reports {back}")
        log.info("parameter %s set to %s", name, back)
        ref = self.reference[1] if self.reference else None
        return {"ok": True, "param": row(name, back, ptype, meta.get(name), ref)}

    # -- files
    async def parse(self, text: str, name: str = "upload.params") -> ParamSet:
        """An uploaded .params text (off the event loop); 422 with the line on a problem."""
        if len(text) > MAX_FILE_CHARS:
            raise ScreenError(422, "text", f"file over {MAX_FILE_CHARS} characters")
        try:
            return await asyncio.to_thread(parse_param_text, text, name, allow_unknown=True)
        except ParamFileError as exc:
            ln, msg = exc.problems[0]
            more = f" (and {len(exc.problems) - 1} more)" if len(exc.problems) > 1 else ""
            raise ScreenError(422, f"text[{ln}]", f"line {ln}: {msg}{more}") from None

    async def diff(self, text: str, name: str = "upload.params") -> dict[str, Any]:
        """The uploaded file against the vehicle; it becomes the 'changed from file' reference."""
        wanted = await self.parse(text, name)
        values = await self.refresh()
        meta = await self.meta()
        self.reference = (name, wanted)
        out = []
        same = 0
        for pname, fv, ftype in wanted.entries():
            info = meta.get(pname)
            base = {"name": pname, "file": fv, "units": info.units if info else "",
                    "known": info is not None}
            if pname not in values:
                out.append({**base, "status": "missing", "vehicle": None})
                continue
            vtype = values.type_of(pname)
            vv = values.get(pname)
            if vtype is not ftype:
                out.append({**base, "status": "type", "vehicle": vv,
                            "problem": f"file {ftype.name}, vehicle {vtype.name}"})
            elif values_equal(fv, vv, ftype):
                same += 1
            else:
                problem = None
                try:
                    check_value(info, pname, fv, vtype)
                except MetadataError as exc:
                    problem = str(exc)
                out.append({**base, "status": "changed", "vehicle": vv, "problem": problem})
        return {"ok": True, "file": name, "count": len(wanted), "same": same, "rows": out,
                "metadata": {"source": meta.source, "note": meta.note}}

    async def apply(self, text: str, name: str = "upload.params",
                    only: list[str] | None = None) -> dict[str, Any]:
        """Write the file's differing values (those in ``only`` if given), read each back."""
        d = await self.diff(text, name)
        changed = [r for r in d["rows"] if r["status"] == "changed"
                   and (only is None or r["name"] in only)]
        bad = [r for r in changed if r["problem"]]
        if bad:
            raise ScreenError(422, f"params.{bad[0]['name']}", bad[0]["problem"])
        self._refuse_if_armed(f"writing {len(changed)} parameters")
        backend = self.backend()
        values = self.values if self.values is not None else await self.refresh()
        written, failed = [], []
        for r in changed:
            ptype = values.type_of(r["name"])
            try:
                back = await backend.write(r["name"], r["file"], ptype)
            except ScreenError as exc:
                failed.append({"name": r["name"], "reason": exc.reason})
                continue
            values.set(r["name"], back, ptype)
            if values_equal(back, r["file"], ptype):
                written.append(r["name"])
            else:
                failed.append({"name": r["name"], "reason": f"read back {back}"})
        log.info("parameter file %s: %d written, %d failed", name, len(written), len(failed))
        return {"ok": not failed, "file": name, "written": written, "failed": failed,
                "skipped": [r["name"] for r in d["rows"] if r["status"] != "changed"]}


def row(name: str, value: float | int, ptype: ParamType, info: ParamInfo | None,
        reference: ParamSet | None) -> dict[str, Any]:
    """One screen row: value, type, metadata (or known=False), default and file markers."""
    out: dict[str, Any] = {"name": name, "value": value, "type": ptype.name,
                           "known": info is not None}
    if info is None:
        out.update(group="Unknown", units="", min=None, max=None, default=None,
                   short_desc="", long_desc="", decimal_places=None, values=[], bitmask=[],
                   reboot_required=False)
    else:
        j = info.to_json()
        for k in ("group", "units", "min", "max", "default", "short_desc", "long_desc",
                  "decimal_places", "values", "bitmask", "reboot_required", "increment"):
            out[k] = j[k]
    default = out.get("default")
    out["non_default"] = default is not None and not values_equal(value, default, ptype)
    if reference is not None and name in reference:
        fv = reference.get(name)
        out["file_value"] = fv
        out["changed_from_file"] = not values_equal(value, fv, ptype)
    else:
        out["file_value"] = None
        out["changed_from_file"] = False
    return out


__all__ = ["MavsdkParams", "ParamBackend", "ParamError", "ParamScreen", "ScreenError",
           "VehicleLink", "row"]

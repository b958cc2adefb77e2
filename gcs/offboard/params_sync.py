"""Live parameter exchange with a PX4 (or our simulator) over MAVSDK: download, diff, upload.

Uses mavsdk's ParamAsync (PARAM_REQUEST_LIST / PARAM_REQUEST_READ / PARAM_SET -> PARAM_VALUE;
MAVSDK handles PX4's bytewise INT32 encoding). Upload writes only the parameters whose value
differs, refuses while the vehicle is armed, and reads every written parameter back.
"""

from __future__ import annotations

import asyncio
import fnmatch
import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, System
from mavsdk.asyncio.plugins.param import ParamAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.param import ParamError as MavsdkParamError

from airframe.params import ParamDiff, ParamSet, ParamType, diff_params, values_equal
from gcs.offboard.mavsdk_lifetime import destroy_mavsdk, plugin_scope

log = logging.getLogger(__name__)

ProgressFn = Callable[[int, int, str], None]


class ParamSyncError(RuntimeError):
    """A live parameter operation could not be done; the message says what and why."""


class VehicleArmedError(ParamSyncError):
    """Upload refused: the vehicle is armed (or its armed state could not be confirmed)."""


@dataclass
class Link:
    """An open MAVSDK connection to one autopilot; close() releases it."""

    mavsdk: Mavsdk
    system: System
    url: str

    def close(self) -> None:
        """Destroy the MAVSDK instance (stops its threads and sockets)."""
        destroy_mavsdk(self.mavsdk)


async def connect(url: str, timeout_s: float = 10.0) -> Link:
    """Open `url` (e.g. udpin://0.0.0.0:14540) and wait for an autopilot heartbeat."""
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await mavsdk.add_any_connection(url)
    except Exception as exc:  # MavsdkConnectionError and URL parse failures
        destroy_mavsdk(mavsdk)
        raise ParamSyncError(f"cannot open connection {url!r}: {exc}") from exc
    system = await mavsdk.first_autopilot(timeout_s=timeout_s)
    if system is None:
        destroy_mavsdk(mavsdk)
        raise ParamSyncError(f"no autopilot heartbeat on {url} within {timeout_s:g} s")
    return Link(mavsdk, system, url)


async def download(link: Link) -> ParamSet:
    """All parameters the vehicle reports, as it reports them (types kept, no range checks)."""
    try:
        with plugin_scope(ParamAsync(link.system)) as param:
            allp = await param.get_all_params()
    except MavsdkParamError as exc:
        raise ParamSyncError(f"parameter download failed: {exc.result.name}") from exc
    entries: list[tuple[str, float | int, ParamType]] = []
    entries += [(p.name, int(p.value), ParamType.INT32) for p in allp.int_params]
    entries += [(p.name, float(p.value), ParamType.REAL32) for p in allp.float_params]
    if not entries:
        raise ParamSyncError("the vehicle reported no parameters")
    entries.sort(key=lambda e: e[0])
    return ParamSet(entries, validate=False)


def _select(params: ParamSet, exclude: Iterable[str]) -> ParamSet:
    patterns = list(exclude)
    out = params.copy()
    for name in params.names():
        if any(fnmatch.fnmatchcase(name, p) for p in patterns):
            out.remove(name)
    return out


async def diff_live(link: Link, wanted: ParamSet, exclude: Iterable[str] = ()) -> ParamDiff:
    """Compare `wanted` (minus names matching `exclude` globs) with the vehicle's values."""
    return diff_params(_select(wanted, exclude), await download(link))


async def is_armed(link: Link, timeout_s: float = 3.0) -> bool:
    """The vehicle's armed flag from its heartbeat; ParamSyncError if none arrives in time."""
    with plugin_scope(TelemetryAsync(link.system)) as telemetry:
        gen = telemetry.subscribe_armed()
        try:
            return bool(await asyncio.wait_for(anext(gen), timeout_s))
        except TimeoutError as exc:
            raise ParamSyncError(f"armed state not reported within {timeout_s:g} s") from exc
        finally:
            await gen.aclose()


@dataclass
class UploadReport:
    """What an upload planned, wrote and verified.

    planned: (name, vehicle value, file value) for every differing parameter; written: names
    the vehicle accepted; verified: names whose read-back equals the file; failed: (name,
    reason); missing: file names the vehicle lacks; type_mismatch: (name, file type, vehicle
    type), never written; unchanged: count already equal; applied: False for a dry run.
    """

    applied: bool
    planned: list[tuple[str, float | int, float | int]] = field(default_factory=list)
    written: list[str] = field(default_factory=list)
    verified: list[str] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    type_mismatch: list[tuple[str, str, str]] = field(default_factory=list)
    excluded: list[str] = field(default_factory=list)
    unchanged: int = 0

    @property
    def ok(self) -> bool:
        """True when the vehicle now (or, for a dry run, would) match the file exactly."""
        if self.missing or self.type_mismatch or self.failed:
            return False
        return not self.applied or len(self.verified) == len(self.planned)

    def to_dict(self) -> dict:
        """JSON-friendly summary."""
        return {
            "ok": self.ok,
            "applied": self.applied,
            "unchanged": self.unchanged,
            "planned": [{"name": n, "vehicle": a, "file": b} for n, a, b in self.planned],
            "written": list(self.written),
            "verified": list(self.verified),
            "failed": [{"name": n, "reason": r} for n, r in self.failed],
            "missing": list(self.missing),
            "type_mismatch": [
                {"name": n, "file": a, "vehicle": b} for n, a, b in self.type_mismatch
            ],
            "excluded": list(self.excluded),
        }


async def _write(param: ParamAsync, name: str, value: float | int, ptype: ParamType) -> None:
    if ptype is ParamType.INT32:
        await param.set_param_int(name, int(value))
    else:
        await param.set_param_float(name, float(value))


async def _read(param: ParamAsync, name: str, ptype: ParamType) -> float | int:
    if ptype is ParamType.INT32:
        return int(await param.get_param_int(name))
    return float(await param.get_param_float(name))


async def _write_and_verify(param: ParamAsync, selected: ParamSet, report: UploadReport,
                            progress: ProgressFn | None) -> None:
    """Write ``report.planned`` (names into ``written`` or ``failed``), then read each
    written one back (``verified`` or ``failed``)."""
    total = len(report.planned)
    for i, (name, _old, new) in enumerate(report.planned):
        ptype = selected.type_of(name)
        if progress is not None:
            progress(i, total, name)
        try:
            await _write(param, name, new, ptype)
        except MavsdkParamError as exc:
            report.failed.append((name, f"write rejected: {exc.result.name}"))
            continue
        report.written.append(name)
    for name in report.written:
        ptype = selected.type_of(name)
        try:
            back = await _read(param, name, ptype)
        except MavsdkParamError as exc:
            report.failed.append((name, f"read-back failed: {exc.result.name}"))
            continue
        if values_equal(back, selected.get(name), ptype):
            report.verified.append(name)
        else:
            report.failed.append((name, f"read back {back}, wanted {selected.get(name)}"))


async def upload(
    link: Link,
    wanted: ParamSet,
    *,
    apply: bool = False,
    exclude: Iterable[str] = (),
    progress: ProgressFn | None = None,
) -> UploadReport:
    """Bring the vehicle's parameters to `wanted`; a dry run unless `apply`.

    Refuses (VehicleArmedError) while armed or when the armed state is unknown. Only differing
    parameters are written; each is read back and compared at float32 precision.
    """
    patterns = list(exclude)
    selected = _select(wanted, patterns)
    report = UploadReport(applied=apply)
    report.excluded = [n for n in wanted.names() if n not in selected]
    try:
        armed = await is_armed(link)
    except ParamSyncError as exc:
        raise VehicleArmedError(f"refusing to upload: {exc}; cannot confirm disarmed") from exc
    if armed:
        raise VehicleArmedError("refusing to upload parameters while the vehicle is armed")
    vehicle = await download(link)
    d = diff_params(selected, vehicle)
    report.unchanged = d.same
    report.missing = list(d.missing)
    report.type_mismatch = [(n, a.name, b.name) for n, a, b in d.type_mismatch]
    report.planned = [(n, vehicle.get(n), v) for n, v, _ in d.changed]
    if not apply:
        return report
    total = len(report.planned)
    with plugin_scope(ParamAsync(link.system)) as param:
        await _write_and_verify(param, selected, report, progress)
    if progress is not None:
        progress(total, total, "")
    log.info(
        "upload: %d planned, %d written, %d verified, %d failed",
        total,
        len(report.written),
        len(report.verified),
        len(report.failed),
    )
    return report

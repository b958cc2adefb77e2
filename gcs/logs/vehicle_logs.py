"""The vehicle's own logs (PX4's ULog files), listed and downloaded over MAVSDK's LogFiles.

MAVSDK's LogFiles plugin speaks PX4's log protocol (LOG_REQUEST_LIST -> LOG_ENTRY, then
LOG_REQUEST_DATA -> LOG_DATA in 90-byte pieces; MAVSDK ``log_files_impl.cpp``); the
simulator serves its flights the same way (sim_bridge.mavlink.log_handler). Ids are PX4's,
0-based in the vehicle's list order; ``date`` is MAVSDK's ISO 8601 UTC text of the entry's
``time_utc``; sizes in bytes.

``VehicleLogs(system)`` (a connected ``mavsdk`` System, e.g. ``MavsdkVehicle.system``):
``await entries()`` and ``await download(log_id, dest)``; failures are ``VehicleLogError``
with MAVSDK's result in the text. MAVSDK downloads only entries it listed, into a file that
must not exist: ``download`` lists first, writes beside ``dest`` and renames it into place,
so ``dest`` is either the whole log or untouched.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from mavsdk.asyncio.plugins.log_files import LogFilesAsync
from mavsdk.plugins.log_files import LogFilesError, LogFilesResult

from gcs.offboard.mavsdk_lifetime import destroy_plugins


class VehicleLogError(Exception):
    """Listing or downloading the vehicle's logs failed; the text says why."""


@dataclass(frozen=True)
class VehicleLog:
    """One log on the vehicle: id (PX4's, 0-based), date (ISO 8601 UTC), size [bytes]."""

    id: int
    date: str
    size_bytes: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return asdict(self)


class VehicleLogs:
    """List and download the logs of one connected MAVSDK system."""

    def __init__(self, system: Any):
        if system is None:
            raise VehicleLogError("not connected to a vehicle")
        self._plugin = LogFilesAsync(system)
        self._lock = asyncio.Lock()

    def close(self) -> None:
        """Destroy the MAVSDK plugin (idempotent); call it on the event loop's thread before
        the system's Mavsdk is destroyed (gcs.offboard.mavsdk_lifetime)."""
        destroy_plugins(self._plugin)

    async def entries(self, timeout_s: float = 30.0) -> list[VehicleLog]:
        """The vehicle's logs (empty when it has none)."""
        async with self._lock:
            return [_entry(e) for e in await self._raw_entries(timeout_s)]

    async def _raw_entries(self, timeout_s: float) -> list[Any]:
        try:
            return list(await asyncio.wait_for(self._plugin.get_entries(), timeout_s))
        except LogFilesError as exc:
            if exc.result == LogFilesResult.NO_LOGFILES:
                return []
            raise VehicleLogError(
                f"listing the vehicle's logs failed: {exc.result.name}") from None
        except TimeoutError:
            raise VehicleLogError(
                f"the vehicle did not list its logs within {timeout_s:g} s") from None

    async def download(self, log_id: int, dest: Path | str, timeout_s: float = 300.0,
                       progress: Callable[[float], None] | None = None) -> VehicleLog:
        """Download log ``log_id`` to ``dest`` (replaced when it exists); returns its entry.

        progress: called with the fraction done (0..1). A log the vehicle does not list is a
        VehicleLogError naming the ids it has.
        """
        dest = Path(dest)
        async with self._lock:
            raw = await self._raw_entries(30.0)
            wanted = next((e for e in raw if int(e.id) == log_id), None)
            if wanted is None:
                have = ", ".join(str(e.id) for e in raw) or "none"
                raise VehicleLogError(f"the vehicle has no log {log_id} (it has: {have})")
            entry = _entry(wanted)
            if entry.size_bytes == 0:
                raise VehicleLogError(f"log {log_id} is empty on the vehicle")
            part = dest.with_name(f".{dest.name}.{os.getpid()}.part")
            part.unlink(missing_ok=True)
            try:
                await asyncio.wait_for(self._pull(wanted, part, progress), timeout_s)
            except TimeoutError:
                with contextlib.suppress(Exception):
                    await self._plugin.cancel_download_log_file()
                part.unlink(missing_ok=True)
                raise VehicleLogError(
                    f"log {log_id}: download not done within {timeout_s:g} s") from None
            except LogFilesError as exc:
                part.unlink(missing_ok=True)
                raise VehicleLogError(
                    f"log {log_id}: download failed: {exc.result.name}") from None
            os.replace(part, dest)
            return entry

    async def _pull(self, entry: Any, path: Path,
                    progress: Callable[[float], None] | None) -> None:
        async for _result, data in self._plugin.download_log_file(entry, str(path)):
            if progress is not None:
                progress(float(data.progress))


def _entry(e: Any) -> VehicleLog:
    return VehicleLog(int(e.id), str(e.date), int(e.size_bytes))

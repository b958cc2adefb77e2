"""The vehicle's parameter metadata over MAVLink, fetched as QGroundControl does, and cached.

MAVSDK's component_metadata plugin does the protocol (mavlink/MAVSDK
src/mavsdk/plugins/component_metadata/component_metadata_impl.cpp): MAV_CMD_REQUEST_MESSAGE
for COMPONENT_METADATA (#397) to the autopilot, the general metadata file from its mftp://
URI over MAVLink FTP (xz-decompressed), then each metadataTypes entry (type 1: parameters)
from its URI; MAVSDK keeps the files in its cache directory by CRC, so a second connection
to the same firmware downloads nothing. This module waits for the PARAMETER type (or for
"all completed" without it), parses it strictly (``metadata.parse_px4_metadata``) and keeps
one result per connection (``MetadataCache``). Without vehicle metadata (timeout, a vehicle
that serves none, a malformed file) the caller falls back to the built-in table and says why.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from typing import Any

from gcs.params.metadata import MetadataError, MetadataSet, parse_px4_metadata, table_metadata

log = logging.getLogger(__name__)

AUTOPILOT_COMPID = 1
FETCH_TIMEOUT_S = 20.0
POLL_S = 0.1  # [s] between get_metadata queries while the download runs
FINAL_RESULTS = ("UNSUPPORTED", "DENIED", "NO_SYSTEM")  # answers that will not change


async def fetch_vehicle_metadata(system: Any, timeout_s: float = FETCH_TIMEOUT_S) -> MetadataSet:
    """The autopilot's parameter metadata via MAVSDK (``system``: a connected mavsdk System).

    Raises MetadataError with the reason when the vehicle serves none within ``timeout_s``.
    """
    from mavsdk.asyncio.plugins.component_metadata import (
        ComponentMetadataAsync,
        ComponentMetadataError,
        MetadataType,
    )

    # Polled, not subscribed: MAVSDK can still deliver a queued metadata-available callback
    # after the unsubscribe has released its ctypes trampoline, and the call then jumps into
    # freed memory (a fresh-clone run segfaulted so, in c_callback, while this function
    # destroyed the plugin). get_metadata is a plain query that answers at once.
    # The deadline is checked between queries rather than by cancelling one, so no MAVSDK
    # call is still running on an executor thread when the plugin is destroyed.
    plugin = ComponentMetadataAsync(system)
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    raw: str | None = None
    last = "no answer"
    try:
        await plugin.request_autopilot_component()
        while True:
            try:
                data = await plugin.get_metadata(AUTOPILOT_COMPID, MetadataType.PARAMETER)
            except ComponentMetadataError as exc:
                last = exc.result.name
                if last in FINAL_RESULTS:
                    break
            else:
                if data.json_metadata:
                    raw = data.json_metadata
                    break
                last = "empty"
            if loop.time() >= deadline:
                raise MetadataError(f"no parameter metadata from the vehicle within "
                                    f"{timeout_s:g} s (last answer: {last})")
            await asyncio.sleep(POLL_S)
    finally:
        plugin.destroy()  # now, while the system is alive (gcs.offboard.mavsdk_lifetime)
    if not raw:
        raise MetadataError("the vehicle serves no parameter metadata (COMPONENT_METADATA: "
                            f"{last})")
    params = await asyncio.to_thread(parse_px4_metadata, raw)
    return MetadataSet(params, "vehicle", f"COMPONENT_METADATA: {len(params)} parameters")


class MetadataCache:
    """One metadata fetch per vehicle connection; the table while none has arrived.

    ``get(system)`` starts the fetch the first time it sees ``system`` and returns the
    vehicle's metadata once it is in (or the table with the reason it is not).
    """

    def __init__(self, timeout_s: float = FETCH_TIMEOUT_S):
        self.timeout_s = timeout_s
        self._system: Any = None
        self._task: asyncio.Task[MetadataSet] | None = None

    def _start(self, system: Any) -> asyncio.Task[MetadataSet]:
        if self._task is not None and not self._task.done():
            self._task.cancel()
        self._system = system
        self._task = asyncio.create_task(fetch_vehicle_metadata(system, self.timeout_s),
                                         name="param-metadata")
        return self._task

    def current(self, system: Any) -> MetadataSet:
        """What is known now, without waiting (starting the fetch if ``system`` is new)."""
        if system is None:
            return table_metadata("built-in table (no vehicle connected)")
        task = self._task if system is self._system else self._start(system)
        assert task is not None
        if not task.done():
            return table_metadata("built-in table while the vehicle's metadata downloads")
        if task.cancelled():
            return table_metadata("built-in table (metadata download cancelled)")
        exc = task.exception()
        if exc is not None:
            return table_metadata(f"built-in table: {exc}")
        return task.result()

    async def get(self, system: Any, wait_s: float = 0.0) -> MetadataSet:
        """As ``current``, waiting up to ``wait_s`` for a download in progress."""
        meta = self.current(system)
        task = self._task
        if meta.source == "table" and task is not None and not task.done() and wait_s > 0:
            with contextlib.suppress(TimeoutError, asyncio.CancelledError, Exception):
                await asyncio.wait_for(asyncio.shield(task), wait_s)
            meta = self.current(system)
        return meta

    def close(self) -> None:
        """Cancel a download in progress."""
        if self._task is not None and not self._task.done():
            self._task.cancel()

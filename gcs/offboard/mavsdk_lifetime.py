"""Ending a MAVSDK instance safely: its plugins first, while it is alive.

MAVSDK-Python 4 runs the C library in-process (ctypes). A plugin keeps its callback
trampolines, which refer back to the plugin, so a plugin that had a subscription sits in a
reference cycle: dropping our reference does not free it, the cyclic garbage collector does,
at whatever allocation happens to trigger it, on whatever thread. A plugin collected after
its ``Mavsdk`` was destroyed destroys its C object on a dead system: heap corruption, seen
as a segmentation fault in an unrelated thread of a later test (CI: inside a dataclass
``__init__`` during ``parse_px4_metadata``, after the component-metadata fetch). So an owner
that is done with a subscribed plugin destroys it explicitly while its system is alive
(gcs.params.vehicle_metadata does). A ``gc.collect()`` here would collect them all, but a full
collection on the event loop stalled a MAVLink flight's guidance loop past its watchdog
(0.5 s), so it is not done; every ``Mavsdk.destroy()`` goes through this one place.
"""

from __future__ import annotations

from typing import Any


def destroy_mavsdk(mavsdk: Any) -> None:
    """Destroy ``mavsdk`` (a mavsdk.asyncio.Mavsdk); owners destroy their subscribed plugins
    first (module docstring)."""
    mavsdk.destroy()

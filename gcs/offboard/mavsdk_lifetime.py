"""Ending a MAVSDK instance safely: its plugins first, while it is alive.

MAVSDK-Python 4 runs the C library in-process (ctypes). A plugin keeps its callback
trampolines, which refer back to the plugin, so a plugin that had a subscription sits in a
reference cycle: dropping our reference does not free it, the cyclic garbage collector does,
at whatever allocation happens to trigger it, on whatever thread. A plugin collected after
its ``Mavsdk`` was destroyed destroys its C object on a dead system: heap corruption, seen
as a segmentation fault in an unrelated thread of a later test (CI: inside a dataclass
``__init__`` during ``parse_px4_metadata``). ``destroy_mavsdk`` collects the unreachable
plugins (their ``__del__`` destroys them, safely) and only then destroys the instance.
"""

from __future__ import annotations

import gc
from typing import Any


def destroy_mavsdk(mavsdk: Any) -> None:
    """Destroy ``mavsdk`` (a mavsdk.asyncio.Mavsdk) after every plugin nothing refers to any
    more has been destroyed; callers drop their plugin references first."""
    gc.collect()
    mavsdk.destroy()

"""Ending MAVSDK objects safely: every plugin destroyed by its owner, on the owner's thread,
before its ``Mavsdk`` goes.

MAVSDK-Python 4 runs the C library in-process (ctypes). The asyncio plugin wrappers run
their blocking calls in the loop's default executor as ``lambda: self._plugin.call()``, so a
worker thread holds a reference to the wrapper until it drops its finished work item. When
the owner has already let go of the wrapper, that drop is the last reference: the wrapper's
``__del__`` destroys the C plugin *on the worker thread*, while the event loop carries on and
destroys the ``Mavsdk``. The two C destructions then run at once: CI's pass 1 died of it
("Fatal Python error: Aborted": the main thread in ``Mavsdk.destroy`` from
``MavsdkVehicle.close``, a worker in ``LogFiles.destroy`` from ``__del__``, in
test_logs_cli). A plugin that had a subscription also sits in a reference cycle (its
callback trampolines refer back to it), so the cyclic collector may free it at any later
allocation, on any thread.

Hence the rule: an owner destroys each plugin it created explicitly, on its own thread,
before it drops the plugin and before its ``Mavsdk`` is destroyed (``destroy_plugins``, or
``plugin_scope`` for a plugin used in one block). A plugin's ``destroy()`` is idempotent and
locked, so the late ``__del__`` on a worker thread then does nothing. ``Mavsdk.destroy()``
also destroys the plugins its systems still track (mavsdk 4.1), but only those not already
being destroyed elsewhere, which is the race above. A ``gc.collect()`` before destroying
would free the unreachable ones, but a full collection on the event loop stalled a MAVLink
flight's guidance loop past its watchdog (0.5 s), so it is not done.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any, TypeVar

P = TypeVar("P")


def destroy_plugins(*plugins: Any) -> None:
    """Destroy these MAVSDK plugins now, on this thread (None skipped; idempotent)."""
    for plugin in plugins:
        if plugin is not None:
            plugin.destroy()


@contextlib.contextmanager
def plugin_scope(plugin: P) -> Iterator[P]:
    """``with plugin_scope(ParamAsync(system)) as param: ...``: the plugin, destroyed on this
    thread when the block ends (also on an exception or cancellation)."""
    try:
        yield plugin
    finally:
        destroy_plugins(plugin)


def destroy_mavsdk(mavsdk: Any) -> None:
    """Destroy ``mavsdk`` (a mavsdk.asyncio.Mavsdk); its owners have destroyed their plugins
    first (module docstring)."""
    mavsdk.destroy()

"""The guidance watchdog: trips once when no guidance tick completed within its deadline.

Checked from outside the event loop (``Clock.start_monitor``: a thread in real time, a step
hook in lockstep simulation), so it still trips when the loop is stuck; ``on_trip(now_s,
gap_s)`` then commands Hold. Times in seconds on the vehicle's clock.
"""

from __future__ import annotations

import threading
from collections.abc import Callable


class Watchdog:
    """Trips once when ``feed`` has not been called for longer than ``deadline_s`` [s].

    ``arm`` starts watching, ``disarm`` stops (a disarmed watchdog never trips); ``check`` is
    called by the monitor. After a trip ``trip_t_s`` and ``gap_s`` say when and how long the
    gap was.
    """

    def __init__(self, deadline_s: float, on_trip: Callable[[float, float], None]):
        self.deadline_s = deadline_s
        self._on_trip = on_trip
        self._last: float | None = None
        self._lock = threading.Lock()
        self.tripped = False
        self.trip_t_s: float | None = None
        self.gap_s: float | None = None
        self.enabled = False

    def feed(self, now_s: float) -> None:
        """A tick completed at now_s."""
        self._last = now_s

    def arm(self, now_s: float) -> None:
        """Start watching from now_s."""
        self._last = now_s
        self.enabled = True

    def disarm(self) -> None:
        """Stop watching."""
        self.enabled = False

    def check(self, now_s: float) -> None:
        """Trip (once) when armed and the last feed is more than ``deadline_s`` old."""
        with self._lock:
            if not self.enabled or self.tripped or self._last is None:
                return
            gap = now_s - self._last
            if gap <= self.deadline_s:
                return
            self.tripped = True
            self.trip_t_s = now_s
            self.gap_s = gap
        self._on_trip(now_s, gap)

"""The vehicle clock of a real (MAVLink) flight: wall-clock seconds, optionally scaled.

``RealClock(speed=K)`` is the clock of a simulator run at K x real time (``python -m
sim_bridge --speed K``): every time the runner reads or sleeps is then simulated seconds.
The guidance watchdog runs on a daemon thread of its own, so it keeps checking while the
event loop is blocked or the guidance task is dead.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable


class RealClock:
    """Wall-clock time, optionally scaled by ``speed`` (a simulator running K x real time).

    ``now()`` is ``speed`` x monotonic seconds since construction; ``sleep(dt)`` sleeps
    ``dt / speed`` real seconds. Monitors run in a daemon thread, so they keep running
    while the event loop is blocked or the guidance task is dead.
    """

    def __init__(self, speed: float = 1.0):
        if not speed > 0.0:
            raise ValueError(f"clock speed must be > 0, got {speed}")
        self.speed = float(speed)
        self._t0 = time.monotonic()

    def now(self) -> float:
        return (time.monotonic() - self._t0) * self.speed

    async def sleep(self, dt_s: float) -> None:
        await asyncio.sleep(max(dt_s, 0.0) / self.speed)

    async def sleep_until(self, t_s: float) -> None:
        dt = t_s - self.now()
        if dt > 0.0:
            await asyncio.sleep(dt / self.speed)
        else:
            await asyncio.sleep(0)

    def start_monitor(self, period_s: float, check: Callable[[float], None]) -> Callable[[], None]:
        stop = threading.Event()
        real_period = max(period_s / self.speed, 0.001)

        def run() -> None:
            while not stop.wait(real_period):
                check(self.now())

        thread = threading.Thread(target=run, name="gcs-guidance-watchdog", daemon=True)
        thread.start()

        def stop_monitor() -> None:
            stop.set()
            if thread is not threading.current_thread():
                thread.join(timeout=2.0)

        return stop_monitor

"""A mission's ``speed_schedule`` applied to a sequencer: each reactive eta_trav change once, in
order, when its time [s since the mission start] has come. Pure."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from gcs.mission.model import SpeedChange

if TYPE_CHECKING:
    from gcs.mission.sequencer import Sequencer


class SpeedScheduler:
    """Applies a mission's ``speed_schedule`` (reactive coefficients) to a sequencer.

    Call :meth:`apply` with the time since the mission start [s]; each change is applied
    once, in order, when its time has come.
    """

    def __init__(self, schedule: Sequence[SpeedChange]):
        self._changes = sorted(schedule, key=lambda c: c.t_s)
        self._next = 0

    @property
    def pending(self) -> int:
        """How many changes are still to come."""
        return len(self._changes) - self._next

    def apply(self, seq: Sequencer, t_since_start_s: float, t_s: float | None = None
              ) -> list[SpeedChange]:
        """Apply the changes due by ``t_since_start_s`` (time since the mission start [s]);
        ``t_s`` is the same instant on the sequencer's clock (default: its latest step).
        Returns the changes applied now."""
        done: list[SpeedChange] = []
        while self._next < len(self._changes) and (
                self._changes[self._next].t_s <= t_since_start_s):
            change = self._changes[self._next]
            seq.set_speed(change.speed, change.ramp_s, t_s=t_s)
            done.append(change)
            self._next += 1
        return done

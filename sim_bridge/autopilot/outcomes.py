"""What the autopilot answers: command outcomes (MAV_RESULT codes) and STATUSTEXT severities."""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum


class CommandResult(IntEnum):
    """Outcome of a command, with MAVLink MAV_RESULT codes."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5


@dataclass(frozen=True, slots=True)
class CommandOutcome:
    """What a command did: a MAV_RESULT-like code and, unless accepted, why."""

    result: CommandResult
    reason: str = ""

    @property
    def accepted(self) -> bool:
        """True when the command was accepted."""
        return self.result is CommandResult.ACCEPTED


ACCEPTED = CommandOutcome(CommandResult.ACCEPTED)


class Severity(IntEnum):
    """STATUSTEXT severities (MAVLink MAV_SEVERITY)."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7

"""How a flight ended: the one set of outcomes the runner, its record, the web and reports share.

Values are the strings written to flight records, summaries (JSON/CSV) and the CLI's exit-code
table; ``FlightOutcome`` is a ``StrEnum``, so a member compares equal to its string and
serialises as it.
"""

from __future__ import annotations

import enum


class FlightOutcome(enum.StrEnum):
    """The outcome of one flight (``FlightSummary.outcome``).

    completed: the mission ran to its end (finish action carried out). aborted: the operator
    ended it (hold / land / rtl, a cancel). pilot-takeover: the pilot took the vehicle; the
    runner commanded nothing. failsafe: a guard, the watchdog or a lost estimate ended it.
    failed: a command or phase failed (takeoff, offboard entry, not disarmed, link errors).
    refused: preflight refused the mission or the vehicle; nothing was flown. link-lost: the
    link did not return (or no decision came) within ``link_wait_s``; the vehicle was left to
    its own failsafe.
    """

    COMPLETED = "completed"
    ABORTED = "aborted"
    PILOT_TAKEOVER = "pilot-takeover"
    FAILSAFE = "failsafe"
    FAILED = "failed"
    REFUSED = "refused"
    LINK_LOST = "link-lost"


FlightEnd = tuple[FlightOutcome, str]
"""How a flight (or a phase that ended it) ended: the outcome and a sentence saying why."""

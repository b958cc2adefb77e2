"""FlightOutcome: one set of outcome strings for the runner, its record, the web and reports."""

from __future__ import annotations

import csv
import json

from gcs.offboard.outcome import FlightOutcome
from gcs.offboard.record import FlightRecorder, FlightSummary
from gcs.offboard.runner import FlightOutcome as RunnerFlightOutcome

STRINGS = ("completed", "aborted", "pilot-takeover", "failsafe", "failed", "refused", "link-lost")


def test_values_are_the_strings_records_and_reports_carry():
    assert tuple(o.value for o in FlightOutcome) == STRINGS
    assert RunnerFlightOutcome is FlightOutcome
    for s in STRINGS:
        assert FlightOutcome(s) == s
        assert f"{FlightOutcome(s)}: why" == f"{s}: why"


def test_summary_serialises_outcomes_as_plain_strings(tmp_path):
    rec = FlightRecorder(None)
    s = rec.summary("link-lost", "no link for 300 s", [])
    assert s.outcome is FlightOutcome.LINK_LOST
    assert json.loads(json.dumps(s.to_dict()))["outcome"] == "link-lost"
    assert FlightSummary().outcome == "failed"
    path = tmp_path / "o.csv"
    with open(path, "w", newline="") as fh:
        csv.writer(fh).writerow([FlightOutcome.PILOT_TAKEOVER])
    assert path.read_text().strip() == "pilot-takeover"

"""A ground station's recording of its flights: the relay tap on the link, and per flight a
CSV record, a ``.tlog`` and a summary under one id in a FlightLogDir.

The web server keeps one vehicle link across flights, so ``FlightRecording`` puts one
``MavlinkRelay`` on the link at start (``wrap(url)``: only UDP links can be relayed; others
fly without a tlog) with a ``TlogRecorder`` as its tap, and switches files per flight:

    rec = FlightRecording(Path("flights"))
    url = rec.wrap(url)                 # MAVSDK connects here
    csv_path = rec.begin("my mission")  # the runner's record_path; the tlog starts now
    ...
    rec.end(summary_dict)               # tlog closed, <id>.json written
    rec.stop()                          # at shutdown

Without a directory (``FlightRecording(None)``) everything is a no-op and nothing is
relayed.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from gcs.logs.flights import FlightLogDir
from gcs.logs.tlog import TlogRecorder
from gcs.offboard.mavlink_relay import MavlinkRelay, relayable

log = logging.getLogger("gcs.logs")


class FlightRecording:
    """Per-flight files in ``root`` (None: record nothing)."""

    def __init__(self, root: Path | str | None) -> None:
        self.dir = FlightLogDir(root) if root is not None else None
        self.recorder = TlogRecorder()
        self.relay: MavlinkRelay | None = None
        self.flight_id: str | None = None

    def wrap(self, url: str) -> str:
        """The URL to give MAVSDK for the vehicle link ``url`` (a relay recording the tlog
        when there is a directory and the link is UDP; else ``url``)."""
        if self.dir is None or self.relay is not None:
            return self.relay.mavsdk_url if self.relay is not None else url
        if not relayable(url):
            log.warning("%s is not a UDP link: flights are recorded without a .tlog", url)
            return url
        self.relay = MavlinkRelay(url, self.recorder.record, "flight recording")
        return self.relay.start()

    def begin(self, mission_name: str) -> Path | None:
        """Start a flight: its id, the tlog from now on; returns the CSV record's path."""
        if self.dir is None:
            return None
        self.end(None)
        self.flight_id = self.dir.new_flight(mission_name)
        if self.relay is not None:
            self.recorder.begin(self.dir.file(self.flight_id, "tlog"))
        return self.dir.file(self.flight_id, "csv")

    def end(self, summary: dict[str, Any] | None) -> str | None:
        """End the flight (tlog closed, the summary written when given); returns its id."""
        fid, self.flight_id = self.flight_id, None
        stats = self.recorder.end()
        if fid is None or self.dir is None:
            return None
        if summary is not None:
            out = dict(summary)
            if stats is not None:
                out["tlog"] = {"frames": stats.frames, "bytes": stats.bytes,
                               "dropped_datagrams": stats.dropped_datagrams}
            try:
                self.dir.write_summary(fid, out)
            except OSError as exc:
                log.error("flight %s: cannot write its summary: %s", fid, exc)
        return fid

    def discard(self) -> None:
        """Forget a flight that never started (refused in preflight): its files go."""
        fid, self.flight_id = self.flight_id, None
        self.recorder.end()
        if fid is not None and self.dir is not None:
            for kind in ("csv", "tlog", "json"):
                self.dir.file(fid, kind).unlink(missing_ok=True)

    def stop(self) -> None:
        """At shutdown: end a flight still open, stop the relay."""
        self.end(None)
        if self.relay is not None:
            self.relay.stop()
            self.relay = None

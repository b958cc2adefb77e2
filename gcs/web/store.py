"""Mission files on disk: one JSON file per mission in a directory, written atomically.

A mission id is a short slug (`[a-z0-9][a-z0-9_-]{0,63}`) and names the file `<id>.json`;
ids are checked before any path is built, so a request cannot reach outside the directory.
Writes go through `common.atomic_write` (temporary file in the same directory, fsync, rename
over the old file, fsync of the directory), so a crash leaves either the old or the new
mission, never half of one. New missions go through `create`: the complete file is written to
a temporary file and hard-linked to a free `<id>.json` (link fails if the name exists, so two
concurrent creates can never take one id: an exclusive create of a whole file); ids derived
from names stay within 64 characters (base of at most 48, then `-2`, `-3`, ...). Temporary
files a killed process left behind (`.*.tmp`) are removed when the store opens. The store
does not validate missions: callers validate through `gcs.mission` first and hand the
canonical dict over.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from common.atomic_write import atomic_write_text, fsync_directory

MISSION_ID_RE = re.compile(r"^[a-z0-9][a-z0-9_-]{0,63}$")


class MissionNotFound(KeyError):
    """No mission with this id exists in the store."""


class InvalidMissionId(ValueError):
    """A mission id that is not a slug (and so cannot name a file safely)."""


@dataclass(frozen=True, slots=True)
class StoredMission:
    """A mission file's id, content and modification time [s since the epoch]."""

    mission_id: str
    data: dict[str, Any]
    modified_s: float


def check_mission_id(mission_id: str) -> str:
    """Return `mission_id` if it is a valid slug; raise InvalidMissionId saying why not."""
    if not MISSION_ID_RE.fullmatch(mission_id):
        raise InvalidMissionId(
            f"mission id {mission_id!r}: use 1-64 characters a-z, 0-9, '-' or '_', "
            "starting with a letter or digit"
        )
    return mission_id


def slug_from_name(name: str) -> str:
    """A mission id derived from a human name ('Thesis circle #2' -> 'thesis-circle-2')."""
    slug = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-_")[:64].rstrip("-_")
    return slug or "mission"


BASE_ID_CHARS = 48
MAX_ID_SUFFIX = 99_999


class StoreFull(RuntimeError):
    """No free id is left for this name (MAX_ID_SUFFIX missions share it)."""


class MissionStore:
    """CRUD over `<directory>/<id>.json`; the directory is created on first use."""

    def __init__(self, directory: Path) -> None:
        self.directory = Path(directory)
        self._lock = threading.Lock()
        self.stale_removed = self.remove_stale_temp_files()

    def remove_stale_temp_files(self) -> int:
        """Delete `.*.tmp` files left by a writer that was killed; how many were removed."""
        if not self.directory.is_dir():
            return 0
        n = 0
        for tmp in self.directory.glob(".*.tmp"):
            with contextlib.suppress(OSError):
                tmp.unlink()
                n += 1
        return n

    def _path(self, mission_id: str) -> Path:
        return self.directory / f"{check_mission_id(mission_id)}.json"

    def list_all(self) -> list[StoredMission]:
        """Every readable mission, sorted by id (unreadable files are skipped)."""
        if not self.directory.is_dir():
            return []
        out = []
        for path in sorted(self.directory.glob("*.json"), key=lambda p: p.stem):
            mission_id = path.stem
            if not MISSION_ID_RE.fullmatch(mission_id):
                continue
            with contextlib.suppress(OSError, ValueError, MissionNotFound):
                out.append(self.get(mission_id))
        return out

    def exists(self, mission_id: str) -> bool:
        """Whether a mission with this id is stored."""
        return self._path(mission_id).is_file()

    def get(self, mission_id: str) -> StoredMission:
        """The stored mission; MissionNotFound if absent, ValueError if the file is not JSON."""
        path = self._path(mission_id)
        try:
            text = path.read_text(encoding="utf-8")
            modified_s = path.stat().st_mtime
        except FileNotFoundError:
            raise MissionNotFound(mission_id) from None
        data = json.loads(text)
        if not isinstance(data, dict):
            raise ValueError(f"{path.name}: top level is not a JSON object")
        return StoredMission(mission_id, data, modified_s)

    def put(self, mission_id: str, data: dict[str, Any]) -> StoredMission:
        """Write `data` as `<id>.json` atomically (temp file, fsync, rename, fsync dir)."""
        path = self._path(mission_id)
        self.directory.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")
        return StoredMission(mission_id, data, path.stat().st_mtime)

    def delete(self, mission_id: str) -> None:
        """Remove the mission; MissionNotFound if absent."""
        path = self._path(mission_id)
        try:
            path.unlink()
        except FileNotFoundError:
            raise MissionNotFound(mission_id) from None
        fsync_directory(self.directory)

    def unused_id(self, base: str) -> str:
        """`base` if free, else the next `base-N` after the highest taken (base slugified and
        cut to BASE_ID_CHARS). Only a hint: `create` is what reserves an id."""
        base = slug_from_name(base)[:BASE_ID_CHARS].rstrip("-_") or "mission"
        if not self.exists(base):
            return base
        taken = re.compile(rf"^{re.escape(base)}-(\d{{1,5}})$")
        highest = 1
        if self.directory.is_dir():
            for path in self.directory.glob(f"{base}-*.json"):
                m = taken.match(path.stem)
                if m:
                    highest = max(highest, int(m.group(1)))
        if highest >= MAX_ID_SUFFIX:
            raise StoreFull(f"{MAX_ID_SUFFIX} missions are already named {base!r}")
        return f"{base}-{highest + 1}"

    def create(self, base: str, data: dict[str, Any]) -> StoredMission:
        """Store `data` under a new id derived from `base`; never overwrites, never shares an
        id with a concurrent create (temp file + fsync, then an exclusive hard link)."""
        self.directory.mkdir(parents=True, exist_ok=True)
        text = json.dumps(data, indent=2, allow_nan=False) + "\n"
        fd, tmp = tempfile.mkstemp(prefix=".create.", suffix=".tmp", dir=self.directory)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            for _ in range(1000):
                with self._lock:
                    mission_id = self.unused_id(base)
                    try:
                        os.link(tmp, self._path(mission_id))
                    except FileExistsError:
                        continue  # another process took it between the scan and the link
                fsync_directory(self.directory)
                path = self._path(mission_id)
                return StoredMission(mission_id, data, path.stat().st_mtime)
            raise StoreFull(f"no free id for {base!r} after 1000 tries")
        finally:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


"""Offline map tiles for the browser map: a z/x/y tile directory or an MBTiles file.

    source = open_tiles(Path("tiles/"))          # tiles/{z}/{x}/{y}.png (or .jpg/.jpeg/.webp)
    source = open_tiles(Path("area.mbtiles"))    # MBTiles 1.3 (SQLite; rows in TMS order)
    data, media_type = source.tile(17, 68640, 45514)

Tiles are Web Mercator (EPSG:3857) in the XYZ ("slippy map") numbering: x east from -180 deg,
y south from +85.05 deg. MBTiles stores rows in TMS order (y north from the bottom), so the
row read is 2^z - 1 - y. The z/x/y of a request are integers checked against the zoom's
range before anything is read, so a request can only name a tile, never a path. SQLite is
opened read-only (``mode=ro``); reads run in a worker thread (the caller's job).
"""

from __future__ import annotations

import sqlite3
import threading
from dataclasses import dataclass, field
from pathlib import Path

MAX_ZOOM = 24
TILE_EXTENSIONS = ("png", "jpg", "jpeg", "webp")


class TileSourceError(ValueError):
    """The tile path is not a tile directory or a readable MBTiles file."""


def media_type_of(data: bytes) -> str:
    """The image type from its first bytes (PNG, JPEG, WebP); octet-stream otherwise."""
    if data.startswith(b"\x89PNG"):
        return "image/png"
    if data.startswith(b"\xff\xd8"):
        return "image/jpeg"
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "image/webp"
    return "application/octet-stream"


def valid_tile(z: int, x: int, y: int) -> bool:
    """Whether (z, x, y) names a tile: 0 <= z <= MAX_ZOOM and 0 <= x, y < 2^z."""
    return 0 <= z <= MAX_ZOOM and 0 <= x < (1 << z) and 0 <= y < (1 << z)


@dataclass
class DirectoryTiles:
    """Tiles as files ``root/{z}/{x}/{y}.{png,jpg,jpeg,webp}``."""

    root: Path
    kind: str = "directory"

    def tile(self, z: int, x: int, y: int) -> tuple[bytes, str] | None:
        """(bytes, media type) of the tile, None when the set has none there."""
        if not valid_tile(z, x, y):
            return None
        for ext in TILE_EXTENSIONS:
            p = self.root / str(z) / str(x) / f"{y}.{ext}"
            if p.is_file():
                data = p.read_bytes()
                return data, media_type_of(data)
        return None

    def zoom_range(self) -> tuple[int, int]:
        """(lowest, highest) zoom level present (0, MAX_ZOOM when none is)."""
        zooms = [int(d.name) for d in self.root.iterdir() if d.is_dir() and d.name.isdigit()]
        return (min(zooms), max(zooms)) if zooms else (0, MAX_ZOOM)


@dataclass
class MbTiles:
    """Tiles in an MBTiles file (SQLite table ``tiles``; rows in TMS order)."""

    path: Path
    kind: str = "mbtiles"
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def _connect(self) -> sqlite3.Connection:
        return sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, check_same_thread=False)

    def check(self) -> None:
        """TileSourceError unless the file is SQLite with a ``tiles`` table or view."""
        try:
            with self._connect() as db:
                db.execute("SELECT zoom_level, tile_column, tile_row, tile_data FROM tiles "
                           "LIMIT 1").fetchall()
        except sqlite3.Error as e:
            raise TileSourceError(f"{self.path}: not an MBTiles file ({e})") from None

    def tile(self, z: int, x: int, y: int) -> tuple[bytes, str] | None:
        """(bytes, media type) of the tile, None when the set has none there."""
        if not valid_tile(z, x, y):
            return None
        with self._lock, self._connect() as db:
            row = db.execute(
                "SELECT tile_data FROM tiles WHERE zoom_level=? AND tile_column=? "
                "AND tile_row=?", (z, x, (1 << z) - 1 - y)).fetchone()
        if row is None:
            return None
        data = bytes(row[0])
        return data, media_type_of(data)

    def zoom_range(self) -> tuple[int, int]:
        """(lowest, highest) zoom level present (0, MAX_ZOOM for an empty file)."""
        with self._connect() as db:
            lo, hi = db.execute("SELECT MIN(zoom_level), MAX(zoom_level) FROM tiles").fetchone()
        return (0, MAX_ZOOM) if lo is None else (int(lo), int(hi))


TileSource = DirectoryTiles | MbTiles


def open_tiles(path: Path) -> TileSource:
    """The tile source at ``path``: a directory of z/x/y files or an MBTiles file;
    TileSourceError when it is neither."""
    if path.is_dir():
        return DirectoryTiles(path)
    if path.is_file():
        source = MbTiles(path)
        source.check()
        return source
    raise TileSourceError(f"{path}: no such tile directory or MBTiles file")


@dataclass(frozen=True)
class MapConfig:
    """What the page's map draws under the mission: ``source`` (a local tile set), or
    ``url_template`` (an external tile server, ``https://host/{z}/{x}/{y}.png``), or neither
    (the metre grid only). ``attribution`` is shown in the map's corner."""

    source: TileSource | None = None
    url_template: str | None = None
    attribution: str = ""

    def public(self) -> dict[str, object]:
        """The JSON the page reads from GET /api/map/config."""
        if self.source is not None:
            lo, hi = self.source.zoom_range()
            return {"tiles": "local", "url_template": "/tiles/{z}/{x}/{y}", "min_zoom": lo,
                    "max_zoom": hi, "attribution": self.attribution or "local tiles"}
        if self.url_template:
            return {"tiles": "url", "url_template": self.url_template, "min_zoom": 0,
                    "max_zoom": 19, "attribution": self.attribution}
        return {"tiles": "none", "url_template": None, "min_zoom": 0, "max_zoom": 0,
                "attribution": ""}

    def img_origin(self) -> str | None:
        """The external tile server's origin (for the page's Content-Security-Policy)."""
        if not self.url_template or self.source is not None:
            return None
        from urllib.parse import urlsplit

        parts = urlsplit(self.url_template)
        return f"{parts.scheme}://{parts.netloc}" if parts.scheme in ("http", "https") else None

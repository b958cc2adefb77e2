"""A local tile set for the map tests: small PNG tiles (stdlib only) as a z/x/y directory
and as an MBTiles file, around a chosen place.

Each tile is one flat colour (from z, x, y) with a 4 px dark border, so a screenshot shows
the tile grid and a test can tell tiles apart by their bytes.
"""

from __future__ import annotations

import math
import sqlite3
import struct
import zlib
from pathlib import Path


def png(width: int, height: int, rgb: tuple[int, int, int], border: int = 4) -> bytes:
    """An RGB PNG: a flat colour with a dark border."""
    edge = bytes((30, 40, 50))
    fill = bytes(rgb)
    edge_row = b"\x00" + edge * width
    row = b"\x00" + edge * border + fill * (width - 2 * border) + edge * border
    raw = b"".join(edge_row if y < border or y >= height - border else row
                   for y in range(height))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def tile_xy(lat_deg: float, lon_deg: float, z: int) -> tuple[float, float]:
    """Web Mercator tile coordinates (fractional) of a point at zoom z."""
    n = 2 ** z
    lat = math.radians(lat_deg)
    return ((lon_deg + 180.0) / 360.0 * n,
            (1.0 - math.log(math.tan(lat) + 1.0 / math.cos(lat)) / math.pi) / 2.0 * n)


def tile_colour(z: int, x: int, y: int) -> tuple[int, int, int]:
    """The flat colour of tile (z, x, y): a checkerboard of two greens, shade by zoom."""
    base = (70, 120, 70) if (x + y) % 2 else (100, 150, 90)
    return tuple(min(255, c + 8 * (z - 16)) for c in base)  # type: ignore[return-value]


def make_tiles(root: Path, lat_deg: float, lon_deg: float, zooms: range = range(16, 21),
               half_size_m: float = 150.0) -> list[tuple[int, int, int]]:
    """Write root/{z}/{x}/{y}.png covering +-half_size_m around (lat, lon); the tiles made."""
    made = []
    dlat = math.degrees(half_size_m / 6_371_000.0)
    dlon = dlat / math.cos(math.radians(lat_deg))
    for z in zooms:
        x0, y0 = tile_xy(lat_deg + dlat, lon_deg - dlon, z)
        x1, y1 = tile_xy(lat_deg - dlat, lon_deg + dlon, z)
        for x in range(int(x0), int(x1) + 1):
            for y in range(int(y0), int(y1) + 1):
                path = root / str(z) / str(x) / f"{y}.png"
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_bytes(png(256, 256, tile_colour(z, x, y)))
                made.append((z, x, y))
    return made


def make_mbtiles(path: Path, tiles_dir: Path) -> None:
    """The same tiles as an MBTiles file (rows in TMS order: 2^z - 1 - y)."""
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE metadata (name TEXT, value TEXT)")
    db.execute("CREATE TABLE tiles (zoom_level INTEGER, tile_column INTEGER, tile_row INTEGER, "
               "tile_data BLOB)")
    db.executemany("INSERT INTO metadata VALUES (?, ?)",
                   [("name", "test"), ("format", "png")])
    for f in tiles_dir.glob("*/*/*.png"):
        z, x, y = int(f.parent.parent.name), int(f.parent.name), int(f.stem)
        db.execute("INSERT INTO tiles VALUES (?, ?, ?, ?)",
                   (z, x, (1 << z) - 1 - y, f.read_bytes()))
    db.commit()
    db.close()

"""Offline map tiles: `gcs serve --tiles DIR|FILE.mbtiles` serves them at /tiles/{z}/{x}/{y},
/api/map/config tells the page which source it has, and a --tile-url host joins img-src."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from gcs.web.app import create_app
from gcs.web.settings import WebSettings
from gcs.web.tiles import MapConfig, TileSourceError, media_type_of, open_tiles
from tests.web_tiles_fixture import make_mbtiles, make_tiles, tile_xy

LAT, LON = 46.5191, 6.5668  # a field on the shore of Lake Geneva


def _client(tmp_path: Path, config: MapConfig) -> TestClient:
    settings = WebSettings(missions_dir=tmp_path / "missions", token="t" * 20,
                           allowed_hosts=("testserver",))
    return TestClient(create_app(settings, map_config=config))


@pytest.fixture(scope="module")
def tile_sets(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, list]:
    root = tmp_path_factory.mktemp("tiles")
    made = make_tiles(root / "xyz", LAT, LON, zooms=range(17, 19), half_size_m=80.0)
    make_mbtiles(root / "area.mbtiles", root / "xyz")
    return root / "xyz", root / "area.mbtiles", made


def test_directory_and_mbtiles_serve_the_same_tiles(tmp_path: Path, tile_sets):
    xyz, mbtiles, made = tile_sets
    z, x, y = made[len(made) // 2]
    expected = (xyz / str(z) / str(x) / f"{y}.png").read_bytes()
    for source in (open_tiles(xyz), open_tiles(mbtiles)):
        with _client(tmp_path, MapConfig(source=source)) as c:
            r = c.get(f"/tiles/{z}/{x}/{y}")  # public: an <img> cannot send the token
            assert r.status_code == 200 and r.content == expected
            assert r.headers["content-type"] == "image/png"
            cfg = c.get("/api/map/config").json()
            assert cfg["tiles"] == "local" and (cfg["min_zoom"], cfg["max_zoom"]) == (17, 18)
            assert cfg["url_template"] == "/tiles/{z}/{x}/{y}"
            # a tile the set lacks, one outside its zoom's range, a non-number: 404 / 422
            assert c.get(f"/tiles/{z}/{x + 50}/{y}").status_code == 404
            assert c.get("/tiles/3/8/0").status_code == 404
            assert c.get("/tiles/40/0/0").status_code == 404
            assert c.get("/tiles/17/../0").status_code in (404, 422)


def test_the_tile_set_covers_the_place(tile_sets):
    xyz, _, made = tile_sets
    fx, fy = tile_xy(LAT, LON, 18)
    assert (18, int(fx), int(fy)) in made


def test_without_tiles_the_page_draws_its_grid_and_a_url_joins_img_src(tmp_path: Path):
    with _client(tmp_path, MapConfig()) as c:
        assert c.get("/api/map/config").json()["tiles"] == "none"
        assert c.get("/tiles/0/0/0").status_code == 404
        assert "img-src 'self' data: blob:;" in c.get("/").headers["content-security-policy"]
    url = "https://tiles.example.org/{z}/{x}/{y}.png"
    with _client(tmp_path, MapConfig(url_template=url, attribution="© example")) as c:
        cfg = c.get("/api/map/config").json()
        assert cfg == {"tiles": "url", "url_template": url, "min_zoom": 0, "max_zoom": 19,
                       "attribution": "© example"}
        csp = c.get("/").headers["content-security-policy"]
        assert "img-src 'self' data: blob: https://tiles.example.org;" in csp


def test_bad_tile_paths_are_refused_with_the_reason(tmp_path: Path):
    with pytest.raises(TileSourceError, match="no such tile directory"):
        open_tiles(tmp_path / "missing")
    junk = tmp_path / "junk.mbtiles"
    junk.write_bytes(b"not sqlite at all" * 100)
    with pytest.raises(TileSourceError, match="not an MBTiles file"):
        open_tiles(junk)
    from gcs.cli.serve_cmd import _map_config

    ns = argparse.Namespace(tiles=junk, tile_url=None, tile_attribution="")
    assert "--tiles" in _map_config(ns)[1]
    ns = argparse.Namespace(tiles=None, tile_url="ftp://x/{z}", tile_attribution="")
    assert "--tile-url" in _map_config(ns)[1]


def test_media_types_from_bytes():
    assert media_type_of(b"\x89PNG\r\n") == "image/png"
    assert media_type_of(b"\xff\xd8\xff") == "image/jpeg"
    assert media_type_of(b"RIFF\0\0\0\0WEBPVP8 ") == "image/webp"
    assert media_type_of(b"<html>") == "application/octet-stream"

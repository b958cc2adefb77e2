"""The map's tiles and configuration: GET /api/map/config and GET /tiles/{z}/{x}/{y}.

Both are public like /api/health: map tiles carry no secret, and an image element cannot
send the token. The tile set is the one given to ``gcs serve --tiles PATH``
(gcs.web.tiles); without one, /tiles answers 404 and the page draws its metre grid.
"""

from __future__ import annotations

from anyio import to_thread
from fastapi import APIRouter, HTTPException, Request, Response

from gcs.web.tiles import MapConfig, valid_tile

router = APIRouter(tags=["map"])
TILE_CACHE = "public, max-age=86400"


def _config(request: Request) -> MapConfig:
    return getattr(request.app.state, "map_config", None) or MapConfig()


@router.get("/api/map/config", summary="The map's tile source (local, a URL template, none)")
def map_config(request: Request) -> dict[str, object]:
    return _config(request).public()


@router.get("/tiles/{z}/{x}/{y}", include_in_schema=False)
async def tile(request: Request, z: int, x: int, y: int) -> Response:
    source = _config(request).source
    if source is None or not valid_tile(z, x, y):
        raise HTTPException(404, "no such tile")
    found = await to_thread.run_sync(source.tile, z, x, y)
    if found is None:
        raise HTTPException(404, "no such tile")
    data, media_type = found
    return Response(data, media_type=media_type, headers={"Cache-Control": TILE_CACHE})

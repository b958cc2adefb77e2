"""The browser UI and the self-hosted API docs page (all assets local: no CDN)."""

from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"
OPTIONAL_MODULES = ("logs", "params")
"""Page modules main.js loads when present (static/js/<name>.js): the Logs and Parameters
views, each exporting ``mount(panel, ctx)``."""

router = APIRouter(include_in_schema=False)


@router.get("/")
def index() -> FileResponse:
    return FileResponse(STATIC_DIR / "index.html", headers={"Cache-Control": "no-cache"})


@router.get("/api/docs")
def docs() -> FileResponse:
    return FileResponse(STATIC_DIR / "docs.html", headers={"Cache-Control": "no-cache"})


@router.get("/favicon.ico")
def favicon() -> FileResponse:
    return FileResponse(STATIC_DIR / "favicon.svg", media_type="image/svg+xml")


@router.get("/api/ui/modules")
def ui_modules() -> dict[str, list[str]]:
    """Which optional page modules this server has (no 404 probing from the page)."""
    return {"modules": [m for m in OPTIONAL_MODULES if (STATIC_DIR / "js" / f"{m}.js").is_file()]}

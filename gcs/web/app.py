"""Builds the FastAPI app: routers, static UI, security headers, and the lifespan that starts
and stops the vehicle link, the mission runner and the simulator child.

    app = create_app(WebSettings(missions_dir=Path("missions"), sim=True))

Everything the app holds lives on `app.state` (settings, store, flight, telemetry_hub); the
lifespan creates the flight side and tears it down in reverse order, so stopping the server
(Ctrl-C) leaves no simulator or stream running.
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator, Callable
from contextlib import asynccontextmanager
from typing import Any

from anyio import to_thread
from fastapi import FastAPI
from fastapi.exceptions import RequestValidationError
from fastapi.staticfiles import StaticFiles
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from gcs.web.body_limit import BodyLimit
from gcs.web.flight import FlightService
from gcs.web.problems import located_422
from gcs.web.routers import (
    field,
    health,
    logs,
    missions,
    pages,
    params,
    telemetry,
    tiles,
    vehicle,
)
from gcs.web.routers.pages import STATIC_DIR
from gcs.web.settings import WebSettings
from gcs.web.store import MissionStore
from gcs.web.telemetry import TelemetryHub
from gcs.web.tiles import MapConfig

log = logging.getLogger(__name__)

# Same-origin only: scripts, styles, fetches and the WebSocket ('self' covers ws:/wss: of
# this host); no inline script, no frames, no third-party anything.
def content_security_policy(img_origin: str | None = None) -> str:
    """The page's CSP; ``img_origin`` adds an external tile server to img-src (only when
    `gcs serve --tile-url` names one)."""
    img = "'self' data: blob:" + (f" {img_origin}" if img_origin else "")
    return (
        f"default-src 'self'; script-src 'self'; style-src 'self'; img-src {img}; "
        "connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; form-action 'self'"
    )


CONTENT_SECURITY_POLICY = content_security_policy()


def security_headers(csp: str = CONTENT_SECURITY_POLICY) -> list[tuple[bytes, bytes]]:
    """The headers every HTTP response carries."""
    return [
        (b"content-security-policy", csp.encode()),
        (b"x-content-type-options", b"nosniff"),
        (b"referrer-policy", b"no-referrer"),
        (b"x-frame-options", b"DENY"),
    ]


SECURITY_HEADERS = security_headers()


class SecurityHeaders:
    """ASGI middleware adding the security headers to every HTTP response."""

    def __init__(self, app: ASGIApp, headers: list[tuple[bytes, bytes]] | None = None) -> None:
        self.app = app
        self.headers = headers or SECURITY_HEADERS

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", []),
                                                  *self.headers]}
            await send(message)

        await self.app(scope, receive, send_with_headers)


FlightFactory = Callable[[WebSettings], FlightService]


def default_flight(settings: WebSettings) -> FlightService:
    """The FlightService the settings ask for (none, --connect URL or --sim)."""
    return FlightService(
        connect_url=settings.connect_url, sim=settings.sim, loop_rate_hz=settings.loop_rate_hz,
        flights_dir=settings.flights_dir,
    )


def create_app(
    settings: WebSettings | None = None, flight_factory: FlightFactory = default_flight,
    map_config: MapConfig | None = None,
) -> FastAPI:
    """The web GCS app for `settings` (validated defaults when None); `map_config`: the
    map's tiles (gcs.web.tiles; None: the metre grid only)."""
    settings = settings or WebSettings()
    map_config = map_config or MapConfig()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        # Request handlers that validate user input run in worker threads; fewer of them
        # compete less with the event loop (and the guidance loop on it) for the GIL.
        to_thread.current_default_thread_limiter().total_tokens = settings.request_workers
        flight = flight_factory(settings)
        hub = TelemetryHub(flight.telemetry)
        app.state.telemetry_hub = hub
        try:
            await flight.start()
            app.state.flight = flight
            yield
        finally:
            app.state.flight = None
            await hub.stop()
            await flight.stop()
            log.info("web GCS stopped")

    app = FastAPI(
        title="Streamline GCS",
        summary="Mission editor and flight view for velocity-field path following on PX4.",
        version=_version(),
        lifespan=lifespan,
        docs_url=None,  # the default pages load Swagger/ReDoc from a CDN; /api/docs is ours
        redoc_url=None,
        openapi_url="/api/openapi.json",
    )
    app.state.settings = settings
    app.state.store = MissionStore(settings.missions_dir)
    app.state.flight = None
    app.state.map_config = map_config
    for router in (health.router, missions.router, field.router, vehicle.router,
                   telemetry.router, logs.router, tiles.router, pages.router):
        app.include_router(router)
    app.include_router(params.router)  # the parameter screen (gcs.params, docs/parameters.md)
    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")
    app.add_middleware(BodyLimit, settings=settings)
    app.add_middleware(SecurityHeaders,
                       headers=security_headers(content_security_policy(map_config.img_origin())))
    app.add_middleware(TrustedHostMiddleware, allowed_hosts=settings.effective_allowed_hosts())
    app.add_exception_handler(RequestValidationError, located_422)
    _document_mission_schema(app)
    return app


MISSION_SCHEMA_NAME = "Mission"


def _document_mission_schema(app: FastAPI) -> None:
    """Put gcs.mission's pydantic Mission schema into the OpenAPI document and point the
    mission request bodies at it. (The handlers take the body as a plain object and validate
    it through gcs.mission.io, which reports every problem with its own location.)"""
    from gcs.mission.model import Mission

    build = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema:
            return app.openapi_schema
        schema = build()
        mission = Mission.model_json_schema(
            ref_template="#/components/schemas/{model}", by_alias=True
        )
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        components.update(mission.pop("$defs", {}))
        components[MISSION_SCHEMA_NAME] = mission
        ref = {"$ref": f"#/components/schemas/{MISSION_SCHEMA_NAME}"}
        for path, method in MISSION_BODIES:
            op = schema["paths"].get(path, {}).get(method)
            if op and "requestBody" in op:
                op["requestBody"]["content"]["application/json"]["schema"] = ref
        app.openapi_schema = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]


MISSION_BODIES = (
    ("/api/missions", "post"),
    ("/api/missions/{mission_id}", "put"),
    ("/api/missions/validate", "post"),
)


def _version() -> str:
    from gcs.web.routers.health import _version as v

    return v()

"""Web server settings, validated once at start and injected into the app (tests override)."""

from __future__ import annotations

import secrets
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, field_validator

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")


def new_token() -> str:
    """A fresh random access token (URL-safe, 32 bytes of entropy)."""
    return secrets.token_urlsafe(32)


class WebSettings(BaseModel):
    """Everything `create_app` needs.

    host/port: where uvicorn binds (loopback unless told otherwise). token: the access token
    for control endpoints and the WebSocket (generated when not given). public_telemetry:
    let clients without the token read telemetry (WebSocket and GET /api/vehicle/state).
    allowed_origins: extra browser origins (scheme://host:port) allowed on the WebSocket
    besides the server's own. allowed_hosts: Host header values accepted (DNS-rebinding
    defence); empty means the loopback names when bound to loopback, else any.
    connect_url: MAVLink URL of a vehicle to fly (MAVSDK syntax). sim: start the MAVLink
    simulator as a child process and connect to it. telemetry_hz: default WebSocket
    telemetry rate [Hz]. loop_rate_hz: the offboard loop rate [Hz]. max_body_bytes: largest
    request body read [bytes] (413 beyond, see gcs.web.body_limit). validate_budget_s: time a
    mission's validation and preflight may take off the event loop before a 503 [s].
    request_workers: worker threads for request handlers (validation of user input).
    flights_dir: where every flight's CSV record, .tlog and summary are written and listed
    (gcs.logs; None: flights are not recorded).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    missions_dir: Path = Path("missions")
    token: str = Field(default_factory=new_token, min_length=16)
    public_telemetry: bool = False
    allowed_origins: tuple[str, ...] = ()
    allowed_hosts: tuple[str, ...] = ()
    connect_url: str | None = None
    sim: bool = False
    telemetry_hz: float = Field(10.0, gt=0.0, le=50.0)
    loop_rate_hz: float = Field(50.0, gt=0.0, le=250.0)
    field_max_points: int = Field(4096, ge=4, le=65536)
    max_body_bytes: int = Field(512 * 1024, ge=1024, le=64 * 1024 * 1024)
    validate_budget_s: float = Field(2.0, gt=0.0, le=60.0)
    request_workers: int = Field(2, ge=1, le=40)
    flights_dir: Path | None = None

    @field_validator("allowed_origins")
    @classmethod
    def _origins_have_scheme(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        for origin in v:
            if not origin.startswith(("http://", "https://")):
                raise ValueError(f"origin {origin!r} must start with http:// or https://")
        return tuple(o.rstrip("/") for o in v)

    def effective_allowed_hosts(self) -> list[str]:
        """Host names the server answers to (for TrustedHostMiddleware)."""
        if self.allowed_hosts:
            return list(self.allowed_hosts)
        if self.binds_loopback:
            return ["127.0.0.1", "localhost", "::1", "[::1]"]
        return ["*"]

    @property
    def binds_loopback(self) -> bool:
        """Whether the server listens only on this machine."""
        return self.host in LOOPBACK_HOSTS

    def url(self, with_token: bool = True) -> str:
        """The address to open in a browser (with the token in the fragment, like Jupyter)."""
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        if ":" in host:
            host = f"[{host}]"
        base = f"http://{host}:{self.port}/"
        return f"{base}#token={self.token}" if with_token else base

"""What ``python -m sim_bridge`` / ``gcs sim`` can set, checked at construction.

Ports follow PX4 SITL: offboard API 14540+instance, ground station 14550+instance; the
geodetic origin of the local frame defaults to PX4 SITL's Zurich home.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from airframe.params import load_param_file, load_vehicle_params
from contract.geodetic import GeodeticOrigin

API_PORT_BASE = 14540
GCS_PORT_BASE = 14550
PX4_SITL_HOME = GeodeticOrigin(47.397742, 8.545594, 488.0)
"""PX4 SITL's default home (Zurich), the default origin of the local frame."""


class BridgeConfigError(ValueError):
    """A bridge option is invalid; the message names the option and the value."""


@dataclass
class BridgeConfig:
    """Everything ``python -m sim_bridge`` / ``gcs sim`` can set.

    origin: geodetic origin of the local frame and initial home (``--home``); speed: simulated
    seconds per wall-clock second; api_port/gcs_port: UDP destination ports (default
    14540+instance / 14550+instance); serial: ``"DEV:BAUD"``.
    """

    vehicle: str = "custom_hexa"
    params_file: Path | None = None
    world_file: Path | None = None
    origin: GeodeticOrigin = PX4_SITL_HOME
    speed: float = 1.0
    instance: int = 0
    api_host: str = "127.0.0.1"
    api_port: int | None = None
    gcs_host: str = "127.0.0.1"
    gcs_port: int | None = None
    gcs_enabled: bool = True
    serial: str | None = None
    bind_host: str = "127.0.0.1"
    partner_any: bool = False
    signing_key_file: Path | None = None
    sign_cfg: int | None = None
    physics_hz: float = 400.0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed) and 0.01 <= self.speed <= 1000.0):
            raise BridgeConfigError(f"--speed must be within 0.01..1000, got {self.speed}")
        if not 0 <= self.instance <= 200:
            raise BridgeConfigError(f"--instance must be within 0..200, got {self.instance}")
        for name in ("api_port", "gcs_port"):
            port = getattr(self, name)
            if port is not None and not 1 <= port <= 65535:
                raise BridgeConfigError(f"--{name.replace('_', '-')} must be 1..65535, got {port}")
        if self.serial is not None:
            parse_serial(self.serial)
        if self.sign_cfg is None:
            self.sign_cfg = 1 if self.signing_key_file is not None else 0
        if self.sign_cfg not in (0, 1, 2):
            raise BridgeConfigError(f"--sign-cfg must be 0, 1 or 2, got {self.sign_cfg}")

    @property
    def sysid(self) -> int:
        """MAVLink system id of this vehicle (1 + instance)."""
        return 1 + self.instance

    @property
    def api_address(self) -> tuple[str, int]:
        """Default destination of the offboard API link."""
        return self.api_host, self.api_port or API_PORT_BASE + self.instance

    @property
    def gcs_address(self) -> tuple[str, int]:
        """Default destination of the GCS link."""
        return self.gcs_host, self.gcs_port or GCS_PORT_BASE + self.instance


def parse_serial(text: str) -> tuple[str, int]:
    """``"/dev/ttyUSB0:57600"`` -> (device, baud); BridgeConfigError when malformed."""
    dev, sep, baud_s = text.rpartition(":")
    if not sep or not dev:
        raise BridgeConfigError(f"--serial must be DEV:BAUD, got {text!r}")
    try:
        baud = int(baud_s)
    except ValueError:
        raise BridgeConfigError(f"--serial baud must be an integer, got {baud_s!r}") from None
    if baud <= 0:
        raise BridgeConfigError(f"--serial baud must be > 0, got {baud}")
    return dev, baud


def build_core(config: BridgeConfig) -> Any:
    """The SimCore for ``config`` (vehicle, parameter file, world file, seed)."""
    from sim_bridge.core import SimCore
    from sim_bridge.world import load_world

    params = load_param_file(config.params_file) if config.params_file else load_vehicle_params(
        config.vehicle)
    if "MAV_SYS_ID" in params:
        params.set("MAV_SYS_ID", config.sysid)  # PX4 SITL: instance i is system 1 + i
    world = load_world(config.world_file) if config.world_file else None
    return SimCore(vehicle=config.vehicle, params=params, world=world, seed=config.seed,
                   physics_hz=config.physics_hz)

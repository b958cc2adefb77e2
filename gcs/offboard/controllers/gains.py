"""Gains of the geometric velocity-tracking controller (thesis eq. 3.5, Table 4.1).

Units follow eq. 3.5 with thrust in newtons and moments in newton metres:
k_v, k_vz [N/(m/s)]; k_I, k_Iz [N/m] on the velocity-error integral [m];
k_R, k_Rz [N m/rad]; k_Omega, k_Omegaz [N m/(rad/s)]; k_RI, k_RIz [N m/(rad s)] on the
rotation-error integral [rad s]. "xy" gains act on the horizontal (NED north/east) velocity
components and on the body roll/pitch components of the rotation errors; "z" gains on the
NED down component and the body yaw component.

Anti-windup: every integrator state is clipped component-wise to +-its limit after each step
(i_v_max_m for north/east, i_vz_max_m for down, i_R_max_rad_s for body x/y,
i_Rz_max_rad_s for body z), so the integral force never exceeds k_I * i_v_max_m etc.

omega_d_cutoff_hz is the cutoff of the first-order low-pass filters applied to the desired
angular velocity Omega_d and its derivative, both estimated from the change of R_d.
omega_d_max_rad_s [rad/s] and omega_d_dot_max_rad_s2 [rad/s^2] cap their norms (default 220
deg/s, PX4's MC_ROLLRATE_MAX, and 40 rad/s^2): a step in the commanded velocity is a step in
R_d, whose numerical derivative would otherwise be an impulse of feed-forward moment that
saturates the mixer. Smooth field tracking stays far below both caps.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any


class GainsError(ValueError):
    """A gains preset or gains file is unknown or malformed; the message says where and what."""


@dataclass(frozen=True)
class GeometricGains:
    """Gains and limits of the geometric velocity controller (units in the module docstring)."""

    k_v: float
    k_vz: float
    k_I: float
    k_Iz: float
    k_R: float
    k_Rz: float
    k_Omega: float
    k_Omegaz: float
    k_RI: float
    k_RIz: float
    i_v_max_m: float = 1.0
    i_vz_max_m: float = 1.0
    i_R_max_rad_s: float = 0.3
    i_Rz_max_rad_s: float = 0.3
    omega_d_cutoff_hz: float = 15.0
    omega_d_max_rad_s: float = 3.84
    omega_d_dot_max_rad_s2: float = 40.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise GainsError(f"gain {f.name} must be a number, got {value!r}")
            if not math.isfinite(value) or value < 0.0:
                raise GainsError(f"gain {f.name} must be finite and >= 0, got {value!r}")
        for name in (
            "k_R",
            "k_Rz",
            "k_Omega",
            "k_Omegaz",
            "omega_d_cutoff_hz",
            "omega_d_max_rad_s",
            "omega_d_dot_max_rad_s2",
        ):
            if getattr(self, name) <= 0.0:
                raise GainsError(f"gain {name} must be > 0, got {getattr(self, name)!r}")

    def to_dict(self) -> dict[str, float]:
        """All gains and limits by name (the JSON file format)."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}


# Thesis Table 4.1: (a) Gazebo Typhoon H480, (b) the custom hexa flown for real.
PRESETS: dict[str, GeometricGains] = {
    "typhoon_h480": GeometricGains(
        k_v=8.50, k_vz=11.60, k_I=4.00, k_Iz=10.00, k_R=5.00, k_Rz=1.00,
        k_Omega=0.50, k_Omegaz=0.30, k_RI=0.00, k_RIz=0.00,
    ),
    "custom_hexa": GeometricGains(
        k_v=5.30, k_vz=10.10, k_I=0.00, k_Iz=5.00, k_R=1.50, k_Rz=0.50,
        k_Omega=0.21, k_Omegaz=0.15, k_RI=0.50, k_RIz=0.00,
    ),
}  # fmt: skip

GAIN_NAMES: tuple[str, ...] = tuple(f.name for f in fields(GeometricGains))


def preset_gains(name: str) -> GeometricGains:
    """The Table 4.1 preset for a vehicle name ("typhoon_h480" or "custom_hexa")."""
    try:
        return PRESETS[name]
    except KeyError:
        raise GainsError(
            f"unknown gains preset {name!r}; known: {', '.join(sorted(PRESETS))}"
        ) from None


def gains_from_dict(
    raw: Any, base: GeometricGains | None = None, where: str = "gains"
) -> GeometricGains:
    """Gains from a mapping; a "preset" key (or `base`) supplies every value not given.

    Without a preset or base every gain k_* must be present; limits and the filter cutoff
    default as in GeometricGains. `where` prefixes error messages (e.g. the file path).
    """
    if not isinstance(raw, dict):
        raise GainsError(f"{where}: expected a JSON object, got {type(raw).__name__}")
    values = dict(raw)
    preset = values.pop("preset", None)
    if preset is not None:
        if not isinstance(preset, str):
            raise GainsError(f"{where}: 'preset' must be a string, got {preset!r}")
        try:
            base = preset_gains(preset)
        except GainsError as exc:
            raise GainsError(f"{where}: {exc}") from None
    unknown = sorted(set(values) - set(GAIN_NAMES))
    if unknown:
        raise GainsError(
            f"{where}: unknown gain(s) {', '.join(unknown)}; allowed: preset, "
            + ", ".join(GAIN_NAMES)
        )
    for key, value in values.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise GainsError(f"{where}: {key} must be a number, got {value!r}")
    try:
        if base is not None:
            return replace(base, **{k: float(v) for k, v in values.items()})
        missing = [n for n in GAIN_NAMES if n.startswith("k_") and n not in values]
        if missing:
            raise GainsError(
                f"{where}: missing gain(s) {', '.join(missing)} (or give a 'preset' to start from)"
            )
        return GeometricGains(**{k: float(v) for k, v in values.items()})
    except GainsError as exc:
        if str(exc).startswith(where):
            raise
        raise GainsError(f"{where}: {exc}") from None


def load_gains(path: str | Path, base: GeometricGains | None = None) -> GeometricGains:
    """Read gains from a JSON file: {"preset": "typhoon_h480", "k_v": 9.0, ...}.

    Values in the file override the preset named in it (or `base`); GainsError names the file
    and the offending field.
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise GainsError(f"{p}: cannot read gains file: {exc.strerror or exc}") from None
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as exc:
        raise GainsError(
            f"{p}: invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from None
    return gains_from_dict(raw, base=base, where=str(p))


def gains_for_vehicle(vehicle: str, override_path: str | Path | None = None) -> GeometricGains:
    """The vehicle's Table 4.1 preset, optionally overridden by a gains file."""
    base = preset_gains(vehicle)
    return base if override_path is None else load_gains(override_path, base=base)

"""Physical description of a vehicle (mass, inertia, rotor geometry, motor constants).

One source for the simulator (JSBSim model, mixer) and the GCS (geometric controller, thrust
model). Data lives in airframe/data/<name>.json; frames: body FRD, metres, kilograms, newtons.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

DATA_DIR = Path(__file__).with_name("data")
GRAVITY_M_S2 = 9.80665
AIR_DENSITY_KG_M3 = 1.225  # ISA sea level


class VehicleSpecError(ValueError):
    """A vehicle spec file is missing or malformed; the message names the file and field."""


@dataclass(frozen=True)
class Rotor:
    """One rotor: position in body FRD [m] and spin direction (+1 CCW seen from above, -1 CW)."""

    x_m: float
    y_m: float
    z_m: float
    spin: int


@dataclass(frozen=True)
class VehicleSpec:
    """Rigid-body and propulsion data of one multirotor.

    mass_kg; inertia_kg_m2 3x3 about the centre of mass in body FRD; rotors in PX4 motor order;
    max_thrust_n per rotor; yaw moment = km_m * thrust [N m per N]; motor first-order time
    constants [s]; thrust per rotor = max_thrust_n * u for normalised command u in [0, 1]
    (PX4 with a linearised thrust curve); rotor_drag_coeff: in-plane rotor drag per rotor
    [N/((m/s)(rad/s))], Gazebo's `rotorDragCoefficient`: each rotor adds
    -rotor_drag_coeff * |omega| * v_air_in_plane; body_drag_cda_m2: drag area Cd*A [m^2] per body
    axis (x, y, z): F_i = -0.5 rho Cd A_i |v_i| v_i on the air-relative body velocity;
    radius_m: collision radius of the airframe.
    Optional (defaults 0 / simulator-side): prop_diameter_m (battery current model),
    avionics_current_a (constant electrical load [A]), gear_height_m (CG height above the
    ground when resting on the landing gear [m]), gear_radius_m (horizontal distance of the
    gear feet from the CG [m]). Sources of every number: airframe/data/README.md.
    """

    name: str
    mass_kg: float
    inertia_kg_m2: np.ndarray
    arm_m: float
    rotors: tuple[Rotor, ...]
    max_thrust_n: float
    km_m: float
    tau_up_s: float
    tau_down_s: float
    rotor_drag_coeff: float
    body_drag_cda_m2: tuple[float, float, float]
    radius_m: float
    max_rotor_speed_rad_s: float
    prop_diameter_m: float = 0.0
    avionics_current_a: float = 0.0
    gear_height_m: float = 0.1
    gear_radius_m: float = 0.1

    @property
    def thrust_coeff_n_s2(self) -> float:
        """Rotor thrust coefficient c_f [N/(rad/s)^2]: thrust = c_f * omega^2 (max at max speed)."""
        return self.max_thrust_n / self.max_rotor_speed_rad_s**2

    @property
    def hover_rotor_speed_rad_s(self) -> float:
        """Rotor speed at which all rotors together carry the weight [rad/s]."""
        return math.sqrt(self.mass_kg * GRAVITY_M_S2 / len(self.rotors) / self.thrust_coeff_n_s2)

    @property
    def drag_coeff_n_per_m_s(self) -> float:
        """Total in-plane rotor drag at hover rotor speed [N/(m/s)] (the simulator scales it
        with each rotor's speed; this is its linearisation for feed-forward models)."""
        return self.rotor_drag_coeff * len(self.rotors) * self.hover_rotor_speed_rad_s

    @property
    def body_drag_quad_n_per_m2_s2(self) -> tuple[float, float, float]:
        """0.5 rho Cd A per body axis [N/(m/s)^2] at sea-level ISA density."""
        return tuple(0.5 * AIR_DENSITY_KG_M3 * a for a in self.body_drag_cda_m2)

    @property
    def quad_drag(self) -> float:
        """Horizontal (body x) quadratic body drag [N/(m/s)^2] for feed-forward models."""
        return self.body_drag_quad_n_per_m2_s2[0]

    @property
    def max_total_thrust_n(self) -> float:
        """All rotors at full command [N]."""
        return self.max_thrust_n * len(self.rotors)

    @property
    def hover_thrust_norm(self) -> float:
        """Normalised collective thrust that balances gravity (PX4's MPC_THR_HOVER)."""
        return self.mass_kg * GRAVITY_M_S2 / self.max_total_thrust_n

    def thrust_norm_to_n(self, thrust_norm: float) -> float:
        """Normalised collective thrust [0..1] -> total thrust [N]."""
        return min(max(thrust_norm, 0.0), 1.0) * self.max_total_thrust_n

    def thrust_n_to_norm(self, thrust_n: float) -> float:
        """Total thrust [N] -> normalised collective thrust, clipped to [0..1]."""
        return min(max(thrust_n / self.max_total_thrust_n, 0.0), 1.0)


def _three_floats(value: object) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in value)  # type: ignore[union-attr]
    return (x, y, z)


def available_vehicles() -> list[str]:
    """Names of the vehicles with a spec file."""
    return sorted(p.stem for p in DATA_DIR.glob("*.json"))


def load_vehicle_spec(name: str) -> VehicleSpec:
    """Load airframe/data/<name>.json; VehicleSpecError says which file and field is wrong."""
    path = DATA_DIR / f"{name}.json"
    if not path.is_file():
        raise VehicleSpecError(
            f"unknown vehicle {name!r}: no {path}; known: {', '.join(available_vehicles())}"
        )
    try:
        raw = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise VehicleSpecError(f"{path}: invalid JSON at line {exc.lineno}: {exc.msg}") from exc
    try:
        rotors = tuple(
            Rotor(float(r["x_m"]), float(r["y_m"]), float(r.get("z_m", 0.0)), int(r["spin"]))
            for r in raw["rotors"]
        )
        inertia = np.array(raw["inertia_kg_m2"], dtype=float)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        spec = VehicleSpec(
            name=name,
            mass_kg=float(raw["mass_kg"]),
            inertia_kg_m2=inertia,
            arm_m=float(raw["arm_m"]),
            rotors=rotors,
            max_thrust_n=float(raw["max_thrust_n"]),
            km_m=float(raw["km_m"]),
            tau_up_s=float(raw["tau_up_s"]),
            tau_down_s=float(raw["tau_down_s"]),
            rotor_drag_coeff=float(raw["rotor_drag_coeff"]),
            body_drag_cda_m2=_three_floats(raw["body_drag_cda_m2"]),
            radius_m=float(raw["radius_m"]),
            max_rotor_speed_rad_s=float(raw["max_rotor_speed_rad_s"]),
            prop_diameter_m=float(raw.get("prop_diameter_m", 0.0)),
            avionics_current_a=float(raw.get("avionics_current_a", 0.0)),
            gear_height_m=float(raw.get("gear_height_m", 0.1)),
            gear_radius_m=float(raw.get("gear_radius_m", 0.1)),
        )
    except KeyError as exc:
        raise VehicleSpecError(f"{path}: missing field {exc.args[0]!r}") from exc
    except (TypeError, ValueError) as exc:
        raise VehicleSpecError(f"{path}: {exc}") from exc
    if spec.inertia_kg_m2.shape != (3, 3) or not np.all(np.isfinite(spec.inertia_kg_m2)):
        raise VehicleSpecError(f"{path}: inertia_kg_m2 must be 3 or 3x3 finite numbers")
    for field in (
        "mass_kg", "arm_m", "max_thrust_n", "tau_up_s", "tau_down_s", "radius_m",
        "max_rotor_speed_rad_s", "gear_height_m", "gear_radius_m",
    ):
        value = getattr(spec, field)
        if not (math.isfinite(value) and value > 0):
            raise VehicleSpecError(f"{path}: {field} must be > 0, got {value}")
    if not (math.isfinite(spec.rotor_drag_coeff) and spec.rotor_drag_coeff >= 0) or not all(
            math.isfinite(a) and a >= 0 for a in spec.body_drag_cda_m2):
        raise VehicleSpecError(f"{path}: rotor_drag_coeff and body_drag_cda_m2 must be >= 0")
    return spec

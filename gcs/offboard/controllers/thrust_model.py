"""Collective thrust: normalised command [0..1] <-> total thrust [N].

PX4 maps a normalised collective thrust u to rotor thrust through its thrust curve
THR_MDL_FAC: relative thrust r = (1 - fac) * u + fac * u^2, total thrust = r * max total
thrust. The model is built either from a vehicle spec (max thrust known, linear curve as in
airframe.spec) or from MPC_THR_HOVER and the mass (the max thrust is whatever makes hover
balance gravity at u = MPC_THR_HOVER).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from airframe.spec import GRAVITY_M_S2


class ThrustSpecLike(Protocol):
    """What from_spec needs: airframe.spec.VehicleSpec satisfies it."""

    mass_kg: float

    @property
    def max_total_thrust_n(self) -> float: ...


@dataclass(frozen=True)
class ThrustModel:
    """Thrust curve of one vehicle: max_total_thrust_n [N] at u = 1, thr_mdl_fac in [0, 1]."""

    max_total_thrust_n: float
    thr_mdl_fac: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_total_thrust_n) and self.max_total_thrust_n > 0.0):
            raise ValueError(
                f"max_total_thrust_n must be finite and > 0, got {self.max_total_thrust_n!r}"
            )
        if not (0.0 <= self.thr_mdl_fac <= 1.0):
            raise ValueError(f"thr_mdl_fac must be in [0, 1], got {self.thr_mdl_fac!r}")

    @classmethod
    def from_spec(cls, spec: ThrustSpecLike) -> ThrustModel:
        """Linear curve with the spec's max total thrust (matches VehicleSpec.thrust_norm_to_n)."""
        return cls(max_total_thrust_n=float(spec.max_total_thrust_n), thr_mdl_fac=0.0)

    @classmethod
    def from_hover(cls, mass_kg: float, thr_hover: float, thr_mdl_fac: float = 0.0) -> ThrustModel:
        """From MPC_THR_HOVER: hover (m g) at u = thr_hover on the THR_MDL_FAC curve."""
        if not (math.isfinite(mass_kg) and mass_kg > 0.0):
            raise ValueError(f"mass_kg must be finite and > 0, got {mass_kg!r}")
        if not (0.0 < thr_hover < 1.0):
            raise ValueError(f"MPC_THR_HOVER must be in (0, 1), got {thr_hover!r}")
        if not (0.0 <= thr_mdl_fac <= 1.0):
            raise ValueError(f"THR_MDL_FAC must be in [0, 1], got {thr_mdl_fac!r}")
        rel = (1.0 - thr_mdl_fac) * thr_hover + thr_mdl_fac * thr_hover**2
        return cls(max_total_thrust_n=mass_kg * GRAVITY_M_S2 / rel, thr_mdl_fac=thr_mdl_fac)

    def norm_to_n(self, thrust_norm: float) -> float:
        """Normalised collective thrust (clipped to [0, 1]) -> total thrust [N]."""
        u = min(max(float(thrust_norm), 0.0), 1.0)
        return ((1.0 - self.thr_mdl_fac) * u + self.thr_mdl_fac * u * u) * self.max_total_thrust_n

    def n_to_norm(self, thrust_n: float) -> float:
        """Total thrust [N] -> normalised collective thrust, clipped to [0, 1]."""
        r = min(max(float(thrust_n) / self.max_total_thrust_n, 0.0), 1.0)
        fac = self.thr_mdl_fac
        lin = 1.0 - fac
        if r == 0.0:
            return 0.0
        # Root of fac u^2 + lin u - r = 0 in the cancellation-free form (exact at fac = 0).
        return 2.0 * r / (lin + math.sqrt(lin * lin + 4.0 * fac * r))

    def hover_norm(self, mass_kg: float) -> float:
        """Normalised thrust that balances gravity for mass_kg (MPC_THR_HOVER)."""
        return self.n_to_norm(mass_kg * GRAVITY_M_S2)

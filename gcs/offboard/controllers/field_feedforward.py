"""Feed-forward acceleration from the velocity field's own rate of change (pure).

The field V(x; eta_trav) is known analytically, so the acceleration a vehicle needs to keep
flying it is its total derivative along the motion:

    dV/dt = J_V(x) v  +  (dV/d eta_trav) d(eta_trav)/dt,    dV/d eta_trav = H(D) T

(gcs.mission.field.field_rate gives the first term; the second comes from eta_trav ramps the
sequencer reports as eta_trav_rate_m_s2). Frames: local NED, m/s^2.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from gcs.mission.field import field_rate
from gcs.mission.geometry import SegmentGeometry

_TWO_OVER_PI = 2.0 / math.pi


class GuidanceStepLike(Protocol):
    """The parts of gcs.mission.sequencer.GuidanceOutput used here."""

    distance_m: float
    tangent: Any
    eta_conv: float
    eta_trav: float
    k_f: float
    eta_trav_rate_m_s2: float


def field_feedforward_ned_m_s2(
    segment: SegmentGeometry,
    pos_ned_m: np.ndarray,
    vel_ned_m_s: np.ndarray,
    guidance: GuidanceStepLike,
) -> np.ndarray:
    """dV/dt [m/s^2 NED] at pos_ned_m [m] for a vehicle moving at vel_ned_m_s [m/s] on the
    active segment, with the coefficients of this guidance step."""
    acc = field_rate(
        segment,
        pos_ned_m,
        vel_ned_m_s,
        eta_conv=guidance.eta_conv,
        eta_trav=guidance.eta_trav,
        k_f=guidance.k_f,
    )
    rate = float(guidance.eta_trav_rate_m_s2)
    if rate != 0.0:
        g = _TWO_OVER_PI * math.atan(guidance.k_f * guidance.distance_m)
        h = math.sqrt(max(0.0, 1.0 - g * g))
        acc = acc + rate * h * np.asarray(guidance.tangent, dtype=float)
    return acc


def drag_feedforward_ned_m_s2(
    vel_des_ned_m_s: np.ndarray,
    R_body_to_ned: np.ndarray,
    mass_kg: float,
    drag_coeff_n_per_m_s: float,
    quad_drag: float = 0.0,
) -> np.ndarray:
    """Acceleration [m/s^2 NED] that cancels the airframe drag at the desired velocity.

    Drag model of airframe.spec (as simulated): linear rotor drag drag_coeff_n_per_m_s
    [N/(m/s)] on the body x and y velocity components, quadratic body drag quad_drag
    [N/(m/s)^2] on each body axis; evaluated at the desired velocity in still air (wind
    is left to the integrators).
    """
    r = np.asarray(R_body_to_ned, dtype=float)
    v_b = r.T @ np.asarray(vel_des_ned_m_s, dtype=float)
    f_b = quad_drag * np.abs(v_b) * v_b
    f_b[0] += drag_coeff_n_per_m_s * v_b[0]
    f_b[1] += drag_coeff_n_per_m_s * v_b[1]
    return (r @ f_b) / float(mass_kg)

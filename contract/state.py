"""Rigid-body snapshots of the aircraft, exchanged between simulator, autopilot and guidance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class VehicleState:
    """One kinematic snapshot (ground truth or the estimator's estimate).

    t_s: simulation time [s]; pos_ned_m [m] and vel_ned_m_s [m/s] in local NED relative to
    home; q_wxyz: attitude, rotating body FRD into NED; omega_frd_rad_s: body rates [rad/s];
    acc_ned_m_s2: acceleration [m/s^2] (kinematic, without gravity).
    """

    t_s: float
    pos_ned_m: np.ndarray
    vel_ned_m_s: np.ndarray
    q_wxyz: np.ndarray
    omega_frd_rad_s: np.ndarray
    acc_ned_m_s2: np.ndarray

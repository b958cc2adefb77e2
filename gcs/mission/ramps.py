"""The C1 smoothstep ramp the sequencer blends eta_trav with (and its derivative). Pure."""

from __future__ import annotations


def smoothstep(tau: float) -> float:
    """C1 ramp 3 tau^2 - 2 tau^3 on [0, 1] (0 before, 1 after)."""
    if tau <= 0.0:
        return 0.0
    if tau >= 1.0:
        return 1.0
    return tau * tau * (3.0 - 2.0 * tau)


def smoothstep_rate(tau: float) -> float:
    """d/dtau of :func:`smoothstep`."""
    if tau <= 0.0 or tau >= 1.0:
        return 0.0
    return 6.0 * tau * (1.0 - tau)

"""Transitional: ``VehicleState`` now lives in ``contract.state``; import it from there."""

from contract.state import VehicleState  # noqa: F401

"""Transitional: the quaternion helpers now live in ``contract.frames``; import from there."""

from contract.frames import *  # noqa: F403
from contract.frames import Quat, Vec, wrap_pi  # noqa: F401

"""The compiled per-physics-step kernels, when built, and the switch that turns them off.

`sim_bridge/_hotloop.c` holds compiled twins of the Python functions the simulator runs
every physics step (400 Hz), every attitude step (200 Hz) and every position step (100 Hz):

- `rate_mix6`: `Cascade.update_rates_python`, the rate PID and the six-rotor mix;
- `motor6`: `JSBSimHexa._step6`, the rotor model and the forces handed to JSBSim;
- `unit_quat`: `jsbsim_model.unit_quat_from_euler`, the attitude loop's quaternion;
- `attitude_p`: `Cascade.update_attitude_python`, PX4's attitude P law and rate limits;
- `position_update` (`_hotloop_outer.c`): `Cascade.update_position_python` in its common case,
  PX4's position and velocity control and the attitude of the thrust (100 Hz); outside that
  case it returns None having changed nothing, and the Python runs;
- `hover_thrust_fuse` (`_hotloop_outer.c`): `HoverThrustEstimator.fuse_python`, PX4's
  hover-thrust filter step in air (100 Hz), declining likewise.

Each does the same floating-point operations in the same order as its twin, so a flight gives
the same bits either way (tests/test_sim_hotloop_compiled.py). The Python code stays the
reference: the compiled module is optional (`setup.py` builds it when `make` installs the
package and a C compiler is there; without one the install still succeeds) and
`STREAMLINE_PURE_PYTHON=1` in the environment ignores it. What it buys is in
docs/benchmarks.md (`python -m bench.sim_bench --json` reports which path ran).
"""

from __future__ import annotations

import os
from types import ModuleType

PURE_PYTHON_ENV = "STREAMLINE_PURE_PYTHON"

try:
    from sim_bridge import _hotloop as _built
except ImportError:  # not built (no compiler, or a checkout without `make`)
    _built = None


def built() -> bool:
    """True when the compiled module is importable (whatever the environment says)."""
    return _built is not None


def kernels(use: bool | None = None) -> ModuleType | None:
    """The compiled kernels module, or None for the pure-Python path.

    use None: the compiled one when built and `STREAMLINE_PURE_PYTHON` is unset or "0";
    False: None; True: the compiled one, ImportError when it is not built."""
    if use is False:
        return None
    if use is True:
        if _built is None:
            raise ImportError("sim_bridge._hotloop is not built: run `make setup` (needs a C "
                              "compiler and Python's headers)")
        return _built
    if os.environ.get(PURE_PYTHON_ENV, "0") not in ("", "0"):
        return None
    return _built

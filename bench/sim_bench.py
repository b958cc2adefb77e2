"""Simulator speed: real-time factor of the in-process closed loop vs bare JSBSim stepping.

    python -m bench.sim_bench [--json] [--duration S] [--repeats N]

Closed loop (issue 3): custom_hexa, 400 Hz physics with the PX4-like rate loop, 200 Hz
attitude, 100 Hz position/velocity loop, 50 Hz guidance (the gcs.mission Sequencer flying
the thesis circle at 1 m/s from the estimate), recording on; one process, one core.
Baseline, measured in the same run on the same aircraft model: a bare FGFDMExec.run() loop
at 400 Hz with no property access. Figures are medians over `repeats` runs, interleaved;
the ratio closed/bare shows what our Python costs. Target (issue 17), on CPU time: closed
loop >= 100x real time (aim 150x) and closed/bare >= 0.33; `meets_target` judges both.
`hot_loop` says whether the closed loop ran the compiled per-step kernels (sim_bridge.hotloop,
the default when built) or the pure-Python path; with the kernels, the pure-Python closed
loop is measured too in the same run (`python_*`), the in-run baseline.
On a shared machine the CPU figures still move with the load (caches, SMT siblings): compare
builds in one run, interleaved, as docs/benchmarks.md does.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from gcs.cli.output import emit_json

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TARGET_RTF = 100.0  # closed loop, CPU time
AIM_RTF = 150.0
TARGET_RATIO = 0.33  # closed over bare JSBSim, CPU time


def _closed_loop_rtf(duration_s: float, compiled: bool | None = None) -> tuple[float, float]:
    from contract.setpoints import VelocitySetpoint
    from gcs.mission.io import mission_from_dict
    from gcs.mission.sequencer import Sequencer
    from sim_bridge.control.flight_tasks import Takeoff
    from sim_bridge.core import SimCore
    from sim_bridge.simulation import Simulation

    raw = json.loads((EXAMPLES / "thesis-circle.json").read_text())
    raw["defaults"] = {"speed": 1.0, "convergence_speed": 1.0, "k_f": 8.0}
    raw["segments"][0]["turns"] = 100.0
    mission = mission_from_dict(raw)
    core = SimCore("custom_hexa", physics_hz=400.0, compiled=compiled)
    core.arm()
    core.set_task(Takeoff(alt_m=1.2))
    while not core.task.done:
        core.step(40)
    core.set_task(None)
    seq = Sequencer(mission)

    def guidance(t_s, est):
        v = seq.step(est.pos_ned_m, t_s).vel_ned_m_s
        return VelocitySetpoint((float(v[0]), float(v[1]), float(v[2])))

    sim = Simulation(core, guidance, guidance_hz=50.0, record=True)
    t0, c0 = time.perf_counter(), time.process_time()
    sim.run(duration_s=duration_s)
    return (duration_s / (time.perf_counter() - t0), duration_s / (time.process_time() - c0))


def _bare_rtf(duration_s: float) -> tuple[float, float]:
    from airframe.spec import load_vehicle_spec
    from sim_bridge.jsbsim_model import JSBSimHexa

    model = JSBSimHexa(load_vehicle_spec("custom_hexa"), physics_hz=400.0)
    fdm = model.fdm
    n = round(duration_s * 400.0)
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        fdm.run()
    return (duration_s / (time.perf_counter() - t0), duration_s / (time.process_time() - c0))


def run(duration_s: float = 20.0, repeats: int = 3, **_: Any) -> dict[str, Any]:
    """Median real-time factors of the closed loop and of bare JSBSim, and their ratio.

    *_rtf figures use wall-clock time; *_cpu_rtf use this process's CPU time (on a shared,
    busy machine the CPU figures show what the code costs, the wall figures what you get).
    """
    from sim_bridge import hotloop

    compiled = hotloop.kernels() is not None
    closed, bare, python = [], [], []
    for _ in range(repeats):
        closed.append(_closed_loop_rtf(duration_s))
        bare.append(_bare_rtf(duration_s))
        if compiled:  # the pure-Python reference path, measured in the same run
            python.append(_closed_loop_rtf(duration_s, compiled=False))
    c = statistics.median(x[0] for x in closed)
    b = statistics.median(x[0] for x in bare)
    c_cpu = statistics.median(x[1] for x in closed)
    b_cpu = statistics.median(x[1] for x in bare)
    py_cpu = statistics.median(x[1] for x in python) if python else c_cpu
    return {
        "hot_loop": "compiled" if compiled else "python",
        "python_closed_loop_cpu_rtf": round(py_cpu, 1),
        "python_closed_over_bare_cpu": round(py_cpu / b_cpu, 3),
        "closed_loop_rtf": round(c, 1),
        "bare_jsbsim_rtf": round(b, 1),
        "closed_over_bare": round(c / b, 3),
        "closed_loop_cpu_rtf": round(c_cpu, 1),
        "bare_jsbsim_cpu_rtf": round(b_cpu, 1),
        "closed_over_bare_cpu": round(c_cpu / b_cpu, 3),
        "closed_loop_steps_per_s": round(c * 400.0),
        "bare_jsbsim_steps_per_s": round(b * 400.0),
        "target_rtf": TARGET_RTF,
        "aim_rtf": AIM_RTF,
        "target_ratio": TARGET_RATIO,
        "meets_target": c_cpu >= TARGET_RTF and c_cpu / b_cpu >= TARGET_RATIO,
        "duration_s": duration_s,
        "repeats": repeats,
        "closed_loop_rtf_runs": [round(x[0], 1) for x in closed],
        "bare_jsbsim_rtf_runs": [round(x[0], 1) for x in bare],
        "closed_loop_cpu_rtf_runs": [round(x[1], 1) for x in closed],
        "bare_jsbsim_cpu_rtf_runs": [round(x[1], 1) for x in bare],
        "python_closed_loop_cpu_rtf_runs": [round(x[1], 1) for x in python],
    }


def main(argv: list[str] | None = None) -> int:
    """CLI entry: prints a table, or one JSON object with --json."""
    parser = argparse.ArgumentParser(prog="python -m bench.sim_bench", description=__doc__)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--duration", type=float, default=20.0, metavar="S",
                        help="simulated seconds per measurement (default 20)")
    parser.add_argument("--repeats", type=int, default=3, metavar="N",
                        help="measurements per figure, median reported (default 3)")
    args = parser.parse_args(argv)
    if args.duration <= 0 or args.repeats < 1:
        parser.error("--duration must be > 0 and --repeats >= 1")
    figures = run(duration_s=args.duration, repeats=args.repeats)
    if args.json:
        emit_json(figures)
    else:
        for key, value in figures.items():
            sys.stdout.write(f"{key:26s} {value}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Coefficient planner comparison (issue 19): the scenarios of scenarios/coefficient-planner/
flown in four modes (bench.planner_flight: path following + planner, path following,
trajectory tracking, trajectory tracking + the same distance rule), lockstep in-process.

Writes docs/results/coefficient-planner.md (the table: collisions, minimum clearance, time
waiting, cross-track error, outcome) and one PNG per scenario (range reading straight ahead
and the planner's along-path clearance; eta_trav; the true clearance, over time).

    python -m bench.coefficient_planner_bench [--scenarios a,b] [--modes pf+planner,pf]
        [--vehicle typhoon_h480] [--out docs/results] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from bench.planner_flight import MODES, FlightTrace, fly
from gcs.mission.geometry import compile_path
from gcs.scenario.loader import load_scenario

ROOT = Path(__file__).resolve().parent.parent
SCENARIO_DIR = ROOT / "scenarios" / "coefficient-planner"
ORDER = ("walker-crossing", "forklift-stops-20s", "box-never-leaves", "false-echo",
         "sensor-dropout")
COMMAND = "python -m bench.coefficient_planner_bench"


def _finite(xs: list[float], cap: float = 12.0) -> list[float]:
    return [x if math.isfinite(x) else math.nan for x in (min(v, cap) for v in xs)]


def plot(name: str, title: str, traces: dict[str, FlightTrace], out: Path) -> Path:
    """Three panels over time: range straight ahead + along-path clearance (planner runs),
    eta_trav per mode, true clearance per mode."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    pf = traces.get("pf+planner")
    if pf is not None:
        ax[0].plot(pf.t, _finite(pf.forward_m), lw=0.8, label="scanner bin 0 (straight ahead)")
        ax[0].plot(pf.t, _finite(pf.clearance), lw=1.2, label="planner: clearance along path")
    ax[0].set_ylabel("range [m]")
    ax[0].set_ylim(0, 12)
    ax[0].legend(loc="upper right", fontsize=8)
    for mode, tr in traces.items():
        ax[1].plot(tr.t, tr.eta_trav, lw=1.0, label=mode)
        ax[2].plot(tr.t, _finite(tr.gap, 6.0), lw=1.0, label=mode)
    ax[1].set_ylabel("eta_trav [m/s]")
    ax[1].legend(loc="upper right", fontsize=8)
    ax[2].axhline(0.0, color="k", lw=0.6)
    ax[2].set_ylabel("true clearance [m]")
    ax[2].set_xlabel("time since release [s]")
    ax[2].set_ylim(-0.2, 6.0)
    fig.suptitle(f"{title} ({name})")
    fig.tight_layout()
    path = out / f"coefficient-planner-{name}.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def table(rows: list[dict[str, Any]]) -> str:
    """The markdown comparison table."""
    head = ("| scenario | mode | collisions | min clearance [m] | time waiting [s] | "
            "follow [s] | XTE rms / max [m] | outcome |")
    lines = [head, "|" + "---|" * 8]
    for r in rows:
        lines.append(
            f"| {r['scenario']} | {r['mode']} | {r['collisions']} | {r['min_clearance_m']} | "
            f"{r['waiting_s']} | {r['follow_s']} | {r['xte_rms_m']} / {r['xte_max_m']} | "
            f"{r['ended_by']} |")
    return "\n".join(lines)


def run(names: list[str], modes: list[str], vehicle: str | None, out: Path,
        plots: bool = True) -> list[dict[str, Any]]:
    """Fly every scenario in every mode; write the plots; return the table rows."""
    rows = []
    for name in names:
        sc = load_scenario(SCENARIO_DIR / f"{name}.json")
        path = compile_path(sc.mission)
        traces = {}
        for mode in modes:
            t0 = time.perf_counter()
            tr = fly(sc, mode, vehicle)
            traces[mode] = tr
            row = {"scenario": name, **tr.figures(path),
                   "wall_s": round(time.perf_counter() - t0, 1)}
            rows.append(row)
            print(json.dumps(row), file=sys.stderr)
        if plots:
            out.mkdir(parents=True, exist_ok=True)
            plot(name, sc.title, traces, out)
    return rows


def write_markdown(rows: list[dict[str, Any]], out: Path, argv: list[str]) -> Path:
    """docs/results/coefficient-planner.md."""
    names = list(dict.fromkeys(r["scenario"] for r in rows))
    cmd = " ".join([COMMAND, *argv])
    body = [
        "# Coefficient planner: reactive eta_trav from range sensors (issue 19)",
        "",
        "Thesis sections 2.4 and 5.2: eta_trav does not affect convergence, so a range "
        "sensor may drive it. Each scenario (scenarios/coefficient-planner/) is flown "
        "lockstep in-process on the Typhoon H480 with a forward rangefinder and a 72-sector "
        "scanner (simulated as PX4 gets them, decoded from DISTANCE_SENSOR / "
        "OBSTACLE_DISTANCE) in four modes: path following with the planner (`pf+planner`), "
        "without it (`pf`), trajectory tracking (`traj`) and trajectory tracking with the "
        "same distance rule on its time scaling (`traj+planner`). Truth figures. The aisle "
        "has shelves 1.5 m either side of the path (they never stop the vehicle). "
        "Collisions end the run (the world's 'stop' policy). Min clearance is the true "
        "surface-to-surface gap to the nearest obstacle, shelves included; time waiting is "
        "the time stopped while travelling (planned hovers excluded); XTE counts the "
        "end-point overshoot.",
        "",
        f"Reproduce: `{cmd}` (about 20 min on a loaded 2-core machine; `--scenarios` and "
        "`--modes` pick a subset; `--json` prints the rows).",
        "",
        table(rows),
        "",
        "Time waiting counts every tick slower than 0.05 m/s while travelling; the start "
        "and after-hover speed ramps contribute about 1.1 s (path following) and 1.7 s "
        "(trajectory) to every run, obstacle or not. In the plots the trajectory runs' "
        "eta_trav is the speed of their reference clock (rate x nominal speed: it does not "
        "drop on hovers, the reference itself holds there).",
        "",
        "## How the planner decides (gcs/offboard/guidance/travel_planner.py)",
        "",
        "- Each range frame (decoded from OBSTACLE_DISTANCE / DISTANCE_SENSOR with PX4's "
        "semantics) becomes a clearance ALONG THE PATH: the arc length to where the corridor "
        "of half width `half_width_m` around the path ahead first meets a return (lines and "
        "arcs alike, up to the next hover). Shelves beside the aisle are outside the corridor "
        "and never slow the vehicle.",
        "- PX4's stop rule (CollisionPrevention): the admissible speed stops `keep_m` short "
        "after the sensor / guidance latency at the planned deceleration; the command is "
        "lowered by `decel x tau` for the velocity loop's lag (tau = 1 / MPC_XY_VEL_P_ACC).",
        "- A return must persist two frames (a one-frame false echo does nothing); no frame "
        "for 0.5 s is a dropout: the speed is capped at 0.3 m/s and at what the last known "
        "clearance allows.",
        "- A warning field (returns within 1.3 m of the path in the next 4 m, outside the "
        "corridor) caps the speed at 0.5 m/s: a person about to step onto the path.",
        "- Blocked: eta_trav holds the vehicle `keep_m` short on the path (backing off if "
        "closer), waits with hysteresis (clear by 0.5 m for 1 s, then a gentle ramp), and "
        "after an optional timeout holds, lands or reverses along the path to the previous "
        "hover point and lands (box-never-leaves).",
        "- Only eta_trav changes: with nothing in the way the planner returns the sequencer's "
        "output untouched, so the flights with and without it are identical (the false-echo "
        "and dropout rows outside their events, and tests/test_travel_planner_flight.py).",
        "",
    ]
    for n in names:
        body += [f"![{n}](coefficient-planner-{n}.png)", ""]
    out.mkdir(parents=True, exist_ok=True)
    path = out / "coefficient-planner.md"
    path.write_text("\n".join(body))
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default=",".join(ORDER))
    ap.add_argument("--modes", default=",".join(MODES))
    ap.add_argument("--vehicle", default=None)
    ap.add_argument("--out", default=str(ROOT / "docs" / "results"))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    names = [s for s in args.scenarios.split(",") if s]
    modes = [m for m in args.modes.split(",") if m]
    bad = [m for m in modes if m not in MODES] + [
        n for n in names if not (SCENARIO_DIR / f"{n}.json").is_file()]
    if bad:
        msg = {"ok": False, "problems": [{"loc": "args", "msg": f"unknown: {bad}"}]}
        print(json.dumps(msg) if args.json else f"unknown scenario/mode: {bad}")
        return 2
    out = Path(args.out)
    rows = run(names, modes, args.vehicle, out)
    md = write_markdown(rows, out, [a for a in (argv if argv is not None else sys.argv[1:])
                                    if a != "--json"])
    if args.json:
        print(json.dumps({"ok": True, "rows": rows, "markdown": str(md)}))
    else:
        print(table(rows))
        print(f"\nwritten {md}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

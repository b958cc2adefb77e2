"""Every built-in scenario's expectations, in-process, for every controller it lists.

Real runs: the mission runner on the in-process simulator (JSBSim + PX4-like autopilot on a
lockstep clock) for 'velocity' and 'trajectory', the lockstep geometric f/M loop for
'geometric'. No figures (the CLI tests and the report make those).

KNOWN_MISSES lists the expectations that a run misses as measured, with why; the test
demands exactly those misses, so a new miss fails and so does a known one that starts to
pass (then remove it here and from docs/scenarios.md). The expectations were written before
the runs and have not been moved to meet them.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from gcs.scenario.loader import builtin_scenarios, load_scenario
from gcs.scenario.run import RunResult, run_scenario

SCENARIOS = {p.stem: p for p in builtin_scenarios()}
CASES = [(name, ctl) for name, path in SCENARIOS.items()
         for ctl in load_scenario(path).controllers]

KNOWN_MISSES: dict[tuple[str, str], dict[str, str]] = {
    ("gust-while-hovering", "trajectory"): {
        "min_clearance_m": "returning on its position error, trajectory tracking overshoots "
                           "towards the wall: clearance 0.490 m (< 0.5 m; 0.488 m with the "
                           "former low-pass hover-thrust estimator, 0.497 m before the "
                           "per-rotor-speed drag of issue 14)",
    },
    ("hover-sequence", "velocity"): {
        "xte_max_m": "the field stops abruptly at the end of the last line (0.3 m/s to the "
                     "final hold); PX4's velocity loop overshoots the end point by 0.156 m",
    },
    ("hover-sequence", "trajectory"): {
        "xte_max_m": "the time reference stops abruptly at the end point too (it ramps up "
                     "after hovers, never down before them): 0.152 m overshoot",
    },
    ("traversal-reversal", "velocity"): {
        "xte_max_m": "flying back, the field stops at the line's start point; PX4's velocity "
                     "loop overshoots it by 0.060 m (> 0.05 m; 0.063 m before issue 14's "
                     "drag model); sideways it stays within 1 mm",
    },
}


@functools.cache
def result(name: str, controller: str) -> RunResult:
    """One in-process run (cached: the claim tests below reuse it)."""
    return run_scenario(load_scenario(SCENARIOS[name]), controller)


def test_the_builtin_scenarios_are_there() -> None:
    assert {"wind-gust-circle", "perceptual-aliasing-corridor", "traversal-reversal",
            "hover-sequence"} <= set(SCENARIOS)
    assert len(SCENARIOS) >= 6
    for name in ("wind-gust-circle", "perceptual-aliasing-corridor"):
        sc = load_scenario(SCENARIOS[name])
        assert set(sc.controllers) == {"velocity", "geometric", "trajectory"}
        assert "mavlink" in sc.transports


@pytest.mark.parametrize(("name", "controller"), CASES, ids=[f"{n}-{c}" for n, c in CASES])
def test_scenario_expectations(name: str, controller: str) -> None:
    r = result(name, controller)
    assert r.error is None, r.error
    assert r.checks, "every listed controller has expectations"
    failed = {c.metric: c for c in r.checks if not c.passed}
    expected = KNOWN_MISSES.get((name, controller), {})
    report = "; ".join(f"{c.requirement}: measured {c.value}" for c in r.checks)
    assert set(failed) == set(expected), report


def test_safety_scenarios_prove_the_claim() -> None:
    """Trajectory tracking collides in both thesis safety scenarios; path following does not."""
    for name in ("wind-gust-circle", "perceptual-aliasing-corridor"):
        assert result(name, "trajectory").metrics["collision"] is True
        for ctl in ("velocity", "geometric"):
            m = result(name, ctl).metrics
            assert m["collision"] is False
            assert m["min_clearance_m"] > 0.3


def test_gust_setpoint_runs_away_reference_point_stays(  # thesis Fig. 4.5
) -> None:
    tt = result("wind-gust-circle", "trajectory").metrics
    # the setpoint kept moving along the circle: far further from the vehicle than the path
    assert tt["max_reference_gap_m"] > tt["max_deviation_m"] + 2.0
    for ctl in ("velocity", "geometric"):
        m = result("wind-gust-circle", ctl).metrics
        # the reference point is the closest point on the path: its distance IS the deviation
        assert m["max_reference_gap_m"] == pytest.approx(m["max_deviation_m"], abs=0.02)
        assert m["max_deviation_m"] > 1.0


def test_aliasing_reacquires_corridor_2_trajectory_chases_corridor_3(  # thesis Fig. 4.13
) -> None:
    correction_s = 22.0
    for ctl in ("velocity", "geometric"):
        tr = result("perceptual-aliasing-corridor", ctl).trace
        assert tr is not None
        i = tr.index_at(correction_s + 0.5)
        assert tr.segment[i] == 2  # corridor 2's segment, re-acquired from the corrected estimate
        assert abs(tr.ref_ned_m[i][0]) < 0.05  # the reference point is in corridor 2 (n = 0)
        # and it flies corridor 2 eastwards, its own direction (it was flying west before)
        assert tr.truth_ned_m[-1][1] - tr.truth_ned_m[i][1] > 1.0
    tr = result("perceptual-aliasing-corridor", "trajectory").trace
    assert tr is not None
    ref_n = tr.ref_ned_m[tr.t_s > correction_s][:, 0]
    ref_n = ref_n[np.isfinite(ref_n)]  # (no setpoint once the vehicle is down)
    assert len(ref_n) > 10
    assert np.all(np.abs(ref_n + 2.4) < 0.01)  # its setpoint stays in corridor 3


def test_hover_return_overshoot_larger_for_trajectory_tracking() -> None:
    tt = result("gust-while-hovering", "trajectory").metrics
    for ctl in ("velocity", "geometric"):
        assert result("gust-while-hovering", ctl).metrics["min_clearance_m"] > \
            tt["min_clearance_m"] + 0.1


def test_reversal_turns_near_3_m_and_comes_back() -> None:  # thesis Fig. 5.2
    m = result("traversal-reversal", "velocity").metrics
    assert 2.9 <= m["along_track_max_m"] <= 3.1
    assert m["along_track_final_m"] < 0.05


def test_scenario_files_are_json_objects_with_a_schema() -> None:
    import json

    for path in SCENARIOS.values():
        raw = json.loads(Path(path).read_text())
        assert raw["schema"] == "streamline.scenario/1"
        assert raw["name"] == Path(path).stem

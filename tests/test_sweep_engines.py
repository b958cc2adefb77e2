"""The same sweep gives the same rows on one core, two worker processes and a local Ray of
2 CPUs (rows compared without wall time and version); the rows file has one row per run."""

from __future__ import annotations

import importlib.util

import pytest

from gcs.scenario.sweep import load_sweep
from gcs.scenario.sweep.engines import LocalEngine, RayEngine
from gcs.scenario.sweep.rows import read_rows
from gcs.scenario.sweep.runner import run_sweep
from gcs.scenario.sweep.worker import comparable
from tests.test_sweep_fixture import write_tiny

pytestmark = pytest.mark.slow


def _rows(engine, tmp_path, name: str) -> list[dict]:
    sweep = load_sweep(write_tiny(tmp_path))
    res = run_sweep(sweep, engine, tmp_path / name)
    assert res.total == res.flown == sweep.n_runs == 4
    on_disk = read_rows(tmp_path / name / "rows.jsonl")
    assert sorted(r["run_id"] for r in on_disk) == sorted(r["run_id"] for r in res.rows)
    return sorted((comparable(r) for r in on_disk), key=lambda r: r["run_id"])


@pytest.fixture(scope="module")
def one_job(tmp_path_factory) -> list[dict]:
    return _rows(LocalEngine(1), tmp_path_factory.mktemp("one"), "out")


def test_one_job_rows_are_the_runs_own(one_job) -> None:
    assert all(r["outcome"] == "safe" and r["error"] is None for r in one_job)
    dev = {(r["controller"], r["params"]["gust_m_s"]): r["metrics"]["max_deviation_m"]
           for r in one_job}
    # a 6 m/s gust moves the hexa several times further than a 1 m/s one (measured: ~5x)
    for c in ("velocity", "trajectory"):
        assert dev[(c, 6.0)] > 2.5 * dev[(c, 1.0)]
    assert len({r["seed"] for r in one_job}) == 2  # one seed per cell, shared by controllers


def test_two_jobs_give_identical_rows(one_job, tmp_path) -> None:
    assert _rows(LocalEngine(2), tmp_path, "out") == one_job


@pytest.mark.ray
@pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                    reason="Ray is not installed (pip install 'streamline-gcs[sweep]')")
def test_ray_on_two_local_cpus_gives_identical_rows(one_job, tmp_path) -> None:
    assert _rows(RayEngine(jobs=2), tmp_path, "out") == one_job

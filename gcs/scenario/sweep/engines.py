"""Where a sweep's runs are flown: the engine seam.

An engine takes the runs still to fly and calls ``on_row(row)`` in the calling process as
each one completes (in completion order). ``LocalEngine`` flies them in this process
(``jobs`` = 1) or in a process pool; ``RayEngine`` submits each run as a Ray task
(``num_cpus=1``) to a running cluster (``address``, or ``RAY_ADDRESS``) or to a local Ray
started for the sweep with ``jobs`` CPUs. Ray comes with the extra
``pip install 'streamline-gcs[sweep]'``; the nodes of a cluster need the package installed.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any, Protocol

from gcs.scenario.sweep.cells import RunSpec
from gcs.scenario.sweep.worker import fly_run

RowFn = Callable[[dict[str, Any]], None]
ENGINES = ("local", "ray")
REPO_ROOT = Path(__file__).resolve().parents[3]
# A local Ray's raylet gives its dashboard agent a fixed 15 s to start (ray-project/ray
# issue 65983) and dies when a loaded machine is slower: start it again, up to this often.
START_ATTEMPTS = 3


class EngineError(RuntimeError):
    """An engine that cannot start (Ray not installed, no cluster at the address)."""


class Engine(Protocol):
    """Flies runs and reports each row as it completes."""

    name: str
    workers: int

    def run(self, runs: Iterable[RunSpec], on_row: RowFn) -> None:
        """Fly every run; ``on_row`` is called once per run, in this process."""


class LocalEngine:
    """This machine: in this process (jobs = 1) or a pool of ``jobs`` worker processes."""

    name = "local"

    def __init__(self, jobs: int = 1):
        self.workers = max(1, int(jobs))

    def run(self, runs: Iterable[RunSpec], on_row: RowFn) -> None:
        """Fly the runs; rows arrive in completion order."""
        if self.workers == 1:
            for r in runs:
                on_row(fly_run(r))
            return
        with ProcessPoolExecutor(max_workers=self.workers) as pool:
            futures = [pool.submit(fly_run, r) for r in runs]
            try:
                for f in as_completed(futures):
                    on_row(f.result())
            except BaseException:
                for f in futures:
                    f.cancel()
                raise


class RayEngine:
    """Ray tasks on a cluster at ``address`` (or ``RAY_ADDRESS``), else a local Ray of
    ``jobs`` CPUs started (and shut down) for the sweep."""

    name = "ray"

    def __init__(self, jobs: int = 2, address: str | None = None):
        try:
            import ray  # noqa: F401
        except ImportError:
            raise EngineError("the ray engine needs Ray: pip install 'streamline-gcs[sweep]'"
                              ) from None
        self.address = address or os.environ.get("RAY_ADDRESS") or None
        self.jobs = max(1, int(jobs))
        self.workers = self.jobs

    def start(self) -> bool:
        """Start a local Ray or connect to the cluster; False if Ray was already up."""
        import ray

        if ray.is_initialized():
            return False
        kwargs: dict[str, Any] = {"log_to_driver": False, "include_dashboard": False,
                                  "configure_logging": False}
        if self.address:
            kwargs["address"] = self.address
        else:
            kwargs["num_cpus"] = self.jobs
            kwargs["runtime_env"] = {"env_vars": {"PYTHONPATH": str(REPO_ROOT)}}
        for attempt in range(1, START_ATTEMPTS + 1):
            try:
                ray.init(**kwargs)
                break
            except Exception as exc:  # ray.init raises a bare Exception on a startup timeout
                ray.shutdown()
                if self.address or attempt == START_ATTEMPTS:
                    raise EngineError(f"cannot start or reach Ray ({self.address or 'local'})"
                                      f": {exc}") from None
        self.workers = int(ray.cluster_resources().get("CPU", self.jobs))
        return True

    def run(self, runs: Iterable[RunSpec], on_row: RowFn) -> None:
        """Submit every run as a task; rows arrive as tasks finish."""
        import ray

        started = self.start()
        try:
            task = ray.remote(num_cpus=1, max_retries=2)(fly_run)
            pending = [task.remote(r) for r in runs]
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    on_row(ray.get(ref))
        finally:
            if started:
                ray.shutdown()


def make_engine(name: str, jobs: int | None = None, address: str | None = None) -> Engine:
    """An engine by name (``local`` or ``ray``); ``jobs`` defaults to the CPU count."""
    n = jobs if jobs is not None else (os.cpu_count() or 1)
    if name == "local":
        return LocalEngine(n)
    if name == "ray":
        return RayEngine(n, address)
    raise EngineError(f"unknown engine {name!r}; known: {', '.join(ENGINES)}")

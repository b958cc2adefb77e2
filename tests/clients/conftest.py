"""Client programs, written the way PX4's users write them, against ``python -m sim_bridge``.

Each test starts its own simulator through ``gcs.sim_launcher.SimProcess`` (free ports, the
child dies with the test) and drives it with an unmodified client library: MAVSDK 4.x
(``mavsdk.asyncio``) or pymavlink. They assert on the flown result (ground truth), not on
our internals.
"""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MAVLINK20", "1")

from gcs.sim_launcher import SimProcess  # noqa: E402


def pytest_collection_modifyitems(items):
    """Every client test flies over real MAVLink (marker ``mavlink``)."""
    for item in items:
        if "tests/clients/" in str(item.fspath):
            item.add_marker(pytest.mark.mavlink)


@pytest.fixture
def sim_factory():
    """``start(speed=..., extra_args=...)`` -> a started SimProcess, stopped after the test."""
    started: list[SimProcess] = []

    def start(speed: float = 2.0, **kwargs) -> SimProcess:
        sim = SimProcess(speed=speed, **kwargs)
        sim.start()
        started.append(sim)
        return sim

    yield start
    for sim in started:
        sim.stop()
        sim.cleanup()

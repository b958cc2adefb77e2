"""A signed flight end to end: real MAVSDK -> gcs.offboard.signing_proxy -> ``python -m sim_bridge
--signing-key FILE``, while another process fires unsigned and wrongly-signed commands (force
disarm, flight termination, Hold, Land) at the simulator's sockets and unsigned/forged frames
at the proxy. The flight completes as an unsigned one does (same cross-track bound as
tests/test_fly_mavlink.py) and every hostile frame is dropped and counted on its side.
"""

from __future__ import annotations

import asyncio
import json
import os
import re

import pytest

os.environ.setdefault("MAVLINK20", "1")
from bench.signing_bench import Attacker, udp_ports_of  # noqa: E402
from common.mavlink_signing import create_key_file  # noqa: E402
from gcs.offboard.mavsdk_vehicle import MavsdkVehicle, RealClock  # noqa: E402
from gcs.offboard.runner import MissionRunner  # noqa: E402
from gcs.offboard.signing_proxy import start_signing_link  # noqa: E402
from gcs.sim_launcher import SimProcess  # noqa: E402
from tests.flight_kit import example_at, speed_scaled_config  # noqa: E402

pytestmark = [pytest.mark.mavlink, pytest.mark.slow]
# 50 Hz ground loop x 2 = 100 Hz of wall clock, within docs/testing.md's rule for wire flights.
# At 3 (150 Hz) a fresh-clone run beside a one-core busy loop achieved 32 ticks per simulated
# second and 0.128 m RMS; at 2 beside the same loop, 0.080-0.082 m in six runs.
SPEED = 2.0


def _sim_rejected(log: str) -> int:
    total = 0
    for link in ("api", "gcs"):
        found = re.findall(rf"link {link} counters: (\{{.*\}})", log)
        assert found, log[-2000:]
        total += json.loads(found[-1])["signing_rejected"]
    return total


async def test_signed_flight_completes_while_hostile_frames_are_dropped(tmp_path):
    key_file = tmp_path / "link.key"
    create_key_file(key_file)
    sim = SimProcess(speed=SPEED, extra_args=("--signing-key", str(key_file)))
    sim.start()
    proxy = None
    attacker = None
    try:
        url, proxy = start_signing_link(sim.url, key_file)
        vehicle = MavsdkVehicle(url, clock=RealClock(speed=SPEED))
        attacker = Attacker(udp_ports_of(sim.proc.pid), sim.api_port)
        attacker.start()
        runner = MissionRunner(vehicle, example_at(0.5), speed_scaled_config(tmp_path, SPEED))
        summary = await runner.run()
        await vehicle.close()
        attacker.finish()
        await asyncio.sleep(0.3)
    finally:
        if attacker is not None and attacker.is_alive():
            attacker.finish()
        if proxy is not None:
            proxy.stop()
        sim.stop()
    log = sim.log_text()
    assert summary.outcome == "completed", (summary.reason, log[-2000:])
    assert summary.truth_cross_track_rms_m is not None
    assert summary.truth_cross_track_rms_m < 0.10  # the unsigned flight's bound
    assert summary.landed and summary.disarmed
    assert attacker.sent_to_sim > 100 and attacker.sent_to_proxy > 50
    assert _sim_rejected(log) == attacker.sent_to_sim
    c = proxy.counters()
    assert c["dropped_unsigned"] + c["dropped_bad_signature"] == attacker.sent_to_proxy, c
    assert c["to_vehicle"] > 1000 and c["to_mavsdk"] > 1000, c

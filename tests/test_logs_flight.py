"""Issue 16, after the flight: one real MAVSDK flight against `python -m sim_bridge --log-dir`
through the GCS relay leaves (1) a .tlog that pymavlink and `mavlogdump.py` read and whose
positions are those of the CSV record, and (2) a ULog on the vehicle that pyulog reads, that
the vehicle lists with its size on disk and that MAVSDK's LogFiles downloads byte for byte.

Positions: the record's estimate columns come from MAVSDK's position_velocity_ned, which is
LOCAL_POSITION_NED: each row's (n, e, d) must be one of the tlog's LOCAL_POSITION_NED
samples (the CSV keeps 6 decimals of a float32, hence 1e-6 m). The ULog samples the same
estimate on the vehicle's clock: where a ULog sample and a LOCAL_POSITION_NED share a
millisecond of boot time they are one physics state and agree to float32 rounding.
"""

from __future__ import annotations

import asyncio
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from contract.geodetic import geodetic_to_ned  # noqa: E402
from gcs.logs.tlog import TlogWriter  # noqa: E402
from gcs.logs.vehicle_logs import VehicleLogs  # noqa: E402
from gcs.offboard.mavlink_relay import MavlinkRelay  # noqa: E402
from gcs.offboard.mavsdk_vehicle import MavsdkVehicle, RealClock  # noqa: E402
from gcs.offboard.record import read_record  # noqa: E402
from gcs.offboard.runner import MissionRunner  # noqa: E402
from gcs.sim_launcher import SimProcess  # noqa: E402
from sim_bridge.mavlink.config import PX4_SITL_HOME  # noqa: E402
from tests.test_fly_mavlink import config, short_line  # noqa: E402

pytestmark = [pytest.mark.mavlink, pytest.mark.slow]

SPEED = 1.5
"""Simulated seconds per wall-clock second. The runner believes the arm when a 1 Hz (wall
clock) heartbeat shows it within 3 s of vehicle time (gcs.offboard.confirm): at 3x that is
1 s of wall clock, which a loaded machine misses; at 1.5x it is 2 s."""


def read_tlog_in_order(path: Path) -> list:
    """Every message of a .tlog in file order, through pymavlink's own log reader."""
    conn = mavutil.mavlink_connection(str(path))
    out = []
    while (msg := conn.recv_match()) is not None:
        out.append(msg)
    conn.close()
    return out


def read_tlog(path: Path) -> dict[str, list]:
    """Messages of a .tlog by type, through pymavlink's own log reader."""
    conn = mavutil.mavlink_connection(str(path))
    out: dict[str, list] = {}
    while True:
        msg = conn.recv_match()
        if msg is None:
            break
        out.setdefault(msg.get_type(), []).append(msg)
    conn.close()
    return out


async def test_a_flight_leaves_a_tlog_like_its_record_and_a_ulog_the_vehicle_serves(tmp_path):
    log_dir = tmp_path / "vehicle-logs"
    sim = SimProcess(speed=SPEED, extra_args=("--log-dir", str(log_dir)))
    url = await sim.start_async()
    tlog = TlogWriter(tmp_path / "flight.tlog").start()
    relay = MavlinkRelay(url, tlog.record)
    vehicle = MavsdkVehicle(relay.start(), clock=RealClock(speed=SPEED))
    try:
        summary = await MissionRunner(vehicle, short_line(), config(tmp_path, SPEED)).run()
        assert summary.outcome == "completed", (summary.reason, sim.log_text()[-2000:])
        assert summary.disarmed
        logs = VehicleLogs(vehicle.system)
        entries = await logs.entries()
        on_disk = sorted(log_dir.glob("*/*.ulg"))
        assert len(on_disk) == 1 and len(entries) == 1, (entries, on_disk)
        assert entries[0].id == 0
        assert entries[0].size_bytes == on_disk[0].stat().st_size
        got = tmp_path / "downloaded.ulg"
        done = []
        await logs.download(0, got, timeout_s=120.0, progress=done.append)
        assert got.read_bytes() == on_disk[0].read_bytes()
        assert done and done[-1] == pytest.approx(1.0)
    finally:
        await vehicle.close()
        sim.stop()  # first: what it sends until it stops still reaches the relay
        await asyncio.sleep(0.5)  # the relay drains its socket
        relay.stop()
        stats = tlog.close()
    assert stats.dropped_datagrams == 0
    lpn = check_tlog_against_record(tmp_path)
    # nothing lost: the vehicle numbers its messages on the link (MAVLink seq, mod 256), and
    # every one from the relay's start to the simulator's stop is in the tlog, in order
    seqs = [m.get_seq() for m in read_tlog_in_order(tmp_path / "flight.tlog")
            if (m.get_srcSystem(), m.get_srcComponent()) == (1, 1)]
    gaps = sum((b - a) % 256 != 1 for a, b in zip(seqs, seqs[1:], strict=False))
    assert len(seqs) > 2000 and gaps == 0, (len(seqs), gaps)
    sent = json.loads(re.search(r"link api counters: (\{.*\})", sim.log_text()).group(1))
    # the only ones missing were sent before the relay listened (the launcher's readiness
    # check, then the gap until the relay bound the port): as many as the first seq (from 0)
    assert (sent["tx_messages"] - len(seqs)) % 256 == seqs[0], (sent, len(seqs), seqs[0])
    check_ulog(got, lpn)


def check_tlog_against_record(tmp_path: Path) -> list:
    """The tlog holds both directions, pymavlink and mavlogdump.py read it, and its positions
    are the record's; returns its LOCAL_POSITION_NED messages."""
    rows = read_record(tmp_path / "rec.csv")
    msgs = read_tlog(tmp_path / "flight.tlog")

    lpn = msgs["LOCAL_POSITION_NED"]
    assert "HEARTBEAT" in msgs and "SET_POSITION_TARGET_LOCAL_NED" in msgs  # ours, outgoing
    xyz = np.array([[m.x, m.y, m.z] for m in lpn])
    est = np.array([[float(r["est_n_m"]), float(r["est_e_m"]), float(r["est_d_m"])]
                    for r in rows if r["est_n_m"] != ""])
    assert len(est) > 100
    nearest = np.min(np.linalg.norm(est[:, None, :] - xyz[None, :, :], axis=2), axis=1)
    assert nearest.max() < 2e-6, nearest.max()
    stamps = np.array([m._timestamp for m in lpn])
    assert np.all(np.diff(stamps) >= 0)
    # GLOBAL_POSITION_INT is the same estimate about the origin: against LOCAL_POSITION_NED
    # interpolated to its boot-time millisecond it agrees to its 1e-7 deg (1.1 cm) and 1 mm
    # quantisation plus the interpolation's error over one 20-35 ms sample gap (at most
    # v dt / 4 where the velocity changes at once: ~5 mm at touchdown); a wrong origin,
    # altitude reference or axis would be off by metres
    t = np.array([m.time_boot_ms for m in lpn], dtype=float)
    gpis = [g for g in msgs["GLOBAL_POSITION_INT"] if t[0] <= g.time_boot_ms <= t[-1]]
    assert len(gpis) > 100
    for g in gpis:
        n, e, d = geodetic_to_ned(PX4_SITL_HOME, g.lat * 1e-7, g.lon * 1e-7, g.alt * 1e-3)
        ref = [np.interp(g.time_boot_ms, t, xyz[:, k]) for k in range(3)]
        assert abs(n - ref[0]) < 0.02 and abs(e - ref[1]) < 0.02, (g, ref)
        assert abs(d - ref[2]) < 0.01, (g, ref)

    # mavlogdump.py, pymavlink's own tool
    tool = Path(sys.executable).parent / "mavlogdump.py"
    out = subprocess.run([sys.executable, str(tool), "--types", "LOCAL_POSITION_NED",
                          str(tmp_path / "flight.tlog")], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert sum("LOCAL_POSITION_NED" in line for line in out.splitlines()) == len(lpn)
    return lpn


def check_ulog(got: Path, lpn: list) -> None:
    """pyulog reads the downloaded ULog's topics; its estimate agrees with the tlog's."""
    from pyulog import ULog

    ulog = ULog(str(got))
    topics = {d.name: d.data for d in ulog.data_list}
    assert set(topics) >= {"vehicle_local_position", "vehicle_attitude",
                           "vehicle_global_position", "vehicle_status"}
    lp = topics["vehicle_local_position"]
    flight_s = (lp["timestamp"][-1] - lp["timestamp"][0]) * 1e-6
    assert len(lp["timestamp"]) == pytest.approx(50.0 * flight_s, rel=0.05)
    assert [m.message for m in ulog.logged_messages] == ["Armed", "Disarmed"]
    by_ms = {int(m.time_boot_ms): (m.x, m.y, m.z) for m in lpn}
    same = []  # physics chunks are 10 ms apart: +-1 ms (rounding) is the same state
    for t, x, y, z in zip(lp["timestamp"], lp["x"], lp["y"], lp["z"], strict=True):
        ms = [k for k in (int(t // 1000) + d for d in (-1, 0, 1)) if k in by_ms]
        if ms:
            same.append((by_ms[ms[0]], (x, y, z)))
    assert len(same) > 20
    diffs = np.array([np.subtract(a, b) for a, b in same])
    assert np.abs(diffs).max() < 1e-5
    assert max(-z for z in lp["z"]) > 1.0  # it flew

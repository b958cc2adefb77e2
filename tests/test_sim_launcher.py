"""gcs.sim_launcher: the one way the ground station starts `python -m sim_bridge`. Ports,
readiness (the first datagram on the API port, then the port is MAVSDK's), a failed start
with the log, stop and cleanup, the child dying with its parent, and that the launcher and
the real-vehicle path load no simulator module."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from gcs.sim_launcher import PICK_PORTS, SimLaunchError, SimProcess, free_udp_port

ROOT = Path(__file__).resolve().parents[1]


def _env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def _gone(pid: int, within_s: float) -> bool:
    t_end = time.monotonic() + within_s
    while time.monotonic() < t_end:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        # a zombie of an exited parent is reaped by init; treat "Z" as gone
        try:
            if Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z":
                return True
        except OSError:
            return True
        time.sleep(0.1)
    return False


def test_free_ports_are_distinct_bindable_and_outside_the_ephemeral_range() -> None:
    """Parallel workers: a picked port is never one an unbound socket's sendto can draw."""
    import random
    import socket

    first, _last = map(int, Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split())
    if first < PICK_PORTS[1]:
        pytest.skip(f"this kernel's ephemeral range starts at {first}: the kernel picks")
    random.seed(0)  # a test's seed does not make two processes pick alike (SystemRandom)
    ports = [free_udp_port() for _ in range(200)]
    assert len(set(ports)) == 200
    assert all(PICK_PORTS[0] <= p < PICK_PORTS[1] for p in ports)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", ports[-1]))


def test_command_ports_and_world_file() -> None:
    sim = SimProcess(speed=2.5, world={"wind": []}, seed=7, vehicle="typhoon_h480",
                     extra_args=("--instance", "1"))
    try:
        argv = sim.command()
        assert argv[:3] == [sys.executable, "-m", "sim_bridge"]
        assert sim.api_port != sim.gcs_port and sim.url == f"udpin://127.0.0.1:{sim.api_port}"
        opts = dict(zip(argv[3::2], argv[4::2], strict=False))
        assert opts["--api-port"] == str(sim.api_port)
        assert opts["--gcs-port"] == str(sim.gcs_port)
        assert float(opts["--speed"]) == 2.5 and opts["--seed"] == "7"
        assert opts["--vehicle"] == "typhoon_h480" and argv[-2:] == ["--instance", "1"]
        assert Path(opts["--world"]).read_text() == '{"wind": []}'
        assert "--no-gcs-port" in SimProcess(gcs_port=None).command()
        assert SimProcess(api_port=14999).url.endswith(":14999")
    finally:
        sim.cleanup()
    assert not Path(opts["--world"]).exists()


def test_start_waits_for_mavlink_then_frees_the_port_and_stops_cleanly() -> None:
    sim = SimProcess(log_level="INFO")
    try:
        url = sim.start()
        assert url == sim.url and sim.alive() and sim.pid is not None
        # The port is released for MAVSDK, and the simulator keeps sending to it.
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", sim.api_port))
            s.settimeout(5.0)
            data, _ = s.recvfrom(65535)
        assert data[:1] == b"\xfd"  # a MAVLink 2 frame
        assert sim.stop() == 0
        assert not sim.alive() and sim.exit_reason().startswith("simulator exited with status 0")
        assert "up: api -> 127.0.0.1:" in sim.log_text()
    finally:
        sim.cleanup()
    assert not sim.log_path.parent.exists()
    assert sim.stop() == 0  # idempotent


def test_a_child_that_fails_raises_with_its_log() -> None:
    sim = SimProcess(vehicle="no_such_vehicle")
    with pytest.raises(SimLaunchError) as info:
        sim.start(ready_timeout_s=30.0)
    assert "exited with status" in str(info.value) and "no_such_vehicle" in str(info.value)
    assert not sim.alive()
    sim.cleanup()


def test_the_child_dies_with_its_parent(tmp_path: Path) -> None:
    parent = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent("""
            import sys, time
            from gcs.sim_launcher import SimProcess
            sim = SimProcess()
            sim.start()
            print(sim.pid, flush=True)
            time.sleep(60)
        """)],
        stdout=subprocess.PIPE, text=True, env=_env(),
    )
    try:
        line = parent.stdout.readline()
        assert line.strip().isdigit(), line
        child = int(line)
        os.kill(parent.pid, signal.SIGKILL)  # no cleanup runs in the parent
        parent.wait(10)
        assert _gone(child, 10.0), "the simulator outlived its parent"
    finally:
        if parent.poll() is None:
            parent.kill()


def test_the_launcher_and_the_real_vehicle_path_load_no_simulator() -> None:
    code = textwrap.dedent("""
        import sys
        import gcs.sim_launcher, gcs.cli.fly_cmd, gcs.offboard.mavsdk_vehicle, gcs.web.app
        import gcs.web.sim_child
        gcs.sim_launcher.SimProcess(world={"wind": []}).command()
        loaded = sorted({m.split(".")[0] for m in sys.modules} & {"sim_bridge", "jsbsim"})
        print(loaded)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=_env(), timeout=60, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr

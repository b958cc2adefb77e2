"""`gcs params diff|upload|download` over real MAVSDK against our simulator (python -m sim_bridge).

The simulator runs as a subprocess on free loopback ports: the CLI uses its offboard-API link,
a second MAVSDK client (arming, flying) uses its ground-station link.
"""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.offboard import VelocityNedYaw

from airframe.param_meta import PARAM_META
from airframe.params import (
    ParamSet,
    ParamType,
    load_param_file,
    load_vehicle_params,
    save_param_file,
    values_equal,
)
from gcs.cli.main import main
from gcs.offboard.mavsdk_lifetime import destroy_mavsdk, destroy_plugins
from gcs.sim_launcher import SimProcess

pytestmark = pytest.mark.mavlink


class Sim(SimProcess):
    """The simulator (gcs.sim_launcher) with the test's ground-station URL."""

    @property
    def client_url(self) -> str:
        """The ground-station link, for the test's own MAVSDK client."""
        return f"udpin://127.0.0.1:{self.gcs_port}"


def start_sim() -> Sim:
    """The simulator on free ports, sending (the CLI uses ``sim.url``, its offboard-API link)."""
    sim = Sim(vehicle="custom_hexa", log_level="WARNING", extra_args=("--duration", "120"))
    sim.start()
    return sim


def stop_sim(sim: Sim) -> None:
    sim.cleanup()


@pytest.fixture
def sim() -> Iterator[Sim]:
    s = start_sim()
    yield s
    stop_sim(s)


def gcs(capsys, *argv: str) -> tuple[int, dict]:
    """Run `gcs ... --json` in-process; returns (exit code, the one JSON object)."""
    code = main([*argv, "--json"])
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 1, f"--json must print exactly one JSON object, got {out!r}"
    return code, json.loads(lines[0])


def modified_stock(tmp_path: Path, changes: dict[str, float | int], name="mod.params") -> Path:
    ps = load_vehicle_params("custom_hexa")
    for k, v in changes.items():
        ps.set(k, v)
    return save_param_file(tmp_path / name, ps)


CHANGES = {"MPC_XY_VEL_P_ACC": 3.3, "COM_OBL_RC_ACT": 4, "CA_ROTOR0_KM": -0.06}


def test_diff_upload_verify_download(sim, tmp_path, capsys):
    n = len(PARAM_META)
    code, d = gcs(capsys, "params", "diff", "custom_hexa", "--connect", sim.url)
    assert code == 0 and d["clean"] and d["same"] == n and d["extra_count"] == 0

    mod = modified_stock(tmp_path, CHANGES)
    code, up = gcs(capsys, "params", "upload", str(mod), "--connect", sim.url)  # dry run
    assert code == 0 and up["applied"] is False and up["written"] == []
    assert sorted(p["name"] for p in up["planned"]) == sorted(CHANGES)
    planned = {p["name"]: p for p in up["planned"]}
    assert planned["COM_OBL_RC_ACT"]["vehicle"] == 5 and planned["COM_OBL_RC_ACT"]["file"] == 4
    code, d = gcs(capsys, "params", "diff", str(mod), "--connect", sim.url)
    assert code == 1 and len(d["changed"]) == 3, "a dry run must not write"

    code, up = gcs(capsys, "params", "upload", str(mod), "--connect", sim.url, "--apply")
    assert code == 0 and up["ok"] and up["applied"]
    assert sorted(up["verified"]) == sorted(CHANGES) and up["unchanged"] == n - 3

    code, d = gcs(capsys, "params", "diff", str(mod), "--connect", sim.url)
    assert code == 0 and d["clean"] and d["same"] == n
    code, d = gcs(capsys, "params", "diff", "custom_hexa", "--connect", sim.url)
    assert code == 1 and {c["name"]: c["vehicle"] for c in d["changed"]}["COM_OBL_RC_ACT"] == 4

    out = tmp_path / "down.params"
    code, dl = gcs(capsys, "params", "download", str(out), "--connect", sim.url)
    assert code == 0 and dl["count"] == n and dl["described"] == n
    got = load_param_file(out)  # what the vehicle holds is a valid file of ours
    want = load_param_file(mod)
    for name, value, ptype in want.entries():
        assert got.type_of(name) is ptype
        assert values_equal(got.get(name), value, ptype), name
    code, dl = gcs(capsys, "params", "download", str(out), "--connect", sim.url)
    assert code == 2 and "exists" in dl["problems"][0]["msg"] and dl["problems"][0]["loc"] == "FILE"


def test_upload_reports_parameters_the_vehicle_lacks(sim, tmp_path, capsys):
    ps = ParamSet(load_vehicle_params("custom_hexa").entries(), allow_unknown=True)
    ps.set("MPC_Z_VEL_P_ACC", 5.0)
    ps.set("ZZ_NOT_ON_SIM", 3, ParamType.INT32)
    f = save_param_file(tmp_path / "extra.params", ps)
    code, _ = gcs(capsys, "params", "upload", str(f), "--connect", sim.url, "--apply")
    assert code == 2  # unknown name without --allow-unknown: file refused before connecting
    code, up = gcs(capsys, "params", "upload", str(f), "--connect", sim.url, "--apply",
                   "--allow-unknown")
    assert code == 1 and not up["ok"]
    assert up["missing"] == ["ZZ_NOT_ON_SIM"] and up["verified"] == ["MPC_Z_VEL_P_ACC"]
    code, up = gcs(capsys, "params", "upload", str(f), "--connect", sim.url, "--apply",
                   "--allow-unknown", "--exclude", "ZZ_*")
    assert code == 0 and up["excluded"] == ["ZZ_NOT_ON_SIM"] and up["planned"] == []


async def _client(url: str):
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    await mavsdk.add_any_connection(url)
    system = await mavsdk.first_autopilot(timeout_s=10.0)
    assert system is not None, "simulator not discovered on its ground-station link"
    return mavsdk, system


async def _wait_armable(tel: TelemetryAsync, timeout_s: float = 20.0) -> None:
    async def wait():
        async for h in tel.subscribe_health():
            if h.is_local_position_ok and h.is_armable:
                return
    await asyncio.wait_for(wait(), timeout_s)


def test_upload_refused_while_armed(sim, tmp_path, capsys):
    mod = modified_stock(tmp_path, CHANGES)

    async def arm():
        mavsdk, system = await _client(sim.client_url)
        tel, act = TelemetryAsync(system), ActionAsync(system)
        await _wait_armable(tel)
        await act.arm()
        return mavsdk, tel, act

    loop = asyncio.new_event_loop()
    try:
        mavsdk, tel, act = loop.run_until_complete(arm())
        code, up = gcs(capsys, "params", "upload", str(mod), "--connect", sim.url, "--apply")
        assert code == 2 and up["armed"] is True and "armed" in up["problems"][0]["msg"]
        code, d = gcs(capsys, "params", "diff", "custom_hexa", "--connect", sim.url)
        assert code == 0 and d["clean"], "nothing may be written while armed"
        loop.run_until_complete(act.disarm())
        destroy_plugins(tel, act)  # here, before the instance (gcs.offboard.mavsdk_lifetime)
        destroy_mavsdk(mavsdk)
    finally:
        loop.close()
    code, up = gcs(capsys, "params", "upload", str(mod), "--connect", sim.url, "--apply")
    assert code == 0 and sorted(up["verified"]) == sorted(CHANGES)


async def _velocity_step(url: str, step_m_s: float = 1.0, record_s: float = 3.0):
    """Take off, hover in offboard, command a north velocity step; (t, v_north) samples."""
    mavsdk, system = await _client(url)
    tel, act, off = TelemetryAsync(system), ActionAsync(system), OffboardAsync(system)
    try:
        await tel.set_rate_position_velocity_ned(50.0)
        await _wait_armable(tel)
        await act.arm()
        await act.takeoff()

        async def airborne():
            async for pv in tel.subscribe_position_velocity_ned():
                if -pv.position.down_m > 1.0:
                    return
        await asyncio.wait_for(airborne(), 20.0)
        await off.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        await asyncio.sleep(1.3)  # PX4 accepts Offboard after ~1 s of setpoints
        await off.start()
        await asyncio.sleep(1.5)  # settle in hover
        await off.set_velocity_ned(VelocityNedYaw(step_m_s, 0.0, 0.0, 0.0))
        t0 = time.monotonic()
        samples: list[tuple[float, float]] = []
        async for pv in tel.subscribe_position_velocity_ned():
            t = time.monotonic() - t0
            samples.append((t, pv.velocity.north_m_s))
            if t >= record_s:
                break
        return samples
    finally:
        destroy_plugins(tel, act, off)
        destroy_mavsdk(mavsdk)


def _rise_time(samples: list[tuple[float, float]], level: float) -> float:
    return next(t for t, v in samples if v >= level)


@pytest.mark.slow
def test_simulator_flies_differently_after_gain_upload(tmp_path, capsys):
    """MPC_XY_VEL_P_ACC uploaded with `gcs params upload` changes the simulated velocity step.

    PX4's horizontal velocity loop is roughly first order with time constant 1/P, so raising
    the gain from the file's 1.8 to 4.0 should cut the 90 % rise time about 2.2 times
    (measured here: about 1.5 s -> 0.6 s at 1 m/s).
    """
    flights = {}
    for label, gain in (("stock", None), ("uploaded", 4.0)):
        sim = start_sim()
        try:
            if gain is not None:
                f = modified_stock(tmp_path, {"MPC_XY_VEL_P_ACC": gain}, "gain.params")
                code, up = gcs(capsys, "params", "upload", str(f), "--connect", sim.url,
                               "--apply")
                assert code == 0 and up["verified"] == ["MPC_XY_VEL_P_ACC"]
            flights[label] = asyncio.run(_velocity_step(sim.client_url))
        finally:
            stop_sim(sim)
    t90 = {k: _rise_time(v, 0.9) for k, v in flights.items()}
    final = {k: sum(v for _, v in s[-25:]) / 25 for k, s in flights.items()}
    for k in flights:
        assert abs(final[k] - 1.0) < 0.15, f"{k}: not tracking 1 m/s after 3 s ({final[k]:.2f})"
    ratio = t90["stock"] / t90["uploaded"]
    assert ratio > 1.6, f"t90 stock {t90['stock']:.2f} s vs uploaded {t90['uploaded']:.2f} s"

"""The ground station reads the simulator's parameter metadata the way QGC reads PX4's: real
MAVSDK (component_metadata plugin: COMPONENT_METADATA, MAVLink FTP, xz) over UDP to a real
`python -m sim_bridge`. What the GCS shows online is the vehicle's metadata, not the table:
descriptions and enum labels only the vehicle's file has, and `metadata.source == "vehicle"`."""

from __future__ import annotations

import asyncio
import json

import pytest

from gcs.cli.main import main
from gcs.offboard.params_sync import connect
from gcs.params.metadata import table_metadata
from gcs.params.vehicle_metadata import MetadataCache, fetch_vehicle_metadata
from gcs.sim_launcher import SimProcess
from sim_bridge.mavlink.component_metadata import load_metadata_source

pytestmark = pytest.mark.mavlink


@pytest.fixture
def sim(tmp_path, monkeypatch):
    # MAVSDK keeps downloaded metadata by CRC under $XDG_CACHE_HOME: start from an empty cache.
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    with SimProcess(gcs_port=None) as proc:
        proc.start()
        yield proc


def test_mavsdk_downloads_the_vehicle_parameter_metadata(sim):
    async def run():
        link = await connect(sim.url, 15.0)
        try:
            return await fetch_vehicle_metadata(link.system, 30.0)
        finally:
            link.close()

    meta = asyncio.run(run())
    source = load_metadata_source()
    assert meta.source == "vehicle" and set(meta.params) == set(source)
    cruise = meta.get("MPC_XY_CRUISE")
    assert cruise.long_desc == source["MPC_XY_CRUISE"]["longDesc"] != ""
    assert (cruise.units, cruise.min, cruise.max, cruise.default) == ("m/s", 3.0, 20.0, 5.0)
    assert meta.get("COM_OBL_RC_ACT").values[5] == "Hold mode"
    # the table stands in only offline, and has neither
    table = table_metadata()
    assert table.source == "table" and table.get("MPC_XY_CRUISE").long_desc == ""
    assert table.get("COM_OBL_RC_ACT").values[5] == "5"


def test_cli_list_online_shows_the_vehicle_metadata(sim, capsys):
    code = main(["params", "list", "--connect", sim.url, "--json", "--search", "COM_OBL"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["metadata"]["source"] == "vehicle"
    (row,) = out["params"]
    assert row["name"] == "COM_OBL_RC_ACT" and row["value"] == 5 and row["known"]
    assert {"value": 5, "description": "Hold mode"} in row["values"]
    assert row["group"] == "Commander"


def test_metadata_cache_without_a_vehicle_is_the_table():
    async def run():
        cache = MetadataCache()
        return cache.current(None), await cache.get(None, wait_s=0.1)

    now, later = asyncio.run(run())
    assert now.source == later.source == "table" and "no vehicle" in now.note

"""The import rules of docs/architecture.md, checked on the source (ast, no imports run) and,
for "flying a real vehicle loads no simulator module", in a fresh interpreter."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
IO_MODULES = {
    "asyncio", "socket", "subprocess", "threading", "selectors", "serial", "pty",
    "mavsdk", "pymavlink", "jsbsim", "fastapi", "starlette", "uvicorn", "httpx", "websockets",
    "matplotlib",
}
PURE_FOLDERS = (
    "contract",                  # what crosses the ground/aircraft line
    "gcs/mission",               # path model, validation, formats, geometry, field, sequencer
    "gcs/offboard/controllers",  # the control-law plug-ins and their math
    "gcs/offboard/guidance",     # the guidance loop the runner ticks, the safety guards
    "sim_bridge/control",        # the aircraft's PX4 control laws and allocation
    "airframe",                  # parameter files and vehicle specs
)
"""Pure by layout: every module below these folders is pure, whatever its name."""

PURE_FILES = (
    "sim_bridge/autopilot/geofence.py",  # fence areas and PX4's point-in-area tests
    "sim_bridge/autopilot/rtl_destination.py",  # home or rally point, as PX4's rtl.cpp chooses
    "sim_bridge/sih_plant.py",  # PX4's SIH multirotor equations, the reference plant
    "sim_bridge/land_detector.py",  # PX4-like land detector and COM_DISARM_LAND timer
)
"""Pure modules in rooms that are not: plain data in and out."""

GCS_SIM_DRIVERS = {
    "gcs/offboard/sim_vehicle.py",  # the in-process Vehicle: lockstep clock over SimCore
    "gcs/offboard/inprocess.py",  # a controller straight on SimCore (gcs sim-run, f and M)
    "gcs/scenario/sim_adapter.py",  # scenario worlds, wind replay, the lockstep loop
    "gcs/cli/sim_cmd.py",  # `gcs sim`: the MAVLink simulator in this process
    "gcs/cli/simrun_cmd.py",  # `gcs sim-run`: worlds and model errors, imported when run
    "gcs/cli/fly_cmd.py",  # `gcs fly --in-process`: the world file, imported when run
    "gcs/cli/link_cmd.py",  # `gcs radio-sim`: the radio emulator, imported when run
}
"""The only ground-station modules that may import the simulator: they drive it in-process.
Everything else flies a Vehicle and works on a laptop without JSBSim."""

REAL_FLIGHT_MODULES = (
    "gcs.cli.main", "gcs.offboard.runner", "gcs.offboard.mavsdk_vehicle", "gcs.web.app",
    "gcs.scenario.run", "gcs.sim_launcher",
)
"""What `gcs fly --connect`, `gcs serve` and `gcs params` load."""


def _imports(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def _top(names: set[str]) -> set[str]:
    return {n.split(".")[0] for n in names}


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _files(*folders: str) -> list[Path]:
    return sorted(p for folder in folders for p in (ROOT / folder).rglob("*.py"))


def test_the_pure_folders_exist_and_hold_modules() -> None:
    for folder in PURE_FOLDERS:
        assert len(_files(folder)) >= 2, f"{folder}: no modules (renamed? update PURE_FOLDERS)"


@pytest.mark.parametrize("path", _files("contract"), ids=_rel)
def test_the_contract_imports_neither_side(path: Path) -> None:
    bad = sorted(_top(_imports(path)) & {"gcs", "sim_bridge", "airframe", "common"})
    assert not bad, f"{_rel(path)} imports {bad}: the contract stands below both sides"


@pytest.mark.parametrize("path", _files("sim_bridge"), ids=_rel)
def test_the_aircraft_never_imports_the_ground_station(path: Path) -> None:
    assert "gcs" not in _top(_imports(path)), f"{_rel(path)} imports gcs"


@pytest.mark.parametrize("path", _files("airframe", "common"), ids=_rel)
def test_the_ground_floor_imports_neither_side(path: Path) -> None:
    bad = sorted(_top(_imports(path)) & {"gcs", "sim_bridge"})
    assert not bad, f"{_rel(path)} imports {bad}"


@pytest.mark.parametrize("path", _files(*PURE_FOLDERS) + [ROOT / f for f in PURE_FILES],
                         ids=_rel)
def test_pure_modules_import_no_io(path: Path) -> None:
    bad = sorted(_top(_imports(path)) & IO_MODULES)
    assert not bad, f"pure module {_rel(path)} imports I/O: {bad}"
    if not _rel(path).startswith("sim_bridge/"):
        assert "sim_bridge" not in _top(_imports(path)), f"pure {_rel(path)} imports the aircraft"


def test_the_ground_station_imports_the_simulator_only_where_it_drives_it() -> None:
    importers = {_rel(p) for p in _files("gcs") if "sim_bridge" in _top(_imports(p))}
    assert importers <= GCS_SIM_DRIVERS, (
        f"{sorted(importers - GCS_SIM_DRIVERS)} import sim_bridge; only the in-process drivers "
        "may (docs/architecture.md)"
    )


@pytest.mark.parametrize("path", _files("gcs/web"), ids=_rel)
def test_the_web_app_does_not_fly_the_aircraft_itself(path: Path) -> None:
    assert "sim_bridge" not in _top(_imports(path)), f"{_rel(path)}: the web app talks to a Vehicle"


def test_flying_a_real_vehicle_loads_no_simulator_module() -> None:
    code = (
        "import importlib, json, sys\n"
        f"for m in {REAL_FLIGHT_MODULES!r}: importlib.import_module(m)\n"
        "print(json.dumps(sorted(m for m in sys.modules "
        "if m.split('.')[0] in ('sim_bridge', 'jsbsim'))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert json.loads(out) == [], f"a real flight's modules load the simulator: {out}"

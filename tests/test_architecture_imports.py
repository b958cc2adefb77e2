"""The import rules of docs/architecture.md, checked on the source (ast, no imports run)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
IO_MODULES = {
    "asyncio", "socket", "subprocess", "threading", "selectors", "serial", "pty",
    "mavsdk", "pymavlink", "jsbsim", "fastapi", "starlette", "uvicorn", "httpx", "websockets",
    "matplotlib",
}
PURE = [
    "gcs/mission/*.py",
    "gcs/offboard/geometric.py", "gcs/offboard/gains.py", "gcs/offboard/thrust_model.py",
    "gcs/offboard/field_feedforward.py", "gcs/offboard/guards.py",
    "gcs/offboard/guidance_loop.py", "gcs/offboard/trajectory.py",
    "gcs/offboard/controllers/*.py", "gcs/offboard/loop_types.py", "gcs/offboard/transit.py",
    "gcs/offboard/link_budget.py", "gcs/offboard/vehicle.py",
    "sim_bridge/mixer.py", "sim_bridge/cascade.py", "sim_bridge/frames.py",
    "sim_bridge/radio_link.py", "sim_bridge/setpoints.py", "sim_bridge/state.py",
    "airframe/*.py",
]


def _imports(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def _rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def _files(patterns: list[str]) -> list[Path]:
    return sorted({p for pattern in patterns for p in ROOT.glob(pattern)})


@pytest.mark.parametrize("path", _files(["sim_bridge/**/*.py"]), ids=_rel)
def test_the_aircraft_never_imports_the_ground_station(path: Path) -> None:
    bad = sorted(n for n in _imports(path) if n == "gcs" or n.startswith("gcs."))
    assert not bad, f"{path.relative_to(ROOT)} imports {bad}"


@pytest.mark.parametrize("path", _files(["airframe/**/*.py"]), ids=_rel)
def test_airframe_imports_neither_side(path: Path) -> None:
    bad = sorted(n for n in _imports(path) if n.split(".")[0] in {"gcs", "sim_bridge"})
    assert not bad, f"{path.relative_to(ROOT)} imports {bad}"


@pytest.mark.parametrize("path", _files(PURE), ids=_rel)
def test_pure_modules_import_no_io(path: Path) -> None:
    bad = sorted(n for n in _imports(path) if n.split(".")[0] in IO_MODULES)
    assert not bad, f"pure module {path.relative_to(ROOT)} imports I/O: {bad}"
    aircraft = sorted(
        n for n in _imports(path)
        if n.split(".")[0] == "sim_bridge" and not str(path).startswith(str(ROOT / "sim_bridge"))
    )
    assert not aircraft, f"pure GCS module {_rel(path)} imports the aircraft: {aircraft}"


@pytest.mark.parametrize("path", _files(["gcs/web/**/*.py"]), ids=_rel)
def test_the_web_app_does_not_fly_the_aircraft_itself(path: Path) -> None:
    bad = sorted(n for n in _imports(path) if n.split(".")[0] == "sim_bridge")
    assert not bad, f"{path.relative_to(ROOT)} imports {bad}: the web app talks to a Vehicle"

"""The parameter screen's rules (gcs.params.screen) over an in-memory vehicle: what a value
must be to be written (the vehicle's type, the metadata's range and enum codes), refusals
while armed or with the armed state unknown, the located problems of an uploaded file, the
diff and the changed-from-file marker, and a hostile metadata file refused with its place."""

from __future__ import annotations

import asyncio
import json

import pytest

from airframe.params import ParamSet, ParamType, load_vehicle_params
from gcs.params.metadata import MetadataError, MetadataSet, parse_px4_metadata
from gcs.params.screen import MAX_FILE_CHARS, ParamScreen, ScreenError, VehicleLink
from sim_bridge.mavlink.component_metadata import METADATA_SOURCE


class MemoryVehicle:
    """A ParamBackend holding values in a ParamSet; counts writes."""

    def __init__(self, params: ParamSet):
        self.params = params
        self.writes: list[tuple[str, float | int]] = []

    async def read_all(self) -> ParamSet:
        return self.params.copy()

    async def write(self, name: str, value: float | int, ptype: ParamType) -> float | int:
        self.writes.append((name, value))
        self.params.set(name, value, ptype)
        return self.params.get(name)


class VehicleMeta:
    """A MetadataCache stand-in serving the simulator's metadata file as 'vehicle'."""

    def __init__(self):
        self.meta = MetadataSet(parse_px4_metadata(METADATA_SOURCE.read_bytes()), "vehicle")

    async def get(self, system, wait_s: float = 0.0) -> MetadataSet:
        return self.meta


def make(armed: bool | None = False, extra: bool = False):
    params = ParamSet(load_vehicle_params("custom_hexa").entries(), validate=False)
    if extra:
        params.set("XX_NEW_PARAM", 7, ParamType.INT32)
    vehicle = MemoryVehicle(params)
    state = {"armed": armed}
    system = object()
    screen = ParamScreen(VehicleLink(system=lambda: system, armed=lambda: state["armed"]),
                         backend_factory=lambda _s: vehicle, metadata=VehicleMeta())
    screen.link_state = state  # type: ignore[attr-defined]
    return screen, vehicle, state


def run(coro):
    return asyncio.run(coro)


def refused(coro) -> ScreenError:
    with pytest.raises(ScreenError) as info:
        run(coro)
    return info.value


def test_listing_has_metadata_groups_markers_and_unknowns():
    screen, _, _ = make(extra=True)
    out = run(screen.listing())
    assert out["metadata"]["source"] == "vehicle" and out["count"] == 141
    by = {r["name"]: r for r in out["params"]}
    cruise = by["MPC_XY_CRUISE"]
    assert (cruise["value"], cruise["units"], cruise["min"], cruise["max"]) == (3.0, "m/s", 3, 20)
    assert cruise["non_default"] and cruise["group"] == "Multicopter Position Control"
    unknown = by["XX_NEW_PARAM"]  # shown, not hidden
    assert not unknown["known"] and unknown["group"] == "Unknown" and unknown["value"] == 7
    assert out["groups"]["Unknown"] == 1 and sum(out["groups"].values()) == 141


@pytest.mark.parametrize(("name", "value", "why"), [
    ("MPC_XY_CRUISE", 20.5, "above the maximum 20 m/s"),
    ("MPC_XY_CRUISE", 2.9, "below the minimum 3 m/s"),
    ("COM_OBL_RC_ACT", 2.5, "integer parameter (INT32)"),
    ("NAV_DLL_ACT", 4, "is not one of 0 (Disabled), 1 (Hold mode)"),
    ("CA_ROTOR_COUNT", 2**31, "does not fit in INT32"),
    ("MPC_XY_CRUISE", float("nan"), "not finite"),
    ("MPC_XY_CRUISE", "4", "is not a number"),
])
def test_set_refuses_values_outside_type_and_range(name, value, why):
    screen, vehicle, _ = make()
    err = refused(screen.set(name, value))
    assert err.status == 422 and err.location == "value" and why in err.reason
    assert vehicle.writes == []


def test_set_writes_reads_back_and_refuses_while_armed_or_unknown():
    screen, vehicle, state = make()
    out = run(screen.set("MPC_XY_CRUISE", 4.25))
    assert out["param"]["value"] == 4.25 and vehicle.writes == [("MPC_XY_CRUISE", 4.25)]
    assert run(screen.set("COM_OBL_RC_ACT", 3))["param"]["value"] == 3
    state["armed"] = True
    err = refused(screen.set("MPC_XY_CRUISE", 5.0))
    assert err.status == 409 and "the vehicle is armed" in err.reason
    state["armed"] = None
    err = refused(screen.set("MPC_XY_CRUISE", 5.0))
    assert err.status == 409 and "armed state is not known" in err.reason
    assert len(vehicle.writes) == 2
    err = refused(screen.set("NO_SUCH_PARAM", 1))
    assert err.status == 404 and err.location == "name"


def _file(text_edit=None) -> str:
    from airframe.params import default_param_path

    text = default_param_path("custom_hexa").read_text()
    return text_edit(text) if text_edit else text


def test_diff_marks_changes_and_apply_writes_only_them():
    screen, vehicle, state = make()
    text = _file(lambda t: t.replace("MPC_XY_CRUISE\t3.0\t9", "MPC_XY_CRUISE\t3.5\t9")
                 .replace("RTL_RETURN_ALT\t5.0\t9", "RTL_RETURN_ALT\t6.0\t9"))
    d = run(screen.diff(text, "two.params"))
    assert d["same"] == 138 and [(r["name"], r["status"], r["file"], r["vehicle"])
                                 for r in d["rows"]] == [
        ("MPC_XY_CRUISE", "changed", 3.5, 3.0), ("RTL_RETURN_ALT", "changed", 6.0, 5.0)]
    rows = {r["name"]: r for r in run(screen.listing())["params"]}
    assert rows["MPC_XY_CRUISE"]["changed_from_file"] and rows["MPC_XY_CRUISE"]["file_value"] == 3.5
    assert not rows["MPC_THR_HOVER"]["changed_from_file"]
    state["armed"] = True
    assert refused(screen.apply(text, "two.params")).status == 409 and vehicle.writes == []
    state["armed"] = False
    out = run(screen.apply(text, "two.params", only=["RTL_RETURN_ALT"]))
    assert out["ok"] and out["written"] == ["RTL_RETURN_ALT"] and vehicle.writes == [
        ("RTL_RETURN_ALT", 6.0)]
    assert run(screen.diff(text))["same"] == 139


def test_an_uploaded_file_is_refused_at_its_line():
    screen, vehicle, _ = make()
    bad = _file(lambda t: t + "1\t1\tMPC_XY_CRUISE\t4.0\t9\n")
    err = refused(screen.diff(bad))
    assert err.status == 422 and err.location.startswith("text[")
    assert "duplicate parameter MPC_XY_CRUISE" in err.reason
    err = refused(screen.diff("1 1 MPC_XY_CRUISE 99 9\n"))
    assert "above the PX4 maximum" in err.reason and err.location == "text[1]"
    err = refused(screen.diff("#" * (MAX_FILE_CHARS + 1)))
    assert err.status == 422 and err.location == "text"
    # a file value outside the vehicle's range is shown, and never applied
    out_of_range = _file(lambda t: t.replace("COM_OBL_RC_ACT\t5\t6", "COM_OBL_RC_ACT\t4\t6"))
    screen.metadata.meta.params["COM_OBL_RC_ACT"] = screen.metadata.meta.params[
        "COM_OBL_RC_ACT"].__class__(**{**screen.metadata.meta.params["COM_OBL_RC_ACT"].__dict__,
                                       "max": 3.0})
    d = run(screen.diff(out_of_range))
    (row,) = d["rows"]
    assert "above the maximum 3" in row["problem"]
    err = refused(screen.apply(out_of_range))
    assert err.status == 422 and err.location == "params.COM_OBL_RC_ACT" and not vehicle.writes


@pytest.mark.parametrize(("doc", "where"), [
    ("[1, 2]", "parameters: missing"),
    (json.dumps({"parameters": [{"name": "X"}]}), "parameters[0].type"),
    (json.dumps({"parameters": [{"name": "X" * 17, "type": "Float"}]}), "parameters[0].name"),
    (json.dumps({"parameters": [{"name": "X", "type": "Float", "min": "a"}]}),
     "parameters[0].min"),
    (json.dumps({"parameters": [{"name": "X", "type": "Int32", "values": [{"value": 0.5}]}]}),
     "parameters[0].values[0].value"),
    ("{" * 100_000, "not JSON"),
])
def test_hostile_metadata_is_refused_with_its_place(doc, where):
    with pytest.raises(MetadataError) as info:
        parse_px4_metadata(doc)
    assert where in str(info.value)

"""Table 4.1 gain presets and the JSON override file: values, precedence and clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from gcs.offboard.controllers.gains import (
    GAIN_NAMES,
    PRESETS,
    GainsError,
    GeometricGains,
    gains_for_vehicle,
    gains_from_dict,
    load_gains,
    preset_gains,
)

TABLE_4_1 = {
    # (a) Gazebo Typhoon H480
    "typhoon_h480": dict(
        k_v=8.50, k_vz=11.60, k_R=5.00, k_Rz=1.00, k_Omega=0.50, k_Omegaz=0.30,
        k_I=4.00, k_Iz=10.00, k_RI=0.00, k_RIz=0.00,
    ),
    # (b) custom hexa, real flight
    "custom_hexa": dict(
        k_v=5.30, k_vz=10.10, k_R=1.50, k_Rz=0.50, k_Omega=0.21, k_Omegaz=0.15,
        k_I=0.00, k_Iz=5.00, k_RI=0.50, k_RIz=0.00,
    ),
}  # fmt: skip


@pytest.mark.parametrize("vehicle", sorted(TABLE_4_1))
def test_presets_are_table_4_1(vehicle: str) -> None:
    gains = preset_gains(vehicle)
    for name, value in TABLE_4_1[vehicle].items():
        assert getattr(gains, name) == value, name
    assert set(PRESETS) == set(TABLE_4_1)


def test_unknown_preset_names_the_known_ones() -> None:
    with pytest.raises(GainsError, match=r"unknown gains preset 'iris'.*custom_hexa.*typhoon_h480"):
        preset_gains("iris")


def _write(tmp_path: Path, obj: object, name: str = "gains.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(obj) if not isinstance(obj, str) else obj)
    return p


def test_file_overrides_only_the_given_gains(tmp_path: Path) -> None:
    p = _write(tmp_path, {"preset": "custom_hexa", "k_v": 6.0, "i_vz_max_m": 0.5})
    gains = load_gains(p)
    assert gains.k_v == 6.0
    assert gains.i_vz_max_m == 0.5
    assert gains.k_vz == 10.10 and gains.k_RI == 0.50


def test_vehicle_preset_is_the_base_of_a_file_without_preset(tmp_path: Path) -> None:
    p = _write(tmp_path, {"k_R": 4.0})
    gains = gains_for_vehicle("typhoon_h480", p)
    assert gains.k_R == 4.0 and gains.k_v == 8.50
    assert gains_for_vehicle("typhoon_h480") == PRESETS["typhoon_h480"]


def test_full_file_round_trip(tmp_path: Path) -> None:
    p = _write(tmp_path, PRESETS["custom_hexa"].to_dict())
    assert load_gains(p) == PRESETS["custom_hexa"]
    assert set(PRESETS["custom_hexa"].to_dict()) == set(GAIN_NAMES)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{not json", r"invalid JSON at line 1"),
        ([1, 2], r"expected a JSON object, got list"),
        ({"preset": "typhoon_h480", "k_vv": 1.0}, r"unknown gain\(s\) k_vv"),
        ({"preset": "typhoon_h480", "k_v": "fast"}, r"k_v must be a number, got 'fast'"),
        ({"preset": "typhoon_h480", "k_v": True}, r"k_v must be a number"),
        ({"preset": "typhoon_h480", "k_I": -1.0}, r"k_I must be finite and >= 0"),
        ({"preset": "typhoon_h480", "k_R": 0.0}, r"k_R must be > 0"),
        ({"preset": "typhoon_h480", "omega_d_cutoff_hz": 0}, r"omega_d_cutoff_hz must be > 0"),
        ({"preset": "hexa"}, r"unknown gains preset 'hexa'"),
        ({"preset": 3}, r"'preset' must be a string"),
        ({"k_v": 1.0}, r"missing gain\(s\) k_vz, k_I"),
    ],
)
def test_bad_files_say_which_file_and_field(tmp_path: Path, content: object, message: str) -> None:
    p = _write(tmp_path, content)
    with pytest.raises(GainsError, match=message) as info:
        load_gains(p)
    assert str(p) in str(info.value)


def test_missing_file_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(GainsError, match=r"nope\.json: cannot read gains file"):
        load_gains(tmp_path / "nope.json")


def test_constructor_rejects_non_finite() -> None:
    with pytest.raises(GainsError, match="k_v must be finite"):
        GeometricGains(**{**TABLE_4_1["typhoon_h480"], "k_v": float("nan")})
    with pytest.raises(GainsError, match="gains: gain k_Iz must be finite"):
        gains_from_dict({"preset": "custom_hexa", "k_Iz": float("inf")})

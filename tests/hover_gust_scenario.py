"""The tiny scenario the scenario and sweep tests fly: the custom hexa hovering 4 s at 1.2 m
next to a post (a 0.3 m cylinder 2 m south), hit by a 1.5 s gust from t = 6.5 s (3 m/s north
unless a sweep sets it), scored from 6 s to 13 s of simulated time, with the velocity and
trajectory controllers (tests/test_scenario_cli.py, tests/test_sweep_fixture.py)."""

from __future__ import annotations

from typing import Any


def hover_gust_scenario(
    name: str,
    *,
    title: str | None = None,
    pos_noise_m: float | None = None,
    expect: dict[str, Any] | None = None,
    plots: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The scenario document; `pos_noise_m` adds position-estimate noise [m] (so a seed
    matters), `title`, `expect` and `plots` the scenario file's own fields."""
    raw: dict[str, Any] = {"schema": "streamline.scenario/1", "name": name}
    if title is not None:
        raw["title"] = title
    raw["vehicle"] = "custom_hexa"
    raw["mission"] = {"schema": "streamline.mission/1", "name": "hover",
                      "segments": [{"type": "hover", "position": [0, 0, -1.2],
                                    "duration_s": 4.0}]}
    world: dict[str, Any] = {
        "wind": [{"type": "gust", "t_start_s": 6.5, "duration_s": 1.5,
                  "amplitude_ned_m_s": [3.0, 0.0, 0.0]}],
        "obstacles": [{"type": "cylinder", "name": "post", "center_ne_m": [-2.0, 0.0],
                       "radius_m": 0.3, "height_m": 3.0}],
    }
    if pos_noise_m is not None:
        world["estimation"] = {"pos_noise_m": pos_noise_m}
    raw["world"] = world
    raw["start_s"] = 6.0
    raw["end_s"] = 13.0
    if expect is not None:
        raw["expect"] = expect
    raw["controllers"] = {"velocity": {}, "trajectory": {}}
    if plots is not None:
        raw["plots"] = plots
    return raw

"""A tiny sweep for the sweep tests: a 7 s hover of the custom hexa near a post, a 1.5 s
1-cosine gust of 1 or 6 m/s towards the post, position-estimate noise (so the seed matters),
two controllers: 4 runs of ~13 s simulated time each."""

from __future__ import annotations

import json
from pathlib import Path

from tests.hover_gust_scenario import hover_gust_scenario

SCENARIO = hover_gust_scenario("tiny-hover-gust", pos_noise_m=0.01)

SWEEP = {
    "schema": "streamline.sweep/1",
    "name": "tiny",
    "scenario": "tiny-hover-gust.json",
    "seed": 3,
    "axes": [{"name": "gust_m_s", "unit": "m/s", "list": [1.0, 6.0]},
             {"name": "towards_deg", "list": [180.0]}],
    "derived": [{"path": "world.wind[0].amplitude_ned_m_s",
                 "wind_vector": {"speed": "gust_m_s", "towards_deg": "towards_deg"}}],
    "controllers": ["velocity", "trajectory"],
    "metrics": ["collision", "min_clearance_m", "max_deviation_m", "completed"],
    "envelope": {"x": "towards_deg", "y": "gust_m_s"},
}


def write_tiny(folder: Path, **changes: object) -> Path:
    """Write the scenario and the sweep (with ``changes`` laid over it); returns the sweep."""
    (folder / "tiny-hover-gust.json").write_text(json.dumps(SCENARIO))
    path = folder / "tiny.sweep.json"
    path.write_text(json.dumps({**SWEEP, **changes}))
    return path

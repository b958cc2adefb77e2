"""Where Return mode goes: home or a rally point, chosen as PX4's navigator chooses (pure).

PX4 release/1.17, ``src/modules/navigator/rtl.cpp`` (``RTL::findRtlDestination``,
``findClosestSafePoint``, ``setSafepointAsDestination``) and ``rtl_params``:

- RTL_TYPE 0 (PX4's default, "return to closest safe point: home or rally point, direct"):
  home unless a rally point is closer; 1: a rally point in preference to home (home only if
  there is none); 3: the closest of home and the rally points (mission landings are not
  simulated, so as 0); 5: rally points only, none -> land where the vehicle is; 2 and 4 follow
  the mission path home and do not consider rally points (here: home, direct).
- A rally point is considered only if it is more than MAX_DIST_FROM_HOME_FOR_LAND_APPROACHES
  (10 m) from home (closer ones are home's landing approaches), except with RTL_TYPE 5, and it
  wins only if it is closer than the best so far by MIN_DIST_THRESHOLD (2 m): ``dist + 2 <
  min_dist``. Distances are horizontal, from the vehicle's current position.
- The destination's altitude is the rally point's (AMSL frames as given, relative frames above
  home); Return climbs to RTL_RETURN_ALT above it, descends to RTL_DESCEND_ALT above it and
  lands there.

Positions are local NED metres (the autopilot's frame); horizontal distances in that frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

MAX_DIST_FROM_HOME_FOR_LAND_APPROACHES = 10.0
"""[m] rally points closer to home than this are not return destinations (rtl.cpp)."""
MIN_DIST_THRESHOLD = 2.0
"""[m] a candidate must be this much closer than the best so far (rtl.cpp)."""

Ned = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class RtlDestination:
    """The chosen destination: ``kind`` home | rally | here, ``index`` of the rally point in
    the uploaded list (None otherwise), ``ned`` its local NED position [m]."""

    kind: str
    index: int | None
    ned: Ned


def _hdist(a: Ned, b: Ned) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def choose_destination(vehicle: Ned, home: Ned, rally: Sequence[Ned], rtl_type: int
                       ) -> RtlDestination:
    """The Return destination for a vehicle at ``vehicle`` (all local NED [m])."""
    if rtl_type in (2, 4):
        return RtlDestination("home", None, home)
    best = RtlDestination("home", None, home)
    min_dist = math.inf if rtl_type in (1, 5) else _hdist(vehicle, home)
    found = False
    for i, point in enumerate(rally):
        if rtl_type != 5 and _hdist(home, point) <= MAX_DIST_FROM_HOME_FOR_LAND_APPROACHES:
            continue
        dist = _hdist(vehicle, point)
        if dist + MIN_DIST_THRESHOLD < min_dist:
            min_dist = dist
            best = RtlDestination("rally", i, point)
            found = True
    if rtl_type == 5 and not found:
        return RtlDestination("here", None, vehicle)
    return best

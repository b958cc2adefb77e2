"""Which command the vehicle can take now, and why not: the frame's ``controls`` object.

Pure: computed from the parts of one telemetry frame (link, vehicle, guidance), so the page
enables exactly the buttons the server would accept and shows the reason of the others on
hover. The server still decides every command itself (409 with the vehicle's reason); this
is the same rule said in advance, like QGroundControl greying out what the vehicle cannot do.

    {"arm": {"enabled": false, "reason": "already armed"}, "takeoff": {...}, ...}
"""

from __future__ import annotations

from typing import Any

COMMANDS = ("arm", "takeoff", "mission/start", "mission/pause", "mission/resume",
            "mission/reverse", "mission/speed", "hold", "land", "rtl", "kill")
ON_GROUND = {"ON_GROUND", "UNDEFINED", "UNKNOWN"}
FOLLOWING = {"transit", "follow", "finish"}


def _why_not(name: str, link: dict[str, Any], v: dict[str, Any] | None,
             g: dict[str, Any]) -> str | None:
    state = link.get("state")
    if state == "none":
        return "no vehicle: start the server with --sim or --connect URL"
    if state == "connecting" or v is None:
        return "not connected to the vehicle yet"
    if state == "lost":
        return "link lost: commands are not sent until the autopilot's heartbeat returns"
    armed = bool(v.get("armed"))
    landed = v.get("landed_state") in ON_GROUND
    active = bool(g.get("active"))
    phase = g.get("state")
    health = v.get("health") or {}
    if name == "arm":
        if armed:
            return "already armed"
        if active:
            return "a mission is running"
        if not health.get("armable"):
            return "pre-flight checks not passed (the vehicle is not armable)"
        return None
    if name == "takeoff":
        if not armed:
            return "arm first: take-off needs armed motors"
        if not landed:
            return "already in the air"
        if active:
            return "a mission is running"
        return None
    if name == "mission/start":
        if active:
            return "a mission is already running: hold or land first"
        if not armed and not health.get("armable"):
            return "pre-flight checks not passed (the vehicle is not armable)"
        return None
    if name in ("mission/pause", "mission/resume", "mission/reverse", "mission/speed"):
        if not active:
            return "no mission is running"
        if phase not in FOLLOWING:
            return f"the mission is in phase {phase}, not following the path"
        if name == "mission/pause" and g.get("paused"):
            return "already paused"
        if name == "mission/resume" and not g.get("paused"):
            return "not paused"
        return None
    if not armed:
        return "the vehicle is disarmed"
    if name in ("land", "rtl") and landed and not active:
        return "on the ground"
    if name == "rtl" and not health.get("home_position_ok"):
        return "no home position"
    return None


def controls(link: dict[str, Any], vehicle: dict[str, Any] | None,
             guidance: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """{command: {"enabled", "reason"}} for every command of COMMANDS (reason None when
    enabled)."""
    out = {}
    for name in COMMANDS:
        reason = _why_not(name, link, vehicle, guidance)
        out[name] = {"enabled": reason is None, "reason": reason}
    return out

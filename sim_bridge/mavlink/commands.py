"""COMMAND_LONG / COMMAND_INT -> the autopilot's commands, answered with COMMAND_ACK.

Every command gets exactly one COMMAND_ACK with the MAV_RESULT of the outcome; a denial with
a reason the autopilot has not said already goes out as a CRITICAL STATUSTEXT too (QGC shows
it). COMMAND_INT carries lat/lon as degE7 in x/y; its frame decides whether an altitude is
AMSL or relative to home (DO_REPOSITION). Message-interval and message requests are answered
from the requesting link's own stream schedule.

Addressing, as PX4's ``MavlinkReceiver::handle_message_command_both``
(src/modules/mavlink/mavlink_receiver.cpp): a command that fails ``evaluate_target_ok`` (the
endpoint's ``target_ok``: this system exactly and component 1 or 0, broadcast only for
REQUEST_AUTOPILOT_CAPABILITIES / REQUEST_PROTOCOL_VERSION) is not executed and is answered
``acknowledge(sender, command, VEHICLE_RESULT_FAILED)``: COMMAND_ACK MAV_RESULT_FAILED
(:meth:`CommandHandler.reject_wrong_target`). PX4 SITL forwards (``-f``), and newer PX4
skips that ACK only when forwarding has seen the target component; the simulator has no
other component, so FAILED is always the answer. A vehicle command (one PX4 hands to
Commander) whose source is the vehicle's own sysid/compid is ignored without an ACK ("ignoring
CMD with same SYS/COMP ID").

SET_MESSAGE_INTERVAL, as PX4's ``set_message_interval``: HEARTBEAT and message ids with no
stream return PX4_ERROR, which the receiver ACKs VEHICLE_RESULT_FAILED (MAV_RESULT_FAILED,
not UNSUPPORTED).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

from contract.geodetic import GeodeticOrigin, geodetic_to_ned
from sim_bridge.autopilot import Autopilot, CommandOutcome, CommandResult, Severity
from sim_bridge.mavlink.dialect import COMP_ID, mavlink
from sim_bridge.mavlink.links import Link, Outbox
from sim_bridge.mavlink.protocol_version import MSG_ID_PROTOCOL_VERSION
from sim_bridge.mavlink.streams import STREAM_NAMES
from sim_bridge.mavlink.telemetry import TelemetryBuilder

log = logging.getLogger("sim_bridge.mavlink")

FORCE_MAGIC = 21196.0
"""param2 of MAV_CMD_COMPONENT_ARM_DISARM that forces arming/disarming (PX4)."""

Handler = Callable[[Link, Any, float], None]

RECEIVER_COMMANDS = frozenset({
    mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
    mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION,
    mavlink.MAV_CMD_GET_HOME_POSITION,
    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
    mavlink.MAV_CMD_GET_MESSAGE_INTERVAL,
    mavlink.MAV_CMD_REQUEST_MESSAGE,
    mavlink.MAV_CMD_INJECT_FAILURE,
})
"""Commands PX4's mavlink receiver answers itself; the rest go to Commander (vehicle_command),
which is where the same-SYS/COMP check applies."""


class CommandHandler:
    """Runs MAV_CMDs on the autopilot and ACKs them on the link they came from.

    core: the SimCore (current estimate for DO_REPOSITION); origin: the local frame's geodetic
    origin; telemetry: builds messages a command asks for; outbox: STATUSTEXT to every link;
    flush_events: called after each command so its status texts go out before the next one.
    """

    def __init__(self, core: Any, autopilot: Autopilot, origin: GeodeticOrigin,
                 telemetry: TelemetryBuilder, outbox: Outbox,
                 flush_events: Callable[[float], None]):
        self.core = core
        self.autopilot = autopilot
        self.origin = origin
        self.telemetry = telemetry
        self.outbox = outbox
        self.flush_events = flush_events

    def handlers(self) -> dict[int, Handler]:
        """Message id -> handler for COMMAND_LONG and COMMAND_INT."""
        return {
            mavlink.MAVLINK_MSG_ID_COMMAND_LONG: self.on_command_long,
            mavlink.MAVLINK_MSG_ID_COMMAND_INT: self.on_command_int,
        }

    def reject_wrong_target(self, link: Link, msg: Any, now: float) -> None:
        """A COMMAND_LONG/INT addressed to another system or component: not executed, answered
        COMMAND_ACK MAV_RESULT_FAILED to its sender, as PX4 (module docstring)."""
        log.info("%s: command %d from %d/%d for %d/%d: not this vehicle -> FAILED", link.name,
                 msg.command, msg.get_srcSystem(), msg.get_srcComponent(), msg.target_system,
                 msg.target_component)
        link.send(mavlink.MAVLink_command_ack_message(
            msg.command, int(CommandResult.FAILED), 0, 0, msg.get_srcSystem(),
            msg.get_srcComponent()))

    def on_command_long(self, link: Link, msg: Any, now: float) -> None:
        """COMMAND_LONG: seven float parameters."""
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self._command(link, msg, msg.command, p, None, now)

    def on_command_int(self, link: Link, msg: Any, now: float) -> None:
        """COMMAND_INT: x/y are degE7 (passed on as degrees), z and the frame as given."""
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x * 1e-7, msg.y * 1e-7, msg.z)
        self._command(link, msg, msg.command, p, msg.frame, now)

    def _command(self, link: Link, msg: Any, command: int, p: tuple, frame: int | None,
                 now: float) -> None:
        link.stats.commands += 1
        name = mavlink.enums["MAV_CMD"].get(command)
        cmd_name = name.name if name is not None else str(command)
        if command not in RECEIVER_COMMANDS and (msg.get_srcSystem(), msg.get_srcComponent()) \
                == (link.mav.srcSystem, COMP_ID):
            log.warning("%s: ignoring %s with this vehicle's own SYS/COMP ID (%d/%d)",
                        link.name, cmd_name, link.mav.srcSystem, COMP_ID)
            return
        try:
            outcome = self._dispatch(link, command, p, frame, now)
        except (ValueError, OverflowError) as exc:
            outcome = CommandOutcome(CommandResult.DENIED, f"{cmd_name}: {exc}")
        log.info(
            "%s: %s %s from %d/%d params %s -> %s%s",
            link.name, "COMMAND_INT" if frame is not None else "COMMAND_LONG", cmd_name,
            msg.get_srcSystem(), msg.get_srcComponent(),
            [f"{v:.6g}" for v in p], outcome.result.name,
            f" ({outcome.reason})" if outcome.reason else "",
        )
        link.send(mavlink.MAVLink_command_ack_message(
            command, int(outcome.result), 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))
        if outcome.result is CommandResult.DENIED and outcome.reason and not any(
            text == outcome.reason for _, text in self.autopilot.status_texts
        ):
            self.outbox.statustext(Severity.CRITICAL, outcome.reason)
        self.flush_events(now)

    def _dispatch(self, link: Link, command: int, p: tuple, frame: int | None,
                  now: float) -> CommandOutcome:
        ap = self.autopilot
        m = mavlink
        accepted = CommandOutcome(CommandResult.ACCEPTED)
        if command == m.MAV_CMD_COMPONENT_ARM_DISARM:
            force = abs(p[1] - FORCE_MAGIC) < 0.5
            return ap.arm(now, force=force) if p[0] > 0.5 else ap.disarm(now, force=force)
        if command == m.MAV_CMD_NAV_TAKEOFF:
            alt = None
            if math.isfinite(p[6]):
                alt = p[6] - ap.home_geodetic[2]
            return ap.takeoff(now, alt)
        if command == m.MAV_CMD_NAV_LAND:
            return ap.land(now)
        if command == m.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return ap.rtl(now)
        if command == m.MAV_CMD_NAV_LOITER_UNLIM:
            return ap.hold(now)
        if command == m.MAV_CMD_DO_SET_MODE:
            if not int(p[0]) & m.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                return ap.set_base_mode(now, int(p[0]))  # PX4 maps the plain base-mode flags
            return ap.set_mode(now, int(p[1]), int(p[2]))
        if command == m.MAV_CMD_MISSION_START:
            first = int(p[0]) if math.isfinite(p[0]) and p[0] > 0 else None
            return ap.start_mission(now, first)
        if command == m.MAV_CMD_DO_SET_MISSION_CURRENT:
            return ap.set_mission_current(int(p[0]))
        if command == m.MAV_CMD_DO_FLIGHTTERMINATION:
            return ap.kill(now) if p[0] > 0.5 else accepted
        if command == m.MAV_CMD_DO_CHANGE_SPEED:
            return ap.set_mission_speed(p[1])
        if command == m.MAV_CMD_DO_SET_HOME:
            if p[0] > 0.5:
                return ap.set_home(now)
            return ap.set_home(now, geodetic_to_ned(self.origin, p[4], p[5], p[6]))
        if command == m.MAV_CMD_DO_REPOSITION:
            return self._reposition(p, frame, now)
        if command == m.MAV_CMD_SET_MESSAGE_INTERVAL:
            msg_id = round(p[0]) if math.isfinite(p[0]) else -1  # PX4: (int)roundf(param1)
            if not link.streams.set_interval(msg_id, p[1], now):
                return CommandOutcome(CommandResult.FAILED)  # PX4: set_message_interval error
            return accepted
        if command == m.MAV_CMD_GET_MESSAGE_INTERVAL:
            msg_id = int(p[0])
            link.send(m.MAVLink_message_interval_message(msg_id, link.streams.interval_us(msg_id)))
            return accepted
        if command == m.MAV_CMD_REQUEST_MESSAGE:
            return self._request_message(link, int(p[0]))
        if command == m.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            link.send(self.telemetry.autopilot_version())
            return accepted
        if command == m.MAV_CMD_INJECT_FAILURE:
            return ap.inject_failure(now, int(p[0]), int(p[1]), int(p[2]))
        if command == m.MAV_CMD_DO_ORBIT:
            return self._orbit(p, now)
        if command == m.MAV_CMD_REQUEST_PROTOCOL_VERSION:
            link.send(self.telemetry.protocol_version())
            return accepted
        if command == m.MAV_CMD_GET_HOME_POSITION:
            link.send(self.telemetry.build("HOME_POSITION"))
            return accepted
        return CommandOutcome(CommandResult.UNSUPPORTED)

    def _reposition(self, p: tuple, frame: int | None, now: float) -> CommandOutcome:
        ap = self.autopilot
        here = self.core.estimate.pos_ned_m
        lat, lon, alt = p[4], p[5], p[6]
        north, east = float(here[0]), float(here[1])
        if math.isfinite(lat) and math.isfinite(lon) and not (lat == 0 and lon == 0):
            north, east, _ = geodetic_to_ned(self.origin, lat, lon, 0.0)
        down = float(here[2])
        if math.isfinite(alt):
            relative = frame in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                 mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
            down = (ap.home_ned_m[2] - alt) if relative else (self.origin.alt_m - alt)
        yaw = math.radians(p[3]) if math.isfinite(p[3]) else None
        speed = p[0] if math.isfinite(p[0]) and p[0] > 0 else None  # param1: ground speed
        return ap.goto(now, (north, east, down), yaw, speed)

    def _orbit(self, p: tuple, now: float) -> CommandOutcome:
        """DO_ORBIT: radius (sign = direction), speed, yaw behaviour, centre, altitude AMSL."""
        ap = self.autopilot
        lat, lon, alt = p[4], p[5], p[6]
        center = None
        if math.isfinite(lat) and math.isfinite(lon) and not (lat == 0 and lon == 0):
            n, e, _ = geodetic_to_ned(self.origin, lat, lon, 0.0)
            center = (n, e)
        # PX4 FlightTaskOrbit reads param7 as AMSL whatever the frame (MAVSDK names it
        # absolute_altitude_m)
        down = self.origin.alt_m - alt if math.isfinite(alt) else None
        return ap.orbit(now, p[0], p[1], center, down)

    def _request_message(self, link: Link, msg_id: int) -> CommandOutcome:
        if msg_id == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            link.send(self.telemetry.autopilot_version())
        elif msg_id == MSG_ID_PROTOCOL_VERSION:
            link.send(self.telemetry.protocol_version())
        elif msg_id in STREAM_NAMES:
            link.send(self.telemetry.build(STREAM_NAMES[msg_id]))
        elif msg_id == mavlink.MAVLINK_MSG_ID_MESSAGE_INTERVAL:
            return CommandOutcome(CommandResult.DENIED, "use MAV_CMD_GET_MESSAGE_INTERVAL")
        else:
            return CommandOutcome(CommandResult.UNSUPPORTED)
        return CommandOutcome(CommandResult.ACCEPTED)

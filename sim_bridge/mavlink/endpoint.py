"""The simulated vehicle on MAVLink 2, as PX4 SITL presents itself to MAVSDK and QGroundControl.

Endpoints (like PX4 SITL): UDP to ``api_host:14540+i`` (offboard API, PX4 "Onboard" stream
rates) and ``gcs_host:14550+i`` (ground station, "Normal" rates), each from one fixed local
socket bound to ``bind_host`` (loopback by default) and sending only to its configured partner
(or PX4's first-heard rule with ``partner_any``, ``links.UdpLink``); optionally a serial
device. Vehicle sysid ``1+i``, compid 1 (MAV_COMP_ID_AUTOPILOT1). Targets are checked at
dispatch as PX4 does (``target_ok``): commands and parameter messages must name this system
exactly (broadcast only for the two request commands PX4 allows it for); a command addressed
elsewhere is not executed and is ACKed FAILED as PX4 does (``commands``), anything else is
ignored (both counted). With a signing key (``signing``) every link signs what it sends and handles
only signed frames or PX4's accept list.

One thread, one select loop with a fixed-step scheduler: physics advances in chunks of
``TICK_STEPS`` steps to keep simulation time at ``speed`` x wall-clock time; the autopilot is
ticked after every chunk with wall-clock seconds (failsafe and link timers run on the wall
clock); telemetry is scheduled on the wall clock per link and message. Message timestamps
(time_boot_ms, time_usec) are simulation time, the vehicle's own boot clock.

This module composes the rooms: ``links`` (transports), ``streams`` (schedules),
``telemetry`` (message builders), ``commands`` (COMMAND_LONG/INT + ACK), ``offboard``
(setpoint messages), ``params``, ``missions``, ``ftp`` and ``log_handler`` (their protocols;
``log_handler`` also writes the flights' ULogs into ``log_dir``), and ``component_metadata``
(COMPONENT_METADATA and the files it points at, served over ``ftp``).
"""

from __future__ import annotations

import contextlib
import json
import logging
import select
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from sim_bridge.autopilot import Autopilot, Severity
from sim_bridge.mavlink.commands import CommandHandler
from sim_bridge.mavlink.component_metadata import ComponentMetadataServer
from sim_bridge.mavlink.config import BridgeConfig, BridgeConfigError, build_core, parse_serial
from sim_bridge.mavlink.dialect import COMP_ID, mavlink
from sim_bridge.mavlink.ftp import FtpServer
from sim_bridge.mavlink.links import Link, Outbox, SerialLink, UdpLink
from sim_bridge.mavlink.log_handler import LogHandler
from sim_bridge.mavlink.manual_control import ManualControlInput
from sim_bridge.mavlink.missions import MissionProtocol
from sim_bridge.mavlink.offboard import OffboardDecoder
from sim_bridge.mavlink.params import ParamProtocol
from sim_bridge.mavlink.range_streams import RANGE_STREAMS, RangeStreams
from sim_bridge.mavlink.signing import VehicleSigning
from sim_bridge.mavlink.streams import (
    NORMAL_RATES_HZ,
    ONBOARD_RATES_HZ,
    STREAM_IDS,
    STREAM_NAMES,
)
from sim_bridge.mavlink.telemetry import TelemetryBuilder

log = logging.getLogger("sim_bridge.mavlink")

TICK_STEPS = 4
"""Physics steps per autopilot tick (10 ms at 400 Hz)."""
MAX_LAG_S = 0.5
"""Simulation time behind schedule beyond which the clock is re-anchored (counted)."""

Handler = Callable[[Link, Any, float], None]

EXACT_TARGET_MESSAGES = frozenset({
    mavlink.MAVLINK_MSG_ID_COMMAND_LONG,
    mavlink.MAVLINK_MSG_ID_COMMAND_INT,
    mavlink.MAVLINK_MSG_ID_PARAM_SET,
    mavlink.MAVLINK_MSG_ID_PARAM_REQUEST_LIST,
    mavlink.MAVLINK_MSG_ID_PARAM_REQUEST_READ,
    mavlink.MAVLINK_MSG_ID_SETUP_SIGNING,
})
"""Messages PX4 handles only when target_system is this vehicle (never broadcast 0)."""
BROADCAST_COMMANDS = frozenset({
    mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
    mavlink.MAV_CMD_REQUEST_PROTOCOL_VERSION,
})
"""PX4 ``evaluate_target_ok``: commands accepted for target_system 0, any component."""


def target_ok(msg_id: int, target_system: int, target_component: int, sysid: int,
              command: int | None = None) -> bool:
    """PX4's target rule for one message addressed to ``target_system/target_component``.

    Commands: exact system and (own or all) component, except ``BROADCAST_COMMANDS`` (system
    0 or own, any component). Parameter and signing messages: exact system, own or all
    component. Any other message with a target: system 0 or own, component 0 or own.
    """
    own_comp = target_component in (0, COMP_ID)
    if msg_id in (mavlink.MAVLINK_MSG_ID_COMMAND_LONG, mavlink.MAVLINK_MSG_ID_COMMAND_INT) \
            and command in BROADCAST_COMMANDS:
        return target_system in (0, sysid)
    if msg_id in EXACT_TARGET_MESSAGES:
        return target_system == sysid and own_comp
    return target_system in (0, sysid) and own_comp


class MavlinkBridge:
    """A simulated PX4 vehicle: SimCore + Autopilot behind MAVLink links.

    Construct, then ``run()`` (blocking until ``stop()`` or a duration), or ``poll()`` from
    your own loop. ``links`` and ``stats()`` expose the counters.
    """

    def __init__(self, config: BridgeConfig, core: Any = None,
                 clock: Callable[[], float] = time.monotonic, log_dir: Any = None):
        self.config = config
        self.clock = clock
        self.core = core if core is not None else build_core(config)
        self.autopilot = Autopilot(self.core, self.core.params, config.origin)
        self.sysid = config.sysid
        self.links: list[Link] = []
        bind = (config.bind_host, 0)
        api = UdpLink("api", self.sysid, ONBOARD_RATES_HZ, config.api_address, bind, clock,
                      config.partner_any)
        self.links.append(api)
        if config.gcs_enabled:
            self.links.append(UdpLink("gcs", self.sysid, NORMAL_RATES_HZ, config.gcs_address,
                                      bind, clock, config.partner_any))
        if config.serial:
            dev, baud = parse_serial(config.serial)
            try:
                self.links.append(SerialLink("serial", self.sysid, NORMAL_RATES_HZ, dev, baud))
            except Exception as exc:  # serial.SerialException and OSError
                self.close()
                raise BridgeConfigError(f"--serial {dev}:{baud}: {exc}") from exc
        try:
            self.signing = VehicleSigning(config.signing_key_file, config.sign_cfg)
        except ValueError as exc:
            self.close()
            raise BridgeConfigError(f"--signing-key: {exc}") from exc
        for i, link in enumerate(self.links):
            self.signing.attach(link, i)
        self._stopped = False
        self._wall0: float | None = None
        self._sim0 = float(self.core.t_s)
        self.lag_resets = 0
        self.steps_run = 0
        self.busy_s = 0.0
        self._load_window: deque[tuple[float, float]] = deque(maxlen=200)
        self.started_wall_s: float | None = None
        self._warned: dict[str, float] = {}
        # the rooms
        self.outbox = Outbox(self.links)
        self.telemetry = TelemetryBuilder(self.core, self.autopilot, config.origin, self.sysid,
                                          self.links, self._load_window)
        self.commands = CommandHandler(self.core, self.autopilot, config.origin, self.telemetry,
                                       self.outbox, self._flush_events)
        self.offboard = OffboardDecoder(self.core, self.autopilot, config.origin,
                                        self._warn_limited)
        self.param_protocol = ParamProtocol(self.core, self.outbox)
        self.range = RangeStreams(self.core)
        for link in self.links:  # a range stream counts against the link once its sensor is up
            for name in RANGE_STREAMS:
                link.streams.set_advertised(STREAM_IDS[name], self.range.advertised(name))
        self.missions = MissionProtocol(self.autopilot, self.outbox,
                                        lambda: self.telemetry.build("MISSION_CURRENT"))
        self.component_metadata = ComponentMetadataServer(
            self.core.params, self.telemetry.time_boot_ms, self.commands)
        self.ftp = FtpServer(self.component_metadata.files)
        self.manual = ManualControlInput(self.autopilot)
        self.logs = LogHandler(self.core, self.autopilot, config.origin, log_dir)
        self._handler_table = self._build_handlers()

    @property
    def params(self):
        """The vehicle's live ParamSet."""
        return self.core.params

    # -- lifecycle
    def stop(self) -> None:
        """Ask ``run()`` to return after the current iteration."""
        self._stopped = True

    def close(self) -> None:
        """Close all transports and the flight log."""
        if hasattr(self, "logs"):
            self.logs.close()
        for link in self.links:
            with contextlib.suppress(OSError):
                link.close()

    def run(self, duration_s: float | None = None) -> None:
        """Serve until ``stop()`` (or for ``duration_s`` wall-clock seconds)."""
        start = self.clock()
        self.started_wall_s = start
        log.info(
            "vehicle sysid %d (%s) up: api -> %s:%d, gcs -> %s, speed %.3g",
            self.sysid, self.config.vehicle, *self.config.api_address,
            "{}:{}".format(*self.config.gcs_address) if self.config.gcs_enabled else "off",
            self.config.speed,
        )
        try:
            while not self._stopped:
                if duration_s is not None and self.clock() - start >= duration_s:
                    break
                timeout = self.poll()
                fds = [link.fileno() for link in self.links]
                if timeout > 0:
                    select.select(fds, [], [], timeout)
        finally:
            for link in self.links:
                counters = {k: v for k, v in vars(link.stats).items() if k != "sent_by_name"}
                counters["stream_rate_mult"] = round(link.streams.rate_mult, 4)
                log.info("link %s counters: %s", link.name, json.dumps(counters))
            self.close()

    def poll(self) -> float:
        """One loop iteration; returns the seconds until the next scheduled work."""
        t0 = time.perf_counter()
        now = self.clock()
        if self._wall0 is None:
            self._wall0 = now
        self.signing.tick()
        for link in self.links:
            self._receive(link, now)
        self._advance_physics(now)
        self.range.update()
        self._flush_events(now)
        for link in self.links:
            self._send_streams(link, now)
            self.param_protocol.service(link)
            self.missions.service(link, now)
            self.logs.service(link)
        busy = time.perf_counter() - t0
        self.busy_s += busy
        self._load_window.append((now, busy))
        next_chunk = self._wall0 + (
            (self.core.t_s - self._sim0) + TICK_STEPS / self.config.physics_hz
        ) / self.config.speed
        deadline = min([next_chunk] + [link.streams.next_deadline() for link in self.links])
        return max(0.0, deadline - self.clock())

    # -- physics
    def _advance_physics(self, now: float) -> None:
        core = self.core
        dt_step = 1.0 / self.config.physics_hz
        target = self._sim0 + (now - self._wall0) * self.config.speed
        behind = target - core.t_s
        if behind > MAX_LAG_S:
            self.lag_resets += 1
            self._warn_limited("simulation behind real time by more than "
                               f"{MAX_LAG_S} s: re-anchoring the clock (counted in lag_resets)")
            self._sim0 = core.t_s
            self._wall0 = now
            target = core.t_s
        while target - core.t_s >= TICK_STEPS * dt_step - 1e-9:
            core.step(TICK_STEPS)
            self.steps_run += TICK_STEPS
            self.autopilot.tick(now)
            self.logs.tick(now)  # the flight's ULog, sampled on simulation time
        if self.steps_run == 0:
            self.autopilot.tick(now)

    # -- receiving
    def _receive(self, link: Link, now: float) -> None:
        for chunk in link.read():
            link.stats.rx_bytes += len(chunk)
            link.stats.rx_datagrams += 1
            if link.datagram:
                link.reset_parser()
            for msg in link.parse(chunk):
                self._handle(link, msg, now)

    def _handle(self, link: Link, msg: Any, now: float) -> None:
        stats = link.stats
        if isinstance(msg, mavlink.MAVLink_bad_data):
            if msg.reason == "Invalid signature":
                stats.signing_rejected += 1
            else:
                stats.bad_frames += 1
            return
        if isinstance(msg, mavlink.MAVLink_unknown):
            stats.unknown_messages += 1
            return
        stats.rx_messages += 1
        if not link.accept_message(now):
            return
        msg_id = msg.get_msgId()
        ts = getattr(msg, "target_system", None)
        if ts is not None:
            command = getattr(msg, "command", None)
            if not target_ok(msg_id, ts, getattr(msg, "target_component", 0), self.sysid,
                             command):
                stats.wrong_target += 1  # not handled; a command is ACKed FAILED, as PX4
                if msg_id in (mavlink.MAVLINK_MSG_ID_COMMAND_LONG,
                              mavlink.MAVLINK_MSG_ID_COMMAND_INT):
                    self.commands.reject_wrong_target(link, msg, now)
                return
        handler = self._handler_table.get(msg_id)
        if handler is None:
            stats.unknown_messages += 1
            return
        try:
            handler(link, msg, now)
        except Exception:
            stats.handler_errors += 1
            log.exception("%s: error handling %s", link.name, msg.get_type())

    def _build_handlers(self) -> dict[int, Handler]:
        m = mavlink
        table: dict[int, Handler] = {
            m.MAVLINK_MSG_ID_HEARTBEAT: self._on_heartbeat,
            m.MAVLINK_MSG_ID_TIMESYNC: self._on_timesync,
            m.MAVLINK_MSG_ID_PING: self._on_ping,
            m.MAVLINK_MSG_ID_SET_GPS_GLOBAL_ORIGIN: self._on_ignored,
            m.MAVLINK_MSG_ID_SYSTEM_TIME: self._on_ignored,
            m.MAVLINK_MSG_ID_SETUP_SIGNING: self.signing.on_setup_signing,
        }
        for room in (self.commands, self.offboard, self.param_protocol, self.missions,
                     self.ftp, self.manual, self.component_metadata, self.logs):
            table.update(room.handlers())
        return table

    def _on_ignored(self, link: Link, msg: Any, now: float) -> None:
        return

    def _on_heartbeat(self, link: Link, msg: Any, now: float) -> None:
        if msg.get_srcSystem() == self.sysid and msg.get_srcComponent() == COMP_ID:
            return
        if msg.type == mavlink.MAV_TYPE_GCS:
            self.autopilot.gcs_heartbeat(now)

    def _on_timesync(self, link: Link, msg: Any, now: float) -> None:
        if msg.tc1 == 0:
            # tc1 is the vehicle boot clock (simulation time); 0 would read as a request
            link.send(mavlink.MAVLink_timesync_message(tc1=max(1, self.telemetry.time_ns()),
                                                       ts1=msg.ts1))

    def _on_ping(self, link: Link, msg: Any, now: float) -> None:
        if msg.target_system == 0:
            link.send(mavlink.MAVLink_ping_message(
                msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()))

    def _warn_limited(self, text: str) -> None:
        """Log a warning at most once per 10 s per text (floods must not flood the log)."""
        now = self.clock()
        last = self._warned.get(text)
        if last is None or now - last >= 10.0:
            self._warned[text] = now
            log.warning("%s", text)

    # -- outgoing
    def _flush_events(self, now: float) -> None:
        """Autopilot status texts, the core's events, then mission progress, to every link."""
        for severity, text in self.autopilot.drain_status_texts():
            self.outbox.statustext(severity, text)
        drain = getattr(self.core, "drain_events", None)
        if drain is not None:
            for ev in drain():
                # arming, takeoff and landing are reported by the autopilot already
                if ev.kind == "collision":
                    self.outbox.statustext(Severity.CRITICAL, f"Collision with {ev.detail}")
                elif ev.kind == "estimate_reset":
                    self.outbox.statustext(Severity.WARNING, f"Estimator reset: {ev.detail}")
        self.missions.report_progress()

    def _send_streams(self, link: Link, now: float) -> None:
        for msg_id in link.streams.due(now):
            name = STREAM_NAMES[msg_id]
            # the streams fit the data rate (rate_mult); other traffic (parameters, missions,
            # logs) can still fill the line, and then a frame is lost as PX4 loses one when
            # its TX buffer lacks room (Mavlink::send_start: counted as a TX error)
            if not link.has_budget(60) and name != "HEARTBEAT":
                link.stats.tx_dropped += 1
                continue
            if name in RANGE_STREAMS:
                msg = self.range.build(name, link)
                link.streams.set_advertised(msg_id, self.range.advertised(name))
            else:
                msg = self.telemetry.build(name)
            if msg is not None:
                link.send(msg)

    # -- reporting
    def stats(self) -> dict[str, Any]:
        """Counters for logs and benchmarks."""
        wall = (self.clock() - self.started_wall_s) if self.started_wall_s else 0.0
        return {
            "sim_time_s": float(self.core.t_s),
            "wall_time_s": wall,
            "steps": self.steps_run,
            "lag_resets": self.lag_resets,
            "busy_s": self.busy_s,
            "links": {
                link.name: {**vars(link.stats), "signing": self.signing.counters(link),
                            "stream_rate_mult": link.streams.rate_mult}
                for link in self.links
            },
            "signing": {"active": self.signing.active, "mode": self.signing.mode,
                        "setups": self.signing.setups},
        }

"""A Vehicle over MAVLink through the ``mavsdk`` 4.x native binding (``mavsdk.asyncio``).

One latest-state snapshot is kept up to date by one task per telemetry subscription
(position/velocity NED, attitude quaternion, body rates, armed, flight mode, landed state,
health, battery, status text, home, ground truth) plus ODOMETRY through MavlinkDirect for the
estimator's ``reset_counter`` (MAVSDK's Telemetry.Odometry does not carry it), and HEARTBEAT
through MavlinkDirect filtered to the autopilot's sysid/compid (``heartbeat_t_s``: the link's
sign of life; a radio's RADIO_STATUS, sysid 51, never counts). Every part is stamped with the
clock time it arrived.

Link loss: while no autopilot HEARTBEAT arrived for ``LINK_LOST_AFTER_S`` (3.5 s) every
command is refused at once with the reason (never queued to go out when the link returns);
``stop_streaming`` stops MAVSDK's setpoint re-send without sending anything (it drops the
Offboard plugin instance: MAVSDK has no other way to stop the re-send without a Hold command).

Blocking MAVSDK calls: ``mavsdk.asyncio`` already runs every blocking C call in the loop's
default executor (``loop.run_in_executor``) and turns subscriptions into async generators fed
by ``loop.call_soon_threadsafe`` from MAVSDK's callback thread; this module only awaits those
wrappers. ``emergency_hold`` runs its own short-lived event loop in the calling thread (the
watchdog thread), so it works while the main loop is stuck.

URLs: ``udpin://0.0.0.0:14540``, ``udpout://host:port``, ``tcpout://host:port``,
``serial:///dev/ttyUSB0:57600``.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import math
import threading
from collections import deque
from collections.abc import AsyncIterator, Callable
from typing import Any

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk, MavsdkConnectionError
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.mavlink_direct import MavlinkDirectAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.exceptions import MavsdkError
from mavsdk.plugins.offboard import (
    AccelerationNed,
    AttitudeRate,
    PositionNedYaw,
    VelocityNedYaw,
)

from contract.geodetic import GeodeticError, GeodeticOrigin, geodetic_to_ned
from contract.modes import FlightMode, LandedState
from contract.setpoints import PositionSetpoint, RateSetpoint, Setpoint, VelocitySetpoint
from contract.telemetry import (
    Battery,
    Health,
    StatusMessage,
    VehicleSnapshot,
    link_lost_refusal,
)
from gcs.offboard.guidance.range_scan import RangeScan
from gcs.offboard.mavsdk_lifetime import destroy_mavsdk, destroy_plugins
from gcs.offboard.radio_status import radio_status_messages
from gcs.offboard.range_mavsdk import MavsdkRangeReader
from gcs.offboard.real_clock import RealClock
from gcs.offboard.snapshot_parts import gps_from_fields, radio_from_fields, snapshot_from_parts
from gcs.offboard.vehicle import Clock, VehicleConnectError, VehicleError

log = logging.getLogger(__name__)
RESUBSCRIBE_S = 0.5

AUTOPILOT_COMPONENT_ID = 1  # MAV_COMP_ID_AUTOPILOT1

_STATUS_KEEP = 20


def _deg(rad: float) -> float:
    return math.degrees(rad)


def _finite_or_none(x: float) -> float | None:
    return float(x) if x is not None and math.isfinite(x) else None


class MavsdkVehicle:
    """A Vehicle on a MAVLink autopilot (PX4 or the sim_bridge stand-in) through MAVSDK.

    url: MAVSDK connection URL; clock: the time base (RealClock; pass RealClock(speed=K) when
    the simulator runs K x real time); telemetry_rate_hz: rate requested for position,
    attitude and odometry (50 on a wire/UDP, 10 on a radio; None = leave the autopilot's);
    truth: subscribe to ground truth (HIL_STATE_QUATERNION) when the autopilot sends it.
    Nothing happens until ``connect()``.
    """

    def __init__(
        self,
        url: str,
        clock: Clock | None = None,
        telemetry_rate_hz: float | None = 50.0,
        truth: bool = True,
    ):
        self._url = url
        self._clock: Clock = clock if clock is not None else RealClock()
        self.telemetry_rate_hz = telemetry_rate_hz
        self.truth = truth
        self._mavsdk: Mavsdk | None = None
        self._system: Any = None
        self._action: ActionAsync | None = None
        self._offboard: OffboardAsync | None = None
        self._telemetry: TelemetryAsync | None = None
        self._direct: MavlinkDirectAsync | None = None
        self._tasks: list[asyncio.Task] = []
        self._range: MavsdkRangeReader | None = None  # started by the first range_scans()
        self._state: dict[str, Any] = {"position_samples": 0}
        self._status: deque[StatusMessage] = deque(maxlen=_STATUS_KEEP)
        self._origin: GeodeticOrigin | None = None
        self._emergency_lock = threading.Lock()
        self.emergency_holds = 0
        self._autopilot_sysid: int | None = None
        self.autopilot_compid = AUTOPILOT_COMPONENT_ID

    # -- identity ---------------------------------------------------------------------------
    @property
    def clock(self) -> Clock:
        return self._clock

    @property
    def url(self) -> str:
        return self._url

    @property
    def system(self) -> Any:
        """The connected mavsdk System (None before connect()), e.g. to apply a link budget."""
        return self._system

    # -- connection -------------------------------------------------------------------------
    async def connect(self, timeout_s: float = 5.0) -> None:
        """Open the link and wait up to timeout_s [s] for an autopilot to answer."""
        if self._mavsdk is not None:
            return
        mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            await mavsdk.add_any_connection(self._url)
        except MavsdkConnectionError as e:
            destroy_mavsdk(mavsdk)
            raise VehicleConnectError("connect", f"cannot open {self._url}: {e}") from e
        system = await mavsdk.first_autopilot(timeout_s=timeout_s)
        if system is None:
            destroy_mavsdk(mavsdk)
            raise VehicleConnectError(
                "connect", f"no autopilot at {self._url}: nothing answered within {timeout_s:g} s"
            )
        self._mavsdk = mavsdk
        self._system = system
        self._action = ActionAsync(system)
        self._offboard = OffboardAsync(system)
        self._telemetry = TelemetryAsync(system)
        self._direct = MavlinkDirectAsync(system)
        self._autopilot_sysid = int(await system.get_system_id())
        self._state["connected"] = True
        await self._request_rates()
        await self._fetch_local_origin()
        self._start_subscriptions()

    async def _fetch_local_origin(self, timeout_s: float = 2.0) -> None:
        """Take the local frame's origin from GPS_GLOBAL_ORIGIN when the autopilot gives it:
        home is where the vehicle armed (its estimate then), not always local (0, 0, 0), and
        ground truth must be in the same local frame as the estimate. Falls back to home."""
        assert self._telemetry is not None
        try:
            o = await asyncio.wait_for(self._telemetry.get_gps_global_origin(), timeout_s)
        except (MavsdkError, TimeoutError) as e:
            log.info("no GPS global origin (%s); ground truth is relative to home", e)
            return
        lat, lon = _finite_or_none(o.latitude_deg), _finite_or_none(o.longitude_deg)
        alt = _finite_or_none(o.altitude_m)
        if lat is not None and lon is not None and alt is not None:
            self._origin = GeodeticOrigin(lat, lon, alt)
            self._state["origin_lla"] = (lat, lon, alt)

    async def _request_rates(self) -> None:
        if self.telemetry_rate_hz is None:
            return
        tel = self._telemetry
        assert tel is not None
        names = ["position_velocity_ned", "attitude_quaternion", "odometry"]
        if self.truth:
            names.append("ground_truth")
        for name in names:
            try:
                await getattr(tel, f"set_rate_{name}")(self.telemetry_rate_hz)
            except MavsdkError as e:
                log.warning("could not set %s rate to %s Hz: %s", name, self.telemetry_rate_hz, e)

    def _start_subscriptions(self) -> None:
        tel = self._telemetry
        assert tel is not None and self._direct is not None and self._system is not None
        subs: list[tuple[str, Callable[[], AsyncIterator[Any]], Callable[[Any], None]]] = [
            ("position_velocity_ned", tel.subscribe_position_velocity_ned, self._on_pv),
            ("attitude_quaternion", tel.subscribe_attitude_quaternion, self._on_quat),
            ("angular_velocity", tel.subscribe_attitude_angular_velocity_body, self._on_rates),
            ("armed", tel.subscribe_armed, self._on_armed),
            ("flight_mode", tel.subscribe_flight_mode, self._on_mode),
            ("landed_state", tel.subscribe_landed_state, self._on_landed),
            ("health", tel.subscribe_health, self._on_health),
            ("battery", tel.subscribe_battery, self._on_battery),
            ("status_text", tel.subscribe_status_text, self._on_status),
            ("home", tel.subscribe_home, self._on_home),
            ("connection", self._system.is_connected_state, self._on_connected),
            ("odometry", lambda: self._direct.subscribe_message("ODOMETRY"), self._on_odometry),
            ("heartbeat", lambda: self._direct.subscribe_message("HEARTBEAT"), self._on_heartbeat),
            ("gps_raw", lambda: self._direct.subscribe_message("GPS_RAW_INT"), self._on_gps_raw),
            ("radio", lambda: radio_status_messages(self._mavsdk), self._on_radio),
        ]
        if self.truth:
            subs.append(("ground_truth", tel.subscribe_ground_truth, self._on_truth))
        for name, gen, handler in subs:
            self._tasks.append(
                asyncio.create_task(self._pump(name, gen, handler), name=f"mavsdk-{name}")
            )

    async def _pump(
        self, name: str, gen: Callable[[], AsyncIterator[Any]], handler: Callable[[Any], None]
    ) -> None:
        # A subscription that ends or fails is opened again (after RESUBSCRIBE_S): telemetry
        # must come back by itself once the autopilot is heard again.
        while True:
            try:
                async for item in gen():
                    try:
                        handler(item)
                    except Exception:  # a bad sample must not end the subscription
                        log.exception("telemetry %s: could not handle %r", name, item)
                log.warning("telemetry subscription %s ended; subscribing again", name)
            except asyncio.CancelledError:
                raise
            except Exception:
                log.exception("telemetry subscription %s failed; subscribing again", name)
            await asyncio.sleep(RESUBSCRIBE_S)

    def range_scans(self) -> list[RangeScan]:
        """The range scans received since the last call (the coefficient planner's range
        source, as SimVehicle.range_scans): DISTANCE_SENSOR and OBSTACLE_DISTANCE through
        gcs.offboard.range_mavsdk. The reader subscribes at the first call after connect(),
        so a flight without the planner pays nothing for it."""
        if self._range is not None:
            return self._range.range_scans()
        if self._system is not None:
            self._range = MavsdkRangeReader(self._system, self.snapshot)
            self._tasks.append(asyncio.get_running_loop().create_task(
                self._range.start(), name="mavsdk-range"))
        return []

    async def close(self) -> None:
        """Cancel the subscriptions and destroy the MAVSDK instance (idempotent)."""
        reader, self._range = self._range, None
        if reader is not None:
            await reader.close()
        tasks, self._tasks = self._tasks, []
        for t in tasks:
            t.cancel()
        for t in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t
        # Plugins first, here on the loop thread, while they and their system are alive
        # (gcs.offboard.mavsdk_lifetime), then the instance; only then are they dropped.
        destroy_plugins(self._action, self._offboard, self._telemetry, self._direct)
        mavsdk, self._mavsdk = self._mavsdk, None
        if mavsdk is not None:
            destroy_mavsdk(mavsdk)
        self._action = self._offboard = self._telemetry = self._direct = None
        self._system = None
        self._state["connected"] = False

    async def __aenter__(self) -> MavsdkVehicle:
        await self.connect()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    # -- telemetry handlers (event-loop thread) ---------------------------------------------
    def _now(self) -> float:
        return self._clock.now()

    def _on_pv(self, pv: Any) -> None:
        p, v = pv.position, pv.velocity
        pos = (float(p.north_m), float(p.east_m), float(p.down_m))
        if not all(math.isfinite(x) for x in pos):
            return
        st = self._state
        st["pos_ned_m"] = pos
        st["vel_ned_m_s"] = (float(v.north_m_s), float(v.east_m_s), float(v.down_m_s))
        st["pos_t_s"] = self._now()
        st["position_samples"] += 1

    def _on_quat(self, q: Any) -> None:
        w, x, y, z = float(q.w), float(q.x), float(q.y), float(q.z)
        if not all(math.isfinite(c) for c in (w, x, y, z)):
            return
        self._state["q_wxyz"] = (w, x, y, z)
        self._state["yaw_rad"] = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        self._state["attitude_t_s"] = self._now()

    def _on_rates(self, r: Any) -> None:
        rates = (float(r.roll_rad_s), float(r.pitch_rad_s), float(r.yaw_rad_s))
        if all(math.isfinite(c) for c in rates):
            self._state["omega_frd_rad_s"] = rates

    def _on_armed(self, armed: bool) -> None:
        self._state["armed"] = bool(armed)

    def _on_mode(self, mode: Any) -> None:
        self._state["flight_mode"] = FlightMode.from_label(getattr(mode, "name", ""))
        self._state["mode_t_s"] = self._now()

    def _on_landed(self, landed: Any) -> None:
        self._state["landed_state"] = LandedState.from_label(getattr(landed, "name", ""))

    def _on_health(self, h: Any) -> None:
        self._state["health"] = Health(
            local_position_ok=bool(h.is_local_position_ok),
            global_position_ok=bool(h.is_global_position_ok),
            home_position_ok=bool(h.is_home_position_ok),
            armable=bool(h.is_armable),
            sensors_ok=bool(
                h.is_gyrometer_calibration_ok
                and h.is_accelerometer_calibration_ok
                and h.is_magnetometer_calibration_ok
            ),
        )

    def _on_battery(self, b: Any) -> None:
        rem = _finite_or_none(b.remaining_percent)
        self._state["battery"] = Battery(
            voltage_v=_finite_or_none(b.voltage_v),
            remaining_frac=None if rem is None else rem / 100.0 if rem > 1.0 else rem,
        )

    def _on_status(self, s: Any) -> None:
        msg = StatusMessage(self._now(), s.type.name, str(s.text))
        self._status.append(msg)
        log.info("vehicle says [%s] %s", msg.severity, msg.text)

    def _on_home(self, h: Any) -> None:
        lat, lon = _finite_or_none(h.latitude_deg), _finite_or_none(h.longitude_deg)
        alt = _finite_or_none(h.absolute_altitude_m)
        if lat is None or lon is None or alt is None:
            return
        # The local frame's origin: the sim and PX4 SITL put home at local (0, 0, 0).
        if self._origin is None:
            self._origin = GeodeticOrigin(lat, lon, alt)
            self._state["origin_lla"] = (lat, lon, alt)

    def _on_truth(self, g: Any) -> None:
        if self._origin is None:
            return
        lat, lon = _finite_or_none(g.latitude_deg), _finite_or_none(g.longitude_deg)
        alt = _finite_or_none(g.absolute_altitude_m)
        if lat is None or lon is None or alt is None:
            return
        try:
            truth = geodetic_to_ned(self._origin, lat, lon, alt)
        except GeodeticError:
            return  # out of range (finite, but not a position): no ground truth this time
        self._state["truth_pos_ned_m"] = truth
        self._state["truth_t_s"] = self._now()

    def _on_connected(self, connected: bool) -> None:
        self._state["connected"] = bool(connected)
        if not connected:
            log.warning("link to %s lost (no heartbeat)", self._url)

    def _on_heartbeat(self, msg: Any) -> None:
        if msg.system_id != self._autopilot_sysid or msg.component_id != self.autopilot_compid:
            return  # another component, a GCS or a radio: no sign of the autopilot's life
        self._state["heartbeat_t_s"] = self._now()
        self._state["heartbeats"] = self._state.get("heartbeats", 0) + 1

    def _on_gps_raw(self, msg: Any) -> None:
        if msg.system_id != self._autopilot_sysid:
            return
        self._state["gps"] = gps_from_fields(json.loads(msg.fields_json))
        self._state["gps_t_s"] = self._now()

    def _on_radio(self, msg: Any) -> None:  # from the radio's own system (sysid 51)
        self._state["radio"] = radio_from_fields(json.loads(msg.fields_json))
        self._state["radio_t_s"] = self._now()

    def _on_odometry(self, msg: Any) -> None:
        try:
            fields = json.loads(msg.fields_json)
        except (TypeError, ValueError):
            return
        rc = fields.get("reset_counter")
        if rc is not None:
            self._state["reset_counter"] = int(rc)
        tu = fields.get("time_usec")
        if tu is not None:
            self._state["vehicle_time_s"] = float(tu) * 1e-6
            self._state["vehicle_time_rx_s"] = self._now()

    def vehicle_time_s(self) -> float | None:
        """The autopilot's own boot clock now [s] (simulation time for the simulator): the
        last ODOMETRY time_usec plus the clock time since it arrived; None before one came."""
        t = self._state.get("vehicle_time_s")
        if t is None:
            return None
        return float(t) + (self._now() - float(self._state["vehicle_time_rx_s"]))

    # -- snapshot ---------------------------------------------------------------------------
    def snapshot(self) -> VehicleSnapshot:
        """The latest telemetry (never blocks)."""
        return snapshot_from_parts(self._now(), self._state, self._status)

    def recent_status(self, since_s: float) -> list[str]:
        """Status texts that arrived at or after since_s [clock s]."""
        return [m.text for m in self._status if m.t_s >= since_s]

    # -- commands ---------------------------------------------------------------------------
    def _need(self, obj: Any, action: str) -> Any:
        if obj is None:
            raise VehicleError(action, f"not connected to {self._url}")
        return obj

    def _refuse_if_link_lost(self, action: str) -> None:
        why = link_lost_refusal(self.snapshot(), action)
        if why is not None:
            raise VehicleError(action, why)

    async def _command(self, action: str, call: Callable[[], Any]) -> None:
        self._refuse_if_link_lost(action)
        t0 = self._now()
        try:
            await call()
        except MavsdkError as e:
            result = getattr(e, "result", None)
            why = result.name if result is not None else str(e)
            await asyncio.sleep(0.05)  # a STATUSTEXT explaining a denial arrives just after
            said = self.recent_status(t0)
            if said:
                why += " (vehicle says: " + "; ".join(said[-3:]) + ")"
            raise VehicleError(action, why) from e

    async def arm(self) -> None:
        action = self._need(self._action, "arm")
        await self._command("arm", action.arm)

    async def disarm(self) -> None:
        action = self._need(self._action, "disarm")
        await self._command("disarm", action.disarm)

    async def takeoff(self, alt_m: float | None = None) -> None:
        """Take off to alt_m [m above home] (MIS_TAKEOFF_ALT; default when None or refused)."""
        action = self._need(self._action, "takeoff")
        self._refuse_if_link_lost("takeoff")
        if alt_m is not None:
            try:
                await action.set_takeoff_altitude(float(alt_m))
            except MavsdkError as e:
                log.warning("takeoff altitude %.2f m not accepted (%s); using default", alt_m, e)
        await self._command("takeoff", action.takeoff)

    async def kill(self) -> None:
        """Flight termination by emergency disarm: the motors stop now, in the air too
        (MAVSDK Action.kill: MAV_CMD_COMPONENT_ARM_DISARM with PX4's force value 21196)."""
        action = self._need(self._action, "kill")
        await self._command("kill", action.kill)

    async def land(self) -> None:
        action = self._need(self._action, "land")
        await self._command("land", action.land)

    async def hold(self) -> None:
        action = self._need(self._action, "hold")
        await self._command("hold", action.hold)

    async def return_to_launch(self) -> None:
        action = self._need(self._action, "rtl")
        await self._command("rtl", action.return_to_launch)

    async def start_offboard(self) -> None:
        offboard = self._need(self._offboard, "start offboard")
        await self._command("start offboard", offboard.start)

    async def stop_offboard(self) -> None:
        offboard = self._need(self._offboard, "stop offboard")
        await self._command("stop offboard", offboard.stop)

    async def stop_streaming(self) -> None:
        """Stop MAVSDK's setpoint re-send and send nothing (see the module docstring): the
        autopilot's COM_OF_LOSS_T failsafe takes over. The next setpoint starts a new stream."""
        offboard = self._offboard
        if offboard is None or self._system is None:
            return
        # Destroying the plugin instance runs MAVSDK's deinit, which stops the re-send timer.
        offboard.destroy()
        self._offboard = OffboardAsync(self._system)

    async def send_setpoint(self, sp: Setpoint) -> None:
        """Send one setpoint now; MAVSDK repeats the latest at 20 Hz until offboard ends."""
        offboard = self._need(self._offboard, "setpoint")
        yaw_rad = getattr(sp, "yaw_rad", None)
        if yaw_rad is None:
            yaw_rad = self._state.get("yaw_rad", 0.0)
        yaw_deg = _deg(yaw_rad)
        try:
            if isinstance(sp, VelocitySetpoint):
                await offboard.set_velocity_ned(VelocityNedYaw(*sp.vel_ned_m_s, yaw_deg))
            elif isinstance(sp, PositionSetpoint):
                pos = PositionNedYaw(*sp.pos_ned_m, yaw_deg)
                if sp.vel_ned_m_s is None:
                    await offboard.set_position_ned(pos)
                elif sp.acc_ned_m_s2 is None:
                    await offboard.set_position_velocity_ned(
                        pos, VelocityNedYaw(*sp.vel_ned_m_s, yaw_deg)
                    )
                else:
                    await offboard.set_position_velocity_acceleration_ned(
                        pos,
                        VelocityNedYaw(*sp.vel_ned_m_s, yaw_deg),
                        AccelerationNed(*sp.acc_ned_m_s2),
                    )
            elif isinstance(sp, RateSetpoint):
                r = sp.rates_frd_rad_s
                await offboard.set_attitude_rate(
                    AttitudeRate(_deg(r[0]), _deg(r[1]), _deg(r[2]), float(sp.thrust_norm))
                )
            else:
                raise TypeError(f"not a setpoint: {type(sp).__name__}")
        except MavsdkError as e:
            raise VehicleError("setpoint", str(e)) from e

    def emergency_hold(self) -> None:
        """Stop MAVSDK's setpoint resend and command Hold; callable from any thread. While the
        link is lost only the re-send stops (the Hold would be a stale command)."""
        offboard, action = self._offboard, self._action
        if offboard is None or action is None:
            return
        with self._emergency_lock:
            self.emergency_holds += 1
            if link_lost_refusal(self.snapshot(), "emergency hold") is not None:
                log.error("emergency hold while the link is lost: stopping the re-send only")
                offboard.destroy()
                if self._system is not None:
                    self._offboard = OffboardAsync(self._system)
                return

            async def run() -> None:
                try:
                    # Offboard.stop() stops MAVSDK's own 20 Hz resend, then asks for Hold.
                    await offboard.stop()
                except MavsdkError as e:
                    log.error("emergency hold: offboard stop failed (%s); commanding hold", e)
                    await action.hold()

            try:
                asyncio.run(run())
            except Exception:
                log.exception("emergency hold failed")

"""A Vehicle over the simulator in-process (sim_bridge SimCore + Autopilot), lockstep clock.

The same MissionRunner that flies a MAVLink vehicle flies this one; only the Vehicle and the
clock differ. No sockets, no wall clock: simulated time advances only while every task using
the clock sleeps on it, so a flight runs as fast as the physics computes, and identically
every time for the same seed.

What is emulated of the MAVLink path, so the runner sees what it would see over MAVSDK:
telemetry sampled at ``telemetry_rate_hz`` (position/velocity/attitude/truth/reset counter)
and at ``heartbeat_hz`` (mode, armed, landed state, health); MAVSDK's own 20 Hz re-send of
the last offboard setpoint, which stops on ``stop_offboard``/``emergency_hold`` or once the
mode has left OFFBOARD for 3 s after start (MAVSDK's rule); a GCS heartbeat every second.
``link_outages`` take the whole link down as a radio outage does: no telemetry or heartbeat
reaches the GCS, no setpoint or GCS heartbeat reaches the autopilot (so its COM_OF_LOSS_T /
NAV_DLL_ACT failsafes run), and a command sent meanwhile is retried like MAVSDK does
(``COMMAND_ATTEMPTS`` x ``COMMAND_TIMEOUT_S``) and then fails with TIMEOUT. While no heartbeat
arrived for LINK_LOST_AFTER_S commands are refused at once, as over MAVSDK.

This is the only gcs.offboard module that imports sim_bridge (the in-process adapter).
"""

from __future__ import annotations

import asyncio
import contextlib
import heapq
import itertools
import logging
import math
from collections import deque
from collections.abc import Callable
from typing import Any

from contract.geodetic import GeodeticOrigin
from contract.modes import FlightMode, LandedState
from contract.setpoints import PositionSetpoint, RateSetpoint, Setpoint, VelocitySetpoint
from contract.telemetry import (
    Battery,
    Health,
    StatusMessage,
    VehicleSnapshot,
    link_lost_refusal,
)
from gcs.offboard.guidance.range_scan import (
    RangeScan,
    scan_from_distance_sensor,
    scan_from_obstacle_distance,
)
from gcs.offboard.snapshot_parts import snapshot_from_parts
from gcs.offboard.vehicle import Clock, VehicleError
from sim_bridge.autopilot import Autopilot
from sim_bridge.core import SimCore
from sim_bridge.sensors.rig import RangeFrame, distance_sensor_fields, obstacle_distance_fields
from sim_bridge.sensors.suite import SensorSuite
from sim_bridge.sih_plant import PlantFactory

log = logging.getLogger(__name__)

PX4_SITL_ORIGIN = GeodeticOrigin(47.397742, 8.545594, 488.0)
MAVSDK_RESEND_HZ = 20.0
MAVSDK_OFFBOARD_STOP_AFTER_S = 3.0
COMMAND_TIMEOUT_S = 0.5  # MAVSDK's per-attempt command timeout
COMMAND_ATTEMPTS = 4  # first send + 3 retries: MAVSDK gives up after about 2 s


def scan_of_frame(frame: RangeFrame, t_s: float, yaw_rad: float, pos_ned_m: Any,
                  speed_m_s: float = 0.0) -> RangeScan | None:
    """A simulator range frame as the GCS gets it over MAVLink: encoded into the
    DISTANCE_SENSOR / OBSTACLE_DISTANCE fields (sim_bridge.sensors.rig) and decoded by
    gcs.offboard.guidance.range_scan, stamped with the pose the GCS knows at receipt."""
    if frame.sensor == "rangefinder":
        f = distance_sensor_fields(frame, int(frame.t_s * 1000.0))
        return scan_from_distance_sensor(f, t_s, yaw_rad, pos_ned_m, speed_m_s)
    f = obstacle_distance_fields(frame, int(frame.t_s * 1e6),
                                 math.degrees(frame.angles_body_rad[0]))
    return scan_from_obstacle_distance(f, t_s, yaw_rad, pos_ned_m, speed_m_s)


class SimClock:
    """Simulated time in lockstep with a stepped world.

    ``step_chunk()`` advances the world by ``chunk_s`` seconds; the clock calls it whenever
    every sleeper is waiting for a later time. A driver task (started by the first sleep)
    wakes sleepers in time order; after waking one it yields to the event loop
    ``yield_passes`` times so the woken task can run up to its next sleep before time moves
    on. Tasks using this clock must not wait on real I/O. ``start_monitor`` checks run
    between chunks, on simulated time.
    """

    def __init__(
        self,
        chunk_s: float,
        step_chunk: Callable[[], None] | None = None,
        t0_s: float = 0.0,
        yield_passes: int = 8,
    ):
        if not chunk_s > 0.0:
            raise ValueError(f"chunk_s must be > 0, got {chunk_s}")
        self.chunk_s = float(chunk_s)
        self.step_chunk = step_chunk
        self._t0 = float(t0_s)
        self._t = self._t0
        self.yield_passes = int(yield_passes)
        self._heap: list[tuple[float, int, asyncio.Future]] = []
        self._seq = itertools.count()
        self._kick: asyncio.Event | None = None
        self._driver: asyncio.Task | None = None
        self._monitors: list[list[Any]] = []
        self._hooks: list[Callable[[float], None]] = []
        self.chunks = 0

    lockstep = True  # telemetry is sampled at tick times; see MissionRunner's phase lock

    def now(self) -> float:
        return self._t

    def add_step_hook(self, hook: Callable[[float], None]) -> None:
        """Call hook(now) after every chunk (the vehicle's telemetry sampling uses it)."""
        self._hooks.append(hook)

    def advance(self, dt_s: float) -> None:
        """Step the world dt_s seconds now, synchronously (tests and set-up only)."""
        self._advance_to(self._t + dt_s)

    def _advance_to(self, t_s: float) -> None:
        if self.step_chunk is None:
            raise RuntimeError("SimClock has no world to step (step_chunk not set)")
        while self._t < t_s - 1e-9:
            self.step_chunk()
            self.chunks += 1
            self._t = self._t0 + self.chunks * self.chunk_s
            for hook in self._hooks:
                hook(self._t)
            for mon in self._monitors:
                if self._t >= mon[1] - 1e-9:
                    mon[1] += mon[0]
                    mon[2](self._t)

    async def sleep(self, dt_s: float) -> None:
        await self.sleep_until(self._t + max(float(dt_s), 0.0))

    async def sleep_until(self, t_s: float) -> None:
        if t_s <= self._t + 1e-12:
            await asyncio.sleep(0)
            return
        loop = asyncio.get_running_loop()
        fut = loop.create_future()
        heapq.heappush(self._heap, (float(t_s), next(self._seq), fut))
        if self._driver is None or self._driver.done():
            self._kick = asyncio.Event()
            self._driver = loop.create_task(self._drive(), name="sim-clock")
        assert self._kick is not None
        self._kick.set()
        await fut

    async def _drive(self) -> None:
        assert self._kick is not None
        kick = self._kick
        while True:
            for _ in range(self.yield_passes):
                await asyncio.sleep(0)
            while self._heap and self._heap[0][2].done():
                heapq.heappop(self._heap)  # cancelled sleepers
            if not self._heap:
                kick.clear()
                await kick.wait()
                continue
            t_wake = self._heap[0][0]
            self._advance_to(t_wake)
            while self._heap and self._heap[0][0] <= self._t + 1e-9:
                _, _, fut = heapq.heappop(self._heap)
                if not fut.done():
                    fut.set_result(None)

    def start_monitor(self, period_s: float, check: Callable[[float], None]) -> Callable[[], None]:
        mon = [float(period_s), self._t + float(period_s), check]
        self._monitors.append(mon)

        def stop() -> None:
            with contextlib.suppress(ValueError):
                self._monitors.remove(mon)

        return stop

    async def close(self) -> None:
        """Stop the driver task (pending sleepers never wake)."""
        driver, self._driver = self._driver, None
        if driver is not None:
            driver.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await driver


class SimVehicle:
    """The Vehicle protocol over an in-process SimCore + Autopilot (see the module docstring).

    vehicle / params / world / seed / physics_hz / plant: passed to SimCore (world: a
    sim_bridge.world.World or None; plant: None for the JSBSim airframe, or a factory such as
    PX4's SIH equations, sim_bridge.sih_plant.sih_plant_factory); origin: geodetic origin of the
    local frame; telemetry_rate_hz: position/attitude sample rate; heartbeat_hz:
    mode/armed/landed rate; chunk_steps: physics steps per autopilot tick. ``core`` and
    ``autopilot`` are public for scenarios and tests (e.g. a "pilot" changing the mode:
    ``autopilot.hold(now)``);
    ``telemetry_outages``: [t0, t1) windows [s] in which no position sample arrives (a link
    outage as the GCS sees it; the vehicle flies on). ``link_outages``: [t0, t1) windows [s]
    in which the link carries nothing either way (see the module docstring).
    """

    def __init__(
        self,
        vehicle: str = "custom_hexa",
        world: Any = None,
        seed: int = 0,
        physics_hz: float = 400.0,
        origin: GeodeticOrigin | None = None,
        params: Any = None,
        telemetry_rate_hz: float = 50.0,
        heartbeat_hz: float = 1.0,
        chunk_steps: int = 4,
        plant: PlantFactory | None = None,
    ):
        self.vehicle_name = vehicle
        self._plant = plant  # None: the vehicle's JSBSim model (SimCore's `plant`)
        self._world = world
        self._seed = seed
        self._physics_hz = float(physics_hz)
        self._origin = origin or PX4_SITL_ORIGIN
        self._params = params
        self.telemetry_rate_hz = float(telemetry_rate_hz)
        self.heartbeat_hz = float(heartbeat_hz)
        self.chunk_steps = int(chunk_steps)
        self.core: SimCore | None = None
        self.autopilot: Autopilot | None = None
        self._clock = SimClock(self.chunk_steps / self._physics_hz, self._step_chunk)
        self._clock.add_step_hook(self._after_chunk)
        self._state: dict[str, Any] = {"position_samples": 0, "connected": False}
        self._status: deque[StatusMessage] = deque(maxlen=20)
        self._next_pos_t = 0.0
        self._next_hb_t = 0.0
        self._next_gcs_hb_t = 0.0
        self._resend: Setpoint | None = None
        self._resend_last_t = -math.inf
        self._offboard_started_t: float | None = None
        self.emergency_holds = 0
        self.setpoints_sent = 0
        self.telemetry_outages: list[tuple[float, float]] = []
        self.link_outages: list[tuple[float, float]] = []
        self.commands_timed_out = 0
        self.sensors: SensorSuite | None = None
        self._scans: deque[RangeScan] = deque(maxlen=64)

    # -- identity / lifecycle ---------------------------------------------------------------
    @property
    def clock(self) -> Clock:
        return self._clock

    @property
    def sim_clock(self) -> SimClock:
        """The lockstep clock itself (advance() for synchronous set-up)."""
        return self._clock

    @property
    def url(self) -> str:
        return f"sim://{self.vehicle_name}?seed={self._seed}"

    async def connect(self, timeout_s: float = 5.0) -> None:
        """Build the simulator (first call only) and take the first telemetry sample."""
        if self.core is None:
            self.core = SimCore(
                vehicle=self.vehicle_name,
                params=self._params,
                world=self._world,
                seed=self._seed,
                physics_hz=self._physics_hz,
                plant=self._plant,
            )
            self.autopilot = Autopilot(self.core, self.core.params, self._origin)
            self.sensors = SensorSuite(self.core.world, self.core.spec.radius_m, self._seed)
            self._state["connected"] = True
            self._sample_position(self._clock.now())
            self._sample_heartbeat(self._clock.now())

    async def close(self) -> None:
        """Stop the clock driver (the simulator state stays inspectable)."""
        self._state["connected"] = False
        await self._clock.close()

    async def __aenter__(self) -> SimVehicle:
        await self.connect()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    # -- stepping ---------------------------------------------------------------------------
    def _step_chunk(self) -> None:
        if self.core is None or self.autopilot is None:
            raise RuntimeError("SimVehicle: connect() before stepping the simulation")
        self.core.step(self.chunk_steps)

    def _after_chunk(self, now: float) -> None:
        ap = self.autopilot
        assert ap is not None
        down = self.link_down(now)
        if now >= self._next_gcs_hb_t - 1e-9:
            if not down:
                ap.gcs_heartbeat(now)
            self._next_gcs_hb_t += 1.0
        # MAVSDK re-sends the latest offboard setpoint at 20 Hz by itself.
        if self._resend is not None and now - self._resend_last_t >= 1.0 / MAVSDK_RESEND_HZ - 1e-9:
            if not down:
                ap.offboard_setpoint(now, self._resend)
            self._resend_last_t = now
        ap.tick(now)
        self._sample_range(now, down)
        for sev, text in ap.drain_status_texts():
            msg = StatusMessage(now, sev.name, text)
            self._status.append(msg)
            log.info("sim vehicle says [%s] %s", msg.severity, msg.text)
        if down:
            return
        if now >= self._next_pos_t - 1e-9 and not self._in_outage(now):
            self._sample_position(now)
        if now >= self._next_hb_t - 1e-9:
            self._sample_heartbeat(now)

    def _sample_range(self, now: float, down: bool) -> None:
        """Range frames of the airframe's sensors, as the GCS receives them (none over a
        down link); the moving-obstacle contact check runs with them."""
        if self.sensors is None or not self.sensors.active or self.core is None:
            return
        frames = self.sensors.update(self.core)
        if down or not frames:
            return
        st = self._state
        pos = st.get("pos_ned_m")
        vel = st.get("vel_ned_m_s") or (0.0, 0.0, 0.0)
        if pos is None:
            return
        speed = math.hypot(vel[0], vel[1])
        for frame in frames:
            scan = scan_of_frame(frame, now, float(st.get("yaw_rad") or 0.0), pos, speed)
            if scan is not None:
                self._scans.append(scan)

    def range_scans(self) -> list[RangeScan]:
        """The range scans received since the last call (a TravelPlanner RangeSource)."""
        out = list(self._scans)
        self._scans.clear()
        return out

    def _in_outage(self, now: float) -> bool:
        return any(t0 <= now < t1 for t0, t1 in self.telemetry_outages)

    def link_down(self, now_s: float | None = None) -> bool:
        """True while a ``link_outages`` window covers now_s (default: now)."""
        t = self._clock.now() if now_s is None else now_s
        return any(t0 <= t < t1 for t0, t1 in self.link_outages)

    def _sample_position(self, now: float) -> None:
        core = self.core
        assert core is not None
        est, truth = core.estimate, core.truth
        st = self._state
        st["pos_ned_m"] = tuple(float(x) for x in est.pos_ned_m)
        st["vel_ned_m_s"] = tuple(float(x) for x in est.vel_ned_m_s)
        st["pos_t_s"] = now
        st["position_samples"] += 1
        q = tuple(float(x) for x in est.q_wxyz)
        w, x, y, z = q
        st["q_wxyz"] = q
        st["yaw_rad"] = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        st["omega_frd_rad_s"] = tuple(float(v) for v in est.omega_frd_rad_s)
        st["attitude_t_s"] = now
        st["truth_pos_ned_m"] = tuple(float(v) for v in truth.pos_ned_m)
        st["truth_t_s"] = now
        st["reset_counter"] = int(core.estimate_reset_counter)
        self._next_pos_t = now + 1.0 / self.telemetry_rate_hz

    def _sample_heartbeat(self, now: float) -> None:
        ap, core = self.autopilot, self.core
        assert ap is not None and core is not None
        st = self._state
        mode = FlightMode.from_custom_mode(ap.custom_mode)
        st["flight_mode"] = mode
        st["mode_t_s"] = now
        st["heartbeat_t_s"] = now
        st["heartbeats"] = st.get("heartbeats", 0) + 1
        st["armed"] = bool(ap.armed)
        st["landed_state"] = LandedState(ap.landed_state)
        sensors = core.sensors_healthy
        st["health"] = Health(
            local_position_ok=bool(core.estimate_valid),
            global_position_ok=bool(sensors.get("gps", True)),
            home_position_ok=True,
            armable=bool(ap.armable),
            sensors_ok=all(sensors.values()),
        )
        remaining = getattr(core.battery, "remaining", None)
        voltage = getattr(core.battery, "voltage_v", None)
        st["battery"] = Battery(voltage_v=voltage, remaining_frac=remaining)
        # MAVSDK stops its re-send once heartbeats say "not offboard" 3 s after start().
        if (
            self._resend is not None
            and mode != FlightMode.OFFBOARD
            and self._offboard_started_t is not None
            and now - self._offboard_started_t > MAVSDK_OFFBOARD_STOP_AFTER_S
        ):
            self._resend = None
        self._next_hb_t = now + 1.0 / self.heartbeat_hz

    # -- snapshot ---------------------------------------------------------------------------
    def snapshot(self) -> VehicleSnapshot:
        """The latest telemetry (never blocks)."""
        return snapshot_from_parts(self._clock.now(), self._state, self._status)

    # -- commands ---------------------------------------------------------------------------
    def _ap(self, action: str) -> Autopilot:
        if self.autopilot is None:
            raise VehicleError(action, f"not connected to {self.url}")
        return self.autopilot

    def _check(self, action: str, outcome: Any) -> None:
        if not outcome.accepted:
            raise VehicleError(action, f"{outcome.result.name} (vehicle says: {outcome.reason})")

    async def _command(self, action: str, call: Callable[[Autopilot, float], Any]) -> None:
        """Refused at once while the link is lost; over a down link retried like MAVSDK."""
        ap = self._ap(action)
        why = link_lost_refusal(self.snapshot(), action)
        if why is not None:
            raise VehicleError(action, why)
        for _ in range(COMMAND_ATTEMPTS):
            if not self.link_down():
                self._check(action, call(ap, self._clock.now()))
                return
            await self._clock.sleep(COMMAND_TIMEOUT_S)
        self.commands_timed_out += 1
        raise VehicleError(action, "TIMEOUT")

    async def arm(self) -> None:
        await self._command("arm", lambda ap, t: ap.arm(t))

    async def disarm(self) -> None:
        await self._command("disarm", lambda ap, t: ap.disarm(t))

    async def takeoff(self, alt_m: float | None = None) -> None:
        await self._command("takeoff", lambda ap, t: ap.takeoff(t, alt_m))

    async def land(self) -> None:
        await self._command("land", lambda ap, t: ap.land(t))

    async def hold(self) -> None:
        await self._command("hold", lambda ap, t: ap.hold(t))

    async def return_to_launch(self) -> None:
        await self._command("rtl", lambda ap, t: ap.rtl(t))

    async def start_offboard(self) -> None:
        def start(ap: Autopilot, t: float) -> Any:
            self._offboard_started_t = t
            return ap.set_mode(t, 6, 0)

        await self._command("start offboard", start)

    async def stop_offboard(self) -> None:
        self._ap("stop offboard")
        self._resend = None
        await self._command("stop offboard", lambda ap, t: ap.hold(t))

    async def stop_streaming(self) -> None:
        """Stop the (emulated MAVSDK) re-send and send nothing."""
        self._resend = None

    async def send_setpoint(self, sp: Setpoint) -> None:
        ap = self._ap("setpoint")
        now = self._clock.now()
        if not isinstance(sp, VelocitySetpoint | PositionSetpoint | RateSetpoint):
            raise TypeError(f"not a setpoint MAVSDK can send: {type(sp).__name__}")
        if not self.link_down(now):
            ap.offboard_setpoint(now, sp)
        self._resend = sp
        self._resend_last_t = now
        self.setpoints_sent += 1

    def emergency_hold(self) -> None:
        """Stop the re-send and command Hold (synchronous; safe inside a clock monitor)."""
        if self.autopilot is None:
            return
        self.emergency_holds += 1
        self._resend = None
        if not self.link_down():
            self.autopilot.hold(self._clock.now())

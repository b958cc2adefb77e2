"""SimCore: one simulated multirotor (JSBSim physics + PX4-like inner loops + world).

The contract the autopilot, the MAVLink endpoint and the in-process GCS adapter use:
arm/disarm, a held setpoint (or an auto task), fixed-rate stepping, truth and estimate,
land detection (sim_bridge.land_detector), battery, sensor health, events. Loop rates
(derived from physics_hz):

- physics and body-rate loop: physics_hz (400 Hz default);
- attitude loop: ATTITUDE_HZ (200 Hz);
- outer loop (position/velocity control, tasks, estimate, wind, collisions, land detector,
  battery): OUTER_HZ (100 Hz). PX4's position controller runs at its estimator's rate,
  50-100 Hz, so this is the same structure.

Setpoints are in the ESTIMATE frame, as on a real vehicle: the outer loop only sees the
estimate (truth + world estimation faults + noise); attitude and rates are truth (attitude
estimation assumed perfect). Ground truth stays available via `truth`.

Setpoint timing (as PX4, whose inner controllers run on the newest setpoint): velocity and
position setpoints take effect at the next outer-loop tick (the position controller's rate);
attitude, body-rate and thrust + moment setpoints (no task active, armed) at the next physics
step after `set_setpoint`: a thrust + moment setpoint is mixed at once and drives the rotor
commands of that step; a rate setpoint feeds that step's rate loop; an attitude setpoint gets
its rate setpoint from the attitude law at once, then at the attitude-loop rate.
"""

from __future__ import annotations

import logging
import math
import random
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from airframe.params import ParamSet, load_vehicle_params
from airframe.spec import VehicleSpec, load_vehicle_spec
from contract.frames import quat_normalize, wrap_pi
from contract.setpoints import (
    AttitudeSetpoint,
    PositionSetpoint,
    RateSetpoint,
    Setpoint,
    ThrustMomentSetpoint,
    VelocitySetpoint,
)
from contract.state import VehicleState
from sim_bridge import hotloop
from sim_bridge.battery import Battery
from sim_bridge.control.cascade import Cascade
from sim_bridge.control.cascade_gains import param_value
from sim_bridge.control.flight_tasks import FlightTask, TaskContext
from sim_bridge.control.mixer import HexaMixer
from sim_bridge.jsbsim_model import JSBSimHexa, step_calls, unit_quat_from_euler
from sim_bridge.land_detector import LandDetector
from sim_bridge.sih_plant import PlantFactory
from sim_bridge.world import World

log = logging.getLogger(__name__)

OUTER_HZ = 100.0
ATTITUDE_HZ = 200.0
BATTERY_DT_S = 0.1  # battery model update interval (10 Hz: it changes slowly)

_MODE_IDLE = 0  # armed, rotors at zero thrust (on the ground)
_MODE_ATT = 1  # attitude setpoint (from position/velocity control or given)
_MODE_RATE = 2  # body-rate setpoint given
_MODE_DIRECT = 3  # thrust + moment straight into the mixer
# setpoint kinds the outer loop flies, and those the inner loops take at once (tuples, not
# X | Y unions: the union would be built again at every outer tick)
_OUTER_SETPOINTS = (VelocitySetpoint, PositionSetpoint)
_INNER_SETPOINTS = (AttitudeSetpoint, RateSetpoint, ThrustMomentSetpoint)


@dataclass(frozen=True, slots=True)
class SimEvent:
    """Something that happened: kind in {'collision', 'estimate_reset', 'landed', 'takeoff',
    'armed', 'disarmed'}; position_ned_m is the TRUE position [m NED]; detail is free text."""

    t_s: float
    kind: str
    position_ned_m: tuple[float, float, float]
    detail: str = ""


@dataclass
class _Collision:
    in_contact: bool = False
    count: int = 0
    obstacles: list[str] = field(default_factory=list)


class SimCore:
    """One simulated vehicle, stepped in lockstep (no wall clock, no I/O after loading)."""

    def __init__(
        self,
        vehicle: str = "custom_hexa",
        params: ParamSet | None = None,
        world: World | None = None,
        seed: int = 0,
        physics_hz: float = 400.0,
        plant: PlantFactory | None = None,
        compiled: bool | None = None,
    ):
        """`plant`: builds the physics from (spec, physics_hz) instead of the vehicle's
        JSBSim model, e.g. PX4's SIH equations (`sim_bridge.sih_plant.sih_plant_factory`).
        `compiled`: the kernels of `sim_bridge.hotloop` for the rate loop, the mix, the
        attitude law and its quaternion, the position loop, the hover-thrust filter, and the
        JSBSim motor model (None: when built, unless STREAMLINE_PURE_PYTHON is set; False: all
        Python; True: required). The flight is the same bits either way."""
        self.vehicle = vehicle
        self.spec: VehicleSpec = load_vehicle_spec(vehicle)
        self.params: ParamSet = params if params is not None else load_vehicle_params(vehicle)
        self.world: World = world if world is not None else World()
        self.seed = int(seed)
        self.physics_hz = float(physics_hz)
        kernels = hotloop.kernels(compiled)
        self._fdm = (plant(self.spec, physics_hz) if plant is not None
                     else JSBSimHexa(self.spec, physics_hz, compiled=kernels is not None))
        self.dt_s = self._fdm.dt_s
        self._outer_div = max(1, round(physics_hz / OUTER_HZ))
        self._att_div = max(1, round(physics_hz / ATTITUDE_HZ))
        self.outer_dt_s = self._outer_div * self.dt_s
        self.att_dt_s = self._att_div * self.dt_s
        self.mixer = HexaMixer.from_spec(self.spec)
        self.cascade = Cascade(self.mixer, self.params, self.spec.hover_thrust_norm)
        # Euler angles -> quaternion for the attitude loop: unit_quat_from_euler or its twin
        self._unit_quat = unit_quat_from_euler
        if kernels is not None:
            self.cascade.use_rate_kernel(kernels.rate_mix6)
            self.cascade.use_attitude_kernel(kernels.attitude_p)
            self.cascade.use_position_kernel(kernels.position_update)
            self.cascade.hte.use_kernel(kernels.hover_thrust_fuse)
            self._unit_quat = kernels.unit_quat
        self._wind = self.world.make_wind(self.seed)
        self._rng = random.Random(f"estimate:{self.seed}")
        self.battery = Battery(
            cells=int(param_value(self.params, "BAT1_N_CELLS")),
            capacity_mah=param_value(self.params, "BAT1_CAPACITY"),
            v_charged_cell_v=param_value(self.params, "BAT1_V_CHARGED"),
            v_empty_cell_v=param_value(self.params, "BAT1_V_EMPTY"),
            prop_diameter_m=self.spec.prop_diameter_m,
            avionics_current_a=self.spec.avionics_current_a,
        )
        self.home_ned_m = np.zeros(3)
        self.events: list[SimEvent] = []
        self._drained = 0
        self.stop_requested = False
        self._zero = [0.0] * len(self.spec.rotors)
        self._k = 0
        self._q_cache_k = -1
        self._q_cache = (1.0, 0.0, 0.0, 0.0)
        self._armed = False
        self._killed = False
        self._setpoint: Setpoint | None = None
        self._task: FlightTask | None = None
        self._hold_pos: tuple[float, float, float] | None = None
        self._yaw_sp = 0.0
        self._yaw_rate_ff = 0.0
        self._mode = _MODE_IDLE
        self._inner_sp: Setpoint | None = None  # the inner setpoint the inner loops fly now
        self._q_sp = (1.0, 0.0, 0.0, 0.0)
        self._rate_sp = (0.0, 0.0, 0.0)
        self._thrust_norm_sp = 0.0
        self._direct_thrusts = list(self._zero)
        self._thrusts_cmd = list(self._zero)
        self._land = LandDetector(*self._land_params())
        self._collision = _Collision()
        self._offset = (0.0, 0.0, 0.0)
        self.estimate_reset_counter = 0
        self._est_valid = True
        self._sensors = self.world.sensors_healthy(0.0)
        self._wind_value = (0.0, 0.0, 0.0)
        self._truth_pos = (0.0, 0.0, 0.0)
        self._truth_vel = (0.0, 0.0, 0.0)
        self._truth_acc = (0.0, 0.0, 0.0)
        self._est_pos = (0.0, 0.0, 0.0)
        self._est_vel = (0.0, 0.0, 0.0)
        self._est_vel_prev = (0.0, 0.0, 0.0)
        self._battery_dt = 0.0
        self._refresh_params()
        self._outer_tick()

    # -- time and state -------------------------------------------------------------------
    @property
    def t_s(self) -> float:
        """Simulation time [s]."""
        return self._k * self.dt_s

    def _attitude_q(self) -> tuple[float, float, float, float]:
        """Attitude quaternion now (computed once per physics step)."""
        if self._q_cache_k != self._k:
            self._q_cache = self._unit_quat(*self._fdm.euler_rad())
            self._q_cache_k = self._k
        return self._q_cache

    @property
    def truth(self) -> VehicleState:
        """True state now (position relative to home, NED)."""
        return VehicleState(
            t_s=self.t_s,
            pos_ned_m=np.array(self._fdm.position_ned_m()),
            vel_ned_m_s=np.array(self._fdm.velocity_ned_m_s()),
            q_wxyz=np.array(self._attitude_q()),
            omega_frd_rad_s=np.array(self._fdm.rates_frd()),
            acc_ned_m_s2=np.array(self._truth_acc),
        )

    @property
    def estimate(self) -> VehicleState:
        """What the vehicle believes (updated at the outer-loop rate)."""
        return VehicleState(  # (positional: t_s, pos, vel, q, omega, acc; per guidance tick)
            self._k * self.dt_s, np.array(self._est_pos), np.array(self._est_vel),
            np.array(self._attitude_q()), np.array(self._fdm.rates_frd()),
            np.array(self._truth_acc))

    def snapshot(self) -> tuple:
        """Fast plain-tuple sample for recorders: (t_s, truth_pos, truth_vel, truth_q,
        estimate_pos, estimate_vel, rotor_thrusts, wind), as of the latest outer-loop tick."""
        return (self.t_s, self._truth_pos, self._truth_vel, self._attitude_q(), self._est_pos,
                self._est_vel, list(self._fdm.rotor_thrust_n), self._wind_value)

    @property
    def estimate_valid(self) -> bool:
        """False inside the world's estimation 'invalid' windows."""
        return self._est_valid

    @property
    def on_ground(self) -> bool:
        """Any contact point touches the ground (truth)."""
        return self._fdm.on_ground()

    @property
    def landed(self) -> bool:
        """PX4-like land detector state."""
        return self._land.landed

    @property
    def wind_ned_m_s(self) -> np.ndarray:
        """Current wind (air velocity, NED) [m/s]."""
        return np.array(self._wind_value)

    @property
    def rotor_thrusts_n(self) -> np.ndarray:
        """Actual rotor thrusts after the motor lag [N], PX4 motor order."""
        return np.array(self._fdm.rotor_thrust_n)

    @property
    def rotor_commands_n(self) -> np.ndarray:
        """Rotor thrust commands of the latest physics step [N], before the motor lag (PX4
        motor order)."""
        return np.array(self._thrusts_cmd)

    @property
    def rotor_speeds_rad_s(self) -> np.ndarray:
        """Actual rotor speeds [rad/s]."""
        return np.array(self._fdm.rotor_speed_rad_s)

    @property
    def axial_thrust_factor(self) -> float:
        """The axial-air-speed thrust factor the next physics step applies (JSBSimHexa)."""
        return self._fdm.axial_thrust_factor

    @property
    def sensors_healthy(self) -> dict[str, bool]:
        """Health per sensor (gyro, accel, mag, baro, gps) for SYS_STATUS."""
        return dict(self._sensors)

    @property
    def collisions(self) -> int:
        """Number of collision episodes so far."""
        return self._collision.count

    @property
    def velocity_setpoint_ned_m_s(self) -> tuple[float, float, float]:
        """The velocity setpoint the outer loop used last (after position P and limits)."""
        return self.cascade.vel_sp

    # -- commands ---------------------------------------------------------------------------
    @property
    def armed(self) -> bool:
        """Motors armed."""
        return self._armed

    def arm(self) -> None:
        """Arm: rotors may produce thrust (the autopilot does the pre-arm checks).

        Arming starts a new flight for the land detector: "has flown" is forgotten and a
        vehicle on the ground counts as landed from now, so COM_DISARM_LAND cannot undo the
        arm at once as if the previous landing were this flight's (PX4's commander restarts
        its landed-disarm timer on arming)."""
        if not self._armed and not self._killed:
            self._armed = True
            self._land.on_arm(self.t_s)
            self.cascade.reset()
            self._yaw_sp = self._fdm.euler_rad()[2]
            self._emit("armed")

    def disarm(self) -> None:
        """Disarm: rotors spin down, no thrust."""
        if self._armed:
            self._armed = False
            self._mode = _MODE_IDLE
            self._inner_sp = None
            self._emit("disarmed")

    @property
    def setpoint(self) -> Setpoint | None:
        """The held setpoint (flown unless a task is set)."""
        return self._setpoint

    def set_setpoint(self, sp: Setpoint | None) -> None:
        """Hold `sp` until replaced (estimate frame). None: hold the current position.

        Attitude, rate and thrust + moment setpoints act from the next physics step (when
        armed and no task is active); velocity and position ones from the next outer-loop
        tick (module docstring).
        """
        self._setpoint = sp
        if sp is None:
            self._hold_pos = None
        elif (self._armed and self._task is None
              and isinstance(sp, _INNER_SETPOINTS)):
            self._apply_inner(sp, attitude_now=True)

    @property
    def task(self) -> FlightTask | None:
        """The active auto behaviour (overrides the setpoint while set)."""
        return self._task

    def set_task(self, task: FlightTask | None) -> None:
        """Start an auto behaviour (Takeoff/Hold/Land/ReturnToLaunch) or clear it."""
        self._task = task
        self._hold_pos = None

    def set_param(self, name: str, value: float | int) -> None:
        """Set a parameter; the inner loops use it from the next update."""
        self.params.set(name, value)
        self.cascade.set_params(self.params)
        self._refresh_params()

    def _land_params(self) -> tuple[float, float, float]:
        p = self.params
        return (param_value(p, "LNDMC_Z_VEL_MAX"), param_value(p, "LNDMC_XY_VEL_MAX"),
                param_value(p, "LNDMC_TRIG_TIME"))

    def _refresh_params(self) -> None:
        land = self._land
        land.z_vel_max_m_s, land.xy_vel_max_m_s, land.trig_time_s = self._land_params()
        self._p_lnd_z_vel = land.z_vel_max_m_s
        self._p_disarm_land = param_value(self.params, "COM_DISARM_LAND")

    def drain_events(self) -> list[SimEvent]:
        """Events since the last drain."""
        new = self.events[self._drained:]
        self._drained = len(self.events)
        return new

    def _emit(self, kind: str, detail: str = "", pos: tuple[float, float, float] | None = None
              ) -> None:
        p = pos if pos is not None else self._truth_pos
        self.events.append(SimEvent(self.t_s, kind, (p[0], p[1], p[2]), detail))

    # -- stepping ---------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance n physics steps."""
        # the plant's per-step calls (JSBSimHexa: without the dispatch and the method frames)
        fdm_step, (get_p, get_q, get_r), (get_phi, get_theta, get_psi) = step_calls(self._fdm)
        casc = self.cascade
        update_rates = casc.update_rates
        unit_quat = self._unit_quat
        land = self._land  # its .landed changes only in _outer_tick
        dt = self.dt_s
        od = self._outer_div
        ad = self._att_div
        k = self._k
        for _ in range(n):
            # the mode and the outer loop's outputs change only in _outer_tick (below)
            mode = self._mode
            if mode == _MODE_ATT:
                if k % ad == 0:
                    if self._q_cache_k != k:  # (_attitude_q, inlined)
                        self._q_cache = unit_quat(get_phi(), get_theta(), get_psi())
                        self._q_cache_k = k
                    self._rate_sp = casc.update_attitude(self._q_cache, self._q_sp,
                                                         self._yaw_rate_ff)
                thrusts = update_rates(dt, (get_p(), get_q(), get_r()), self._rate_sp,
                                       self._thrust_norm_sp, land.landed)
            elif mode == _MODE_RATE:
                thrusts = update_rates(dt, (get_p(), get_q(), get_r()), self._rate_sp,
                                       self._thrust_norm_sp, land.landed)
            elif mode == _MODE_DIRECT:
                thrusts = self._direct_thrusts
            else:
                thrusts = self._zero
            self._thrusts_cmd = thrusts
            fdm_step(thrusts)
            k += 1
            self._k = k
            if k % od == 0:
                # sample the new state and run the outer loop (its output acts from the
                # next physics step), so state read between steps is never stale
                self._outer_tick()

    # -- the outer loop -----------------------------------------------------------------------
    def _outer_tick(self) -> None:
        fdm = self._fdm
        t = self._k * self.dt_s  # (t_s)
        dt = self.outer_dt_s
        pos = fdm.position_ned_m()
        vel = fdm.velocity_ned_m_s()
        pv = self._truth_vel
        self._truth_acc = ((vel[0] - pv[0]) / dt, (vel[1] - pv[1]) / dt, (vel[2] - pv[2]) / dt)
        self._truth_pos = pos
        self._truth_vel = vel
        self._update_estimate(t, pos, vel)
        if self.world.sensor_faults:
            self._sensors = self.world.sensors_healthy(t)

        w = self._wind.update(t, dt) if self._wind.models else (0.0, 0.0, 0.0)  # calm: skip
        if w != self._wind_value:
            self._wind_value = w
            fdm.set_wind_ned(*w)

        if self.world.obstacles:
            self._check_collisions(pos)
        self._update_land_detector(dt)
        # PX4's hover-thrust estimator: every local-position update, on the allocated
        # collective's vertical component with the actual attitude (resets while disarmed)
        ea = self._est_vel
        acc_down = (ea[2] - self._est_vel_prev[2]) / dt
        mode = self._mode
        collective = (self.cascade.allocated_thrust_norm if mode in (_MODE_ATT, _MODE_RATE)
                      else self._thrust_norm_sp if mode == _MODE_DIRECT else 0.0)
        phi, theta, _ = fdm.euler_rad()
        self.cascade.update_hover_estimate(
            dt, acc_down, self._land.landed, collective * math.cos(phi) * math.cos(theta), ea,
            float(self.home_ned_m[2]) - self._est_pos[2], self._armed)
        self._est_vel_prev = self._est_vel
        self._battery_dt += dt
        if self._battery_dt >= BATTERY_DT_S - 1e-9:
            self.battery.update(self._battery_dt, fdm.rotor_thrust_n, self._armed)
            self._battery_dt = 0.0
        if self._armed and self._land.landed:  # (_auto_disarm's own guard, without its frame)
            self._auto_disarm()
        self._run_controller(t, dt)

    def _update_estimate(self, t: float, pos, vel) -> None:
        est = self.world.estimation
        off = est.offset_at(t) if est.offsets else (0.0, 0.0, 0.0)
        if off != self._offset:
            jump = tuple(off[i] - self._offset[i] for i in range(3))
            self._offset = off
            self.estimate_reset_counter += 1
            self._emit("estimate_reset",
                       f"offset now {list(off)} m (jump {[round(j, 3) for j in jump]} m)")
        g = self._rng.gauss
        sp, sv = est.pos_noise_m, est.vel_noise_m_s
        if sp > 0.0:
            self._est_pos = (pos[0] + off[0] + g(0.0, sp), pos[1] + off[1] + g(0.0, sp),
                             pos[2] + off[2] + g(0.0, sp))
        else:
            self._est_pos = (pos[0] + off[0], pos[1] + off[1], pos[2] + off[2])
        if sv > 0.0:
            self._est_vel = (vel[0] + g(0.0, sv), vel[1] + g(0.0, sv), vel[2] + g(0.0, sv))
        else:
            self._est_vel = vel
        self._est_valid = est.valid_at(t) if est.invalid else True

    def _check_collisions(self, pos) -> None:
        radius = self.spec.radius_m
        hits = [o.name for o in self.world.obstacles if o.distance_m(pos) < radius]
        c = self._collision
        if hits and not c.in_contact:
            c.count += 1
            c.obstacles.extend(hits)
            self._emit("collision", ", ".join(hits), pos)
            if self.world.collision_policy == "stop":
                self.stop_requested = True
            else:
                self._killed = True
                self.disarm()
        c.in_contact = bool(hits)

    def _update_land_detector(self, dt: float) -> None:
        casc = self.cascade
        event = self._land.update(self.t_s, dt, self._armed, self._killed, self._fdm.on_ground(),
                                  self._truth_vel, self._est_vel, self._thrust_norm_sp,
                                  casc.hover_thrust, casc.gains.thr_min, self._mode == _MODE_IDLE)
        if event is not None:
            self._emit(event)

    def _auto_disarm(self) -> None:
        if not self._armed or not self._land.landed:
            return
        task = self._task
        if task is not None and task.done and getattr(task, "disarm_when_done", False):
            self.disarm()
            return
        if self._land.disarm_due(self.t_s, self._p_disarm_land):
            self.disarm()

    def _run_controller(self, t: float, dt: float) -> None:
        if not self._armed:
            self._mode = _MODE_IDLE
            self._inner_sp = None
            self._thrust_norm_sp = 0.0
            return
        sp: Setpoint | None
        if self._task is not None:
            sp = self._task.update(TaskContext(
                t, self._est_pos, self._est_vel, self._fdm.euler_rad()[2], self._land.landed,
                self.params,
                (float(self.home_ned_m[0]), float(self.home_ned_m[1]),
                 float(self.home_ned_m[2])),
            ))
        else:
            sp = self._setpoint
        if sp is None:
            if self._hold_pos is None:
                self._hold_pos = self._est_pos
            sp = PositionSetpoint(self._hold_pos, None, None, self._yaw_sp)

        if isinstance(sp, _OUTER_SETPOINTS):
            self._inner_sp = None
            self._update_yaw(sp, dt)
            if isinstance(sp, VelocitySetpoint):
                pos_sp, vel_ff, acc_ff = None, sp.vel_ned_m_s, None
            else:
                pos_sp, vel_ff, acc_ff = sp.pos_ned_m, sp.vel_ned_m_s, sp.acc_ned_m_s2
            q_sp, thrust = self.cascade.update_position(
                dt, self._est_pos, self._est_vel, pos_sp, vel_ff, acc_ff, self._yaw_sp,
                self._land.landed,
            )
            if self._land.landed and not -self.cascade.pc.vel_sp[2] > self._p_lnd_z_vel:  # no climb
                self._mode = _MODE_IDLE
                self._thrust_norm_sp = 0.0
                self.cascade.rate_int = [0.0, 0.0, 0.0]
                return
            self._q_sp = q_sp
            self._thrust_norm_sp = thrust
            self._mode = _MODE_ATT
        elif sp is not self._inner_sp:  # (set_setpoint may have applied it already)
            self._apply_inner(sp)

    def _apply_inner(self, sp: Setpoint, attitude_now: bool = False) -> None:
        """Take an attitude, rate or thrust + moment setpoint into the inner loops (effective
        from the next physics step). attitude_now: also run the attitude law at once (off
        the attitude-loop schedule; it is stateless)."""
        if isinstance(sp, ThrustMomentSetpoint):
            m = sp.moment_frd_nm
            res = self.mixer.mix_physical(float(sp.thrust_n), float(m[0]), float(m[1]),
                                          float(m[2]))
            self._direct_thrusts = res.thrusts_n
            self._thrust_norm_sp = res.thrust_norm
            self._mode = _MODE_DIRECT
        elif isinstance(sp, RateSetpoint):
            r = sp.rates_frd_rad_s
            self._rate_sp = (float(r[0]), float(r[1]), float(r[2]))
            self._thrust_norm_sp = min(max(float(sp.thrust_norm), 0.0), 1.0)
            self._mode = _MODE_RATE
        elif isinstance(sp, AttitudeSetpoint):
            self._q_sp = quat_normalize(tuple(float(v) for v in sp.q_wxyz))  # type: ignore[arg-type]
            self._thrust_norm_sp = min(max(float(sp.thrust_norm), 0.0), 1.0)
            self._yaw_rate_ff = 0.0
            self._mode = _MODE_ATT
            if attitude_now:
                self._rate_sp = self.cascade.update_attitude(self._attitude_q(), self._q_sp, 0.0)
        else:
            raise TypeError(f"unsupported setpoint type {type(sp).__name__}")
        self._inner_sp = sp

    def _update_yaw(self, sp: VelocitySetpoint | PositionSetpoint, dt: float) -> None:
        """Yaw setpoint: the given heading, or integrate the given rate, or keep the last."""
        if sp.yaw_rad is not None:
            self._yaw_sp = wrap_pi(float(sp.yaw_rad))
            self._yaw_rate_ff = 0.0
        elif sp.yaw_rate_rad_s is not None:
            self._yaw_rate_ff = float(sp.yaw_rate_rad_s)
            self._yaw_sp = wrap_pi(self._yaw_sp + self._yaw_rate_ff * dt)
        else:
            self._yaw_rate_ff = 0.0

    def status(self) -> dict[str, Any]:
        """A small summary for logs and CLIs."""
        return {
            "t_s": self.t_s, "armed": self._armed, "landed": self._land.landed,
            "truth_pos_ned_m": list(self._truth_pos), "estimate_pos_ned_m": list(self._est_pos),
            "collisions": self._collision.count, "battery_remaining": self.battery.remaining,
        }

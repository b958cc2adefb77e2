"""The hexarotor's rigid-body physics in JSBSim, with the motors modelled in Python.

The aircraft XML in sim_bridge/models/<vehicle>/<vehicle>.xml is rendered from the vehicle's
spec (airframe/data/<vehicle>.json) by `sim_bridge.jsbsim_aircraft.render_aircraft_xml`;
`JSBSimHexa` refuses to load a committed XML that differs from the rendering (run
`python -m sim_bridge.jsbsim_model` to rewrite it), so the two can never silently diverge.

What JSBSim does: 6-DoF rigid body on a rotating WGS84 Earth, gravity, the six rotor thrusts as
`<external_reactions>` forces at the PX4 Hexarotor X positions (motor order as PX4), the summed
yaw reaction as an external `<moment>`, drag on the air-relative body velocity in
`<aerodynamics>` (so JSBSim's wind properties push the vehicle physically), and STRUCTURE ground
contacts (four landing-gear feet, plus three motor hubs for crashes). Drag, as Gazebo's motor
model applies it plus a body term: in the rotor plane (body x, y) each rotor adds
-rotor_drag_coeff * |omega_i| * v_air, so the summed term is -rotor_drag_coeff * sum|omega| *
v_air with sum|omega| set each step from the motor model (it vanishes as the rotors slow); on
each body axis the bluff body adds -0.5 rho CdA_i |v_i| v_i.

What Python does here: first-order rotor-speed lag with separate spin-up / spin-down time
constants, rotor speed and thrust limits, Gazebo's thrust reduction with the axial air speed
(thrust = c_f omega^2 (1 - |w_air| / 25 m/s), w_air the air-relative body-z velocity), unit
conversion, and fast property access through cached property nodes. Frames: body FRD, local
NED about the start point (the CG at rest).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import jsbsim

from airframe.spec import VehicleSpec
from sim_bridge import hotloop
from sim_bridge.jsbsim_aircraft import (
    FT_TO_M,
    GEAR_NATURAL_FREQ_RAD_S,
    M_TO_FT,
    MODELS_DIR,
    N_TO_LBF,
    NM_TO_LBFFT,
    ROTOR_SPEED_SUM_PROP,
    check_model_file,
    crash_hub_indices,
    gear_feet_frd_m,
    model_path,
    write_model_files,
)

log = logging.getLogger(__name__)

# Gazebo's motor model scales each rotor's thrust by 1 - |v_axial| / 25 m/s (air-relative
# velocity along the rotor axis; "at 25 m/s the rotor will not produce any force anymore")
AXIAL_ZERO_THRUST_M_S = 25.0
_AXIAL_PER_FPS = FT_TO_M / AXIAL_ZERO_THRUST_M_S

# Start location of the local NED frame (PX4 SITL's default home, Zurich) [deg, m AMSL terrain].
DEFAULT_ORIGIN_LAT_DEG = 47.397742
DEFAULT_ORIGIN_LON_DEG = 8.545594

# WGS84 for the local flat-earth conversion latitude/longitude -> north/east metres.
_WGS84_A_M = 6378137.0
_WGS84_E2 = 6.69437999014e-3


def unit_quat_from_euler(roll: float, pitch: float, yaw: float
                         ) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z), body FRD -> NED, of ZYX Euler angles [rad]:
    contract.frames' quat_normalize(quat_from_euler(...)) in one call with the same
    arithmetic (the same bits), for the attitude loop's conversion of `euler_rad()`."""
    cos, sin = math.cos, math.sin
    cr, sr = cos(0.5 * roll), sin(0.5 * roll)
    cp, sp = cos(0.5 * pitch), sin(0.5 * pitch)
    cy, sy = cos(0.5 * yaw), sin(0.5 * yaw)
    w = cr * cp * cy + sr * sp * sy
    x = sr * cp * cy - cr * sp * sy
    y = cr * sp * cy + sr * cp * sy
    z = cr * cp * sy - sr * sp * cy
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n < 1e-12:
        return (1.0, 0.0, 0.0, 0.0)
    return (w / n, x / n, y / n, z / n)


def step_calls(plant) -> tuple:  # noqa: ANN001 - JSBSimHexa or any plant with its interface
    """(step, (get_p, get_q, get_r), (get_phi, get_theta, get_psi)) for SimCore's per-step loop:
    `step` for one command per rotor, and getters of the body rates [rad/s] and the Euler
    angles [rad]. JSBSimHexa's are its bound fast paths (`step_all`, the property getters);
    another plant (e.g. sim_bridge.sih_plant) gets its `step` and getters reading
    `rates_frd()` / `euler_rad()` (the same values)."""
    if isinstance(plant, JSBSimHexa):
        return plant.step_all, plant.rate_getters, plant.euler_getters
    rates, euler = plant.rates_frd, plant.euler_rad
    return (plant.step,
            (lambda: rates()[0], lambda: rates()[1], lambda: rates()[2]),
            (lambda: euler()[0], lambda: euler()[1], lambda: euler()[2]))



class _QuietLogger(jsbsim.FGLogger):
    """Routes JSBSim's console messages to Python logging (debug level)."""

    def __init__(self) -> None:
        super().__init__()
        self._buf: list[str] = []

    def set_level(self, level) -> None:  # noqa: ANN001 - JSBSim's enum
        self._buf = []

    def file_location(self, filename: str, line: int) -> None:
        self._buf.append(f"{filename}:{line}: ")

    def message(self, message: str) -> None:
        self._buf.append(message)

    def format(self, format) -> None:  # noqa: ANN001, A002 - JSBSim's signature
        return None

    def flush(self) -> None:
        text = "".join(self._buf).strip()
        self._buf = []
        if text:
            log.debug("jsbsim: %s", text)


_LOGGER_INSTALLED = False


def _install_logger() -> None:
    global _LOGGER_INSTALLED
    if not _LOGGER_INSTALLED:
        jsbsim.set_logger(_QuietLogger())
        _LOGGER_INSTALLED = True


class JSBSimHexa:
    """One JSBSim hexarotor resting on flat ground at the origin, stepped at a fixed rate.

    Motor commands are per-rotor thrusts [N] (in PX4 motor order); each rotor's speed follows
    its command through a first-order lag (spin-up tau_up_s, spin-down tau_down_s) and is
    clipped to [0, max_rotor_speed_rad_s]; thrust = c_f * omega^2 and the yaw reaction is
    km_m * thrust * spin (CCW rotors push the body clockwise seen from above: +yaw in FRD).
    """

    def __init__(
        self,
        spec: VehicleSpec,
        physics_hz: float = 400.0,
        origin_lat_deg: float = DEFAULT_ORIGIN_LAT_DEG,
        origin_lon_deg: float = DEFAULT_ORIGIN_LON_DEG,
        models_dir: Path = MODELS_DIR,
        compiled: bool | None = None,
    ):
        """compiled: the per-step motor model from `sim_bridge.hotloop` (None: when built and
        not turned off by STREAMLINE_PURE_PYTHON; False: the Python `_step6`; True: required)."""
        if not (physics_hz > 0 and math.isfinite(physics_hz)):
            raise ValueError(f"physics_hz must be a positive number, got {physics_hz}")
        self.spec = spec
        self.dt_s = 1.0 / physics_hz
        check_model_file(spec, models_dir)
        _install_logger()
        fdm = jsbsim.FGFDMExec(str(models_dir.parent), None)
        fdm.set_debug_level(0)
        fdm.set_aircraft_path(str(models_dir))
        fdm.set_engine_path(str(models_dir))
        fdm.set_systems_path(str(models_dir))
        if not fdm.load_model(spec.name):
            raise RuntimeError(f"JSBSim could not load {model_path(spec.name, models_dir)}")
        fdm.set_dt(self.dt_s)
        self.fdm = fdm
        pm = fdm.get_property_manager()
        self._pm = pm
        node = pm.get_node
        self._lat0_rad = math.radians(origin_lat_deg)
        self._lon0_rad = math.radians(origin_lon_deg)
        # rest on the gear: CG height = gear height minus the static spring compression
        compression_m = 9.80665 / GEAR_NATURAL_FREQ_RAD_S**2
        self._h0_m = spec.gear_height_m - compression_m
        fdm["ic/lat-geod-deg"] = origin_lat_deg
        fdm["ic/long-gc-deg"] = origin_lon_deg
        fdm["ic/terrain-elevation-ft"] = 0.0
        fdm["ic/h-agl-ft"] = self._h0_m * M_TO_FT
        for name in ("ic/u-fps", "ic/v-fps", "ic/w-fps", "ic/p-rad_sec", "ic/q-rad_sec",
                     "ic/r-rad_sec", "ic/phi-rad", "ic/theta-rad", "ic/psi-true-rad"):
            fdm[name] = 0.0
        if not fdm.run_ic():
            raise RuntimeError(f"JSBSim run_ic failed for {spec.name}")
        lat_geod = fdm["position/lat-geod-rad"]
        s = math.sin(lat_geod)
        w = math.sqrt(1.0 - _WGS84_E2 * s * s)
        self._r_north_m = _WGS84_A_M * (1.0 - _WGS84_E2) / (w * w * w)
        self._r_east_m = _WGS84_A_M / w * math.cos(lat_geod)
        self._lat0_rad = lat_geod
        self._lon0_rad = fdm["position/long-gc-rad"]
        self._alt0_m = fdm["position/h-sl-meters"]

        self._force_nodes = [
            node(f"external_reactions/rotor{i}/magnitude") for i in range(1, len(spec.rotors) + 1)
        ]
        self._moment_node = node("external_reactions/yaw_reaction/magnitude-lbsft")
        self._speed_sum_node = node(ROTOR_SPEED_SUM_PROP)
        self._w_aero_node = node("velocities/w-aero-fps")
        self._n_lat = node("position/lat-geod-rad")
        self._n_lon = node("position/long-gc-rad")
        self._n_alt = node("position/h-sl-meters")
        self._n_vn = node("velocities/v-north-fps")
        self._n_ve = node("velocities/v-east-fps")
        self._n_vd = node("velocities/v-down-fps")
        self._n_p = node("velocities/p-rad_sec")
        self._n_q = node("velocities/q-rad_sec")
        self._n_r = node("velocities/r-rad_sec")
        self._n_phi = node("attitude/phi-rad")
        self._n_theta = node("attitude/theta-rad")
        self._n_psi = node("attitude/psi-rad")
        self._n_wind = (
            node("atmosphere/wind-north-fps"),
            node("atmosphere/wind-east-fps"),
            node("atmosphere/wind-down-fps"),
        )
        n_contacts = len(gear_feet_frd_m(spec)) + len(crash_hub_indices(spec))
        self._wow_nodes = [node(f"contact/unit[{i}]/WOW") for i in range(n_contacts)]
        if (any(n is None for n in self._wow_nodes) or any(n is None for n in self._force_nodes)
                or self._speed_sum_node is None):
            raise RuntimeError(f"JSBSim model {spec.name} lacks expected properties")

        ct = spec.thrust_coeff_n_s2
        self._ct = ct
        self._w_max = spec.max_rotor_speed_rad_s
        self._a_up = 1.0 - math.exp(-self.dt_s / spec.tau_up_s)
        self._a_down = 1.0 - math.exp(-self.dt_s / spec.tau_down_s)
        self._yaw_gain = [spec.km_m * r.spin for r in spec.rotors]
        self._six = len(spec.rotors) == 6  # `step` takes the unrolled `_step6`
        self.rotor_speed_rad_s = [0.0] * len(spec.rotors)
        self.rotor_thrust_n = [0.0] * len(spec.rotors)
        self.t_s = 0.0
        # bound once: the per-step path calls these 9 times a step
        self._force_setters = [n.set_double_value for n in self._force_nodes]
        self._set_moment = self._moment_node.set_double_value
        self._set_speed_sum = self._speed_sum_node.set_double_value
        self._get_w_aero = self._w_aero_node.get_double_value
        self._run = fdm.run
        self._get_p = self._n_p.get_double_value
        self._get_q = self._n_q.get_double_value
        self._get_r = self._n_r.get_double_value
        self._get_phi = self._n_phi.get_double_value
        self._get_theta = self._n_theta.get_double_value
        self._get_psi = self._n_psi.get_double_value
        self._wow_getters = [n.get_double_value for n in self._wow_nodes]
        self._get_lat = self._n_lat.get_double_value
        self._get_lon = self._n_lon.get_double_value
        self._get_alt = self._n_alt.get_double_value
        self._get_vn = self._n_vn.get_double_value
        self._get_ve = self._n_ve.get_double_value
        self._get_vd = self._n_vd.get_double_value
        # `rates_frd`'s getters, for SimCore's per-step loop (p, q, r [rad/s])
        self.rate_getters = (self._get_p, self._get_q, self._get_r)
        self.euler_getters = (self._get_phi, self._get_theta, self._get_psi)  # `euler_rad`'s
        # `step` for exactly one command per rotor, without the dispatch (SimCore's loop):
        # six rotors take `_step6` or its compiled twin, the same bits
        self.step_all = self._step6 if self._six else self.step_reference
        kernels = hotloop.kernels(compiled)
        if self._six and kernels is not None:
            self._motor6 = kernels.motor6
            self._motor6_consts = (ct, self._w_max, self._a_up, self._a_down, _AXIAL_PER_FPS,
                                   N_TO_LBF, NM_TO_LBFFT, *self._yaw_gain)
            self._motor6_setters = (*self._force_setters, self._set_moment, self._set_speed_sum)
            self.step_all = self._step6_compiled
        self.compiled = self._six and kernels is not None  # `step` runs the compiled twin

    # -- stepping
    @property
    def axial_thrust_factor(self) -> float:
        """Gazebo's thrust factor 1 - |w_air| / 25 m/s (w_air: the body-z air speed now, 0 at
        worst) that the next step applies to every rotor's c_f w^2."""
        axial = 1.0 - abs(self._w_aero_node.get_double_value()) * _AXIAL_PER_FPS
        return 0.0 if axial < 0.0 else axial

    def step(self, thrust_cmd_n: list[float]) -> None:
        """Advance one physics step with per-rotor thrust commands [N] (clipped to limits).

        The per-step hot path: six commands on a six-rotor model go through `_step6` (the
        motor model unrolled) or its compiled twin (`compiled`), anything else through
        `step_reference`; all give the same bits (tests/test_sim_perf_equivalence.py,
        tests/test_sim_hotloop_compiled.py)."""
        if self._six and len(thrust_cmd_n) == 6:
            self.step_all(thrust_cmd_n)
        else:
            self.step_reference(thrust_cmd_n)

    def _step6(self, thrust_cmd_n: list[float]) -> None:
        """`step_reference` for six rotors, unrolled: per rotor the same operations in the
        same order (speed command, clip, lag, thrust; speed sum and yaw moment summed from
        0.0 in rotor order), so the rotor states, the forces JSBSim gets and hence the
        flight are bit-identical (tests/test_sim_perf_equivalence.py)."""
        c0, c1, c2, c3, c4, c5 = thrust_cmd_n
        speeds = self.rotor_speed_rad_s
        ct = self._ct
        w_max = self._w_max
        a_up = self._a_up
        a_down = self._a_down
        sqrt = math.sqrt
        axial = 1.0 - abs(self._get_w_aero()) * _AXIAL_PER_FPS
        ct_eff = ct * (0.0 if axial < 0.0 else axial)
        w0, w1, w2, w3, w4, w5 = speeds
        x = sqrt(c0 / ct) if c0 > 0.0 else 0.0
        x = w_max if x > w_max else x
        w0 += (x - w0) * (a_up if x > w0 else a_down)
        x = sqrt(c1 / ct) if c1 > 0.0 else 0.0
        x = w_max if x > w_max else x
        w1 += (x - w1) * (a_up if x > w1 else a_down)
        x = sqrt(c2 / ct) if c2 > 0.0 else 0.0
        x = w_max if x > w_max else x
        w2 += (x - w2) * (a_up if x > w2 else a_down)
        x = sqrt(c3 / ct) if c3 > 0.0 else 0.0
        x = w_max if x > w_max else x
        w3 += (x - w3) * (a_up if x > w3 else a_down)
        x = sqrt(c4 / ct) if c4 > 0.0 else 0.0
        x = w_max if x > w_max else x
        w4 += (x - w4) * (a_up if x > w4 else a_down)
        x = sqrt(c5 / ct) if c5 > 0.0 else 0.0
        x = w_max if x > w_max else x
        w5 += (x - w5) * (a_up if x > w5 else a_down)
        speeds[:] = (w0, w1, w2, w3, w4, w5)
        t0 = ct_eff * w0 * w0
        t1 = ct_eff * w1 * w1
        t2 = ct_eff * w2 * w2
        t3 = ct_eff * w3 * w3
        t4 = ct_eff * w4 * w4
        t5 = ct_eff * w5 * w5
        self.rotor_thrust_n[:] = (t0, t1, t2, t3, t4, t5)
        g0, g1, g2, g3, g4, g5 = self._yaw_gain
        f0, f1, f2, f3, f4, f5 = self._force_setters
        f0(t0 * N_TO_LBF)
        f1(t1 * N_TO_LBF)
        f2(t2 * N_TO_LBF)
        f3(t3 * N_TO_LBF)
        f4(t4 * N_TO_LBF)
        f5(t5 * N_TO_LBF)
        self._set_moment((0.0 + g0 * t0 + g1 * t1 + g2 * t2 + g3 * t3 + g4 * t4 + g5 * t5)
                         * NM_TO_LBFFT)
        self._set_speed_sum(0.0 + w0 + w1 + w2 + w3 + w4 + w5)
        self._run()
        self.t_s += self.dt_s

    def _step6_compiled(self, thrust_cmd_n: list[float]) -> None:
        """`_step6` with its arithmetic and property calls in C (`sim_bridge/_hotloop.c`,
        `motor6`): the same operations in the same order, the same bits."""
        self._motor6(thrust_cmd_n, self.rotor_speed_rad_s, self.rotor_thrust_n,
                     self._motor6_consts, self._get_w_aero, self._motor6_setters, self._run)
        self.t_s += self.dt_s

    def step_reference(self, thrust_cmd_n: list[float]) -> None:
        """`step` written as a loop over the rotors (any rotor count; a shorter command list
        leaves the remaining rotors untouched): the reference `_step6` is tested against.

        Property setters are bound once in __init__, the axial factor is inlined (the same
        arithmetic as `axial_thrust_factor`)."""
        speeds = self.rotor_speed_rad_s
        thrusts = self.rotor_thrust_n
        ct = self._ct
        w_max = self._w_max
        a_up = self._a_up
        a_down = self._a_down
        sqrt = math.sqrt
        yaw = 0.0
        speed_sum = 0.0
        axial = 1.0 - abs(self._get_w_aero()) * _AXIAL_PER_FPS
        ct_eff = ct * (0.0 if axial < 0.0 else axial)
        for i, (c, set_force, yaw_gain) in enumerate(
                zip(thrust_cmd_n, self._force_setters, self._yaw_gain, strict=False)):
            w_cmd = sqrt(c / ct) if c > 0.0 else 0.0
            if w_cmd > w_max:
                w_cmd = w_max
            w = speeds[i]
            w += (w_cmd - w) * (a_up if w_cmd > w else a_down)
            speeds[i] = w
            speed_sum += w
            thrusts[i] = t = ct_eff * w * w
            yaw += yaw_gain * t
            set_force(t * N_TO_LBF)
        self._set_moment(yaw * NM_TO_LBFFT)
        self._set_speed_sum(speed_sum)
        self._run()
        self.t_s += self.dt_s

    def set_wind_ned(self, n_m_s: float, e_m_s: float, d_m_s: float) -> None:
        """Air velocity in local NED [m/s] (the velocity of the air mass, not its origin)."""
        wn, we, wd = self._n_wind
        wn.set_double_value(n_m_s * M_TO_FT)
        we.set_double_value(e_m_s * M_TO_FT)
        wd.set_double_value(d_m_s * M_TO_FT)

    # -- state
    def rates_frd(self) -> tuple[float, float, float]:
        """Body rates p, q, r [rad/s]."""
        return (self._get_p(), self._get_q(), self._get_r())

    def euler_rad(self) -> tuple[float, float, float]:
        """Roll, pitch, yaw [rad] (ZYX, body FRD relative to local NED)."""
        return (self._get_phi(), self._get_theta(), self._get_psi())

    def position_ned_m(self) -> tuple[float, float, float]:
        """CG position in local NED about the start point [m]."""
        return (
            (self._get_lat() - self._lat0_rad) * self._r_north_m,
            (self._get_lon() - self._lon0_rad) * self._r_east_m,
            self._alt0_m - self._get_alt(),
        )

    def velocity_ned_m_s(self) -> tuple[float, float, float]:
        """CG velocity relative to the ground in local NED [m/s]."""
        return (self._get_vn() * FT_TO_M, self._get_ve() * FT_TO_M, self._get_vd() * FT_TO_M)

    def contacts_wow(self) -> list[bool]:
        """Weight-on-wheels of every contact point (4 gear feet, then the crash hubs)."""
        return [n.get_double_value() > 0.5 for n in self._wow_nodes]

    def on_ground(self) -> bool:
        """True if any contact point touches the ground."""
        for get in self._wow_getters:  # noqa: SIM110 - a loop, not any(): no generator
            if get() > 0.5:
                return True
        return False


def main() -> int:
    """Write sim_bridge/models/<vehicle>/<vehicle>.xml for every vehicle spec."""
    for path in write_model_files():
        log.info("wrote %s", path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

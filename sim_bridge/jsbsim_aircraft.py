"""The JSBSim aircraft XML of a vehicle, rendered from its spec, and the check that the
committed file is that rendering.

sim_bridge/models/<vehicle>/<vehicle>.xml is `render_aircraft_xml(spec)` of
airframe/data/<vehicle>.json; `check_model_file` raises ModelMismatchError when the committed
file is missing or differs (`python -m sim_bridge.jsbsim_model` rewrites them all). The XML
describes what JSBSim computes (sim_bridge/jsbsim_model.py's docstring): mass and inertia
(KG, KG*M2), the rotors as body-frame external forces and the yaw reaction as a moment (set in
lbf, lbf ft each step), drag on the air-relative body velocity, and STRUCTURE ground contacts
(four gear feet, three motor hubs) as spring-dampers. Frames: body FRD positions [m].
"""

from __future__ import annotations

import math
from pathlib import Path

from airframe.spec import VehicleSpec, load_vehicle_spec

MODELS_DIR = Path(__file__).with_name("models")


N_TO_LBF = 1.0 / 4.4482216152605
NM_TO_LBFFT = N_TO_LBF / 0.3048
FT_TO_M = 0.3048
M_TO_FT = 1.0 / 0.3048
ROTOR_SPEED_SUM_PROP = "aero/rotor-speed-sum-rad_s"  # sum over rotors of |omega| [rad/s]

# Ground contact: natural frequency and damping ratio of the vehicle on its gear (sets the
# JSBSim spring/damper so the static compression is g / omega^2, about 3 mm).
GEAR_NATURAL_FREQ_RAD_S = 60.0
GEAR_DAMPING_RATIO = 0.8
GEAR_STATIC_FRICTION = 0.9
GEAR_DYNAMIC_FRICTION = 0.7


class ModelMismatchError(RuntimeError):
    """The committed JSBSim XML differs from what the vehicle spec renders."""


def _fmt(x: float) -> str:
    return f"{x:.9g}"


def gear_feet_frd_m(spec: VehicleSpec) -> list[tuple[float, float, float]]:
    """Landing-gear contact points in body FRD [m]: four feet at 45 deg around the CG."""
    r = spec.gear_radius_m / math.sqrt(2.0)
    h = spec.gear_height_m
    return [(r, r, h), (r, -r, h), (-r, r, h), (-r, -r, h)]


def crash_hub_indices(spec: VehicleSpec) -> tuple[int, ...]:
    """Rotors (0-based) whose hubs are ground contacts: three about 120 deg apart, enough to
    keep a strongly tilted or fallen vehicle above ground (each contact costs JSBSim time)."""
    angles = [math.atan2(r.y_m, r.x_m) for r in spec.rotors]
    picks = []
    for target in (math.pi / 2, math.pi / 2 + 2 * math.pi / 3, math.pi / 2 - 2 * math.pi / 3):
        best = min(range(len(angles)), key=lambda i: abs(math.remainder(angles[i] - target,
                                                                       2 * math.pi)))
        picks.append(best)
    return tuple(sorted(set(picks)))


def render_aircraft_xml(spec: VehicleSpec) -> str:
    """JSBSim aircraft XML for `spec` (units: KG, KG*M2, M, N/M; drag functions in lbf)."""
    ixx, iyy, izz = (float(spec.inertia_kg_m2[i][i]) for i in range(3))
    ixy, ixz, iyz = (float(spec.inertia_kg_m2[0][1]), float(spec.inertia_kg_m2[0][2]),
                     float(spec.inertia_kg_m2[1][2]))
    k_total = spec.mass_kg * GEAR_NATURAL_FREQ_RAD_S**2
    c_total = 2.0 * GEAR_DAMPING_RATIO * spec.mass_kg * GEAR_NATURAL_FREQ_RAD_S
    feet = gear_feet_frd_m(spec)
    k_foot = k_total / len(feet)
    c_foot = c_total / len(feet)
    # rotor drag: -rotor_drag_coeff * sum|omega| * v_in_plane (sum set each step); lbf per
    # (ft/s) per (rad/s)
    lam = spec.rotor_drag_coeff * FT_TO_M * N_TO_LBF
    quads = [q * FT_TO_M * FT_TO_M * N_TO_LBF for q in spec.body_drag_quad_n_per_m2_s2]

    def loc(x_frd: float, y_frd: float, z_frd: float, indent: str) -> str:
        # structural frame: x aft, y right, z up; CG at the structural origin
        return (
            f'{indent}<location unit="M">\n'
            f"{indent}  <x> {_fmt(-x_frd)} </x>\n"
            f"{indent}  <y> {_fmt(y_frd)} </y>\n"
            f"{indent}  <z> {_fmt(-z_frd)} </z>\n"
            f"{indent}</location>\n"
        )

    def contact(name: str, p: tuple[float, float, float]) -> str:
        return (
            f'    <contact type="STRUCTURE" name="{name}">\n'
            + loc(*p, "      ")
            + f"      <static_friction> {_fmt(GEAR_STATIC_FRICTION)} </static_friction>\n"
            f"      <dynamic_friction> {_fmt(GEAR_DYNAMIC_FRICTION)} </dynamic_friction>\n"
            f'      <spring_coeff unit="N/M"> {_fmt(k_foot)} </spring_coeff>\n'
            f'      <damping_coeff unit="N/M/SEC"> {_fmt(c_foot)} </damping_coeff>\n'
            "    </contact>\n"
        )

    def drag_axis(axis: str, vel_prop: str, quad: float, in_rotor_plane: bool) -> str:
        terms = ""
        if in_rotor_plane:
            terms += (
                f'      <function name="aero/force/{axis.lower()}-rotor-drag-lbs">\n'
                "        <product>\n"
                f"          <value> {_fmt(-lam)} </value>\n"
                f"          <property> {ROTOR_SPEED_SUM_PROP} </property>\n"
                f"          <property> {vel_prop} </property>\n"
                "        </product>\n"
                "      </function>\n"
            )
        terms += (
            f'      <function name="aero/force/{axis.lower()}-body-drag-lbs">\n'
            "        <product>\n"
            f"          <value> {_fmt(-quad)} </value>\n"
            f"          <property> {vel_prop} </property>\n"
            f"          <abs><property> {vel_prop} </property></abs>\n"
            "        </product>\n"
            "      </function>\n"
        )
        return f'    <axis name="{axis}" frame="BODY">\n{terms}    </axis>\n'

    rotors = ""
    for i, r in enumerate(spec.rotors, start=1):
        rotors += (
            f'    <force name="rotor{i}" frame="BODY">\n'
            + loc(r.x_m, r.y_m, r.z_m, "      ")
            + "      <direction> <x> 0 </x> <y> 0 </y> <z> -1 </z> </direction>\n"
            "    </force>\n"
        )
    zero_loc = loc(0.0, 0.0, 0.0, "      ")
    contacts = "".join(contact(f"foot{i}", p) for i, p in enumerate(feet, start=1))
    contacts += "".join(
        contact(f"hub{i}", (r.x_m, r.y_m, r.z_m))
        for i, r in enumerate(spec.rotors, start=1)
        if i - 1 in crash_hub_indices(spec)
    )
    return (
        '<?xml version="1.0"?>\n'
        f"<!-- Generated from airframe/data/{spec.name}.json by sim_bridge.jsbsim_model;"
        " do not edit: run `python -m sim_bridge.jsbsim_model`. -->\n"
        f'<fdm_config name="{spec.name}" version="2.0" release="ALPHA">\n'
        "  <fileheader>\n"
        "    <author> Streamline GCS </author>\n"
        f"    <description> {spec.name}: hexarotor X, {_fmt(spec.mass_kg)} kg,"
        f" arm {_fmt(spec.arm_m)} m; rotors as external forces (lbf, set each step)."
        " </description>\n"
        "  </fileheader>\n"
        "  <metrics>\n"
        '    <wingarea unit="M2"> 1 </wingarea>\n'
        '    <wingspan unit="M"> 1 </wingspan>\n'
        '    <chord unit="M"> 1 </chord>\n'
        '    <htailarea unit="M2"> 0 </htailarea>\n'
        '    <htailarm unit="M"> 0 </htailarm>\n'
        '    <vtailarea unit="M2"> 0 </vtailarea>\n'
        '    <vtailarm unit="M"> 0 </vtailarm>\n'
        + zero_loc.replace("<location", '<location name="AERORP"', 1)
        + zero_loc.replace("<location", '<location name="EYEPOINT"', 1)
        + zero_loc.replace("<location", '<location name="VRP"', 1)
        + "  </metrics>\n"
        "  <mass_balance>\n"
        f'    <ixx unit="KG*M2"> {_fmt(ixx)} </ixx>\n'
        f'    <iyy unit="KG*M2"> {_fmt(iyy)} </iyy>\n'
        f'    <izz unit="KG*M2"> {_fmt(izz)} </izz>\n'
        f'    <ixy unit="KG*M2"> {_fmt(-ixy)} </ixy>\n'
        f'    <ixz unit="KG*M2"> {_fmt(-ixz)} </ixz>\n'
        f'    <iyz unit="KG*M2"> {_fmt(-iyz)} </iyz>\n'
        f'    <emptywt unit="KG"> {_fmt(spec.mass_kg)} </emptywt>\n'
        + zero_loc.replace("<location", '<location name="CG"', 1)
        + "  </mass_balance>\n"
        "  <ground_reactions>\n"
        + contacts
        + "  </ground_reactions>\n"
        "  <external_reactions>\n"
        + rotors
        + '    <moment name="yaw_reaction" frame="BODY">\n'
        "      <direction> <x> 0 </x> <y> 0 </y> <z> 1 </z> </direction>\n"
        "    </moment>\n"
        "  </external_reactions>\n"
        "  <aerodynamics>\n"
        f'    <property value="0"> {ROTOR_SPEED_SUM_PROP} </property>\n'
        + drag_axis("X", "velocities/u-aero-fps", quads[0], True)
        + drag_axis("Y", "velocities/v-aero-fps", quads[1], True)
        + drag_axis("Z", "velocities/w-aero-fps", quads[2], False)
        + "  </aerodynamics>\n"
        "</fdm_config>\n"
    )


def model_path(vehicle: str, models_dir: Path = MODELS_DIR) -> Path:
    """sim_bridge/models/<vehicle>/<vehicle>.xml."""
    return models_dir / vehicle / f"{vehicle}.xml"


def write_model_files(models_dir: Path = MODELS_DIR) -> list[Path]:
    """Render the XML of every vehicle with a spec into models_dir; returns the paths."""
    from airframe.spec import available_vehicles

    out = []
    for name in available_vehicles():
        path = model_path(name, models_dir)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(render_aircraft_xml(load_vehicle_spec(name)))
        out.append(path)
    return out


def check_model_file(spec: VehicleSpec, models_dir: Path = MODELS_DIR) -> Path:
    """Path of the committed XML; ModelMismatchError if missing or not equal to the rendering."""
    path = model_path(spec.name, models_dir)
    if not path.is_file():
        raise ModelMismatchError(
            f"no JSBSim model {path}; run `python -m sim_bridge.jsbsim_model` to create it"
        )
    if path.read_text() != render_aircraft_xml(spec):
        raise ModelMismatchError(
            f"{path} differs from airframe/data/{spec.name}.json; "
            "run `python -m sim_bridge.jsbsim_model` to regenerate it"
        )
    return path

"""Path model, validation, geometry, velocity field and segment sequencer (pure).

Typical use::

    from gcs.mission import load_mission, compile_path, Sequencer
    mission = load_mission("examples/thesis-circle.json")
    seq = Sequencer(mission)
    out = seq.step(pos_ned_m, t_s)        # out.vel_ned_m_s: the commanded velocity
"""

from gcs.mission.field import FieldSample, VelocityField, field_at, field_batch, field_rate
from gcs.mission.geometry import (
    CircleGeometry,
    Closest,
    ClosestBatch,
    CompiledPath,
    HoverGeometry,
    LineGeometry,
    SegmentGeometry,
    compile_path,
    compile_segment,
)
from gcs.mission.io import (
    load_mission,
    mission_from_dict,
    mission_from_json,
    mission_to_dict,
    save_mission,
)
from gcs.mission.kinematic import KinematicResult, fly_kinematic
from gcs.mission.model import (
    SCHEMA_ID,
    BoxObstacle,
    Circle,
    CylinderObstacle,
    Defaults,
    Geofence,
    Home,
    Hover,
    Line,
    Mission,
    SpeedChange,
)
from gcs.mission.sequencer import (
    GuidanceOutput,
    Sequencer,
    SequencerConfig,
    SequencerEvent,
    SpeedScheduler,
)
from gcs.mission.validation import (
    DEFAULT_LIMITS,
    CheckedMission,
    MissionError,
    Problem,
    ValidationLimits,
    check_mission,
)

__all__ = [
    "DEFAULT_LIMITS", "SCHEMA_ID", "BoxObstacle", "CheckedMission", "Circle", "CircleGeometry",
    "Closest", "ClosestBatch", "CompiledPath", "CylinderObstacle", "Defaults", "FieldSample",
    "Geofence", "GuidanceOutput", "Home", "Hover", "HoverGeometry", "KinematicResult", "Line",
    "LineGeometry", "Mission", "MissionError", "Problem", "SegmentGeometry", "Sequencer",
    "SequencerConfig", "SequencerEvent", "SpeedChange", "SpeedScheduler", "ValidationLimits",
    "VelocityField", "check_mission", "compile_path", "compile_segment", "field_at", "field_batch",
    "field_rate", "fly_kinematic", "load_mission", "mission_from_dict", "mission_from_json",
    "mission_to_dict", "save_mission",
]

"""Motion-capture input: trials in humoc's internal frame, marker sets, gait events,
inverse kinematics, and a synthetic gait trial."""

from humoc.mocap.events import (
    EventComparison,
    PlateContact,
    compare_with_file_events,
    detect_gait_events,
    plate_contacts,
)
from humoc.mocap.gaps import fill_gaps, low_pass, recorded_mask
from humoc.mocap.ik_files import InverseKinematicsOutput, load_ik_result, write_ik_folder
from humoc.mocap.inverse_kinematics import (
    InverseKinematics,
    InverseKinematicsResult,
    ik_position_bounds,
    inverse_kinematics,
    lower_body_weights,
)
from humoc.mocap.loading import load_trial
from humoc.mocap.marker_sets import PLUG_IN_GAIT, MarkerMap, MarkerSet, load_marker_map
from humoc.mocap.opensim_files import Storage, read_storage, write_storage
from humoc.mocap.plates import resample_force_plate
from humoc.mocap.scaling import BodyMeasurements, ScalingResult, scale_model
from humoc.mocap.synthetic import SyntheticWalk, synthetic_walk, write_synthetic_trial
from humoc.mocap.trial import (
    EventKind,
    ForcePlateRecord,
    FrameConversion,
    GaitEvent,
    MarkerTrajectories,
    Side,
    Trial,
)

__all__ = [
    "PLUG_IN_GAIT",
    "BodyMeasurements",
    "EventComparison",
    "EventKind",
    "ForcePlateRecord",
    "FrameConversion",
    "GaitEvent",
    "InverseKinematics",
    "InverseKinematicsOutput",
    "InverseKinematicsResult",
    "MarkerMap",
    "MarkerSet",
    "MarkerTrajectories",
    "PlateContact",
    "ScalingResult",
    "Side",
    "Storage",
    "SyntheticWalk",
    "Trial",
    "compare_with_file_events",
    "detect_gait_events",
    "fill_gaps",
    "ik_position_bounds",
    "inverse_kinematics",
    "load_ik_result",
    "load_marker_map",
    "load_trial",
    "low_pass",
    "lower_body_weights",
    "plate_contacts",
    "read_storage",
    "recorded_mask",
    "resample_force_plate",
    "scale_model",
    "synthetic_walk",
    "write_ik_folder",
    "write_storage",
    "write_synthetic_trial",
]

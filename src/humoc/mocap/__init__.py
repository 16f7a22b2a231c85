"""Motion-capture input: trials in humoc's internal frame, marker sets, gait events and
inverse kinematics."""

from humoc.mocap.loading import load_trial
from humoc.mocap.marker_sets import PLUG_IN_GAIT, MarkerMap, MarkerSet, load_marker_map
from humoc.mocap.opensim_files import Storage, read_storage, write_storage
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
    "EventKind",
    "ForcePlateRecord",
    "FrameConversion",
    "GaitEvent",
    "MarkerMap",
    "MarkerSet",
    "MarkerTrajectories",
    "Side",
    "Storage",
    "Trial",
    "load_marker_map",
    "load_trial",
    "read_storage",
    "write_storage",
]

"""Motion-capture input: trials in humoc's internal frame, marker sets, gait events and
inverse kinematics."""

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
    "EventKind",
    "ForcePlateRecord",
    "FrameConversion",
    "GaitEvent",
    "MarkerTrajectories",
    "Side",
    "Trial",
]

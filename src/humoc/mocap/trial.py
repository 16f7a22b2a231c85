"""A motion-capture trial in humoc's internal frame: the one data type every reader returns.

Internal frame and units (every array here, whatever the file used):

* SI units: metres, newtons, newton metres, seconds.
* z up; the subject walks (or faces, for a static or sit-to-stand trial) along +x; y to the
  left. This is the frame of the models in :mod:`humoc.model` at q = 0.
* Times are absolute: ``time_s[k] = first_frame / rate + k / rate`` as C3D defines them, so
  events stored in the file are on the same clock.

Readers (C3D, TRC, MOT/STO) record how they converted the file's frame in
:class:`FrameConversion` so that a result can say which frame the recording used.
A gap in a marker trajectory is NaN, never zeros.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from humoc.model.tree import Side

if TYPE_CHECKING:
    from humoc.mocap.marker_definitions import MarkerSetUse


class EventKind(StrEnum):
    HEEL_STRIKE = "heel_strike"
    TOE_OFF = "toe_off"


@dataclass(frozen=True)
class GaitEvent:
    """A heel strike or toe off of one foot at an absolute time [s].

    ``source`` says where it came from: ``"file"``, ``"force_plate"`` or ``"kinematics"``.
    """

    kind: EventKind
    side: Side
    time_s: float
    source: str


@dataclass(frozen=True)
class FrameConversion:
    """How the file's coordinates were turned into the internal frame.

    ``rotation`` is the 3x3 matrix R with ``p_internal = R @ (scale * p_file)``;
    ``scale`` converts the file's length unit to metres (0.001 for mm).
    """

    length_unit: str  # as found in the file: "mm" or "m"
    up_axis: str  # the file's up axis, e.g. "+z" or "+y"
    walking_axis: str  # the file's direction of progression, e.g. "+x" or "-y"
    scale: float
    rotation: np.ndarray

    def to_dict(self) -> dict:
        return {
            "length_unit": self.length_unit,
            "up_axis": self.up_axis,
            "walking_axis": self.walking_axis,
            "scale_to_m": self.scale,
            "rotation": np.asarray(self.rotation).tolist(),
        }


@dataclass(frozen=True)
class MarkerTrajectories:
    """Marker positions over time.

    Attributes:
        labels: marker names as used by humoc's marker sets (after any user renaming).
        positions_m: array (n_frames, n_markers, 3) in the internal frame [m]; NaN is a gap.
        rate_hz: sampling rate [Hz].
        first_time_s: absolute time of frame 0 [s].
    """

    labels: tuple[str, ...]
    positions_m: np.ndarray
    rate_hz: float
    first_time_s: float

    @property
    def n_frames(self) -> int:
        return self.positions_m.shape[0]

    @property
    def time_s(self) -> np.ndarray:
        return self.first_time_s + np.arange(self.n_frames) / self.rate_hz

    def index(self, label: str) -> int:
        return self.labels.index(label)

    def __getitem__(self, label: str) -> np.ndarray:
        """The (n_frames, 3) trajectory of one marker."""
        return self.positions_m[:, self.index(label), :]

    def without(self, labels: Iterable[str]) -> MarkerTrajectories:
        """The same trajectories less the markers named in ``labels`` (unknown names ignored)."""
        drop = set(labels)
        keep = [i for i, label in enumerate(self.labels) if label not in drop]
        return replace(
            self,
            labels=tuple(self.labels[i] for i in keep),
            positions_m=self.positions_m[:, keep, :],
        )


@dataclass(frozen=True)
class ForcePlateRecord:
    """The ground reaction measured by one force plate, in the internal frame.

    Attributes:
        name: e.g. ``"FP1"``.
        time_s: (n,) absolute times [s] (analog rate, or the point rate when resampled).
        force_n: (n, 3) force exerted by the plate on the subject [N].
        centre_of_pressure_m: (n, 3) [m]; NaN where the vertical force is below threshold.
        free_moment_nm: (n, 3) free moment about the centre of pressure [N m].
        corners_m: (4, 3) plate corners [m] (NaN where the file has none, e.g. a .mot).
        foot: the foot the file assigns the record to (OpenSim ``..._r``/``..._l`` columns),
            or None when the file does not say (C3D plates; see ``assign_plates_to_feet``).
    """

    name: str
    time_s: np.ndarray
    force_n: np.ndarray
    centre_of_pressure_m: np.ndarray
    free_moment_nm: np.ndarray
    corners_m: np.ndarray
    foot: Side | None = None


@dataclass(frozen=True)
class Trial:
    """One recording: markers, force plates, events, the subject's mass and height if known.

    ``model_outputs`` holds points the capture software computed (Vicon's CentreOfMass,
    joint angles, moments, ...) by label, each (n_frames, 3), in the internal frame and in SI
    units for positions; they are not markers. ``source`` is the file path.

    ``notes`` says what the reader resolved on its own (a duplicated label, a rounded time
    column); ``marker_set`` how the file's labels became humoc's markers;
    ``mass_source``/``height_source`` where ``mass_kg``/``height_m`` came from (``"file"``,
    ``"given"``, ``"force plates"``, ``"static markers"``), None when unknown; ``sex``
    (``"female"``/``"male"``) when the file stores it.
    """

    source: str
    markers: MarkerTrajectories
    force_plates: tuple[ForcePlateRecord, ...] = ()
    events: tuple[GaitEvent, ...] = ()
    mass_kg: float | None = None
    height_m: float | None = None
    frame: FrameConversion | None = None
    model_outputs: dict[str, np.ndarray] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    marker_set: MarkerSetUse | None = None
    mass_source: str | None = None
    height_source: str | None = None
    sex: str | None = None

"""A predicted sit-to-stand beside a recorded one (inverse kinematics of a real trial).

The recording is cut into rises by the pelvis height: a rise crosses the height halfway
between seated and standing upwards; it starts at the last instant before that crossing when
the sagittal joint speed (hip, knee and pelvis tilt together, after the IK's own filtering)
was below ``REST_SPEED_DEG_S``, and ends at the first such instant after it. That start
includes the trunk's forward lean while seated, as the preparation phase of §6.2.1 does.

Compared per rise (the 3D model's sagittal angles, mean of both sides, against the planar
model's): the duration, and the ranges of hip flexion, knee flexion, ankle dorsiflexion and
pelvis tilt (positive forward).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humoc.errors import InputError
from humoc.mocap import InverseKinematicsResult
from humoc.studies.sit_to_stand import SitToStandResult

#: Joint speed below which the subject is taken to be at rest [deg/s].
REST_SPEED_DEG_S = 15.0

MEASURES = ("hip_flexion", "knee_flexion", "ankle_dorsiflexion", "pelvis_tilt")


@dataclass(frozen=True)
class RecordedRise:
    """One rise: its start and end [s], the ranges of the sagittal angles and their values
    at the start [deg]."""

    start_s: float
    end_s: float
    ranges_deg: dict[str, float]
    start_deg: dict[str, float]

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s


def _column(result: InverseKinematicsResult, name: str) -> np.ndarray:
    try:
        return result.q[:, list(result.dof_names).index(name)]
    except ValueError:
        raise InputError(
            "ik result", f"has no DoF {name!r}", "give the IK of the 34-DoF gait model"
        ) from None


def recorded_angles_deg(result: InverseKinematicsResult) -> dict[str, np.ndarray]:
    """Sagittal angles of the 3D model in the sit-to-stand model's sense [deg]."""

    def both(stem):
        return 0.5 * (_column(result, f"{stem}_right_rotY") + _column(result, f"{stem}_left_rotY"))

    return {
        # the 3D model's hip and knee y-rotations are negative in flexion and positive in
        # flexion respectively (segments hang from their joints)
        "hip_flexion": -np.degrees(both("hip")),
        "knee_flexion": np.degrees(both("knee")),
        "ankle_dorsiflexion": -np.degrees(both("ankle")),
        "pelvis_tilt": np.degrees(_column(result, "pelvis_rotY")),
    }


def recorded_rises(result: InverseKinematicsResult) -> list[RecordedRise]:
    """The rises of a recorded sit-to-stand trial (module docstring).

    Raises:
        InputError: if the pelvis never rises from a seated to a standing height.
    """
    time = result.time_s
    height = _column(result, "pelvis_transZ")
    angles = recorded_angles_deg(result)
    low, high = np.percentile(height, [5, 95])
    if high - low < 0.15:
        raise InputError(
            "ik result",
            f"the pelvis moves only {100 * (high - low):.0f} cm up and down",
            "give a sit-to-stand recording",
        )
    speed = np.sqrt(
        sum(
            np.gradient(angles[k], time) ** 2
            for k in ("hip_flexion", "knee_flexion", "pelvis_tilt")
        )
    )
    rest = speed < REST_SPEED_DEG_S
    middle = 0.5 * (low + high)
    crossings = np.flatnonzero((height[:-1] < middle) & (height[1:] >= middle))
    rises = []
    for crossing in crossings:
        before = np.flatnonzero(rest[:crossing])
        after = np.flatnonzero(rest[crossing:])
        if not before.size or not after.size:
            continue  # the trial starts or ends inside this rise
        start, end = before[-1], crossing + after[0]
        window = slice(start, end + 1)
        ranges = {k: float(np.ptp(v[window])) for k, v in angles.items()}
        initial = {k: float(v[start]) for k, v in angles.items()}
        rises.append(RecordedRise(float(time[start]), float(time[end]), ranges, initial))
    if not rises:
        raise InputError("ik result", "no complete rise found", "give a sit-to-stand recording")
    return rises


def seated_knee_flexion_rad(rises: list[RecordedRise]) -> float:
    """The mean knee flexion at the start of the recorded rises [rad] (to seat the model
    like the subject: :func:`~humoc.studies.sit_to_stand.chair_for_knee_flexion`)."""
    return float(np.radians(np.mean([r.start_deg["knee_flexion"] for r in rises])))


def predicted_ranges_deg(result: SitToStandResult) -> dict[str, float]:
    names = result.dof_names
    q = np.degrees(result.stacked("q"))
    ankle, knee, hip = (q[names.index(f"{j}_rotY")] for j in ("ankle", "knee", "hip"))
    series = {
        "hip_flexion": hip,
        "knee_flexion": -knee,
        "ankle_dorsiflexion": ankle,
        "pelvis_tilt": ankle + knee + hip,
    }
    return {k: float(np.ptp(v)) for k, v in series.items()}


def comparison_rows(result: SitToStandResult, rises: list[RecordedRise]) -> list[dict]:
    """One row per quantity: predicted, recorded mean and standard deviation over the rises,
    and the difference predicted - recorded mean."""
    predicted = predicted_ranges_deg(result)
    rows = []
    durations = np.array([r.duration_s for r in rises])
    total = float(sum(result.phase_durations_s.values()))
    rows.append(
        {
            "quantity": "duration_s",
            "predicted": total,
            "recorded_mean": float(durations.mean()),
            "recorded_sd": float(durations.std()),
            "difference": total - float(durations.mean()),
        }
    )
    for measure in MEASURES:
        values = np.array([r.ranges_deg[measure] for r in rises])
        rows.append(
            {
                "quantity": f"{measure}_range_deg",
                "predicted": predicted[measure],
                "recorded_mean": float(values.mean()),
                "recorded_sd": float(values.std()),
                "difference": predicted[measure] - float(values.mean()),
            }
        )
    return rows

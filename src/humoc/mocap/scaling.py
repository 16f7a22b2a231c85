"""A subject-specific gait model from a static trial, the subject's mass and height.

Steps (thesis §5.2: a subject-specific model before inverse kinematics):

1. **Static pose.** Each marker's median position over the static trial's frames.
2. **Joint centres.** Hip joint centres by the regression of Harrington et al. (2007) from the
   pelvis markers (inter-ASIS width PW and the ASIS-PSIS depth PD measured; see
   :class:`humoc.model.BodyProportions`). Knee and ankle centres lie medial of the lateral
   KNE and ANK markers by half the knee (ankle) width plus the marker radius, along the
   pelvis's lateral axis (the knee axis of a subject standing with parallel feet), as in
   Plug-in-Gait; where the trial has the medial landmark too (``KNM`` medial epicondyle,
   ``MED`` medial malleolus: :data:`humoc.mocap.marker_sets.MEDIAL_MARKERS`), the centre is
   the midpoint of the lateral and medial markers instead. Widths come from the C3D
   ``PROCESSING`` group (``RKneeWidth``,
   ``LAnkleWidth``, ... in mm, ``Marker Diameter``) when the trial stored them, otherwise
   from :data:`DEFAULT_KNEE_WIDTH_PER_HEIGHT` and :data:`DEFAULT_ANKLE_WIDTH_PER_HEIGHT`
   times body height and a 14 mm marker.
3. **Segment lengths.** Thigh = |HJC - KJC| and shank = |KJC - AJC| per side; foot length
   from the heel and toe markers, foot height from the ankle centres above the floor (z = 0);
   pelvis, mid and upper trunk scaled together by the height of C7 above the hip centres;
   upper arm and forearm from the shoulder, elbow and wrist markers; shoulder width from the
   shoulder markers. A segment whose markers are missing keeps its anthropometric length
   (de Leva via :func:`humoc.anthropometry.segment_table`); masses are always
   anthropometric. A changed length scales the segment's COM distance and radii of gyration
   with it.
4. **Marker offsets.** The static pose q and the markers' positions in their segment frames
   are solved for alternately: IK of the static pose with the markers and the estimated
   joint centres as targets and a pull of the joint angles toward the neutral pose (the
   subject stands still, upright), then each marker moved to its measured position in its
   segment frame; three times. Markers of the trial that the model lacks are attached to the
   nearest segment (or as ``attach`` says) and placed the same way.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from humoc.anthropometry import SegmentParameters, Sex, Subject, segment_table
from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.mocap.inverse_kinematics import InverseKinematics, InverseKinematicsResult
from humoc.mocap.marker_sets import MEDIAL_MARKERS
from humoc.mocap.trial import MarkerTrajectories, Trial
from humoc.model import BodyProportions, HumanModel, Marker, build_gait_model

#: Knee width (femoral epicondyles) / body height when the trial stores none (about 105 mm
#: at 1.75 m, a typical adult value as recorded for Plug-in-Gait).
DEFAULT_KNEE_WIDTH_PER_HEIGHT = 0.060
#: Ankle width (malleoli) / body height when the trial stores none (about 70 mm at 1.75 m).
DEFAULT_ANKLE_WIDTH_PER_HEIGHT = 0.040
DEFAULT_MARKER_DIAMETER_M = 0.014

SIDES = ("right", "left")
_PREFIX = {"right": "R", "left": "L"}
_LATERAL = {"right": -1.0, "left": 1.0}  # the left side is +y
_REFERENCE_HEIGHT_M = 1.75  # plug_in_gait.py's scale of skin offsets


@dataclass(frozen=True)
class BodyMeasurements:
    """Widths measured on the subject (Plug-in-Gait's subject measurements) [m].

    ``source`` says where each came from: ``"file"`` (the C3D's PROCESSING group),
    ``"given"`` or ``"default"`` (anthropometric default).
    """

    knee_width_m: Mapping[str, float]
    ankle_width_m: Mapping[str, float]
    marker_diameter_m: float = DEFAULT_MARKER_DIAMETER_M
    source: str = "default"

    @classmethod
    def defaults(cls, height_m: float) -> BodyMeasurements:
        return cls(
            knee_width_m={s: DEFAULT_KNEE_WIDTH_PER_HEIGHT * height_m for s in SIDES},
            ankle_width_m={s: DEFAULT_ANKLE_WIDTH_PER_HEIGHT * height_m for s in SIDES},
        )

    @classmethod
    def from_parameters(cls, parameters: Mapping[str, float], height_m: float):
        """From C3D PROCESSING values in mm (``RKneeWidth``, ``LAnkleWidth``, ...,
        ``Marker Diameter``); a missing or zero value takes the default."""
        default = cls.defaults(height_m)

        def width(key: str, fallback: float) -> tuple[float, bool]:
            value = parameters.get(key)
            if value is None or not np.isfinite(value) or value <= 0:
                return fallback, False
            return float(value) / 1000.0, True

        knee, ankle, found = {}, {}, False
        for side in SIDES:
            knee[side], a = width(f"{_PREFIX[side]}KneeWidth", default.knee_width_m[side])
            ankle[side], b = width(f"{_PREFIX[side]}AnkleWidth", default.ankle_width_m[side])
            found = found or a or b
        diameter, _ = width("Marker Diameter", DEFAULT_MARKER_DIAMETER_M)
        return cls(knee, ankle, diameter, "file" if found else "default")

    def to_dict(self) -> dict:
        return {
            "knee_width_m": dict(self.knee_width_m),
            "ankle_width_m": dict(self.ankle_width_m),
            "marker_diameter_m": self.marker_diameter_m,
            "source": self.source,
        }


def measurements_from_c3d(path, height_m: float) -> BodyMeasurements:
    """The knee and ankle widths and marker diameter stored in a C3D's PROCESSING group."""
    import ezc3d  # the C3D library; only this optional look-up needs it here

    try:
        parameters = ezc3d.c3d(str(path))["parameters"]
    except Exception:  # not a C3D: nothing stored
        return BodyMeasurements.defaults(height_m)
    processing = parameters.get("PROCESSING", {})
    values = {}
    for key, entry in processing.items():
        if isinstance(entry, dict) and "value" in entry:
            value = np.asarray(entry["value"]).ravel()
            if value.size and np.issubdtype(value.dtype, np.number):
                values[key] = float(value[0])
    return BodyMeasurements.from_parameters(values, height_m)


@dataclass(frozen=True)
class ScalingResult:
    """The scaled model and what it was made from.

    Attributes:
        model: the subject-specific :class:`HumanModel` (a new tree).
        static_q: (nq,) the static pose [m, rad].
        static_fit: the IK result of the static pose with the final markers.
        joint_centres: estimated centres in the static pose, by name (``hip_right``, ...) [m].
        segment_lengths: the lengths used, by ``segment`` or ``segment_side`` [m], and how
            each was obtained (``"markers"`` or ``"anthropometry"``) in ``length_sources``.
        measurements: the knee/ankle widths used.
    """

    model: HumanModel
    static_q: np.ndarray
    static_fit: InverseKinematicsResult
    joint_centres: Mapping[str, np.ndarray]
    segment_lengths: Mapping[str, float]
    length_sources: Mapping[str, str]
    measurements: BodyMeasurements
    notes: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict:
        return {
            "segment_lengths_m": dict(self.segment_lengths),
            "length_sources": dict(self.length_sources),
            "joint_centres_m": {k: np.asarray(v).tolist() for k, v in self.joint_centres.items()},
            "measurements": self.measurements.to_dict(),
            "static_marker_rms_m": float(np.nanmean(self.static_fit.rms_m)),
            "notes": list(self.notes),
        }


def static_pose(trial: Trial) -> dict[str, np.ndarray]:
    """Median position of every marker over the static trial's frames (those present) [m]."""
    positions = trial.markers.positions_m
    pose = {}
    with np.errstate(all="ignore"):
        for k, label in enumerate(trial.markers.labels):
            values = positions[:, k, :]
            values = values[np.isfinite(values).all(axis=1)]
            if len(values):
                pose[label] = np.median(values, axis=0)
    return pose


def subject_of(
    trial: Trial, mass_kg: float | None, height_m: float | None, sex: str | None, name: str = ""
) -> Subject:
    """The subject from the given values or the trial's; InputError naming the file when
    neither gives the mass or the height. A sex neither given nor stored is
    :attr:`Sex.UNSPECIFIED` (the mean of de Leva's tables; :func:`sex_note` says so)."""
    sex = sex if sex is not None else trial.sex
    if sex is None:
        sex = Sex.UNSPECIFIED
    mass = mass_kg if mass_kg is not None else trial.mass_kg
    height = height_m if height_m is not None else trial.height_m
    for field_name, value, flag in (("mass", mass, "--mass KG"), ("height", height, "--height M")):
        if value is None:
            raise InputError(
                field_name,
                f"the trial stores no subject {field_name} and none was given",
                f"give {flag}",
                trial.source,
            )
    return Subject(sex=sex, height_m=height, mass_kg=mass, name=name)


def sex_note(subject: Subject) -> str | None:
    """What to tell the user when the subject's sex is not known, else None."""
    if subject.sex is not Sex.UNSPECIFIED:
        return None
    return (
        "sex: unspecified (neither given nor stored in the file): segment masses and lengths "
        "from the mean of de Leva's female and male tables; give --sex female or --sex male "
        "to use the subject's"
    )


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


def pelvis_frame(pose: Mapping[str, np.ndarray], source: str | None):
    """(origin = mid-ASIS, rotation columns x anterior, y left, z up, width PW, depth PD)."""
    missing = [m for m in ("LASI", "RASI") if m not in pose]
    back = [pose[m] for m in ("LPSI", "RPSI") if m in pose]
    if len(back) < 2:
        back = [pose["SACR"]] if "SACR" in pose else []
    if missing or not back:
        raise InputError(
            "markers",
            "the static trial lacks pelvis markers "
            + ", ".join(missing or ["LPSI/RPSI or SACR"])
            + " needed to place the hip joint centres",
            "check the static trial's labels or give a --marker-map",
            source,
        )
    mid_asis = 0.5 * (pose["LASI"] + pose["RASI"])
    mid_back = np.mean(back, axis=0)
    y = _unit(pose["LASI"] - pose["RASI"])
    forward = mid_asis - mid_back
    x = _unit(forward - (forward @ y) * y)
    z = np.cross(x, y)
    width = float(np.linalg.norm(pose["LASI"] - pose["RASI"]))
    depth = float(forward @ x)
    return mid_asis, np.column_stack([x, y, z]), width, depth


#: Joint-centre points some capture pipelines store with the static trial (CGM 2, Vicon):
#: ``LHJC``, ``RKJC``, ``LAJC``, ...; used instead of the estimates when present.
_FILE_CENTRES = {"hip": "HJC", "knee": "KJC", "ankle": "AJC"}


def file_joint_centres(trial: Trial) -> dict[str, np.ndarray]:
    """Joint centres the capture software stored as points (median over frames) [m]."""
    centres = {}
    for joint, suffix in _FILE_CENTRES.items():
        for side in SIDES:
            values = trial.model_outputs.get(_PREFIX[side] + suffix)
            if values is None:
                continue
            values = np.asarray(values, dtype=float)
            values = values[np.isfinite(values).all(axis=1)]
            if len(values):
                centres[f"{joint}_{side}"] = np.median(values, axis=0)
    return centres


def joint_centres(
    pose: Mapping[str, np.ndarray],
    measurements: BodyMeasurements,
    source: str | None = None,
    stored: Mapping[str, np.ndarray] | None = None,
) -> tuple[dict[str, np.ndarray], float, float]:
    """Hip, knee and ankle centres in the static pose [m], and the pelvis width and depth.

    ``stored`` centres (from :func:`file_joint_centres`) replace the estimates.
    """
    origin, rotation, width, depth = pelvis_frame(pose, source)
    centres = {}
    radius = 0.5 * measurements.marker_diameter_m
    lateral_axis = rotation[:, 1]
    for side in SIDES:
        sign = _LATERAL[side]
        local = np.array(
            [-0.24 * depth - 0.0099, sign * (0.33 * width + 0.0073), -0.30 * width - 0.0109]
        )  # Harrington et al. (2007), the same regression as BodyProportions
        centres[f"hip_{side}"] = origin + rotation @ local
        for joint, marker, widths in (
            ("knee", "KNE", measurements.knee_width_m),
            ("ankle", "ANK", measurements.ankle_width_m),
        ):
            label = _PREFIX[side] + marker
            medial_label = _PREFIX[side] + MEDIAL_MARKERS[joint]
            if label in pose and medial_label in pose:
                centres[f"{joint}_{side}"] = 0.5 * (pose[label] + pose[medial_label])
            elif label in pose:
                medial = -sign * lateral_axis
                centres[f"{joint}_{side}"] = pose[label] + (0.5 * widths[side] + radius) * medial
    centres.update(stored or {})
    return centres, width, depth


def _with_length(params: SegmentParameters, length: float) -> SegmentParameters:
    ratio = length / params.length_m
    return SegmentParameters(
        length_m=length,
        mass_kg=params.mass_kg,
        com_m=params.com_m * ratio,
        radii_of_gyration_m=tuple(r * ratio for r in params.radii_of_gyration_m),
    )


def _plausible(value: float, nominal: float) -> bool:
    return np.isfinite(value) and 0.6 * nominal <= value <= 1.5 * nominal


def scale_model(
    static: Trial,
    *,
    mass_kg: float | None = None,
    height_m: float | None = None,
    sex: str | None,
    measurements: BodyMeasurements | None = None,
    attach: Mapping[str, str] | str | None = "auto",
    iterations: int = 3,
    neutral_weight_m_per_rad: float = 0.1,
    weights: Mapping[str, float] | None = None,
) -> ScalingResult:
    """A subject-specific 34-DoF gait model from a static trial (see the module docstring).

    Args:
        static: the static trial, labels renamed to the model's marker names.
        mass_kg, height_m: the subject's; default the trial's (``Trial.mass_kg``/``height_m``).
        sex: selects de Leva's female or male tables for the masses and default lengths
            (None takes ``static.sex``, :attr:`Sex.UNSPECIFIED` when the file has none).
        measurements: knee and ankle widths; default from the C3D file when it stores them,
            else anthropometric defaults.
        attach: trial labels the model has no marker for, mapped to the segment they are on
            (e.g. ``{"R.TH1": "thigh_right"}``); they become model markers. ``"auto"``
            (default) attaches every such label to the nearest segment in the static pose
            (:func:`nearest_segments`), except the clusters of the trial's marker set and
            the markers of :data:`KNOWN_SEGMENTS` (SACR, medial landmarks), which go to their
            segment; None attaches none.
        iterations: alternations of static IK and marker placement.
        neutral_weight_m_per_rad: pull of the static pose's joint angles toward 0 (the
            subject stands in the neutral pose; ``static_weight_m_per_rad`` of
            :meth:`InverseKinematics.solve`): a 0.1 rad joint angle costs like a marker 1 cm
            off by default. What the markers'
            layout says about a segment's orientation beyond that (a pelvis's anatomical
            tilt) goes into the marker offsets.
        weights: per-marker weights of the static fit (e.g. :func:`lower_body_weights`).

    Raises:
        InputError: no mass or height, missing pelvis markers, an unknown segment in
            ``attach``.
    """
    subject = subject_of(static, mass_kg, height_m, sex, name="scaled")
    height = subject.height_m
    if measurements is None:
        measurements = measurements_from_c3d(static.source, height)
    pose = static_pose(static)
    stored = file_joint_centres(static)
    centres, pelvis_width, pelvis_depth = joint_centres(pose, measurements, static.source, stored)
    k = height / _REFERENCE_HEIGHT_M
    base = segment_table(subject)
    lengths: dict[str, float] = {}
    sources: dict[str, str] = {}
    notes: list[str] = [f"knee/ankle widths: {measurements.source}"]
    if stored:
        notes.append("joint centres stored in the file: " + ", ".join(sorted(stored)))

    def measured(key: str, value: float, nominal: float) -> None:
        if _plausible(value, nominal):
            lengths[key], sources[key] = value, "markers"
        else:
            lengths[key], sources[key] = nominal, "anthropometry"
            if np.isfinite(value):
                notes.append(f"{key}: measured {value:.3f} m implausible, kept {nominal:.3f} m")

    def distance(a: str, b: str, table: Mapping[str, np.ndarray]) -> float:
        return float(np.linalg.norm(table[a] - table[b])) if a in table and b in table else np.nan

    for side in SIDES:
        p = _PREFIX[side]
        measured(
            f"thigh_{side}",
            distance(f"hip_{side}", f"knee_{side}", centres),
            base["thigh"].length_m,
        )
        measured(
            f"shank_{side}",
            distance(f"knee_{side}", f"ankle_{side}", centres),
            base["shank"].length_m,
        )
        heel_toe = np.nan
        if f"{p}HEE" in pose and f"{p}TOE" in pose:
            heel_toe = (np.linalg.norm((pose[f"{p}TOE"] - pose[f"{p}HEE"])[:2]) - 0.02 * k) / 0.75
        measured(f"foot_{side}", heel_toe, base["foot"].length_m)
        measured(
            f"upper_arm_{side}",
            distance(f"{p}SHO", f"{p}ELB", pose) - 0.04 * k,
            base["upper_arm"].length_m,
        )
        wrist = (
            {"wrist": 0.5 * (pose[f"{p}WRA"] + pose[f"{p}WRB"])}
            if f"{p}WRA" in pose and f"{p}WRB" in pose
            else {}
        )
        measured(
            f"forearm_{side}",
            distance(f"{p}ELB", "wrist", {**pose, **wrist}),
            base["forearm"].length_m,
        )
    ankle_heights = [centres[f"ankle_{s}"][2] for s in SIDES if f"ankle_{s}" in centres]
    foot_height = float(np.mean(ankle_heights)) if ankle_heights else np.nan
    if not _plausible(foot_height, base.foot_height_m):
        foot_height = base.foot_height_m
    trunk_nominal = sum(base[s].length_m for s in ("pelvis", "mid_trunk", "upper_trunk"))
    trunk = np.nan
    if "C7" in pose:
        mid_hip = 0.5 * (centres["hip_right"] + centres["hip_left"])
        trunk = float(pose["C7"][2] - mid_hip[2])
    measured("trunk", trunk, trunk_nominal)

    overrides = {
        name: _with_length(base[name], lengths["trunk"] * base[name].length_m / trunk_nominal)
        for name in ("pelvis", "mid_trunk", "upper_trunk")
    }
    side_segments = {}
    for name in ("thigh", "shank", "foot", "upper_arm", "forearm"):
        right, left = lengths[f"{name}_right"], lengths[f"{name}_left"]
        overrides[name] = _with_length(base[name], 0.5 * (right + left))
        for side, value in (("right", right), ("left", left)):
            side_segments[(side, name)] = _with_length(base[name], value)
    table = dataclasses.replace(base.with_overrides(overrides), foot_height_m=foot_height)
    shoulder_width = np.nan
    if "LSHO" in pose and "RSHO" in pose:
        shoulder_width = (np.linalg.norm(pose["LSHO"] - pose["RSHO"]) - 0.02 * k) / height
    defaults = BodyProportions()
    proportions = dataclasses.replace(
        defaults,
        pelvis_width=pelvis_width / height,
        pelvis_depth_ratio=pelvis_depth / pelvis_width,
        shoulder_width=shoulder_width
        if _plausible(shoulder_width, defaults.shoulder_width)
        else defaults.shoulder_width,
    )
    model = build_gait_model(
        subject, table=table, proportions=proportions, side_segments=side_segments
    )
    explicit = {} if attach is None or isinstance(attach, str) else dict(attach)
    if attach == "auto":
        present = set(static.markers.labels)
        sets = {} if static.marker_set is None else static.marker_set.attachments
        explicit = {k: v for k, v in {**KNOWN_SEGMENTS, **sets}.items() if k in present}
    if isinstance(attach, str) and attach != "auto":
        raise InputError("attach", f"unknown value {attach!r}", "give 'auto', a mapping or None")
    model = _with_landmarks_and_attachments(model, explicit, static.source)

    targets = dict(pose)
    for name, centre in centres.items():
        targets[_LANDMARK[name.split("_")[0]] + "_" + name.split("_")[1]] = centre
    labels = tuple(targets)
    frame = MarkerTrajectories(labels, np.array([[targets[n] for n in labels]]), 1.0, 0.0)
    static_q = None
    attached = set(explicit)
    for iteration in range(iterations + 1):
        # Attached markers have no placement yet: leave them out of the first fit.
        fit_weights = dict(weights or {})
        if iteration == 0:
            fit_weights.update({name: 0.0 for name in attached})
        solver = InverseKinematics(
            model, labels, weights=fit_weights, source=static.source, check_markers=False
        )
        fit = solver.solve(
            frame,
            initial_q=static_q,
            first_frame_iterations=300,
            static_weight_m_per_rad=neutral_weight_m_per_rad,
        )
        static_q = fit.q[0]
        if iteration == iterations:
            break
        if iteration == 0 and attach == "auto":
            known = {m.name for m in model.tree.markers}
            candidates = [label for label in pose if label not in known]
            assigned, skipped = nearest_segments(model, static_q, {c: pose[c] for c in candidates})
            model = _with_landmarks_and_attachments(model, assigned, static.source)
            if weights is not None and any(v == 0 for v in weights.values()):
                weights = {**weights, **_zero_on_weighted_segments(model, weights)}
            if assigned:
                notes.append(f"attached {len(assigned)} markers to their nearest segment")
            if skipped:
                notes.append("not attached (far from every segment): " + ", ".join(skipped))
        model = _placed_markers(model, static_q, targets)
    notes.append(
        f"static fit: marker RMS {np.nanmean(fit.rms_m) * 1000:.1f} mm after {iterations} "
        "placements"
    )
    model = dataclasses.replace(model, notes=model.notes + tuple(notes))
    return ScalingResult(
        model=model,
        static_q=static_q,
        static_fit=fit,
        joint_centres=centres,
        segment_lengths={**lengths, "foot_height": foot_height},
        length_sources=sources,
        measurements=measurements,
        notes=tuple(notes),
    )


#: humoc markers the model has no place for but whose segment is known.
KNOWN_SEGMENTS = {
    "SACR": "pelvis",
    **{f"{_PREFIX[side]}{MEDIAL_MARKERS['knee']}": f"thigh_{side}" for side in SIDES},
    **{f"{_PREFIX[side]}{MEDIAL_MARKERS['ankle']}": f"shank_{side}" for side in SIDES},
}

#: Pull toward the neutral pose when scaling from a walking frame (the subject is not in the
#: neutral pose there, so the markers decide the pose).
WALK_NEUTRAL_WEIGHT_M_PER_RAD = 0.005


def standing_frame(trial: Trial) -> int:
    """The frame of a walk closest to standing: among frames with the most markers recorded,
    the one where the pelvis markers are highest (mid-stance, the stance leg straight)."""
    positions = trial.markers.positions_m
    recorded = np.isfinite(positions).all(axis=2)
    counts = recorded.sum(axis=1)
    full = counts >= counts.max()
    pelvis = [k for k, label in enumerate(trial.markers.labels) if label in _PELVIS_LABELS]
    if not pelvis:
        return int(np.flatnonzero(full)[0])
    pelvis_z = positions[:, pelvis, 2]
    seen = np.isfinite(pelvis_z)
    count = seen.sum(axis=1)
    height = np.where(seen, pelvis_z, 0.0).sum(axis=1) / np.maximum(count, 1)
    height = np.where(full & (count > 0), height, -np.inf)
    return int(np.argmax(height))


def scale_model_from_walk(
    trial: Trial, *, sex: str | None, mass_kg: float | None = None, height_m=None, **options
) -> ScalingResult:
    """Scale the model from the walking trial itself when no static trial exists.

    The "static pose" is one frame of the walk, :func:`standing_frame`, fitted with a weak
    pull toward the neutral pose (:data:`WALK_NEUTRAL_WEIGHT_M_PER_RAD`): segment lengths
    and marker positions come from that frame (joint centres as in :func:`scale_model`), so
    markers the anthropometric model lacks (SACR, clusters) are placed on their segments.
    Options are those of :func:`scale_model`.

    Raises:
        InputError: that frame lacks LASI, RASI and a posterior pelvis marker; as
            :func:`scale_model` otherwise.
    """
    k = standing_frame(trial)
    markers = trial.markers
    recorded = [
        label
        for label in _PELVIS_LABELS
        if label in markers.labels and np.isfinite(markers[label][k]).all()
    ]
    back = [label for label in recorded if label in ("LPSI", "RPSI", "SACR")]
    if not ({"LASI", "RASI"} <= set(recorded) and back):
        raise InputError(
            "markers",
            f"only {len(recorded)} pelvis marker(s) found ({', '.join(recorded) or 'none'}) "
            "in the walk's fullest frame; scaling without a static trial needs LASI, RASI and "
            "LPSI/RPSI or SACR",
            "give a static trial (--static), or check the pelvis labels (--marker-set)",
            trial.source,
        )
    frame = MarkerTrajectories(
        markers.labels,
        markers.positions_m[k : k + 1],
        markers.rate_hz,
        float(markers.time_s[k]),
    )
    single = dataclasses.replace(trial, markers=frame, model_outputs={})
    options.setdefault("neutral_weight_m_per_rad", WALK_NEUTRAL_WEIGHT_M_PER_RAD)
    result = scale_model(single, sex=sex, mass_kg=mass_kg, height_m=height_m, **options)
    note = f"scaled from frame {k} of the walk ({markers.time_s[k]:.3f} s): no static trial"
    model = dataclasses.replace(result.model, notes=result.model.notes + (note,))
    return dataclasses.replace(result, model=model, notes=(*result.notes, note))


_PELVIS_LABELS = ("LASI", "RASI", "LPSI", "RPSI", "SACR")

#: Landmark marker names of the joint centres (the hip ones are built by the model).
_LANDMARK = {"hip": "hip_joint_centre", "knee": "knee_joint_centre", "ankle": "ankle_joint_centre"}


def _with_landmarks_and_attachments(
    model: HumanModel, attach: Mapping[str, str], source: str | None
) -> HumanModel:
    tree = model.tree
    extra = []
    for side in SIDES:
        extra.append(Marker(f"knee_joint_centre_{side}", f"shank_{side}", (0.0, 0.0, 0.0)))
        extra.append(Marker(f"ankle_joint_centre_{side}", f"foot_{side}", (0.0, 0.0, 0.0)))
    existing = {m.name for m in tree.markers}
    for label, segment in attach.items():
        if not tree.has_segment(segment):
            raise InputError(
                "attach",
                f"marker {label!r}: unknown segment {segment!r}",
                "use one of " + ", ".join(s.name for s in tree.segments),
                source,
            )
        if label not in existing:
            extra.append(Marker(label, segment, (0.0, 0.0, 0.0), "attached"))
    extra = [m for m in extra if m.name not in existing]
    return dataclasses.replace(
        model, tree=dataclasses.replace(tree, markers=tree.markers + tuple(extra))
    )


def _zero_on_weighted_segments(model: HumanModel, weights: Mapping[str, float]):
    """Weight 0 for markers on segments all of whose weighted markers have weight 0."""
    tree = model.tree
    zero = {tree.marker(n).segment for n, w in weights.items() if w == 0 and _has(tree, n)}
    kept = {tree.marker(n).segment for n, w in weights.items() if w > 0 and _has(tree, n)}
    return {m.name: 0.0 for m in tree.markers if m.segment in zero - kept}


def _has(tree, name: str) -> bool:
    return any(m.name == name for m in tree.markers)


#: A marker farther than this from every segment's axis is not attached [m].
ATTACH_DISTANCE_M = 0.15


def _segment_axes(model: HumanModel, frames: np.ndarray) -> dict[str, tuple]:
    """Each segment's axis in the ground frame: (start, end) [m]. The end is its farthest
    child joint, or for a leaf its farthest marker or contact point."""
    tree = model.tree
    far = {}
    for segment in tree.segments:
        if segment.parent is not None:
            far.setdefault(segment.parent, []).append(segment.joint_position)
    for point in (*tree.markers, *tree.contact_points):
        if point.segment not in far or not any(s.parent == point.segment for s in tree.segments):
            far.setdefault(point.segment, []).append(point.position)
    axes = {}
    for k, segment in enumerate(tree.segments):
        ends = np.array(far.get(segment.name, [(0.0, 0.0, 0.0)]), dtype=float)
        end = ends[np.argmax(np.linalg.norm(ends, axis=1))]
        frame = frames[k]
        axes[segment.name] = (frame[:3, 3], frame[:3, 3] + frame[:3, :3] @ end)
    return axes


#: How far past a segment's distal joint, along its axis [m], a point may lie and still win
#: a near tie for that segment (:func:`nearest_segments`).
BEYOND_END_M = 0.02


def nearest_segments(
    model: HumanModel, q: np.ndarray, points: Mapping[str, np.ndarray]
) -> tuple[dict[str, str], list[str]]:
    """Assign each point to the segment whose axis (joint to joint) passes nearest, at pose
    ``q``. Within 1 cm of a tie the parent segment wins (a marker at the knee belongs to the
    thigh, as the epicondyles do), unless the point lies more than :data:`BEYOND_END_M` past
    the parent's distal joint along its axis (a calcaneus marker below the ankle belongs to
    the foot, not the shank). Points farther than :data:`ATTACH_DISTANCE_M` from every axis
    are returned apart."""
    tree = model.tree
    frames = np.asarray(ModelFunctions(model).segment_frames(q)).reshape(-1, 4, 4)
    axes = _segment_axes(model, frames)
    assigned, skipped = {}, []
    for label, point in points.items():
        distances, beyond = {}, {}
        for name, (start, end) in axes.items():
            direction = end - start
            length2 = direction @ direction
            along = 0.0 if length2 == 0 else (point - start) @ direction / length2
            t = np.clip(along, 0, 1)
            distances[name] = float(np.linalg.norm(point - (start + t * direction)))
            beyond[name] = float((along - 1.0) * np.sqrt(length2))
        ranked = sorted(distances, key=distances.get)
        if distances[ranked[0]] > ATTACH_DISTANCE_M:
            skipped.append(label)
            continue
        tied = [n for n in ranked if distances[n] - distances[ranked[0]] < 0.01]
        tied = [n for n in tied if beyond[n] <= BEYOND_END_M] or tied
        best = tied[0]
        parent = tree.segment(best).parent
        if parent in tied:
            best = parent
        assigned[label] = best
    return assigned, skipped


def _placed_markers(
    model: HumanModel, q: np.ndarray, targets: Mapping[str, np.ndarray]
) -> HumanModel:
    """Every skin marker with a target moved to it, in its segment's frame at pose ``q``."""
    tree = model.tree
    frames = np.asarray(ModelFunctions(model).segment_frames(q)).reshape(-1, 4, 4)
    index = {s.name: k for k, s in enumerate(tree.segments)}
    markers = []
    for marker in tree.markers:
        if marker.group == "landmark" or marker.name not in targets:
            markers.append(marker)
            continue
        frame = frames[index[marker.segment]]
        local = frame[:3, :3].T @ (targets[marker.name] - frame[:3, 3])
        markers.append(dataclasses.replace(marker, position=tuple(float(v) for v in local)))
    return dataclasses.replace(model, tree=dataclasses.replace(tree, markers=tuple(markers)))

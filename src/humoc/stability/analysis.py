"""Stability and gait analysis of one motion, with what can and cannot be computed.

:class:`MotionData` gathers what the measures need from any source (a motion-capture trial,
an inverse-kinematics result); :func:`analyze_motion` computes every measure the data allow
and, for each one it cannot compute, says why in ``GaitAnalysis.unavailable``. Nothing here
fails because a force plate, a foot on a plate or a model is missing.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.mocap import (
    ForcePlateRecord,
    GaitEvent,
    MarkerTrajectories,
    Side,
    Trial,
    detect_gait_events,
)
from humoc.mocap import low_pass as mocap_low_pass
from humoc.model import HumanModel
from humoc.stability.contact import (
    LOAD_THRESHOLD_N,
    SIDES,
    FootLoad,
    assign_plates,
    estimated_centre_of_pressure,
    foot_loads,
    footprint,
    in_stance,
    stance_intervals,
)
from humoc.stability.gait import (
    GaitParameters,
    HeelStrikeEnergy,
    PendulumBase,
    PostImpact,
    gait_parameters,
    heel_strike_base,
    heel_strike_energies,
    interpolate,
    steps_from_events,
    support_phase_energy,
)
from humoc.stability.ground_points import (
    centre_of_pressure,
    centroidal_moment_pivot,
    zero_moment_point,
)
from humoc.stability.pendulum import (
    GRAVITY,
    capture_point,
    eigenfrequency,
    foot_placement_estimator,
    ground_projection,
    largest_stable_impulse,
)
from humoc.stability.support import convex_hull, margin_of_stability
from humoc.stability.whole_body import (
    SEGMENT_COM_PREFIX,
    CentroidalFunctions,
    differentiate,
    with_segment_com_markers,
)

#: Cut-off [Hz] of the zero-lag 4th-order Butterworth low-pass applied to the COM before it is
#: differentiated (6 Hz, the usual cut-off for gait kinematics, Winter 2009, Biomechanics and
#: Motor Control of Human Movement, §2.2.4).
COM_CUTOFF_HZ = 6.0

#: Marker names tried, in order, for each foot's heel and toe ({S} = L or R).
HEEL_MARKERS = ("{S}HEE", "{S}HEEL", "{S}_HEEL", "{S}CAL")
TOE_MARKERS = ("{S}TOE", "{S}MT2", "{S}_TOE", "{S}MH2", "{S}MT1")
PELVIS_MARKERS = ("LASI", "RASI", "LPSI", "RPSI")


@dataclass(frozen=True)
class MotionData:
    """What the stability measures need, on one time base; any part may be missing.

    Attributes:
        time_s: (n,) absolute times [s].
        com_m: (n, 3) whole-body COM [m] or None; ``com_source`` says where it came from.
        pelvis_com_m: (n, 3) pelvis COM (or pelvis centre) for Table 5.4, or None.
        heel_m, toe_m: side -> (n, 3) heel and toe points [m] (markers or contact points).
        footprints_m: side -> (n, k, 3) contact points of each foot, if known (else the
            heel-toe rectangle of :func:`humoc.stability.contact.footprint` is used).
        events: gait events; force_plates: plate records in the internal frame.
        angular_momentum_rate_nm: (n, 3) dH_com/dt for the ZMP, or None.
        com_acceleration_m_s2: (n, 3) or None (then differentiated from the COM).
        com_velocity_m_s: (n, 3) or None; when given (a model motion, already smooth) the COM
            is used as it is, else it is low-passed and differentiated.
        angular_momentum_nms: (n, 3) about the COM; centroidal_inertia_kgm2: (n, 3, 3) about
            the COM: used by the foot placement estimator when known (else a point mass).
        reference_com_m: (n, 3) another estimate of the COM (e.g. the file's CentreOfMass
            next to a model COM) to compare with, or None.
    """

    source: str
    time_s: np.ndarray
    com_m: np.ndarray | None = None
    com_source: str = ""
    pelvis_com_m: np.ndarray | None = None
    pelvis_source: str = ""
    heel_m: Mapping[Side, np.ndarray] = field(default_factory=dict)
    toe_m: Mapping[Side, np.ndarray] = field(default_factory=dict)
    footprints_m: Mapping[Side, np.ndarray] = field(default_factory=dict)
    events: tuple[GaitEvent, ...] = ()
    force_plates: tuple[ForcePlateRecord, ...] = ()
    mass_kg: float | None = None
    height_m: float | None = None
    angular_momentum_rate_nm: np.ndarray | None = None
    com_acceleration_m_s2: np.ndarray | None = None
    com_velocity_m_s: np.ndarray | None = None
    angular_momentum_nms: np.ndarray | None = None
    centroidal_inertia_kgm2: np.ndarray | None = None
    reference_com_m: np.ndarray | None = None
    reference_com_source: str = ""
    notes: tuple[str, ...] = ()


def _find_marker(trial: Trial, patterns, side: Side | None = None):
    letter = "" if side is None else ("L" if side is Side.LEFT else "R")
    for pattern in patterns:
        name = pattern.format(S=letter)
        if name in trial.markers.labels:
            values = trial.markers[name]
            if np.isfinite(values).any():
                return name, values
    return None, None


def motion_from_trial(
    trial: Trial, pelvis_com_fallback: bool = True, detect_events: bool = True
) -> MotionData:
    """MotionData from a trial's markers, model-output CentreOfMass, plates and events.

    The COM is the capture software's ``CentreOfMass`` model output if the file has one; the
    pelvis centre for Table 5.4 is the mean of the ASIS and PSIS markers. Without a stored
    COM the pelvis centre stands in for it (the pelvis approximation of §5.3.3) unless
    ``pelvis_com_fallback`` is False; the COM comparison is then not available. A trial
    without events gets those of :func:`humoc.mocap.detect_gait_events` unless
    ``detect_events`` is False.
    """
    time = trial.markers.time_s
    notes = []
    heel, toe = {}, {}
    for side in SIDES:
        name, values = _find_marker(trial, HEEL_MARKERS, side)
        if name:
            heel[side] = values
        name, values = _find_marker(trial, TOE_MARKERS, side)
        if name:
            toe[side] = values
    com, com_source = None, ""
    stored = trial.model_outputs.get("CentreOfMass")
    if stored is not None and np.isfinite(stored).any():
        com, com_source = np.asarray(stored, dtype=float), "file CentreOfMass"
    pelvis, pelvis_source = None, ""
    if all(m in trial.markers.labels for m in PELVIS_MARKERS):
        pelvis = np.mean([trial.markers[m] for m in PELVIS_MARKERS], axis=0)
        pelvis_source = "mean of " + "/".join(PELVIS_MARKERS)
    if com is None and pelvis is not None and pelvis_com_fallback:
        com, com_source = pelvis, f"pelvis centre ({pelvis_source}), the approximation of §5.3.3"
        pelvis, pelvis_source = None, ""
        notes.append("no CentreOfMass in the file: the COM is approximated by the pelvis centre")
    events = tuple(trial.events)
    if not events and detect_events:
        events = tuple(detect_gait_events(trial))
        if events:
            sources = sorted({e.source for e in events})
            notes.append(f"no events in the file: {len(events)} detected ({', '.join(sources)})")
    return MotionData(
        source=trial.source,
        time_s=time,
        com_m=com,
        com_source=com_source,
        pelvis_com_m=pelvis,
        pelvis_source=pelvis_source,
        heel_m=heel,
        toe_m=toe,
        events=events,
        force_plates=tuple(trial.force_plates),
        mass_kg=trial.mass_kg,
        height_m=trial.height_m,
        notes=tuple(notes),
    )


def motion_from_model(
    model: HumanModel,
    q,
    time_s,
    events=(),
    force_plates=(),
    source: str = "model motion",
    cutoff_hz: float | None = COM_CUTOFF_HZ,
) -> MotionData:
    """MotionData from a model motion q(t) (e.g. inverse kinematics), with events and plates.

    The COM is the model's (eq. 4.1 over its segments), the pelvis COM that of its pelvis
    segment (Table 5.4); heel, toe and footprints are the foot contact points (heel, hallux,
    meta5); the COM velocity and acceleration and the angular momentum rate about the COM (for
    the ZMP) come from :class:`CentroidalFunctions` with qdot and qddot differentiated (second-
    order central differences) from q after the low-pass.
    """
    t = np.asarray(time_s, dtype=float)
    q = np.asarray(q, dtype=float)
    rate = 1.0 / np.median(np.diff(t))
    smooth = low_pass(q, rate, cutoff_hz) if cutoff_hz else q
    qdot = differentiate(smooth, t)
    qddot = differentiate(qdot, t)
    functions = ModelFunctions(with_segment_com_markers(model.tree))
    n = t.size
    com = np.asarray(functions.centre_of_mass.map(n)(smooth.T)).T
    points = np.asarray(functions.marker_positions.map(n)(smooth.T)).reshape(3, n, -1)

    def point(name):
        return points[:, :, functions.point_index(name)].T

    names = set(functions.point_names)
    heel = {s: point(f"heel_{s}") for s in SIDES if f"heel_{s}" in names}
    toe = {s: point(f"hallux_{s}") for s in SIDES if f"hallux_{s}" in names}
    prints = {
        s: np.stack([point(f"{c}_{s}") for c in ("heel", "hallux", "meta5")], axis=1)
        for s in SIDES
        if {f"heel_{s}", f"hallux_{s}", f"meta5_{s}"} <= names
    }
    pelvis_name = SEGMENT_COM_PREFIX + model.tree.segments[0].name
    centroidal = CentroidalFunctions(functions)
    rate_of_momentum = np.asarray(
        centroidal.angular_momentum_rate.map(n)(smooth.T, qdot.T, qddot.T)
    ).T
    acceleration = np.asarray(centroidal.com_acceleration.map(n)(smooth.T, qdot.T, qddot.T)).T
    velocity = np.asarray(centroidal.com_velocity.map(n)(smooth.T, qdot.T)).T
    momentum = np.asarray(centroidal.angular_momentum.map(n)(smooth.T, qdot.T)).T
    inertia = np.asarray(centroidal.centroidal_inertia.map(n)(smooth.T)).reshape(3, n, 3)
    inertia = np.transpose(inertia, (1, 0, 2))
    return MotionData(
        source=source,
        time_s=t,
        com_m=com,
        com_source=f"model {model.name} (eq. 4.1)",
        pelvis_com_m=point(pelvis_name),
        pelvis_source=f"COM of the model's {model.tree.segments[0].name} segment",
        heel_m=heel,
        toe_m=toe,
        footprints_m=prints,
        events=tuple(events),
        force_plates=tuple(force_plates),
        mass_kg=model.tree.total_mass_kg,
        height_m=model.subject.height_m,
        angular_momentum_rate_nm=rate_of_momentum,
        com_acceleration_m_s2=acceleration,
        com_velocity_m_s=velocity,
        angular_momentum_nms=momentum,
        centroidal_inertia_kgm2=inertia,
    )


def low_pass(values, rate_hz: float, cutoff_hz: float = COM_CUTOFF_HZ) -> np.ndarray:
    """Zero-lag Butterworth low-pass of (n, k) samples along time, by
    :func:`humoc.mocap.low_pass` (-3 dB at ``cutoff_hz`` after both passes, each finite run
    filtered on its own); the columns are packed three by three as pseudo-markers."""
    values = np.asarray(values, dtype=float)
    n, k = values.shape
    padded = np.zeros((n, 3 * -(-k // 3)))
    padded[:, :k] = values
    packed = MarkerTrajectories(
        tuple(f"c{i}" for i in range(padded.shape[1] // 3)), padded.reshape(n, -1, 3), rate_hz, 0.0
    )
    return mocap_low_pass(packed, cutoff_hz).positions_m.reshape(n, -1)[:, :k]


@dataclass(frozen=True)
class ComComparison:
    """Table 5.4: r_com,real - r_com,pelv per axis, mean, std, min, max, RMS [m].

    Also used for any two COM estimates: ``com_source`` minus ``pelvis_source``.
    """

    mean_m: np.ndarray
    std_m: np.ndarray
    min_m: np.ndarray
    max_m: np.ndarray
    rms_m: np.ndarray
    n_samples: int
    com_source: str
    pelvis_source: str


def compare_com(com_m, pelvis_com_m, com_source="", pelvis_source="") -> ComComparison:
    """Deviation of the weighted-sum COM from the pelvis COM (Table 5.4 layout), NaN-aware."""
    deviation = np.asarray(com_m, float) - np.asarray(pelvis_com_m, float)
    deviation = deviation[np.isfinite(deviation).all(axis=1)]
    return ComComparison(
        deviation.mean(axis=0),
        deviation.std(axis=0),
        deviation.min(axis=0),
        deviation.max(axis=0),
        np.sqrt((deviation**2).mean(axis=0)),
        len(deviation),
        com_source,
        pelvis_source,
    )


@dataclass(frozen=True)
class GaitAnalysis:
    """Every measure that could be computed for one motion, and why the others could not.

    Time series are (n, 3) ground points or (n,) values on ``time_s``; NaN where undefined.
    ``unavailable`` maps a measure's name to the reason it was not computed.
    """

    source: str
    time_s: np.ndarray
    com_m: np.ndarray | None
    com_velocity_m_s: np.ndarray | None
    gcom_m: np.ndarray | None
    capture_point_m: np.ndarray | None
    omega0_1_s: np.ndarray | None
    centre_of_pressure_m: np.ndarray | None
    ground_reaction_force_n: np.ndarray | None
    centroidal_moment_pivot_m: np.ndarray | None
    zero_moment_point_m: np.ndarray | None
    margin_of_stability_m: np.ndarray | None
    largest_impulse_n_s: np.ndarray | None
    foot_placement_estimator_m: dict[float, np.ndarray]
    gait: GaitParameters | None
    heel_strikes: tuple[HeelStrikeEnergy, ...]
    orbital_energy: np.ndarray | None
    supporting_side: np.ndarray | None
    footprints_m: tuple[tuple[Side, float, np.ndarray], ...]
    com_comparison: ComComparison | None
    reference_com_comparison: ComComparison | None
    plate_assignment: dict[str, str]
    com_source: str
    post_impact: PostImpact
    pendulum_base: PendulumBase
    unavailable: dict[str, str]
    notes: tuple[str, ...]


class _FootBase:
    """Pendulum base per foot: its measured CoP where a plate carries it, else from markers;
    at the edge of a contact, the nearest known sample within ``NEAREST_S``."""

    NEAREST_S = 0.03

    def __init__(self, motion: MotionData, loads: Mapping[Side, FootLoad], intervals):
        self.time = motion.time_s
        self.measured = {side: load.centre_of_pressure_m for side, load in loads.items()}
        self.estimated = {}
        for side in SIDES:
            if side in motion.heel_m and side in motion.toe_m:
                self.estimated[side] = estimated_centre_of_pressure(
                    motion.heel_m[side], motion.toe_m[side], intervals[side], self.time
                )

    def __call__(self, side: Side, at) -> tuple[np.ndarray, list[str]]:
        at = np.asarray(at, dtype=float)
        points = np.full((at.size, 3), np.nan)
        sources = ["none"] * at.size
        for label, table in (("markers", self.estimated), ("force plate", self.measured)):
            if side not in table:
                continue
            values = table[side]
            finite = np.isfinite(values).all(axis=1).astype(float)
            # a sample counts only if both neighbours used in the interpolation are finite
            ok = np.interp(at, self.time, finite, left=0, right=0) > 1 - 1e-9
            if ok.any():
                points[ok] = interpolate(self.time, np.nan_to_num(values), at[ok])
                for k in np.flatnonzero(ok):
                    sources[k] = label
            # at a contact's first instant (a heel strike) take the nearest known sample
            known = np.flatnonzero(finite > 0)
            for k in np.flatnonzero(~ok):
                if known.size:
                    nearest = known[np.argmin(np.abs(self.time[known] - at[k]))]
                    if abs(self.time[nearest] - at[k]) <= self.NEAREST_S:
                        points[k] = values[nearest]
                        sources[k] = label
        return points, sources


def _foot_placement(motion: MotionData, com, velocity, k: int, gravity: float):
    """FPE (4.32) at sample k: with the body's inertia and angular momentum about the axis
    z x u when the motion has them (a model motion), else for a point mass."""
    if motion.centroidal_inertia_kgm2 is None or motion.angular_momentum_nms is None:
        return foot_placement_estimator(com, velocity, gravity)
    speed = np.hypot(velocity[0], velocity[1])
    if not speed > 0:
        return foot_placement_estimator(com, velocity, gravity)
    axis = np.array([-velocity[1], velocity[0], 0.0]) / speed  # z x u
    return foot_placement_estimator(
        com,
        velocity,
        gravity,
        centroidal_inertia_kgm2=float(axis @ motion.centroidal_inertia_kgm2[k] @ axis),
        angular_momentum_nms=float(motion.angular_momentum_nms[k] @ axis),
        mass_kg=motion.mass_kg,
    )


def analyze_motion(
    motion: MotionData,
    post_impact: PostImpact = PostImpact.HEEL_STRIKE,
    pendulum_base: PendulumBase = PendulumBase.HEEL_STRIKE_LOCATION,
    omega0_1_s: float | None = None,
    com_cutoff_hz: float | None = COM_CUTOFF_HZ,
    gravity: float = GRAVITY,
) -> GaitAnalysis:
    """Compute every measure ``motion`` allows.

    Args:
        post_impact: when the post-impact state of a heel strike is taken (Table 5.6).
        pendulum_base: the LIPM base of each support phase (eq. 5.2, Fig. 5.18).
        omega0_1_s: a fixed eigenfrequency (4.25) for the capture point; default the current
            COM height, sqrt(g / r_com,z(t)).
        com_cutoff_hz: low-pass cut-off for the COM before differentiation (None: none).
    """
    t = np.asarray(motion.time_s, dtype=float)
    unavailable: dict[str, str] = {}
    notes = list(motion.notes)
    rate = 1.0 / np.median(np.diff(t))

    com = velocity = gcom = icp = omega = None
    if motion.com_m is None:
        reason = "no whole-body COM: no CentreOfMass output, pelvis markers or model"
        for name in (
            "com",
            "capture_point",
            "orbital_energy",
            "heel_strike_energy",
            "gait_velocity_and_foot_outreach",
            "margin_of_stability",
            "centroidal_moment_pivot",
            "zero_moment_point",
            "foot_placement_estimator",
            "com_comparison",
        ):
            unavailable[name] = reason
    else:
        com = np.asarray(motion.com_m, dtype=float)
        if motion.com_velocity_m_s is not None:
            velocity = np.asarray(motion.com_velocity_m_s, dtype=float)
        else:
            if com_cutoff_hz:
                com = low_pass(com, rate, com_cutoff_hz)
            velocity = differentiate(com, t)
        gcom = ground_projection(com)
        omega = np.full(t.size, omega0_1_s) if omega0_1_s else eigenfrequency(com[:, 2], gravity)
        icp = capture_point(com, velocity, omega)

    events = tuple(motion.events)
    intervals = {side: stance_intervals(events, side, t[0], t[-1]) for side in SIDES}
    if not events:
        for name in (
            "gait_parameters",
            "orbital_energy",
            "heel_strike_energy",
            "margin_of_stability",
            "footprints",
        ):
            unavailable.setdefault(name, "no gait events in the recording")

    # force plates: per-foot loads, total ground reaction where every foot in stance is carried
    loads: dict[Side, FootLoad] = {}
    assignment: dict[str, Side] = {}
    cop = grf = cmp_ = None
    feet = {
        s: 0.5 * (motion.heel_m[s] + motion.toe_m[s])
        for s in SIDES
        if s in motion.heel_m and s in motion.toe_m
    }
    if not motion.force_plates:
        unavailable["centre_of_pressure"] = "no force plates in the recording"
        unavailable["centroidal_moment_pivot"] = unavailable.get(
            "centroidal_moment_pivot", "no force plates in the recording"
        )
    else:
        assignment = assign_plates(motion.force_plates, feet, t)
        loads = foot_loads(motion.force_plates, assignment, t)
        force = sum((load.force_n for load in loads.values()), np.zeros((t.size, 3)))
        moment = sum((load.moment_nm for load in loads.values()), np.zeros((t.size, 3)))
        carried = force[:, 2] > LOAD_THRESHOLD_N
        for side in SIDES:
            stance = in_stance(intervals[side], t) if events else np.zeros(t.size, bool)
            on_plate = loads[side].loaded if side in loads else np.zeros(t.size, bool)
            carried &= ~stance | on_plate
        if not carried.any():
            unavailable["centre_of_pressure"] = (
                "no sample with every foot in stance on a force plate"
            )
        else:
            cop = centre_of_pressure(force, moment)
            cop[~carried] = np.nan
            grf = np.where(carried[:, None], force, np.nan)
            share = carried.mean()
            notes.append(
                f"whole-body CoP and ground reaction known on {100 * share:.0f}% of the samples "
                "(elsewhere a foot in stance is off the plates)"
            )
            if com is not None:
                cmp_ = centroidal_moment_pivot(com, grf)
        for side in SIDES:
            if side not in loads:
                notes.append(f"no force plate carries the {side} foot: its CoP is estimated")

    zmp = None
    if com is not None:
        if motion.angular_momentum_rate_nm is None or motion.mass_kg is None:
            unavailable["zero_moment_point"] = (
                "needs the angular momentum about the COM: give a model motion (IK result)"
            )
        else:
            acceleration = motion.com_acceleration_m_s2
            if acceleration is None:
                acceleration = differentiate(velocity, t)
            zmp = zero_moment_point(
                com, acceleration, motion.angular_momentum_rate_nm, motion.mass_kg, gravity
            )

    footprints = []
    for side in SIDES:
        if side not in motion.heel_m or side not in motion.toe_m:
            unavailable.setdefault(
                f"footprints_{side}", f"no heel or toe marker of the {side} foot"
            )
            continue
        for a, b in intervals[side]:
            k = int(np.argmin(np.abs(t - 0.5 * (a + b))))
            if side in motion.footprints_m:
                outline = convex_hull(motion.footprints_m[side][k])
            else:
                outline = footprint(motion.heel_m[side][k], motion.toe_m[side][k])
            footprints.append((side, float(a), outline))

    mos = impulse = None
    if com is not None and events and footprints:
        mos = np.full(t.size, np.nan)
        for k in range(t.size):
            polygons = []
            for side in SIDES:
                if not in_stance(intervals[side], t[k : k + 1])[0]:
                    continue
                if side in motion.footprints_m:
                    polygons.append(np.asarray(motion.footprints_m[side][k])[:, :2])
                elif side in motion.heel_m and side in motion.toe_m:
                    polygons.append(footprint(motion.heel_m[side][k], motion.toe_m[side][k]))
            if polygons:
                hull = convex_hull(np.concatenate(polygons))
                mos[k] = margin_of_stability(icp[k], velocity[k], hull)
        impulse = largest_stable_impulse(mos, omega, motion.mass_kg or 1.0)
        if motion.mass_kg is None:
            notes.append("largest impulse given per unit mass (no body mass in the recording)")

    gait = None
    energies: tuple[HeelStrikeEnergy, ...] = ()
    energy = support = None
    fpe: dict[float, np.ndarray] = {}
    if pendulum_base is PendulumBase.HEEL_STRIKE_LOCATION:
        base = heel_strike_base(events, t, motion.heel_m)
    else:
        base = _FootBase(motion, loads, intervals)
    missing_heels = [str(s) for s in SIDES if s not in motion.heel_m]
    if events:
        if missing_heels:
            unavailable["gait_parameters"] = (
                f"no heel marker of the {', '.join(missing_heels)} foot"
            )
        else:
            gait = gait_parameters(events, t, com, velocity, motion.heel_m)
    if events and com is not None:
        energies = tuple(heel_strike_energies(events, t, com, velocity, base, post_impact, gravity))
        energy, support, _ = support_phase_energy(events, t, com, velocity, base, gravity)
        for step in steps_from_events(events):
            k = int(np.searchsorted(t, step.heel_strike_s)) - 1  # last sample before contact
            if 0 <= k < t.size:
                fpe[step.heel_strike_s] = _foot_placement(motion, com[k], velocity[k], k, gravity)
        if not steps_from_events(events):
            unavailable["heel_strike_energy"] = "no heel strike follows one of the other foot"
    comparison = None
    if com is not None and motion.pelvis_com_m is not None:
        comparison = compare_com(
            motion.com_m, motion.pelvis_com_m, motion.com_source, motion.pelvis_source
        )
    elif com is not None:
        unavailable["com_comparison"] = (
            "needs both a whole-body COM (file CentreOfMass or model) and a pelvis COM"
        )

    reference = None
    if motion.com_m is not None and motion.reference_com_m is not None:
        reference = compare_com(
            motion.com_m, motion.reference_com_m, motion.com_source, motion.reference_com_source
        )
    return GaitAnalysis(
        source=motion.source,
        time_s=t,
        com_m=com,
        com_velocity_m_s=velocity,
        gcom_m=gcom,
        capture_point_m=icp,
        omega0_1_s=omega,
        centre_of_pressure_m=cop,
        ground_reaction_force_n=grf,
        centroidal_moment_pivot_m=cmp_,
        zero_moment_point_m=zmp,
        margin_of_stability_m=mos,
        largest_impulse_n_s=impulse,
        foot_placement_estimator_m=fpe,
        gait=gait,
        heel_strikes=energies,
        orbital_energy=energy,
        supporting_side=support,
        footprints_m=tuple(footprints),
        com_comparison=comparison,
        reference_com_comparison=reference,
        plate_assignment={k: str(v) for k, v in assignment.items()},
        com_source=motion.com_source,
        post_impact=post_impact,
        pendulum_base=pendulum_base,
        unavailable=unavailable,
        notes=tuple(notes),
    )

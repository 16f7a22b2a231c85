"""A synthetic gait trial made by humoc itself: walking of the 34-DoF gait model, its
Plug-in-Gait markers, force plates and gait events, written as C3D (no recorded data needed).

The motion (thesis §5.1 model, Appendix B DoFs) is built from smooth periodic joint-angle
patterns over the gait cycle phase ``phi`` (0 = right heel strike; the left side lags by half
a cycle): hip flexion 31 deg at heel strike to 12 deg extension, knee flexion with a 17 deg
loading bump and a 60 deg swing peak, pelvis tilt/roll/yaw, trunk counter-rotation, arm swing
opposite the legs. The ankle angles are not prescribed but solved so that the foot has the
orientation ``Rz(toe_out) Ry(pitch(phi))``: flat (pitch 0) from foot flat (8 % of the cycle)
to heel off (40 %), rolling on the heel before and on the hallux after, toe off at 60 %.
The pelvis translation is then chosen so that the stance foot's rolling point (heel, then
hallux) stays where it touched down; in double support it is blended smoothly from the
trailing to the leading foot, so the feet slip only by the small mismatch of the two legs
(reported as :attr:`SyntheticWalk.foot_slip_m`). The cycle duration is set so the pelvis
advances at the requested mean speed.

Ground reactions are a simple model: the vertical force is ``m (a_com,z + g)`` with the
model's COM acceleration (low-passed at 8 Hz), shared between the feet (all on the stance
foot, a smooth hand-over in double support); the centre of pressure rolls from the heel to the
hallux over each stance; each foot's shear points along the line from its centre of pressure
to the COM (``F_xy = F_z (c_xy - p_xy) / c_z``: the CMP of eq. 4.12 at the CoP); a
small free moment. Plates (type 2: Fx Fy Fz Mx My Mz at the plate centre)
lie under three consecutive steps in the middle of the trial.

Files (:func:`write_synthetic_trial`): ``walk.c3d`` (points in mm with 1 mm noise and a few
gaps, analog plate channels with FORCE_PLATFORM parameters, EVENT group, PROCESSING
Bodymass/Height/Gender), ``static.c3d`` (standing), ``walk_truth.mot`` (the joint angles that made
the markers, degrees, OpenSim storage).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import ezc3d
import numpy as np
from scipy.signal import butter, sosfiltfilt

from humoc.anthropometry import Subject, preset
from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.mocap.opensim_files import write_storage
from humoc.mocap.trial import EventKind, ForcePlateRecord, GaitEvent, Side
from humoc.model import DofKind, HumanModel, build_gait_model

#: Gait-cycle phases of the stance events of each foot (fraction of the cycle).
FOOT_FLAT_PHASE, HEEL_OFF_PHASE, TOE_OFF_PHASE = 0.08, 0.40, 0.60
#: Force-plate size along x and y [m] (a common 500 mm x 400 mm plate).
PLATE_SIZE_M = (0.5, 0.4)
_SIDES = (Side.RIGHT, Side.LEFT)
_LAG = {"right": 0.0, "left": 0.5}
_SIGN = {"right": -1.0, "left": 1.0}
#: Foot pitch knots over the cycle (phase, pitch [rad]; positive toe down).
_PITCH_KNOTS = (
    (0.0, -0.30),
    (FOOT_FLAT_PHASE, 0.0),
    (HEEL_OFF_PHASE, 0.0),
    (TOE_OFF_PHASE, 0.55),
    (0.72, 0.45),
    (0.88, 0.05),
    (1.0, -0.30),
)
_TOE_OUT_RAD = 0.10
#: Fraction of the cycle over which a heel's landing height mismatch fades out.
_LANDING_SETTLE = 0.05
#: Hip flexion knots over the cycle (phase, degrees; extension negative).
_HIP_KNOTS_DEG = ((0.0, 30.0), (0.52, -11.0), (0.87, 33.0), (1.0, 30.0))
#: Knee flexion knots over the cycle (phase, degrees).
_KNEE_KNOTS_DEG = (
    (0.0, 5.0),
    (0.15, 18.0),
    (0.40, 5.0),
    (0.60, 40.0),
    (0.72, 62.0),
    (0.88, 25.0),
    (1.0, 5.0),
)


@dataclass(frozen=True)
class SyntheticWalk:
    """A generated walk at the analog rate and its samples at the marker rate.

    Attributes:
        model: the gait model that walked.
        time_s: (n,) marker frame times [s] (first frame at 0).
        q: (n, nq) joint angles and pelvis translation [m, rad] at the marker frames.
        marker_labels: Plug-in-Gait labels.
        markers_m: (n, m, 3) exact marker positions [m].
        plates: the force plates' records at the analog rate (the truth written to the file).
        plate_corners_m: per plate (4, 3) corners [m].
        events: heel strikes and toe offs inside the trial.
        foot_slip_m: largest displacement of a stance foot's rolling point while it bears
            weight [m].
        cycle_s: gait cycle duration [s]; ``speed_m_s``: mean pelvis speed [m/s].
        analog_rate_hz: plate sampling rate [Hz].
    """

    model: HumanModel
    time_s: np.ndarray
    q: np.ndarray
    marker_labels: tuple[str, ...]
    markers_m: np.ndarray
    plates: tuple[ForcePlateRecord, ...]
    events: tuple[GaitEvent, ...]
    foot_slip_m: float
    cycle_s: float
    speed_m_s: float
    analog_rate_hz: float

    @property
    def rate_hz(self) -> float:
        return 1.0 / (self.time_s[1] - self.time_s[0])


def _knots(phi, knots):
    """Cosine interpolation through knots (zero slope at each): C1 and periodic."""
    phi = np.asarray(phi) % 1.0
    out = np.zeros_like(phi)
    for (a, va), (b, vb) in zip(knots[:-1], knots[1:], strict=True):
        inside = (phi >= a) & (phi < b)
        s = (phi[inside] - a) / (b - a)
        out[inside] = va + (vb - va) * 0.5 * (1.0 - np.cos(np.pi * s))
    return out


def foot_pitch(phi) -> np.ndarray:
    """Foot pitch [rad] (positive toe down) over the cycle phase of that foot."""
    return _knots(phi, _PITCH_KNOTS)


def joint_pattern(model: HumanModel, phase: np.ndarray) -> np.ndarray:
    """(n, nq) joint angles [rad] at right-foot cycle phases ``phase``; pelvis translation
    and ankles zero (the ankles and translation follow from the feet)."""
    names = model.dof_names
    q = np.zeros((phase.size, len(names)))

    def put(name, values):
        q[:, names.index(name)] = values

    two_pi = 2.0 * np.pi
    put("pelvis_rotY", 0.13 + 0.02 * np.cos(2 * two_pi * phase))
    put("pelvis_rotX", 0.04 * np.sin(2 * two_pi * phase))
    yaw = 0.08 * np.cos(two_pi * phase)
    put("pelvis_rotZ", yaw)
    put("middle_trunk_rotY", -0.11 - 0.02 * np.cos(2 * two_pi * phase))
    put("middle_trunk_rotX", -0.5 * 0.04 * np.sin(2 * two_pi * phase))
    put("middle_trunk_rotZ", -1.5 * yaw)
    put("head_rotZ", 0.5 * yaw)
    for side in _SIDES:
        phi = (phase - _LAG[side]) % 1.0
        sign = _SIGN[side]
        flexion = np.radians(_knots(phi, _HIP_KNOTS_DEG))
        put(f"hip_{side}_rotY", -flexion)
        put(f"hip_{side}_rotX", -sign * (0.03 + 0.03 * np.cos(two_pi * (phi - 0.2))))
        put(f"hip_{side}_rotZ", -yaw)
        put(f"knee_{side}_rotY", np.radians(_knots(phi, _KNEE_KNOTS_DEG)))
        swing = np.cos(two_pi * (phi + 0.05))
        put(f"shoulder_{side}_rotY", 0.05 + 0.25 * swing)
        put(f"shoulder_{side}_rotX", sign * 0.2)
        put(f"shoulder_{side}_rotZ", -sign * 0.1)
        put(f"elbow_{side}_rotY", -0.45 + 0.15 * swing)
    return q


def _cardan_yxz(rotation: np.ndarray) -> np.ndarray:
    """Angles (a, b, c) with rotation = Ry(a) Rx(b) Rz(c), for (n, 3, 3) rotations."""
    a = np.arctan2(rotation[:, 0, 2], rotation[:, 2, 2])
    b = np.arcsin(np.clip(-rotation[:, 1, 2], -1.0, 1.0))
    c = np.arctan2(rotation[:, 1, 0], rotation[:, 1, 1])
    return np.stack([a, b, c], axis=1)


def _rot_y(angle):
    c, s = np.cos(angle), np.sin(angle)
    r = np.zeros((angle.size, 3, 3))
    r[:, 0, 0], r[:, 0, 2], r[:, 1, 1], r[:, 2, 0], r[:, 2, 2] = c, s, 1.0, -s, c
    return r


def _rot_z(angle: float):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class _Kinematics:
    """Batched forward kinematics of one model."""

    def __init__(self, model: HumanModel):
        self.functions = ModelFunctions(model)
        self.segments = [s.name for s in model.tree.segments]
        self.names = model.dof_names

    def frames(self, q: np.ndarray) -> np.ndarray:
        """(n, n_segments, 4, 4)."""
        f = self.functions.segment_frames.map(q.shape[0])
        stacked = np.asarray(f(q.T))  # (4 n_seg, 4 n)
        n_seg = len(self.segments)
        return stacked.reshape(n_seg, 4, q.shape[0], 4).transpose(2, 0, 1, 3)

    def points(self, q: np.ndarray) -> np.ndarray:
        """(n, n_points, 3) every marker and contact point."""
        f = self.functions.marker_positions.map(q.shape[0])
        return np.asarray(f(q.T)).reshape(3, -1, q.shape[0], order="F").transpose(2, 1, 0)

    def hallux_jacobian(self, side: Side):
        q = ca.SX.sym("q", len(self.names))
        point = self.functions.marker_positions(q)[:, self.functions.point_index(f"hallux_{side}")]
        return ca.Function("hallux", [q], [point, ca.jacobian(point, q)])

    def com(self, q: np.ndarray) -> np.ndarray:
        f = self.functions.centre_of_mass.map(q.shape[0])
        return np.asarray(f(q.T)).T


def _smooth(s):
    s = np.clip(s, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * s))


def synthetic_walk(
    subject: Subject | None = None,
    *,
    speed_m_s: float = 1.2,
    duration_s: float = 3.0,
    rate_hz: float = 100.0,
    analog_rate_hz: float = 1000.0,
) -> SyntheticWalk:
    """Generate the walk described in the module doc (deterministic, no noise).

    Args:
        subject: default the ``adult-male-average`` preset.
        speed_m_s: mean walking speed [m/s].
        duration_s: trial length [s] (at most about 3.3 s at 1.2 m/s: the pelvis must stay
            within Table B.1's +-2 m).
        rate_hz, analog_rate_hz: marker and plate rates [Hz]; their ratio must be an integer.
    """
    subject = subject or preset("adult-male-average")
    ratio = analog_rate_hz / rate_hz
    if not (speed_m_s > 0 and duration_s > 0 and ratio >= 1 and abs(ratio - round(ratio)) < 1e-9):
        raise InputError(
            "synthetic_walk", "speed, duration and rates", "positive, analog rate k x point rate"
        )
    model = build_gait_model(subject)
    kin = _Kinematics(model)
    n_analog = int(round(duration_s * analog_rate_hz))
    t = np.arange(n_analog) / analog_rate_hz
    # Geometry depends on the phase only: one pass on a unit cycle gives the stride length.
    stride = _stride_length(kin, model)
    cycle = stride / speed_m_s
    phase0 = 0.25
    phase = phase0 + t / cycle
    q, slip, anchors = _walk(kin, model, phase)
    # Start with the pelvis centred on the origin of x.
    names = model.dof_names
    ix = names.index("pelvis_transX")
    shift = -0.5 * (q[0, ix] + q[-1, ix])
    q[:, ix] += shift
    for a in anchors:
        a["position"][0] += shift
    com = kin.com(q)
    sos = butter(4, 8.0, fs=analog_rate_hz, output="sos")
    com_smooth = sosfiltfilt(sos, com, axis=0)
    acceleration = np.gradient(np.gradient(com_smooth, t, axis=0), t, axis=0)
    total_force = model.tree.total_mass_kg * (
        acceleration + np.array([0.0, 0.0, model.tree.gravity_m_s2])
    )
    points = kin.points(q)
    plates = _plates(kin, t, phase, points, com_smooth, total_force, anchors)
    step = int(round(ratio))
    labels = tuple(m.name for m in model.tree.markers if m.group == "plug-in-gait")
    columns = [kin.functions.point_index(label) for label in labels]
    events = []
    for side in _SIDES:
        phi = phase - _LAG[side]
        for k in range(int(np.floor(phi[0])), int(np.ceil(phi[-1])) + 1):
            for offset, kind in ((0.0, EventKind.HEEL_STRIKE), (TOE_OFF_PHASE, EventKind.TOE_OFF)):
                time = (k + offset + _LAG[side] - phase0) * cycle
                if t[0] < time < t[-1]:
                    events.append(GaitEvent(kind, Side(side), float(time), "synthetic"))
    return SyntheticWalk(
        model=model,
        time_s=t[::step].copy(),
        q=q[::step].copy(),
        marker_labels=labels,
        markers_m=points[::step][:, columns, :].copy(),
        plates=plates,
        events=tuple(sorted(events, key=lambda e: e.time_s)),
        foot_slip_m=slip,
        cycle_s=cycle,
        speed_m_s=(q[-1, ix] - q[0, ix]) / (t[-1] - t[0]),
        analog_rate_hz=analog_rate_hz,
    )


def _stride_length(kin: _Kinematics, model: HumanModel) -> float:
    phase = 0.25 + np.arange(0, 2000) / 1000.0  # two cycles
    q, _, _ = _walk(kin, model, phase)
    ix = model.dof_names.index("pelvis_transX")
    return (q[1000 + 500, ix] - q[500, ix]).item()


def _with_ankles(kin: _Kinematics, model: HumanModel, phase: np.ndarray) -> np.ndarray:
    q = joint_pattern(model, phase)
    frames = kin.frames(q)
    names = model.dof_names
    for side in _SIDES:
        shank = frames[:, kin.segments.index(f"shank_{side}"), :3, :3]
        pitch = foot_pitch(phase - _LAG[side])
        desired = _rot_z(_SIGN[side] * _TOE_OUT_RAD)[None] @ _rot_y(pitch)
        ankle = _cardan_yxz(np.transpose(shank, (0, 2, 1)) @ desired)
        for k, axis in enumerate("YXZ"):
            column = names.index(f"ankle_{side}_rot{axis}")
            low, high = model.tree.dofs[column].position_bounds
            # in swing the foot pitch gives way to the ankle's range (Table B.1)
            q[:, column] = np.clip(ankle[:, k], low + 0.02, high - 0.02)
    return q


def _walk(kin: _Kinematics, model: HumanModel, phase: np.ndarray):
    """Joint angles with the pelvis translation that keeps each stance foot in place.

    The pelvis follows the leading stance foot; in double support the trailing leg's knee,
    ankle pitch and hip roll are corrected (Gauss-Newton) so that its hallux stays on its
    anchor, and the correction fades out over the early swing."""
    q = _with_ankles(kin, model, phase)
    points = kin.points(q)  # pelvis translation zero: points = p + these
    index = kin.functions.point_index
    rolling = {
        side: {
            "heel": points[:, index(f"heel_{side}")],
            "hallux": points[:, index(f"hallux_{side}")],
        }
        for side in _SIDES
    }
    n = phase.size
    pelvis = np.zeros((n, 3))
    anchor = {}  # side -> {"point": "heel"|"hallux", "position": (3,), "start": index}
    anchors, double_support = [], []

    def stance_state(side, k):
        phi = (phase[k] - _LAG[side]) % 1.0
        if phi < HEEL_OFF_PHASE:
            return "heel"
        return "hallux" if phi < TOE_OFF_PHASE else None

    for side in _SIDES:
        point = stance_state(side, 0)
        if point is not None:
            position = rolling[side][point][0]
            anchor[side] = {"point": point, "position": np.array([position[0], position[1], 0.0])}
    for k in range(n):
        for side in _SIDES:
            point = stance_state(side, k)
            current = anchor.get(side)
            if point is None and current is not None:
                anchors.append({**current, "side": side, "end": k})
                del anchor[side]
            elif point is not None and current is None:
                other = anchor[_other(side)]  # heel strike where the trailing leg puts it
                p = other["position"] - rolling[_other(side)][other["point"]][k]
                landing = p + rolling[side]["heel"][k]
                anchor[side] = {
                    "point": "heel",
                    "position": np.array([landing[0], landing[1], 0.0]),
                    "start": k,
                    "offset": np.array([0.0, 0.0, landing[2]]),
                }
            elif point == "hallux" and current["point"] == "heel":
                p = current["position"] - rolling[side]["heel"][k]
                current["point"] = "hallux"
                current["position"] = p + rolling[side]["hallux"][k]
        lead = max(anchor, key=lambda s: anchor[s].get("start", -1))
        pelvis[k] = anchor[lead]["position"] - rolling[lead][anchor[lead]["point"]][k]
        if "offset" in anchor[lead]:  # the landing height mismatch fades over 5 % of the cycle
            settle = _smooth(((phase[k] - _LAG[lead]) % 1.0) / _LANDING_SETTLE)
            pelvis[k] += anchor[lead]["offset"] * (1.0 - settle)
        if len(anchor) == 2:
            trail = _other(lead)
            double_support.append((k, trail, anchor[trail]["position"].copy()))
    for side, current in anchor.items():
        anchors.append({**current, "side": side, "end": n})
    names = model.dof_names
    for k, axis in enumerate("XYZ"):
        q[:, names.index(f"pelvis_trans{axis}")] = pelvis[:, k]
    _hold_trailing_feet(kin, model, phase, q, double_support)
    return q, _foot_slip(kin, q, anchors), anchors


def _hold_trailing_feet(kin, model, phase, q, double_support) -> None:
    names = model.dof_names
    for side in _SIDES:
        rows = [(k, a) for k, s, a in double_support if s == side]
        if not rows:
            continue
        frames = np.array([k for k, _ in rows])
        target = np.array([a for _, a in rows])
        columns = [names.index(f"{j}_{side}_rot{x}") for j, x in (("knee", "Y"), ("ankle", "Y"))]
        columns.append(names.index(f"hip_{side}_rotX"))
        function = kin.hallux_jacobian(side).map(frames.size)
        sub = q[frames].copy()
        for _ in range(8):
            position, jacobian = function(sub.T)
            position = np.asarray(position).T  # (n, 3)
            jacobian = np.asarray(jacobian).reshape(3, frames.size, -1)
            jacobian = np.transpose(jacobian, (1, 0, 2))[:, :, columns]  # (n, 3, 3)
            step = np.linalg.solve(jacobian, (target - position)[..., None])[..., 0]
            sub[:, columns] += step
        correction = np.zeros_like(q)
        correction[frames] = sub - q[frames]
        # Fade the correction at toe off out over [TOE_OFF, TOE_OFF + 0.15] of the cycle.
        ends = frames[np.flatnonzero(np.diff(frames) > 1)].tolist() + [frames[-1]]
        phi = (phase - _LAG[side]) % 1.0
        for end in ends:
            later = np.arange(end + 1, q.shape[0])
            fade = 1.0 - _smooth((phi[later] - TOE_OFF_PHASE) / 0.15)
            fade[phi[later] < TOE_OFF_PHASE - 1e-9] = 0.0
            stop = np.flatnonzero(fade <= 0.0)
            later = later[: stop[0]] if stop.size else later
            correction[later] += correction[end] * fade[: later.size, None]
        q += correction


def _foot_slip(kin, q, anchors) -> float:
    """Largest distance of an anchored rolling point from where it was anchored [m]."""
    points = kin.points(q)
    largest = 0.0
    for a in anchors:
        if "start" not in a:
            continue
        side = a["side"]
        heel = points[a["start"] : a["end"], kin.functions.point_index(f"heel_{side}")]
        hallux = points[a["start"] : a["end"], kin.functions.point_index(f"hallux_{side}")]
        flat = (hallux[:, 2] < 1e-3) & (heel[:, 2] < 1e-3)
        if flat.any():
            first = np.flatnonzero(flat)[0]
            largest = max(largest, np.abs(heel[: first + 1] - heel[first]).max().item())
            largest = max(largest, np.abs(hallux[first:] - hallux[first]).max().item())
    return largest


def _other(side: Side) -> Side:
    return Side.LEFT if side == Side.RIGHT else Side.RIGHT


def _plates(kin, t, phase, points, com, total_force, anchors):
    """Three plates under the middle three complete stances, with their records."""
    index = kin.functions.point_index
    complete = sorted(
        (a for a in anchors if "start" in a and a["end"] < t.size), key=lambda a: a["start"]
    )
    middle = max(0, (len(complete) - 3) // 2)
    chosen = complete[middle : middle + 3]
    weights = {side: np.zeros(t.size) for side in _SIDES}
    for side in _SIDES:
        phi = (phase - _LAG[side]) % 1.0
        other = (phase - _LAG[_other(side)]) % 1.0
        stance = phi < TOE_OFF_PHASE
        rising = phi < (TOE_OFF_PHASE - 0.5)
        w = np.where(stance, 1.0, 0.0)
        w = np.where(rising, _smooth(phi / (TOE_OFF_PHASE - 0.5)), w)
        falling = stance & (other < TOE_OFF_PHASE - 0.5)
        w = np.where(falling, 1.0 - _smooth(other / (TOE_OFF_PHASE - 0.5)), w)
        weights[side] = w
    records = []
    for number, a in enumerate(chosen):
        side = a["side"]
        heel = points[:, index(f"heel_{side}")]
        hallux = points[:, index(f"hallux_{side}")]
        flat = a["start"] + int(0.5 * (a["end"] - a["start"]))
        centre = 0.5 * (heel[flat] + hallux[flat])
        centre[2] = 0.0
        half = 0.5 * np.array([*PLATE_SIZE_M, 0.0])
        corners = centre + np.array([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]]) * half
        on = np.zeros(t.size, dtype=bool)
        on[a["start"] : a["end"]] = True
        u = np.clip(((phase - _LAG[side]) % 1.0) / TOE_OFF_PHASE, 0.0, 1.0)
        s = _smooth(u)[:, None]
        cop = heel + s * (hallux - heel)
        cop[:, 2] = 0.0
        force = np.zeros((t.size, 3))
        force[:, 2] = np.clip(total_force[:, 2], 0.0, None) * weights[side] * on
        # shear along the line from the centre of pressure to the COM (pendulum model)
        force[:, :2] = force[:, 2:3] * (com[:, :2] - cop[:, :2]) / com[:, 2:3]
        free = np.zeros((t.size, 3))
        free[:, 2] = -_SIGN[side] * 0.008 * force[:, 2] * np.sin(2 * np.pi * u)
        cop[~on] = np.nan
        records.append(
            ForcePlateRecord(
                name=f"FP{number + 1}",
                time_s=t.copy(),
                force_n=force,
                centre_of_pressure_m=cop,
                free_moment_nm=free,
                corners_m=corners,
                foot=Side(side),
            )
        )
    return tuple(records)


def _add_int(c3d, group: str, name: str, values) -> None:
    values = np.asarray(values, dtype=int)
    c3d.add_parameter(group, name, values.astype(float))
    c3d["parameters"][group][name]["type"] = ezc3d.ezc3d.INT
    c3d["parameters"][group][name]["value"] = values


def _points_mm(positions_m: np.ndarray) -> np.ndarray:
    """(n, m, 3) [m], NaN gaps -> ezc3d (4, m, n) [mm] with residual -1 at gaps."""
    missing = np.isnan(positions_m).any(axis=2)
    points = np.ones((4, positions_m.shape[1], positions_m.shape[0]))
    points[:3] = np.transpose(np.nan_to_num(positions_m) * 1000.0, (2, 1, 0))
    points[:3, missing.T] = 0.0
    return points, np.where(missing.T, -1.0, 0.0)[None]


def _new_c3d(labels, positions_m, rate_hz, subject: Subject):
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rate_hz]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(labels)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    points, residuals = _points_mm(positions_m)
    c3d["data"]["points"] = points
    c3d["data"]["meta_points"]["residuals"] = residuals
    c3d.add_parameter("PROCESSING", "Bodymass", [subject.mass_kg])
    c3d.add_parameter("PROCESSING", "Height", [subject.height_m * 1000.0])
    c3d.add_parameter("PROCESSING", "Gender", [str(subject.sex)])
    return c3d


def noisy_markers(
    walk: SyntheticWalk, noise_m: float = 0.001, gaps: bool = True, seed: int = 0
) -> np.ndarray:
    """The walk's markers with Gaussian noise (``noise_m`` per axis) and, when ``gaps``, three
    short gaps (LTOE 8 frames, RWRA 12, LTHI 5); NaN in the gaps."""
    rng = np.random.default_rng(seed)
    positions = walk.markers_m + rng.normal(0.0, noise_m, walk.markers_m.shape)
    if gaps:
        n = positions.shape[0]
        for label, start, length in (("LTOE", 0.3, 8), ("RWRA", 0.5, 12), ("LTHI", 0.7, 5)):
            k = int(start * n)
            positions[k : k + length, walk.marker_labels.index(label)] = np.nan
    return positions


def write_walk_c3d(walk: SyntheticWalk, path: str | Path, positions_m=None) -> Path:
    """Write the walk as C3D (module doc); ``positions_m`` default :func:`noisy_markers`."""
    path = Path(path)
    positions = noisy_markers(walk) if positions_m is None else positions_m
    c3d = _new_c3d(walk.marker_labels, positions, walk.rate_hz, walk.model.subject)
    n_plates = len(walk.plates)
    ratio = int(round(walk.analog_rate_hz / walk.rate_hz))
    n_analog = positions.shape[0] * ratio
    labels, analogs = [], np.zeros((1, 6 * n_plates, n_analog))
    corners = np.zeros((3, 4, n_plates))
    for p, plate in enumerate(walk.plates):
        centre = plate.corners_m.mean(axis=0)
        force = plate.force_n[:n_analog]
        cop = np.nan_to_num(plate.centre_of_pressure_m[:n_analog])
        arm = (cop - centre) * 1000.0  # mm, from the plate centre (the transducer origin)
        moment = np.cross(arm, force) + 1000.0 * plate.free_moment_nm[:n_analog]
        analogs[0, 6 * p : 6 * p + 3] = force.T
        analogs[0, 6 * p + 3 : 6 * p + 6] = moment.T
        labels += [f"{c}{p + 1}" for c in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")]
        corners[:, :, p] = plate.corners_m.T * 1000.0
    c3d["parameters"]["ANALOG"]["RATE"]["value"] = [walk.analog_rate_hz]
    c3d["parameters"]["ANALOG"]["LABELS"]["value"] = labels
    c3d["parameters"]["ANALOG"]["UNITS"]["value"] = ["N", "N", "N", "Nmm", "Nmm", "Nmm"] * n_plates
    c3d["data"]["analogs"] = analogs
    _add_int(c3d, "FORCE_PLATFORM", "USED", [n_plates])
    _add_int(c3d, "FORCE_PLATFORM", "TYPE", [2] * n_plates)
    _add_int(c3d, "FORCE_PLATFORM", "ZERO", [1, 0])
    c3d.add_parameter("FORCE_PLATFORM", "CORNERS", corners)
    c3d.add_parameter("FORCE_PLATFORM", "ORIGIN", np.zeros((3, n_plates)))
    _add_int(
        c3d,
        "FORCE_PLATFORM",
        "CHANNEL",
        np.arange(1, 6 * n_plates + 1).reshape(n_plates, 6).T,
    )
    c3d.add_parameter("FORCE_PLATFORM", "CAL_MATRIX", np.zeros((6, 6, n_plates)))
    if walk.events:
        c3d.add_parameter(
            "EVENT",
            "LABELS",
            ["Foot Strike" if e.kind is EventKind.HEEL_STRIKE else "Foot Off" for e in walk.events],
        )
        c3d.add_parameter("EVENT", "CONTEXTS", [e.side.value.capitalize() for e in walk.events])
        times = np.array([[0.0] * len(walk.events), [e.time_s for e in walk.events]])
        c3d.add_parameter("EVENT", "TIMES", times)
        _add_int(c3d, "EVENT", "USED", [len(walk.events)])
    path.parent.mkdir(parents=True, exist_ok=True)
    c3d.write(str(path))
    return path


def static_pose(model: HumanModel) -> np.ndarray:
    """(nq,) upright standing: knees 0.05 rad, arms 0.2 rad abducted, elbows -0.25 rad, heels
    on the floor, pelvis above the origin."""
    names = model.dof_names
    q = np.zeros(model.nq)
    for name, value in (
        ("knee_right_rotY", 0.05),
        ("knee_left_rotY", 0.05),
        ("ankle_right_rotY", -0.05),
        ("ankle_left_rotY", -0.05),
        ("shoulder_right_rotX", -0.2),
        ("shoulder_left_rotX", 0.2),
        ("elbow_right_rotY", -0.25),
        ("elbow_left_rotY", -0.25),
    ):
        q[names.index(name)] = value
    functions = ModelFunctions(model)
    heel = functions.point_position(q, "heel_right")
    q[names.index("pelvis_transZ")] = -heel[2]
    return q


def write_static_c3d(
    model: HumanModel, path: str | Path, duration_s: float = 1.0, noise_m: float = 0.001, seed=1
) -> Path:
    """A standing trial of ``model`` (:func:`static_pose`) with ``noise_m`` marker noise."""
    q = static_pose(model)
    functions = ModelFunctions(model)
    labels = [m.name for m in model.tree.markers if m.group == "plug-in-gait"]
    positions = np.asarray(functions.marker_positions(q))[
        :, [functions.point_index(label) for label in labels]
    ].T
    n = int(round(duration_s * 100.0))
    rng = np.random.default_rng(seed)
    frames = positions[None] + rng.normal(0.0, noise_m, (n, *positions.shape))
    c3d = _new_c3d(labels, frames, 100.0, model.subject)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    c3d.write(str(path))
    return path


def write_truth(walk: SyntheticWalk, path: str | Path) -> Path:
    """The generating joint angles as an OpenSim storage (rotations in degrees)."""
    columns = {}
    for k, dof in enumerate(walk.model.tree.dofs):
        values = walk.q[:, k]
        columns[dof.name] = np.degrees(values) if dof.kind is DofKind.ROTATION else values
    return write_storage(path, walk.time_s, columns, True, "humoc synthetic walk (truth)")


def write_synthetic_trial(
    folder: str | Path, subject: Subject | None = None, walk: SyntheticWalk | None = None
) -> dict[str, Path]:
    """``walk.c3d``, ``static.c3d`` and ``walk_truth.mot`` in ``folder``; returns the paths.

    ``walk`` defaults to :func:`synthetic_walk` of ``subject``."""
    folder = Path(folder)
    walk = walk or synthetic_walk(subject)
    return {
        "walk": write_walk_c3d(walk, folder / "walk.c3d"),
        "static": write_static_c3d(walk.model, folder / "static.c3d"),
        "truth": write_truth(walk, folder / "walk_truth.mot"),
    }


__all__ = [
    "SyntheticWalk",
    "foot_pitch",
    "joint_pattern",
    "noisy_markers",
    "static_pose",
    "synthetic_walk",
    "write_static_c3d",
    "write_synthetic_trial",
    "write_truth",
    "write_walk_c3d",
]

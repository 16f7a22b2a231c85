"""Whole-stride dynamic reconstruction of recorded gait (thesis Chapter 5, §5.1-5.3).

The subject-specific 34-DoF model (:func:`humoc.model.build_gait_model`, scaled from the
static trial) is fitted to the inverse kinematics of one stride in the least-squares sense
(5.1a), subject to the equations of motion of each contact configuration (5.1b), rigid impacts
(5.1c), the bounds of Appendix B (5.1d) and the point constraints of §5.2.2 (5.1e). The pelvis
is unactuated: every acceleration of the body comes from the joint torques and the ground.

**Stages (Fig. 5.2).** A stride runs from a toe off of foot A to the next toe off of A, two
steps later (§1.2). With the stance foot B and feet either flat (heel x y z, hallux y z, Meta5
z: the thesis's non-redundant set), on the forefoot (hallux x y z and Meta5 z plus the
horizontal axis that stops a turn about the hallux, :func:`forefoot_contact_axes`: the foot
can only roll about the hallux-Meta5 line) or on the heel (x y z), the twelve stages of
``STAGES_THESIS`` are::

    1  B flat                 A swings; starts at A's toe off (A's hallux on the ground)
    2  B forefoot             B's heel off (heel force zero at the end of stage 1)
    3  impact: A heel strike  (zero duration)
    4  B forefoot, A heel
    5  impact: A forefoot     (zero duration)
    6  B forefoot, A flat     ends at B's toe off (B's forefoot forces zero)
    7-12 the same with A and B exchanged, ending at A's toe off

An impact is the engine's :class:`~humoc.ocp.Impact` transition (2.27, restitution 0) between
two phases, so the twelve stages are eight phases and four impacts. ``STAGES_FLAT`` is the
reduced sequence with flat feet only: B flat; impact A flat; double support; B's toe off; A
flat; impact B flat; double support; A's toe off (four phases, two impacts).
``STAGES_HALLUX_PUSH_OFF`` (``sequence="hallux-push-off"``, the default) is Fig. 5.2 with
stages 6 and 12 changed: the trailing foot pushes off on its medial forefoot point alone
(x y z), free to roll over the first metatarsal head, as the recorded foot does once its
lateral forefoot unloads.

**Events.** Toe offs and heel strikes come from :func:`humoc.mocap.detect_gait_events` (force
plates first, kinematics where no plate carries the foot). Heel off and foot flat, which no
detector gives, are read from the inverse kinematics: heel off is the last time before the
other foot's heel strike at which the stance heel is within ``CONTACT_HEIGHT_M`` of the ground,
foot flat the first time after the heel strike at which hallux and Meta5 both are. Every phase
duration starts at its event interval and is free within ``DURATION_SLACK``; every phase
switch stays within ``EVENT_TOLERANCE_S`` of its event, and the stride keeps its recorded
duration (with free durations alone the optimiser shortened the Plug-in-Gait stride by 0.11 s,
leaving its end untracked).

**Choices the thesis does not state** (each reported in results.json):

* *Contact points at the metatarsal heads and on the floor.* In the inverse kinematics of the
  Plug-in-Gait walk the model's contact triangle (heel, toe-tip hallux and Meta5 at the foot
  height) has its hallux 4-6 cm under the floor in mid stance while heel and Meta5 are at it,
  and in push-off the recorded foot turns about Meta5 while the toe tip sinks further. Held
  flat and rolled about the toe tip, the rigid foot cost 2-4 degrees RMS against IK and gave
  vertical forces up to two body weights. So the hallux point is moved back to Meta5's
  distance along the foot (:func:`hallux_at_metatarsals`, the first metatarsal head), and every
  contact point along its foot's z axis by its median height over 10-35 % of its stance
  (:func:`fit_contact_points`), so that the floor is z = 0, the plates' surface.
* *Forefoot hinges* (``forefoot_contact="hinge"``, the default). Between heel off and toe
  off the recorded foot turns about a line 1-2 cm above the floor near the metatarsal heads,
  its toes staying down, and by its toe off the metatarsal heads are 2-4 cm up; a rigid foot
  rolling about sole points there cannot follow (multi-stride walk: 2.85 deg RMS against
  IK). So each foot gets the points ``mtp1``/``mtp5`` that its IK keeps most still over its
  forefoot intervals (:func:`fit_forefoot_hinges`), and stands on them from heel off to toe
  off: the foot with massless toes flat on the floor and a free joint between (1.49 deg on
  that walk, 1.00 on Plug-in-Gait, with the same force validation). ``"sole"`` keeps the
  thesis's sole points.
* *The reference between frames.* Node times move with the free durations, so the inverse
  kinematics enters (5.1a) as a smooth function of time: a linear trend plus a cosine series
  (``REFERENCE_TERMS`` terms) fitted to the frames of the stride +-50 ms, within 0.3 degrees
  RMS of them on the Plug-in-Gait walk (tests).
* *Weights.* Rotations in radians with weight 1, pelvis translations with
  ``TRANSLATION_WEIGHT`` per metre (1 cm counts as 0.4 rad); a pull of the
  accelerations toward the reference's (``ACCELERATION_REGULARISATION``, same DoF weights):
  positions tracked at 20 ms nodes leave accelerations, hence forces, nearly free (1 mm over
  20 ms is 5 m/s^2), and without it the single-support force oscillated node to node between
  0.2 and 2 body weights. With the force-rate term below, a weak pull (3e-6) and the pelvis
  held close to its recorded path (40 per m instead of 5) brought the vertical force RMSE of
  the Plug-in-Gait walk from 12.4 / 15.6 to 9.2 / 9.4 % body weight (docs/reconstruction.md,
  the trials); and small regularisations of the squared torques
  (``TORQUE_REGULARISATION`` per N m squared) and contact forces (per body weight squared),
  which decide the split of the ground force between the feet in double support (the tracking
  leaves it free). All enter one stacked least-squares term per phase.
* *Force rate.* The squared rate of change of each foot's total ground force, integrated
  over the stride and across every phase switch (``FORCE_RATE_REGULARISATION``): load passes
  smoothly between the feet in double support; without it the optimiser unloaded the
  trailing forefoot within one node of the heel strike and let the stance force jump at the
  switches (vertical force against the plates r 0.80 -> 0.93, RMSE 28 -> 12 % body weight on
  the Plug-in-Gait walk, with the two items below, before the weights above were changed).
* *Events.* The file's own events replace the kinematic ones where it has them
  (:func:`reconstruction_events`), and switches timed by a plate stay within 5 ms of it.
* *Several strides* (``strides=N``) are one problem: the stages of each stride in turn, the
  last of one continuing into the first of the next (A's toe off), the reference fitted over
  all of them with ``REFERENCE_TERMS`` terms per stride.
* *Torque bound.* Table B.3's 50 N m is below the peak ankle and hip torques of the recorded
  walk; the default is ``DEFAULT_TORQUE_LIMIT_NM`` (configurable).
* *Pelvis translation bounds* follow the recording (its range +-0.3 m) instead of Table B.1's
  laboratory-fixed ranges.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.mocap import EventKind, GaitEvent, Side, detect_gait_events
from humoc.mocap.events import MERGE_WINDOW_S
from humoc.model import ContactPoint, HumanModel
from humoc.ocp import (
    Contact,
    Formulation,
    FreeDuration,
    Impact,
    Ipopt,
    LeastSquares,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    Solution,
    contact_start,
    guess,
)
from humoc.stability.analysis import analyze_motion, motion_from_model
from humoc.stability.contact import assign_plates, foot_loads

GRAVITY = 9.81

#: How a foot touches the ground: contact point -> constrained axes (non-redundant sets).
FOOT_CONTACTS: dict[str, tuple[tuple[str, str], ...]] = {
    "flat": (("heel", "xyz"), ("hallux", "yz"), ("meta5", "z")),
    "forefoot": (("hallux", "xyz"), ("meta5", "yz")),
    "heel": (("heel", "xyz"),),
    "hallux": (("hallux", "xyz"),),
}
FOOT_POINTS = ("heel", "hallux", "meta5")

#: How the stance foot touches the floor once its heel is off (``ReconstructionSettings.
#: forefoot_contact``): ``"sole"`` on the hallux and Meta5 points of the sole (the thesis's
#: rigid foot rolling about its metatarsal heads); ``"hinge"`` about the foot's
#: metatarsophalangeal joints, points ``mtp1_{side}`` and ``mtp5_{side}`` fitted to the
#: inverse kinematics (:func:`fit_forefoot_hinges`), as with massless toes flat on the floor
#: and a free joint between them and the foot.
FOREFOOT_CONTACTS = ("sole", "hinge")
#: The hinge point that takes over each sole point's load at heel off (``"hinge"``).
HINGE_OF = {"hallux": "mtp1", "meta5": "mtp5"}
#: Bounds of a fitted hinge in the foot frame, relative to the sole point it replaces [m]:
#: along the foot (x) and above the sole (z). The metatarsophalangeal joints lie within a few
#: centimetres of the metatarsal heads' sole points (fitted on the recorded walks: 0.1-4.4 cm
#: in front, 0-2.9 cm above); a foot that rolls on its toe tips (the synthetic walk's, 9 cm in
#: front) or an IK whose foot never rolls is clipped to these, and the fit says so.
HINGE_X_RANGE_M = (-0.04, 0.05)
HINGE_Z_RANGE_M = (0.0, 0.06)

#: Height above the floor [m] within which a contact point counts as on the ground when heel
#: off and foot flat are read from the inverse kinematics.
CONTACT_HEIGHT_M = 0.01

#: Phase durations are free within +- max(0.05 s, half the initial duration).
DURATION_SLACK = (0.05, 0.5)
MIN_PHASE_S = 0.02

#: How far [s] a solved phase switch may move from its event, by the event's source: force
#: plates (1000 Hz, 20 N threshold: about 4 ms after the contact at a loading rate of 10 body
#: weights per second) time a contact within 5 ms; the file's events agree with the plates
#: within about 10 ms; kinematic events are within tens of ms (docs/mocap.md); heel off and
#: foot flat come from the IK contact heights. With 20 ms for the plates the solved right toe
#: off of the Plug-in-Gait stride sat 20 ms before the plate's, the foot unloaded that early.
EVENT_TOLERANCE_S = {"force_plate": 0.005, "file": 0.03, "kinematics": 0.05, "ik": 0.05}

#: Target node spacing [s] of the shooting grid.
NODE_SPACING_S = 0.02

REFERENCE_TERMS = 40
TRANSLATION_WEIGHT = 40.0
TORQUE_REGULARISATION = 1e-6
FORCE_REGULARISATION = 1e-3
ACCELERATION_REGULARISATION = 3e-6
#: Weight of the squared rate of change of each foot's ground force, integrated over the
#: stride, per (body weight per second)^2 s; the rate runs across phase switches. Load passes
#: smoothly from foot to foot in double support (soft tissue and shoe, and the trailing foot's
#: push-off); without it the split is left to the squared-force and torque regularisations,
#: which unloaded the trailing forefoot within one node of the heel strike.
FORCE_RATE_REGULARISATION = 0.1
DEFAULT_TORQUE_LIMIT_NM = 150.0

#: A foot counts as carried by its plate where the plate reads more than this [N].
LOADED_N = 20.0


@dataclass(frozen=True)
class StageSpec:
    """One stage of a sequence: each foot's contact (a key of ``FOOT_CONTACTS`` or None) by
    role ('A' swings first, 'B' stands first), whether an impact begins it, and the events
    bounding it (names of :func:`stride_events` keys)."""

    name: str
    support: dict
    impact: bool
    start_event: str
    end_event: str


def _stage(name, a, b, impact, start, end) -> StageSpec:
    return StageSpec(name, {"A": a, "B": b}, impact, start, end)


#: Fig. 5.2: twelve stages, eight phases and four impacts (an impact begins a phase).
STAGES_THESIS: tuple[StageSpec, ...] = (
    _stage("B_flat", None, "flat", False, "toe_off_A", "heel_off_B"),
    _stage("B_forefoot", None, "forefoot", False, "heel_off_B", "heel_strike_A"),
    _stage("B_forefoot_A_heel", "heel", "forefoot", True, "heel_strike_A", "foot_flat_A"),
    _stage("B_forefoot_A_flat", "flat", "forefoot", True, "foot_flat_A", "toe_off_B"),
    _stage("A_flat", "flat", None, False, "toe_off_B", "heel_off_A"),
    _stage("A_forefoot", "forefoot", None, False, "heel_off_A", "heel_strike_B"),
    _stage("A_forefoot_B_heel", "forefoot", "heel", True, "heel_strike_B", "foot_flat_B"),
    _stage("A_forefoot_B_flat", "forefoot", "flat", True, "foot_flat_B", "toe_off_A_end"),
)

#: Fig. 5.2 with the trailing foot's push-off on its hallux point alone: in the double support
#: before each toe off (stages 6 and 12) the trailing foot touches the floor at the first
#: metatarsal head only, free to roll over it, and Meta5's force vanishes at the other foot's
#: foot flat. In recorded push-off the lateral forefoot unloads first and the foot rolls
#: toward the big toe, which the two-point forefoot line cannot do (docs/reconstruction.md).
STAGES_HALLUX_PUSH_OFF: tuple[StageSpec, ...] = (
    *STAGES_THESIS[:3],
    _stage("B_hallux_A_flat", "flat", "hallux", True, "foot_flat_A", "toe_off_B"),
    *STAGES_THESIS[4:7],
    _stage("A_hallux_B_flat", "hallux", "flat", True, "foot_flat_B", "toe_off_A_end"),
)

#: The reduced sequence: flat feet only, heel-strike impacts onto the flat foot.
STAGES_FLAT: tuple[StageSpec, ...] = (
    _stage("B_flat", None, "flat", False, "toe_off_A", "heel_strike_A"),
    _stage("double_A_front", "flat", "flat", True, "heel_strike_A", "toe_off_B"),
    _stage("A_flat", "flat", None, False, "toe_off_B", "heel_strike_B"),
    _stage("double_B_front", "flat", "flat", True, "heel_strike_B", "toe_off_A_end"),
)

SEQUENCES = {
    "thesis": STAGES_THESIS,
    "hallux-push-off": STAGES_HALLUX_PUSH_OFF,
    "flat": STAGES_FLAT,
}


# --- events ---------------------------------------------------------------------------------


def _other(side: Side) -> Side:
    return Side.LEFT if side is Side.RIGHT else Side.RIGHT


def _find(events, kind, side, after, before=math.inf):
    hits = [e for e in events if e.kind is kind and e.side is side and after < e.time_s < before]
    return min(hits, key=lambda e: e.time_s) if hits else None


def stride_events(
    events: Sequence[GaitEvent], start_s: float | None = None, source: str = ""
) -> dict[str, GaitEvent]:
    """The five events of a stride from a toe off of foot A to A's next toe off (§1.2).

    Returns ``toe_off_A``, ``heel_strike_A``, ``toe_off_B``, ``heel_strike_B``,
    ``toe_off_A_end`` and, where recorded, ``heel_strike_B_before`` (B's heel strike that
    began its stance). With ``start_s`` the stride whose first toe off is nearest that time is
    taken; otherwise the complete stride with the most force-plate events among these six
    (the earliest on a tie).

    Raises:
        InputError: no complete stride (a missing event, or events out of order).
    """
    ordered = sorted(events, key=lambda e: e.time_s)
    toe_offs = [e for e in ordered if e.kind is EventKind.TOE_OFF]
    if not toe_offs:
        raise InputError(
            "events", "no toe off in the trial", "give a trial with a whole stride", source
        )
    candidates, problems = [], []
    for first in toe_offs:
        a, b = first.side, _other(first.side)
        hs_a = _find(ordered, EventKind.HEEL_STRIKE, a, first.time_s)
        to_b = _find(ordered, EventKind.TOE_OFF, b, first.time_s)
        hs_b = _find(ordered, EventKind.HEEL_STRIKE, b, first.time_s)
        end = _find(ordered, EventKind.TOE_OFF, a, first.time_s)
        chain = [first, hs_a, to_b, hs_b, end]
        if any(e is None for e in chain):
            problems.append(f"{a} toe off at {first.time_s:.3f} s: no complete stride after it")
            continue
        times = [e.time_s for e in chain]
        if not all(x < y for x, y in zip(times, times[1:], strict=False)):
            problems.append(
                f"{a} toe off at {first.time_s:.3f} s: events out of order "
                "(need toe off A < heel strike A < toe off B < heel strike B < toe off A)"
            )
            continue
        names = ("toe_off_A", "heel_strike_A", "toe_off_B", "heel_strike_B", "toe_off_A_end")
        found = dict(zip(names, chain, strict=True))
        before = [
            e
            for e in ordered
            if e.kind is EventKind.HEEL_STRIKE and e.side is b and e.time_s < first.time_s
        ]
        if before:
            found["heel_strike_B_before"] = before[-1]
        candidates.append(found)
    if not candidates:
        raise InputError(
            "events",
            "no complete stride from a toe off to the same foot's next toe off: "
            + "; ".join(problems[:3]),
            "check the trial's events (heel strikes and toe offs of both feet, in order)",
            source,
        )
    if start_s is not None:
        return min(candidates, key=lambda c: abs(c["toe_off_A"].time_s - start_s))

    def plate_count(c):  # the stance-bounding events of both feet, the one before included
        return sum(e.source == "force_plate" for e in c.values())

    best = max(plate_count(c) for c in candidates)
    return next(c for c in candidates if plate_count(c) == best)


def consecutive_strides(
    events: Sequence[GaitEvent], count: int = 1, start_s: float | None = None, source: str = ""
) -> list[dict[str, GaitEvent]]:
    """``count`` consecutive strides (:func:`stride_events`), the first as ``stride_events``
    picks it, each next one starting at the previous one's last toe off.

    Raises:
        InputError: ``count`` < 1, or the trial has fewer complete strides from the first.
    """
    if count < 1:
        raise InputError("strides", f"must be at least 1, got {count}", "ask for 1 or more", source)
    strides = [stride_events(events, start_s, source)]
    while len(strides) < count:
        end = strides[-1]["toe_off_A_end"]
        following = stride_events(events, end.time_s, source)
        if abs(following["toe_off_A"].time_s - end.time_s) > 1e-9:
            raise InputError(
                "strides",
                f"the trial has only {len(strides)} complete stride(s) from "
                f"{strides[0]['toe_off_A'].time_s:.3f} s, {count} asked for",
                "ask for fewer strides",
                source,
            )
        strides.append(following)
    return strides


def reconstruction_events(trial) -> tuple[GaitEvent, ...]:
    """The events a reconstruction is timed by: :func:`humoc.mocap.detect_gait_events`
    (plates first, kinematics elsewhere), with every kinematic event replaced by the trial's
    own event of the same kind and foot within ``MERGE_WINDOW_S``, where the file has one.

    The file's events are the laboratory's (set on the plates or by its own detection); on
    the Plug-in-Gait walk they agree with the plates within 11 ms where both exist, while the
    kinematic heel strikes come 35-75 ms early.
    """
    detected = list(detect_gait_events(trial))
    recorded = [e for e in trial.events if e.kind in (EventKind.HEEL_STRIKE, EventKind.TOE_OFF)]
    out = []
    for event in detected:
        if event.source == "kinematics":
            near = [
                f
                for f in recorded
                if f.kind is event.kind
                and f.side is event.side
                and abs(f.time_s - event.time_s) < MERGE_WINDOW_S
            ]
            if near:
                event = min(near, key=lambda f: abs(f.time_s - event.time_s))
        out.append(event)
    return tuple(sorted(out, key=lambda e: e.time_s))


# --- model and reference --------------------------------------------------------------------


def fit_contact_points(
    model: HumanModel, q: np.ndarray, time_s: np.ndarray, windows: dict[Side, tuple]
) -> tuple[HumanModel, dict[str, float]]:
    """Move every foot contact point along its foot's z axis by its median height over that
    foot's flat-foot window (a (start, end) time range), so the floor is z = 0.

    Returns the new model and the shift of each point [m] (positive: moved up).
    """
    functions = ModelFunctions(model)
    n = len(time_s)
    positions = np.asarray(functions.marker_positions.map(n)(q.T)).reshape(3, n, -1)
    shifts = {}
    replaced = []
    for point in model.tree.contact_points:
        side = next((s for s in Side if point.name.endswith(f"_{s}")), None)
        window = windows.get(side)
        if window is None:
            replaced.append(point)
            continue
        inside = (time_s >= window[0]) & (time_s <= window[1])
        z = positions[2, inside, functions.point_index(point.name)]
        height = float(np.median(z)) if z.size else 0.0
        shifts[point.name] = -height
        x, y, pz = point.position
        replaced.append(dataclasses.replace(point, position=(x, y, pz - height)))
    tree = dataclasses.replace(model.tree, contact_points=tuple(replaced))
    return dataclasses.replace(model, tree=tree), shifts


@dataclass(frozen=True)
class Reference:
    """q_ik(t) as a linear trend plus a cosine series over [start, end] (SX or numpy)."""

    start_s: float
    end_s: float
    offset: np.ndarray
    slope: np.ndarray
    coefficients: np.ndarray  # (terms, nq)

    @classmethod
    def fit(cls, time_s, q, start_s, end_s, terms: int = REFERENCE_TERMS) -> Reference:
        inside = (time_s >= start_s - 1e-9) & (time_s <= end_s + 1e-9)
        t, values = time_s[inside], q[inside]
        span = end_s - start_s
        slope = (values[-1] - values[0]) / (t[-1] - t[0])
        offset = values[0] - slope * (t[0] - start_s)
        detrended = values - offset - np.outer(t - start_s, slope)
        terms = min(terms, max(2, len(t) // 2))
        basis = np.cos(np.outer((t - start_s) / span, np.arange(terms)) * np.pi)
        coefficients = np.linalg.lstsq(basis, detrended, rcond=None)[0]
        return cls(start_s, end_s, offset, slope, coefficients)

    def __call__(self, t):
        """Reference at absolute time(s) ``t``: (nq,) numpy, or an SX column for SX ``t``."""
        s = (t - self.start_s) / (self.end_s - self.start_s)
        k = np.arange(self.coefficients.shape[0])
        if isinstance(t, ca.SX | ca.MX):
            basis = ca.vertcat(*[ca.cos(np.pi * j * s) for j in k])
            return (
                ca.DM(self.offset)
                + ca.DM(self.slope) * (t - self.start_s)
                + ca.mtimes(ca.DM(self.coefficients).T, basis)
            )
        t = np.atleast_1d(np.asarray(t, dtype=float))
        basis = np.cos(np.outer((t - self.start_s) / (self.end_s - self.start_s), k) * np.pi)
        return self.offset + np.outer(t - self.start_s, self.slope) + basis @ self.coefficients

    def acceleration(self, t):
        """Second time derivative of the reference (SX column or (n, nq) numpy)."""
        span = self.end_s - self.start_s
        s = (t - self.start_s) / span
        k = np.arange(self.coefficients.shape[0])
        factor = -((np.pi * k / span) ** 2)
        if isinstance(t, ca.SX | ca.MX):
            basis = ca.vertcat(*[f * ca.cos(np.pi * j * s) for j, f in zip(k, factor, strict=True)])
            return ca.mtimes(ca.DM(self.coefficients).T, basis)
        t = np.atleast_1d(np.asarray(t, dtype=float))
        basis = np.cos(np.outer((t - self.start_s) / span, k) * np.pi) * factor
        return basis @ self.coefficients


# --- the study ------------------------------------------------------------------------------


@dataclass(frozen=True)
class ReconstructionSettings:
    """What a reconstruction may be configured with (see the module docstring)."""

    sequence: str = "hallux-push-off"  # a SEQUENCES key; "thesis" is Fig. 5.2 as drawn
    torque_limit_nm: float = DEFAULT_TORQUE_LIMIT_NM
    node_spacing_s: float = NODE_SPACING_S
    translation_weight: float = TRANSLATION_WEIGHT
    torque_regularisation: float = TORQUE_REGULARISATION
    force_regularisation: float = FORCE_REGULARISATION
    acceleration_regularisation: float = ACCELERATION_REGULARISATION
    force_rate_regularisation: float = FORCE_RATE_REGULARISATION
    fixed_stride_duration: bool = True
    marker_weight: float = 0.0  # optional tracking of the measured markers [1/m]
    grf_weight: float = 0.0  # optional tracking of the measured vertical forces [1/BW]
    hessian: str = "exact"
    formulation: str = "implicit"
    max_iterations: int = 500
    parallel_threads: int = 1
    codegen: bool = False  # compile the node derivatives to C, cached (humoc.ocp.codegen)
    fit_contact_points: bool = True
    hallux_at_metatarsals: bool = True
    forefoot_contact: str = "hinge"  # a FOREFOOT_CONTACTS key; "sole" is the thesis's


@dataclass(frozen=True)
class Stage:
    """A stage as built: its spec, the contacts by side, the initial times and duration
    bounds [s], and the number of intervals."""

    spec: StageSpec
    support: dict  # Side -> a key of FOOT_CONTACTS, or None
    start_s: float
    end_s: float
    lower_s: float
    upper_s: float
    intervals: int
    forefoot_sets: dict = field(default_factory=dict)
    stride: int = 0  # index of the stride (0: the first) in a joint multi-stride problem

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def duration_s(self) -> float:
        return self.end_s - self.start_s

    def contacts(self) -> tuple[Contact, ...]:
        out = []
        for side in (Side.RIGHT, Side.LEFT):
            kind = self.support.get(side)
            if kind:
                sets = dict(FOOT_CONTACTS, **self.forefoot_sets)
                out += [Contact(f"{p}_{side}", axes) for p, axes in sets[kind]]
        return tuple(out)

    def free_points(self) -> tuple[str, ...]:
        """Foot points not in contact (kept above the floor)."""
        touching = {c.point for c in self.contacts()}
        return tuple(
            f"{p}_{s}"
            for s in (Side.RIGHT, Side.LEFT)
            for p in FOOT_POINTS
            if f"{p}_{s}" not in touching
        )


def hallux_at_metatarsals(model: HumanModel) -> HumanModel:
    """The model with each hallux contact point moved back to the Meta5 point's distance
    along the foot (the first metatarsal head), keeping its lateral place: the rigid foot then
    rolls about the metatarsal heads as the recorded foot does, not about the toe tip."""
    points = {p.name: p for p in model.tree.contact_points}
    replaced = []
    for point in model.tree.contact_points:
        side = point.name.rsplit("_", 1)[-1]
        if point.name.startswith("hallux_") and f"meta5_{side}" in points:
            x = points[f"meta5_{side}"].position[0]
            point = dataclasses.replace(point, position=(x, *point.position[1:]))
        replaced.append(point)
    tree = dataclasses.replace(model.tree, contact_points=tuple(replaced))
    return dataclasses.replace(model, tree=tree)


def still_point(rotations: np.ndarray, origins: np.ndarray, windows: np.ndarray, y: float):
    """The point p = (x, y, z) of a body, y given, that stays most still in each of several
    windows: least squares of R_k p + o_k - c_w(k) over the frames k, with one place c_w on
    the ground per window w (the body is elsewhere in each).

    Args:
        rotations, origins: the body frame in the ground frame at the frames, (k, 3, 3), (k, 3).
        windows: (k,) integer window index of each frame, 0 .. W-1.
        y: the point's y in the body frame [m].

    Returns:
        x, z [m] and the places c, (W, 3) [m].
    """
    k = rotations.shape[0]
    count = int(windows.max()) + 1
    a = np.zeros((k, 3, 2 + 3 * count))
    a[:, :, :2] = rotations[:, :, [0, 2]]
    for w in range(count):
        a[windows == w, :, 2 + 3 * w : 5 + 3 * w] = -np.eye(3)
    b = -(origins + rotations[:, :, 1] * y)
    solution = np.linalg.lstsq(a.reshape(3 * k, -1), b.reshape(-1), rcond=None)[0]
    return float(solution[0]), float(solution[1]), solution[2:].reshape(count, 3)


def fit_forefoot_hinges(
    model: HumanModel,
    q: np.ndarray,
    time_s: np.ndarray,
    windows: dict[Side, Sequence[tuple[float, float]]],
    flat_windows: dict[Side, tuple[float, float]],
) -> tuple[HumanModel, dict[str, dict]]:
    """Add to each foot the points ``mtp1_{side}`` and ``mtp5_{side}`` about which its
    inverse kinematics turns between heel off and toe off (``windows``: the forefoot
    intervals of that foot, (start, end) [s]).

    Each is the :func:`still_point` of the foot over the frames of its windows, with y at the
    hallux's, resp. Meta5's: the foot's hinge line where it is most nearly still. Its x and z
    are clipped to ``HINGE_X_RANGE_M`` and ``HINGE_Z_RANGE_M`` relative to the sole point.

    Returns the model with the points added and, per point: ``position_m`` (foot frame),
    ``offset_from_sole_m`` (from the sole point it replaces), ``spread_m`` (RMS distance of
    the point from its window's place over the frames), ``ground_height_m`` (its median
    height over ``flat_windows``: where it stands when the foot is flat), ``clipped`` and
    ``frames``.
    """
    functions = ModelFunctions(model)
    segments = [seg.name for seg in model.tree.segments]
    points = {p.name: p for p in model.tree.contact_points}
    n = len(time_s)
    frames = np.asarray(functions.segment_frames.map(n)(q.T)).reshape(len(segments), 4, n, 4)
    added, report = [], {}
    for side in (Side.RIGHT, Side.LEFT):
        if f"heel_{side}" not in points or not windows.get(side):
            continue
        segment = points[f"heel_{side}"].segment
        frame = frames[segments.index(segment)]  # (4, n, 4): rows, frame, columns
        index = np.full(n, -1)
        for w, (start, end) in enumerate(windows[side]):
            index[(time_s >= start) & (time_s <= end)] = w
        inside = index >= 0
        _, index = np.unique(index[inside], return_inverse=True)  # windows with frames
        rotation = np.moveaxis(frame[:3, inside, :3], 1, 0)  # (k, 3, 3)
        origin = frame[:3, inside, 3].T  # (k, 3)
        flat = (time_s >= flat_windows[side][0]) & (time_s <= flat_windows[side][1])
        for sole, hinge in HINGE_OF.items():
            base = np.array(points[f"{sole}_{side}"].position)
            if not inside.any():  # no IK frame in the intervals: the hinge is the sole point
                fitted_x, fitted_z, places = base[0], base[2], np.zeros((0, 3))
            else:
                fitted_x, fitted_z, places = still_point(rotation, origin, index, base[1])
            x = float(np.clip(fitted_x, *(base[0] + np.array(HINGE_X_RANGE_M))))
            z = float(np.clip(fitted_z, *(base[2] + np.array(HINGE_Z_RANGE_M))))
            clipped = abs(x - fitted_x) > 1e-12 or abs(z - fitted_z) > 1e-12
            position = np.array([x, base[1], z])
            world = np.einsum("kij,j->ki", rotation, position) + origin
            if clipped:  # the best places of the clipped point: its mean in each window
                places = np.array([world[index == w].mean(0) for w in range(len(places))])
            spread = (
                float(np.sqrt(np.mean(np.sum((world - places[index]) ** 2, axis=1))))
                if inside.any()
                else float("nan")
            )
            flat_world = (
                np.einsum("ijk,k->ji", frame[:3, flat, :3], position) + frame[:3, flat, 3].T
            )
            name = f"{hinge}_{side}"
            added.append(ContactPoint(name, segment, tuple(position)))
            report[name] = {
                "position_m": position.tolist(),
                "offset_from_sole_m": (position - base).tolist(),
                "spread_m": spread,
                "ground_height_m": float(np.median(flat_world[:, 2])) if flat.any() else 0.0,
                "clipped": bool(clipped),
                "frames": int(rotation.shape[0]),
            }
    tree = dataclasses.replace(
        model.tree, contact_points=tuple(model.tree.contact_points) + tuple(added)
    )
    return dataclasses.replace(model, tree=tree), report


def forefoot_contact_axes(
    functions: ModelFunctions, side: Side, medial: str = "hallux", lateral: str = "meta5"
) -> tuple[tuple[str, str], ...]:
    """The non-redundant forefoot set: the medial point (hallux) x y z and the lateral one
    (Meta5) z plus the horizontal axis that best stops the foot turning about the medial
    point (the one most perpendicular to the line between them at q = 0)."""
    q = np.zeros(functions.nq)
    d = (
        np.asarray(functions.point_position(q, f"{lateral}_{side}")).ravel()
        - np.asarray(functions.point_position(q, f"{medial}_{side}")).ravel()
    )
    axis = "x" if abs(d[1]) > abs(d[0]) else "y"
    return ((medial, "xyz"), (lateral, "".join(sorted(axis + "z"))))


def _duration_bounds(d: float) -> tuple[float, float]:
    slack = max(DURATION_SLACK[0], DURATION_SLACK[1] * d)
    return min(max(MIN_PHASE_S, d - slack), d), d + slack  # d may round below MIN_PHASE_S


def contact_times(
    functions: ModelFunctions, q, time_s, events: dict[str, GaitEvent]
) -> dict[str, float]:
    """Heel off of each stance foot and foot flat after each heel strike, from the contact
    point heights of the inverse kinematics (``CONTACT_HEIGHT_M``); fallbacks at 60 % and
    30 % of the event interval where the heights never say."""
    a = events["toe_off_A"].side
    b = _other(a)
    n = len(time_s)
    positions = np.asarray(functions.marker_positions.map(n)(q.T)).reshape(3, n, -1)

    def z(point):
        return positions[2, :, functions.point_index(point)]

    def heel_off(side, start, end):
        heel = z(f"heel_{side}")
        down = np.flatnonzero((time_s > start) & (time_s < end) & (heel <= CONTACT_HEIGHT_M))
        t = time_s[down[-1]] if down.size else start + 0.6 * (end - start)
        return float(np.clip(t, start + MIN_PHASE_S, end - MIN_PHASE_S))

    def foot_flat(side, start, end):
        fore = np.maximum(z(f"hallux_{side}"), z(f"meta5_{side}"))
        flat = np.flatnonzero((time_s > start) & (time_s < end) & (fore <= CONTACT_HEIGHT_M))
        t = time_s[flat[0]] if flat.size else start + 0.3 * (end - start)
        return float(np.clip(t, start + MIN_PHASE_S, end - MIN_PHASE_S))

    e = {k: v.time_s for k, v in events.items()}
    return {
        "heel_off_B": heel_off(b, e["toe_off_A"], e["heel_strike_A"]),
        "foot_flat_A": foot_flat(a, e["heel_strike_A"], e["toe_off_B"]),
        "heel_off_A": heel_off(a, e["toe_off_B"], e["heel_strike_B"]),
        "foot_flat_B": foot_flat(b, e["heel_strike_B"], e["toe_off_A_end"]),
    }


def flat_foot_windows(events: dict[str, GaitEvent]) -> dict[Side, tuple[float, float]]:
    """10-35 % of each foot's stance: A's from its heel strike to its toe off ending the
    stride, B's from the heel strike before the stride (if recorded; else the first quarter
    of its stance in the stride)."""
    a = events["toe_off_A"].side
    b = _other(a)
    hs_a, end = events["heel_strike_A"].time_s, events["toe_off_A_end"].time_s
    windows = {a: (hs_a + 0.10 * (end - hs_a), hs_a + 0.35 * (end - hs_a))}
    to_b = events["toe_off_B"].time_s
    if "heel_strike_B_before" in events:
        hs_b = events["heel_strike_B_before"].time_s
        windows[b] = (hs_b + 0.10 * (to_b - hs_b), hs_b + 0.35 * (to_b - hs_b))
    else:
        start = events["toe_off_A"].time_s
        windows[b] = (start, start + 0.25 * (to_b - start))
    return windows


def forefoot_windows(
    stride_event_sets: Sequence[dict[str, GaitEvent]], stride_contact_times: Sequence[dict]
) -> dict[Side, list[tuple[float, float]]]:
    """Each foot's intervals from heel off to toe off within the strides (the contact times
    of :func:`contact_times`)."""
    out: dict[Side, list[tuple[float, float]]] = {Side.RIGHT: [], Side.LEFT: []}
    for events, times in zip(stride_event_sets, stride_contact_times, strict=True):
        a = events["toe_off_A"].side
        out[_other(a)].append((times["heel_off_B"], events["toe_off_B"].time_s))
        out[a].append((times["heel_off_A"], events["toe_off_A_end"].time_s))
    return out


def build_stages(
    events: dict[str, GaitEvent],
    times: dict[str, float],
    sequence: str = "thesis",
    node_spacing_s: float = NODE_SPACING_S,
    forefoot: dict | None = None,
) -> tuple[Stage, ...]:
    """The stages of ``sequence`` (a key of ``SEQUENCES``) with their initial times from the
    stride's events and the contact times of :func:`contact_times`."""
    if sequence not in SEQUENCES:
        raise InputError("sequence", f"unknown {sequence!r}", f"use one of {', '.join(SEQUENCES)}")
    a = events["toe_off_A"].side
    roles = {"A": a, "B": _other(a)}
    at = {k: v.time_s for k, v in events.items()} | dict(times)
    stages = []
    for spec in SEQUENCES[sequence]:
        start, end = at[spec.start_event], at[spec.end_event]
        if not end > start:
            raise InputError(
                "events",
                f"stage {spec.name}: {spec.end_event} ({end:.3f} s) is not after "
                f"{spec.start_event} ({start:.3f} s)",
                "check the order of the trial's events",
            )
        lower, upper = _duration_bounds(end - start)
        intervals = max(2, round((end - start) / node_spacing_s))
        support = {roles[r]: kind for r, kind in spec.support.items()}
        stages.append(Stage(spec, support, start, end, lower, upper, intervals, forefoot or {}))
    return tuple(stages)


def _axis(name: str) -> int:
    return "xyz".index(name)


class GaitReconstruction:
    """The least-squares reconstruction problem of one stride (see the module docstring).

    Args:
        model: the scaled subject model (its torque bound is replaced by the settings').
        ik_time_s, ik_q: inverse kinematics, (n,) and (n, nq), on the trial's clock.
        events: the trial's gait events (plates first).
        settings: :class:`ReconstructionSettings`.
        start_s: the stride's first toe off (nearest event); default: most plate events.
        markers: the trial's (filtered) :class:`~humoc.mocap.MarkerTrajectories`, for the
            optional marker term (``settings.marker_weight`` > 0).
        plates: the trial's force plates, for the optional vertical-force term
            (``settings.grf_weight`` > 0) on the stages where a plate carries the foot.
        source: the trial's file, for error messages.
    """

    def __init__(
        self,
        model: HumanModel,
        ik_time_s,
        ik_q,
        events: Sequence[GaitEvent],
        settings: ReconstructionSettings | None = None,
        start_s: float | None = None,
        markers=None,
        plates=(),
        source: str = "",
        strides: int = 1,
    ):
        self.settings = settings or ReconstructionSettings()
        self.ik_time_s = np.asarray(ik_time_s, dtype=float)
        self.ik_q = np.asarray(ik_q, dtype=float)
        if self.ik_q.shape != (self.ik_time_s.size, model.nq):
            raise InputError(
                "inverse kinematics",
                f"q has shape {self.ik_q.shape}, needs ({self.ik_time_s.size}, {model.nq})",
                source=source,
            )
        self.stride_event_sets = consecutive_strides(events, strides, start_s, source)
        self.events = self.stride_event_sets[0]
        first = self.events["toe_off_A"].time_s
        last = self.stride_event_sets[-1]["toe_off_A_end"].time_s
        self.end_s = last
        if first < self.ik_time_s[0] or last > self.ik_time_s[-1]:
            raise InputError(
                "inverse kinematics",
                f"covers {self.ik_time_s[0]:.3f}-{self.ik_time_s[-1]:.3f} s, the stride "
                f"{first:.3f}-{last:.3f} s",
                "run inverse kinematics over the whole stride",
                source,
            )
        self.contact_shifts_m: dict[str, float] = {}
        if self.settings.hallux_at_metatarsals:
            model = hallux_at_metatarsals(model)
        if self.settings.fit_contact_points:
            model, self.contact_shifts_m = fit_contact_points(
                model, self.ik_q, self.ik_time_s, flat_foot_windows(self.events)
            )
        self.model = _with_torque_limit(model, self.settings.torque_limit_nm)
        self.functions = ModelFunctions(self.model)
        self.stride_contact_times_s = [
            contact_times(self.functions, self.ik_q, self.ik_time_s, e)
            for e in self.stride_event_sets
        ]
        self.contact_times_s = self.stride_contact_times_s[0]
        self.hinges: dict[str, dict] = {}
        if self.settings.forefoot_contact not in FOREFOOT_CONTACTS:
            raise InputError(
                "forefoot contact",
                f"unknown {self.settings.forefoot_contact!r}",
                f"use one of {', '.join(FOREFOOT_CONTACTS)}",
            )
        stands_on_forefoot = any(
            kind in ("forefoot", "hallux")
            for spec in SEQUENCES.get(self.settings.sequence, ())
            for kind in spec.support.values()
        )
        if self.settings.forefoot_contact == "hinge" and stands_on_forefoot:
            model, self.hinges = fit_forefoot_hinges(
                self.model,
                self.ik_q,
                self.ik_time_s,
                forefoot_windows(self.stride_event_sets, self.stride_contact_times_s),
                flat_foot_windows(self.events),
            )
            self.model = model
            self.functions = ModelFunctions(self.model)
            forefoot = {
                "forefoot": forefoot_contact_axes(self.functions, Side.RIGHT, "mtp1", "mtp5"),
                "hallux": (("mtp1", "xyz"),),
            }
        else:
            forefoot = {"forefoot": forefoot_contact_axes(self.functions, Side.RIGHT)}
        self.stages = ()
        for index, (e, times) in enumerate(
            zip(self.stride_event_sets, self.stride_contact_times_s, strict=True)
        ):
            stages = build_stages(
                e, times, self.settings.sequence, self.settings.node_spacing_s, forefoot
            )
            if index:  # later strides' stages: name_2, name_3, ...
                stages = tuple(
                    dataclasses.replace(
                        st,
                        spec=dataclasses.replace(st.spec, name=f"{st.name}_{index + 1}"),
                        stride=index,
                    )
                    for st in stages
                )
            self.stages += stages
        self.start_s = first
        self.reference = Reference.fit(
            self.ik_time_s,
            self.ik_q,
            first - 0.05,
            last + 0.05,
            REFERENCE_TERMS * len(self.stride_event_sets),
        )
        self.markers = markers
        self.plates = tuple(plates)
        self.source = source
        self.problem = self._build()

    # --- building -----------------------------------------------------------------------

    def _weights(self) -> np.ndarray:
        return np.array(
            [
                self.settings.translation_weight if d.kind == "translation" else 1.0
                for d in self.model.tree.dofs
            ]
        )

    def _build(self) -> OptimalControlProblem:
        s = self.settings
        problem = OptimalControlProblem()
        previous = None
        for stage in self.stages:
            duration = FreeDuration(stage.duration_s, stage.lower_s, stage.upper_s)
            phase = Phase(stage.name, self.functions, stage.intervals, duration, stage.contacts())
            problem.add_phase(phase, Impact(0.0) if stage.spec.impact and previous else None)
            previous = stage
        weights = ca.DM(self._weights())
        reference, t0 = self.reference, self.start_s
        body_weight = GRAVITY * self.model.tree.total_mass_kg
        torque = math.sqrt(s.torque_regularisation)
        force = math.sqrt(s.force_regularisation) / body_weight
        acceleration = math.sqrt(s.acceleration_regularisation)
        # one stacked least-squares term per phase (each term costs a node Hessian to build):
        # (5.1a) tracking, then the regularisations of the module docstring
        for stage in self.stages:

            def residual(n):
                rows = [
                    weights * (n.q - reference(n.t + t0)),
                    acceleration * weights * (n.qddot - reference.acceleration(n.t + t0)),
                    torque * n.tau,
                ]
                if n.contact_forces.numel():
                    rows.append(force * n.contact_forces)
                return ca.vertcat(*rows)

            problem.add_objective(f"fit/{stage.name}", LeastSquares(residual, stage.name))
        if s.marker_weight > 0 and self.markers is not None:
            self._marker_term(problem)
        if s.grf_weight > 0 and self.plates:
            self._force_term(problem)
        self._constraints(problem)
        self._bounds(problem)
        self._initial_guess(problem)
        return problem

    def _marker_term(self, problem: OptimalControlProblem) -> None:
        """``marker_weight * (p_i(q) - m_i(t))`` for the model markers recorded in at least
        90 % of the stride's frames (gaps linearly interpolated)."""
        markers = self.markers
        clock = markers.first_time_s + np.arange(markers.positions_m.shape[0]) / markers.rate_hz
        window = (clock >= self.start_s - 0.05) & (clock <= self.end_s + 0.05)
        names = set(self.functions.point_names)
        chosen, columns = [], []
        for j, label in enumerate(markers.labels):
            values = markers.positions_m[window, j, :]
            finite = np.isfinite(values).all(axis=1)
            if label not in names or finite.mean() < 0.9:
                continue
            t = clock[window]
            columns.append(
                np.column_stack([np.interp(t, t[finite], values[finite, i]) for i in range(3)])
            )
            chosen.append(label)
        if not chosen:
            return
        reference = Reference.fit(
            clock[window],
            np.hstack(columns),
            self.start_s - 0.05,
            self.end_s + 0.05,
        )
        indices = [self.functions.point_index(n) for n in chosen]
        weight, t0 = self.settings.marker_weight, self.start_s
        self.tracked_markers = tuple(chosen)
        for stage in self.stages:
            problem.add_objective(
                f"markers/{stage.name}",
                LeastSquares(
                    lambda n: (
                        weight
                        * (
                            ca.vec(self.functions.marker_positions(n.q)[:, indices])
                            - reference(n.t + t0)
                        )
                    ),
                    stage.name,
                ),
            )

    def _force_term(self, problem: OptimalControlProblem) -> None:
        """``grf_weight / BW * (sum of the foot's vertical forces - plate's)`` on the stages
        where the foot is in contact and its plate reads over ``LOADED_N`` throughout."""
        t = self.ik_time_s
        assignment = _assign_plates(self.functions, t, self.ik_q, self.plates)
        loads = foot_loads(self.plates, assignment, t)
        weight = self.settings.grf_weight / (GRAVITY * self.model.tree.total_mass_kg)
        t0 = self.start_s
        for side, load in loads.items():
            reference = Reference.fit(
                t,
                load.force_n[:, 2:3],
                self.start_s - 0.05,
                self.end_s + 0.05,
            )
            for stage in self.stages:
                if not stage.support.get(side):
                    continue
                inside = (t >= stage.start_s) & (t <= stage.end_s)
                if not (load.force_n[inside, 2] > LOADED_N).all():
                    continue
                points = [c.point for c in stage.contacts() if c.point.endswith(f"_{side}")]
                problem.add_objective(
                    f"grf_{side}/{stage.name}",
                    LeastSquares(
                        lambda n, p=points, r=reference: (
                            weight * (sum(n.contact_force(x, "z") for x in p) - r(n.t + t0))
                        ),
                        stage.name,
                    ),
                )

    def _height(self, point: str):
        return lambda n: n.point_position(point)[2]

    def _constraints(self, problem: OptimalControlProblem) -> None:
        stages = self.stages
        first = problem.phases[0]
        a = self.events["toe_off_A"].side
        # stage 1: the stance foot on the floor at rest, A's hallux on the floor (with hinged
        # forefeet: A's first metatarsophalangeal joint where it stands on its toes)
        problem.add_constraint("start/contacts", contact_start(first))
        toe = f"mtp1_{a}" if self.hinges else f"hallux_{a}"
        height = self.hinges.get(toe, {}).get("ground_height_m", 0.0)
        problem.add_constraint(
            "start/toe_off",
            NodeConstraint(self._height(toe), first.name, "start", lower=height, upper=height),
        )
        for index, stage in enumerate(stages):
            free = stage.free_points()
            if free:
                heights = [self._height(p) for p in free]
                problem.add_constraint(
                    f"{stage.name}/clearance",
                    NodeConstraint(
                        lambda n, h=heights: ca.vertcat(*[f(n) for f in h]),
                        stage.name,
                        "all" if index else "interior",
                        lower=0.0,
                        upper=np.inf,
                    ),
                )
            rows, lower, upper = self._end_rows(index)
            problem.add_constraint(
                f"{stage.name}/end",
                NodeConstraint(
                    lambda n, r=rows: ca.vertcat(*[f(n) for f in r]),
                    stage.name,
                    "end",
                    lower=np.array(lower),
                    upper=np.array(upper),
                ),
            )

    def _end_rows(self, index: int):
        """The point constraints at the last node of stage ``index``, stacked into one term
        (each term costs a node Hessian to build): the normal force of every contact that ends
        vanishes (heel off, toe off); a point that gains contact by the next impact is on the
        floor and approaching it; the switch lies within ``EVENT_TOLERANCE_S`` of its event;
        the last stage ends at the recorded stride duration."""
        stages = self.stages
        stage = stages[index]
        rows, lower, upper = [], [], []

        def add(function, low, high):
            rows.append(function)
            lower.append(low)
            upper.append(high)

        after = stages[index + 1] if index + 1 < len(stages) else None
        if after is not None:
            kept = {d.point for d in after.contacts()}
        else:  # the stride ends at A's toe off; B stays
            a = self.events["toe_off_A"].side
            kept = {c.point for c in stage.contacts() if not c.point.endswith(f"_{a}")}
        for contact in stage.contacts():
            kind, _, side = contact.point.rpartition("_")
            hinge = f"{HINGE_OF[kind]}_{side}" if kind in HINGE_OF else None
            if contact.point not in kept and hinge not in kept:  # a hinge takes a sole's load
                add(lambda n, p=contact.point: n.contact_force(p, "z"), 0.0, 0.0)
        if after is not None and after.spec.impact:
            touching = {d.point for d in stage.contacts()}
            for contact in after.contacts():
                if contact.point not in touching:
                    add(lambda n, p=contact.point: n.point_position(p)[2], 0.0, 0.0)
                    add(lambda n, p=contact.point: n.point_velocity(p)[2], -np.inf, 0.0)
        if after is not None:
            event = self.stride_event_sets[after.stride].get(after.spec.start_event)
            source = event.source if event is not None else "ik"
            tolerance = EVENT_TOLERANCE_S.get(source, EVENT_TOLERANCE_S["kinematics"])
            at = after.start_s - self.start_s
            add(lambda n: n.t, at - tolerance, at + tolerance)
        elif self.settings.fixed_stride_duration:
            # the stride is bounded by two recorded toe offs: its duration is the recorded one
            recorded = self.end_s - self.start_s
            add(lambda n: n.t, recorded, recorded)
        return rows, lower, upper

    def _bounds(self, problem: OptimalControlProblem) -> None:
        dofs = self.model.tree.dofs
        lower = np.array([d.position_bounds[0] for d in dofs])
        upper = np.array([d.position_bounds[1] for d in dofs])
        inside = (self.ik_time_s >= self.start_s - 0.05) & (self.ik_time_s <= self.end_s + 0.05)
        q = self.ik_q[inside]
        for i, dof in enumerate(dofs):
            if dof.kind == "translation":
                lower[i], upper[i] = q[:, i].min() - 0.3, q[:, i].max() + 0.3
            else:  # the recording stays inside Table B.1 (IK is bounded by it)
                lower[i] = min(lower[i], q[:, i].min())
                upper[i] = max(upper[i], q[:, i].max())
        self.position_bounds = (lower, upper)
        for stage in self.stages:
            problem.set_bounds(stage.name, "q", lower, upper)

    def _initial_guess(self, problem: OptimalControlProblem) -> None:
        for stage in self.stages:
            times = np.linspace(stage.start_s, stage.end_s, stage.intervals + 1)
            problem.set_initial_guess(
                stage.name, "q", guess.trajectory(times, self.reference(times).T)
            )
            problem.derive_initial_guess(stage.name)

    # --- solving ------------------------------------------------------------------------

    def solve(self, solver=None, progress=None) -> ReconstructionResult:
        """Solve; ``progress`` receives a :class:`~humoc.ocp.SolverProgress` per iteration."""
        s = self.settings
        solver = solver or Ipopt(
            hessian=s.hessian,
            options={"max_iter": s.max_iterations, "print_level": 0},
        )
        started = time.perf_counter()
        transcription = self.problem.transcribe(
            Formulation(s.formulation), parallel_threads=s.parallel_threads, codegen=s.codegen
        )
        if s.force_rate_regularisation > 0:
            self._force_rate_terms(transcription)
        solution = transcription.solve(solver, progress=progress)
        return ReconstructionResult(self, solution, time.perf_counter() - started)

    def _force_rate_terms(self, transcription) -> None:
        """``w * int |dF_foot/dt / BW|^2 dt`` for each foot's total ground force F_foot (the
        sum over its contact points, per axis): within each phase the differences of
        consecutive nodes over ``sqrt(h)``; across each phase switch the difference between
        the last node before and the first node after it (a foot not in contact has F = 0),
        over the next phase's ``sqrt(h)``. Impulses of the impacts are separate variables and
        are not charged."""
        weight = math.sqrt(self.settings.force_rate_regularisation) / (
            GRAVITY * self.model.tree.total_mass_kg
        )

        def foot_sum(axes):  # (6, n_axes): rows right x y z, left x y z
            rows = np.zeros((6, len(axes)))
            for column, (point, axis) in enumerate(axes):
                side = 0 if point.endswith(f"_{Side.RIGHT}") else 3
                rows[side + _axis(axis), column] = 1.0
            return ca.DM(rows)

        phases = transcription.phases
        for index, v in enumerate(phases):
            axes = v.phase.contact_axes
            m = v.phase.intervals
            h = ca.SX.sym("h")
            if axes:
                f0, f1 = ca.SX.sym("f0", len(axes)), ca.SX.sym("f1", len(axes))
                rate = ca.Function(
                    "force_rate",
                    [f0, f1, h],
                    [weight * ca.mtimes(foot_sum(axes), f1 - f0) / ca.sqrt(h)],
                )
                transcription.add_least_squares(
                    f"force_rate/{v.phase.name}",
                    rate,
                    [
                        v.contact_forces[:, :-1],
                        v.contact_forces[:, 1:],
                        ca.repmat(v.duration / m, 1, m),
                    ],
                    m,
                )
            if index == 0:
                continue
            before = phases[index - 1]
            axes_before = before.phase.contact_axes
            fa = ca.SX.sym("fa", len(axes_before))
            fb = ca.SX.sym("fb", len(axes))
            jump = ca.mtimes(foot_sum(axes), fb) - ca.mtimes(foot_sum(axes_before), fa)
            switch = ca.Function("force_switch_rate", [fa, fb, h], [weight * jump / ca.sqrt(h)])
            transcription.add_least_squares(
                f"force_rate/{before.phase.name}->{v.phase.name}",
                switch,
                [before.contact_forces[:, -1], v.contact_forces[:, 0], v.duration / m],
                1,
            )


def _with_torque_limit(model: HumanModel, limit: float) -> HumanModel:
    if not limit > 0:
        raise InputError("torque limit", f"must be positive, got {limit!r}")
    segments = tuple(
        dataclasses.replace(
            segment,
            dofs=tuple(
                dataclasses.replace(d, torque_bounds=(-limit, limit)) if d.torque_bounds else d
                for d in segment.dofs
            ),
        )
        for segment in model.tree.segments
    )
    return dataclasses.replace(model, tree=dataclasses.replace(model.tree, segments=segments))


@dataclass
class ReconstructionResult:
    """A solved (or failed) reconstruction with its figures of merit."""

    study: GaitReconstruction
    solution: Solution
    wall_s: float
    extras: dict = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        return bool(self.solution.success)

    @property
    def phase_durations_s(self) -> dict[str, float]:
        return {p.name: float(p.duration) for p in self.solution.phases}

    def stacked(self, variable: str) -> np.ndarray:
        """(rows, nodes) of ``variable`` over all phases (the shared node between phases is
        repeated, as at an impact velocities jump)."""
        return np.hstack([np.asarray(getattr(p, variable)) for p in self.solution.phases])

    @property
    def time_s(self) -> np.ndarray:
        """Absolute node times [s] on the trial's clock."""
        return self.study.start_s + np.concatenate([p.time for p in self.solution.phases])

    def joint_errors_deg(self) -> dict[str, float]:
        """RMS over the nodes of the difference to IK per rotational DoF [deg]."""
        q = self.stacked("q")
        ik = np.vstack(
            [np.interp(self.time_s, self.study.ik_time_s, row) for row in self.study.ik_q.T]
        )
        out = {}
        for i, dof in enumerate(self.study.model.tree.dofs):
            if dof.kind == "rotation":
                out[dof.name] = float(np.degrees(np.sqrt(np.mean((q[i] - ik[i]) ** 2))))
        return out

    def joint_rms_deg(self) -> float:
        """RMS over rotational DoFs and nodes of the difference to IK [deg]."""
        errors = np.array(list(self.joint_errors_deg().values()))
        return float(np.sqrt(np.mean(errors**2)))

    def pelvis_torque_max(self) -> float:
        """Largest pelvis generalized force [N, N m]: zero by construction (no controls),
        returned from the dynamics residual of the solution as a check."""
        functions = self.study.functions
        unactuated = [i for i in range(functions.nq) if i not in set(functions.actuated)]
        worst = 0.0
        for phase in self.solution.phases:
            axes = phase.contact_axes
            rows = functions.axis_rows(axes) if axes else None
            for k in range(phase.q.shape[1]):
                q, qd, a = phase.q[:, k], phase.qdot[:, k], phase.qddot[:, k]
                force = np.asarray(functions.inverse_dynamics(q, qd, a)).ravel()
                if rows is not None:
                    jacobian = np.asarray(rows(q, qd)[1])
                    force = force - jacobian.T @ phase.contact_forces[:, k]
                worst = max(worst, float(np.abs(force[unactuated]).max()))
        return worst

    def foot_forces_n(self) -> dict[Side, np.ndarray]:
        """Ground force on each foot at the nodes, (nodes, 3) [N] (sum over its points)."""
        out = {s: [] for s in (Side.RIGHT, Side.LEFT)}
        for phase in self.solution.phases:
            n = phase.q.shape[1]
            for side in out:
                force = np.zeros((n, 3))
                for row, (point, axis) in enumerate(phase.contact_axes):
                    if point.endswith(f"_{side}"):
                        force[:, _axis(axis)] += phase.contact_forces[row]
                out[side].append(force)
        return {s: np.vstack(v) for s, v in out.items()}

    def foot_centre_of_pressure_m(self) -> dict[Side, np.ndarray]:
        """Each foot's centre of pressure on the floor z = 0, (nodes, 3) [m]: where the
        resultant of its contact forces crosses the floor, sum_i (f_iz p_i - p_iz f_i) /
        sum_i f_iz over its contact points i (the vertical-force-weighted mean of the points
        where they are on the floor; a hinge above the floor shifts it by its horizontal
        force). NaN where the foot's vertical force is under 20 N."""
        functions = self.study.functions
        out = {s: [] for s in (Side.RIGHT, Side.LEFT)}
        for phase in self.solution.phases:
            n = phase.q.shape[1]
            points = np.asarray(functions.marker_positions.map(n)(phase.q)).reshape(3, n, -1)
            for side in out:
                weighted, total = np.zeros((n, 3)), np.zeros(n)
                for row, (point, axis) in enumerate(phase.contact_axes):
                    if not point.endswith(f"_{side}"):
                        continue
                    place = points[:, :, functions.point_index(point)].T  # (n, 3)
                    force = phase.contact_forces[row]
                    if axis == "z":
                        weighted += force[:, None] * place
                        total += force
                    else:  # a horizontal force at height z moves the crossing by -z f / f_z
                        weighted[:, _axis(axis)] -= place[:, 2] * force
                cop = np.full((n, 3), np.nan)
                loaded = total > 20.0
                cop[loaded] = weighted[loaded] / total[loaded, None]
                cop[loaded, 2] = 0.0
                out[side].append(cop)
        return {s: np.vstack(v) for s, v in out.items()}

    def reconstructed_events(self) -> tuple[GaitEvent, ...]:
        """The strides' events at the solved phase boundaries."""
        out = []
        clock = self.study.start_s
        for stage, phase in zip(self.study.stages, self.solution.phases, strict=True):
            event = self.study.stride_event_sets[stage.stride].get(stage.spec.start_event)
            if event is not None:
                out.append(GaitEvent(event.kind, event.side, clock, "reconstruction"))
            clock += float(phase.duration)
        last = self.study.stride_event_sets[-1]["toe_off_A_end"]
        out.append(GaitEvent(last.kind, last.side, clock, "reconstruction"))
        return tuple(sorted(out, key=lambda e: e.time_s))

    def summary(self) -> dict:
        """The figures of merit of results.json (README)."""
        solution = self.solution
        study = self.study
        lower, upper = study.position_bounds
        dofs = study.model.tree.dofs
        return {
            "converged": self.converged,
            "solver_status": solution.status,
            "iterations": solution.iterations,
            "solve_s": self.wall_s,
            "objective": solution.objective,
            "max_defect": solution.max_constraint_violation,
            "joint_rms_deg": self.joint_rms_deg(),
            "joint_rms_by_dof_deg": self.joint_errors_deg(),
            "pelvis_residual_max": self.pelvis_torque_max(),
            "min_vertical_contact_force_n": min(
                float(p.contact_force(pt, "z").min())
                for p in solution.phases
                for pt, axis in p.contact_axes
                if axis == "z"
            ),
            "sequence": study.settings.sequence,
            "stride_s": [study.start_s, study.start_s + sum(self.phase_durations_s.values())],
            "stride_events": {
                k: {"time_s": e.time_s, "side": str(e.side), "source": e.source}
                for k, e in study.events.items()
            },
            "contact_times_s": study.contact_times_s,
            "joint_strides": len(study.stride_event_sets),
            "stages": [
                {
                    "name": stage.name,
                    "contacts": [f"{c.point}:{''.join(c.axes)}" for c in stage.contacts()],
                    "impact_before": stage.spec.impact,
                    "initial_duration_s": stage.duration_s,
                    "duration_bounds_s": [stage.lower_s, stage.upper_s],
                    "intervals": stage.intervals,
                }
                for stage in study.stages
            ],
            "phase_durations_s": self.phase_durations_s,
            "impulses_n_s": {
                str(k): np.asarray(v).ravel().tolist() for k, v in solution.impulses.items()
            },
            "contact_point_shifts_m": study.contact_shifts_m,
            "forefoot_contact": study.settings.forefoot_contact,
            "forefoot_hinges": study.hinges,
            "bounds": {
                "torque_limit_nm": study.settings.torque_limit_nm,
                "velocity_limit": float(max(abs(b) for d in dofs for b in d.velocity_bounds)),
                "position_rad_or_m": {
                    d.name: [float(lower[i]), float(upper[i])] for i, d in enumerate(dofs)
                },
                "pelvis": "unactuated (no controls on its six DoFs)",
            },
            "weights": {
                "rotation_per_rad": 1.0,
                "translation_per_m": study.settings.translation_weight,
                "acceleration_regularisation_s4": study.settings.acceleration_regularisation,
                "torque_regularisation_per_nm2": study.settings.torque_regularisation,
                "force_regularisation_per_bw2": study.settings.force_regularisation,
                "force_rate_regularisation_per_bw2_s": study.settings.force_rate_regularisation,
            },
            "nodes": int(sum(s.intervals + 1 for s in study.stages)),
        }

    def sampled(self, rate_hz: float = 200.0) -> tuple[np.ndarray, np.ndarray]:
        """The reconstructed q on a uniform clock (linear between nodes), (n,), (n, nq)."""
        t = self.time_s
        keep = np.r_[np.diff(t) > 1e-9, True]  # at an impact keep the node after it
        t, q = t[keep], self.stacked("q")[:, keep]
        clock = np.arange(t[0], t[-1] + 1e-9, 1.0 / rate_hz)
        return clock, np.vstack([np.interp(clock, t, row) for row in q]).T


# --- validation against the plates and stability measures -----------------------------------


def _assign_plates(functions: ModelFunctions, t, q, plates) -> dict[str, Side]:
    """Plate -> foot, by the IK heel-hallux midpoints (:func:`assign_plates`)."""
    points = np.asarray(functions.marker_positions.map(t.size)(q.T)).reshape(3, t.size, -1)

    def mid(side):
        heel = points[:, :, functions.point_index(f"heel_{side}")]
        toe = points[:, :, functions.point_index(f"hallux_{side}")]
        return (0.5 * (heel + toe)).T

    return assign_plates(plates, {s: mid(s) for s in (Side.RIGHT, Side.LEFT)}, t)


def grf_validation(result: ReconstructionResult, plates) -> dict:
    """Reconstructed against measured ground force per foot and axis (on the nodes where the
    foot's plate reads over ``LOADED_N``): correlation, RMSE [N] and [% body weight], the
    time of the vertical peak, and the centre of pressure RMSE [m].

    Returns ``{"available": False, "reason": ...}`` when the trial has no plates or no plate
    carries a foot during the stride.
    """
    if not plates:
        return {"available": False, "reason": "the trial has no force plates"}
    study = result.study
    assignment = _assign_plates(study.functions, study.ik_time_s, study.ik_q, plates)
    t = result.time_s
    loads = foot_loads(plates, assignment, t)
    model_forces = result.foot_forces_n()
    model_cop = result.foot_centre_of_pressure_m()
    body_weight = GRAVITY * result.study.model.tree.total_mass_kg
    feet = {}
    for side in (Side.RIGHT, Side.LEFT):
        load = loads.get(side)
        if load is None:
            feet[str(side)] = {"available": False, "reason": "no plate carries this foot"}
            continue
        covered = load.force_n[:, 2] > LOADED_N
        if covered.sum() < 5:
            feet[str(side)] = {
                "available": False,
                "reason": f"the plates carry this foot at {int(covered.sum())} nodes only",
                "plates": list(load.plates),
            }
            continue
        entry = {
            "available": True,
            "plates": list(load.plates),
            "nodes": int(covered.sum()),
            "covered_s": [float(t[covered].min()), float(t[covered].max())],
        }
        for i, axis in enumerate("xyz"):
            measured, model = load.force_n[covered, i], model_forces[side][covered, i]
            rmse = float(np.sqrt(np.mean((model - measured) ** 2)))
            r = (
                float(np.corrcoef(model, measured)[0, 1])
                if np.std(model) > 1e-9 and np.std(measured) > 1e-9
                else float("nan")
            )
            entry[axis] = {"r": r, "rmse_n": rmse, "rmse_bw": rmse / body_weight}
        vertical_model = model_forces[side][:, 2]
        vertical_measured = load.force_n[:, 2]
        entry["z"]["peak_model_s"] = float(t[covered][np.argmax(vertical_model[covered])])
        entry["z"]["peak_measured_s"] = float(t[covered][np.argmax(vertical_measured[covered])])
        entry["z"]["peak_model_n"] = float(vertical_model[covered].max())
        entry["z"]["peak_measured_n"] = float(vertical_measured[covered].max())
        both = covered & np.isfinite(model_cop[side][:, 0])
        cop_measured = load.centre_of_pressure_m
        if both.sum():
            error = model_cop[side][both, :2] - cop_measured[both, :2]
            entry["cop_rmse_m"] = {
                "x": float(np.sqrt(np.mean(error[:, 0] ** 2))),
                "y": float(np.sqrt(np.mean(error[:, 1] ** 2))),
            }
        feet[str(side)] = entry
    return {
        "available": any(v.get("available") for v in feet.values()),
        "body_weight_n": body_weight,
        "plate_assignment": {k: str(v) for k, v in assignment.items()},
        "feet": feet,
        "vertical_r": {k: v["z"]["r"] for k, v in feet.items() if v.get("available")},
        "vertical_rmse_bw": {k: v["z"]["rmse_bw"] for k, v in feet.items() if v.get("available")},
    }


def stability_analysis(result: ReconstructionResult, plates=()):
    """Table 5.5 gait parameters and Table 5.6 residual orbital energies
    (:func:`humoc.stability.analyze_motion`) of the reconstructed motion, sampled at 200 Hz
    and not filtered (it is already smooth), with the reconstructed events."""
    clock, q = result.sampled()
    motion = motion_from_model(
        result.study.model,
        q,
        clock,
        events=result.reconstructed_events(),
        force_plates=tuple(plates),
        source="gait reconstruction",
        cutoff_hz=None,
    )
    return analyze_motion(motion, com_cutoff_hz=None), motion

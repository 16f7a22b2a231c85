"""The stages of a stride (thesis Fig. 5.2): how each foot touches the ground in each, the
sequences of stages, and the stages of one recorded stride with their initial times."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum

import casadi as ca
import numpy as np

from humoc.errors import InputError
from humoc.mocap import GaitEvent, Side
from humoc.ocp import Contact
from humoc.options import choice
from humoc.studies.gait_reconstruction.events import MIN_PHASE_S, _other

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
class ForefootContact(StrEnum):
    SOLE = "sole"
    HINGE = "hinge"


FOREFOOT_CONTACTS = tuple(ForefootContact)
#: The hinge point that takes over each sole point's load at heel off (``"hinge"``).
HINGE_OF = {"hallux": "mtp1", "meta5": "mtp5"}

#: Phase durations are free within +- max(0.05 s, half the initial duration).
DURATION_SLACK = (0.05, 0.5)

#: Target node spacing [s] of the shooting grid.
NODE_SPACING_S = 0.02


#: Time constant of the trailing foot's share in double support, as a fraction of the double
#: support (:func:`trailing_share`).
SHARE_DECAY = 0.5


def trailing_share(tau, decay: float = SHARE_DECAY):
    """The trailing foot's share of the two feet's vertical ground force at the fraction
    ``tau`` of a double support (0 at the leading foot's heel strike, 1 at the trailing foot's
    toe off), for the smooth-transition prior: an exponential decay with time constant
    ``decay`` (a fraction of the double support), shifted and scaled to run from 1 at
    ``tau = 0`` to 0 at ``tau = 1``, ``(exp(-tau/decay) - exp(-1/decay)) / (1 -
    exp(-1/decay))``. The share falls fastest just after the heel strike (the leading limb's
    load acceptance) and reaches zero gently at the toe off. Works on floats, arrays and
    CasADi expressions."""
    if not decay > 0:
        raise InputError("double support share decay", f"must be positive, got {decay!r}")
    floor = math.exp(-1.0 / decay)
    exp = ca.exp if isinstance(tau, ca.SX | ca.MX | ca.DM) else np.exp
    return (exp(-tau / decay) - floor) / (1.0 - floor)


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


class StageSequence(StrEnum):
    """The sequences of stages (``ReconstructionSettings.sequence``)."""

    THESIS = "thesis"  # Fig. 5.2 as drawn
    HALLUX_PUSH_OFF = "hallux-push-off"
    FLAT = "flat"


SEQUENCES: dict[StageSequence, tuple[StageSpec, ...]] = {
    StageSequence.THESIS: STAGES_THESIS,
    StageSequence.HALLUX_PUSH_OFF: STAGES_HALLUX_PUSH_OFF,
    StageSequence.FLAT: STAGES_FLAT,
}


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


@dataclass(frozen=True)
class DoubleSupport:
    """A run of consecutive stages with both feet on the floor: their indices in the stage
    tuple, the trailing foot (on the floor before the run) and the leading one, and the run's
    initial start and end [s] (the leading foot's heel strike, the trailing foot's toe off)."""

    stages: tuple[int, ...]
    trailing: Side
    leading: Side
    start_s: float
    end_s: float


def double_supports(stages: Sequence[Stage]) -> tuple[DoubleSupport, ...]:
    """The double supports of a stage sequence: each maximal run of stages in which both feet
    touch, with the trailing foot the one that touched in the stage before the run (a run at
    the very start of the sequence has none before it and is skipped)."""
    both = [all(st.support.get(s) for s in (Side.RIGHT, Side.LEFT)) for st in stages]
    out, index = [], 0
    while index < len(stages):
        if not both[index] or index == 0:
            index += 1
            continue
        run = [index]
        while run[-1] + 1 < len(stages) and both[run[-1] + 1]:
            run.append(run[-1] + 1)
        before = stages[index - 1].support
        trailing = next(s for s in (Side.RIGHT, Side.LEFT) if before.get(s))
        out.append(
            DoubleSupport(
                tuple(run),
                trailing,
                _other(trailing),
                stages[run[0]].start_s,
                stages[run[-1]].end_s,
            )
        )
        index = run[-1] + 1
    return tuple(out)


def heel_single_supports(stages: Sequence[Stage]) -> tuple[tuple[Side, float, float], ...]:
    """(side, initial start [s], initial end [s]) of each stage with one foot on its heel
    alone (:func:`with_late_foot_flats`)."""
    out = []
    for stage in stages:
        touching = [(side, kind) for side, kind in stage.support.items() if kind]
        if len(touching) == 1 and touching[0][1] == "heel":
            out.append((touching[0][0], stage.start_s, stage.end_s))
    return tuple(out)


def _duration_bounds(d: float) -> tuple[float, float]:
    slack = max(DURATION_SLACK[0], DURATION_SLACK[1] * d)
    return min(max(MIN_PHASE_S, d - slack), d), d + slack  # d may round below MIN_PHASE_S


def _heel_stance(role: str, start: str, end: str, impact: bool = False) -> StageSpec:
    other = "B" if role == "A" else "A"
    return StageSpec(f"{role}_heel", {role: "heel", other: None}, impact, start, end)


def with_late_foot_flats(specs: Sequence[StageSpec], at: dict) -> tuple[StageSpec, ...]:
    """``specs`` with a single support on the heel wherever a foot's forefoot comes down
    only after the other foot's toe off (:func:`~.events.contact_times`): the heel stage
    after the heel strike then runs to that toe off, the stage from the foot flat to the toe
    off is dropped, the foot stands on its heel alone until its foot flat, and the stage
    after it begins at the foot flat with the forefoot's impact. At the stride's end the
    heel stage runs to the last toe off (the foot flat is after the stride); at its start,
    ``foot_flat_B_start`` splits the first stage the same way. Sequences without foot flats
    (``flat``) are returned as they are."""
    out = list(specs)
    for role in ("A", "B"):
        flat = f"foot_flat_{role}"
        index = next((i for i, sp in enumerate(out) if sp.start_event == flat), None)
        toe_off = out[index].end_event if index is not None else None
        if index is None or not at.get(flat, -math.inf) > at[toe_off]:
            continue
        heel = out[index - 1]
        out[index - 1] = replace(heel, end_event=toe_off)
        del out[index]
        if index < len(out):  # the single stance that followed the toe off
            after = out[index]
            out[index] = replace(after, start_event=flat, impact=True)
            out.insert(index, _heel_stance(role, toe_off, flat))
    if "foot_flat_B_start" in at and out and out[0].support.get("B") == "flat":
        first = out[0]
        out[0] = replace(first, start_event="foot_flat_B_start", impact=True)
        out.insert(0, _heel_stance("B", first.start_event, "foot_flat_B_start"))
    return tuple(out)


def build_stages(
    events: dict[str, GaitEvent],
    times: dict[str, float],
    sequence: StageSequence | str = StageSequence.THESIS,
    node_spacing_s: float = NODE_SPACING_S,
    forefoot: dict | None = None,
    double_support_spacing_s: float | None = None,
) -> tuple[Stage, ...]:
    """The stages of ``sequence`` (a key of ``SEQUENCES``) with their initial times from the
    stride's events and the contact times of :func:`contact_times`; each stage has
    ``round(duration / spacing)`` intervals, at least 2, with ``double_support_spacing_s``
    (default ``node_spacing_s``) as the spacing of the stages where both feet touch."""
    sequence = choice(StageSequence, sequence, "sequence")
    a = events["toe_off_A"].side
    roles = {"A": a, "B": _other(a)}
    at = {k: v.time_s for k, v in events.items()} | dict(times)
    stages = []
    for spec in with_late_foot_flats(SEQUENCES[sequence], at):
        start, end = at[spec.start_event], at[spec.end_event]
        if not end > start:
            raise InputError(
                "events",
                f"stage {spec.name}: {spec.end_event} ({end:.3f} s) is not after "
                f"{spec.start_event} ({start:.3f} s)",
                "check the order of the trial's events",
            )
        lower, upper = _duration_bounds(end - start)
        both = all(spec.support.values())
        spacing = double_support_spacing_s if both and double_support_spacing_s else None
        intervals = max(2, round((end - start) / (spacing or node_spacing_s)))
        support = {roles[r]: kind for r, kind in spec.support.items()}
        stages.append(Stage(spec, support, start, end, lower, upper, intervals, forefoot or {}))
    return tuple(stages)


def _axis(name: str) -> int:
    return "xyz".index(name)

"""Gait parameters (thesis §1.2.1, Table 5.5) and residual orbital energy (§5.3.4, Table 5.6).

A *step* of side S runs from the other foot's heel strike to the heel strike of S (S is the
front foot). Its double support runs from that first heel strike to the toe off of S, its
single support (S swinging, the other foot supporting) from the toe off of S to its heel
strike. Heel positions are ground projections at the heel strikes. Units SI inside; the
tables convert at the file boundary.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from humoc.mocap import EventKind, GaitEvent, Side
from humoc.stability.contact import SIDES, events_of, other
from humoc.stability.pendulum import (
    GRAVITY,
    capture_point,
    eigenfrequency,
    ground_projection,
    instantaneous_orbital_energy,
)


def interpolate(time_s, values, at_s) -> np.ndarray:
    """Linear interpolation of (n, k) samples at one time or several; NaN outside."""
    values = np.asarray(values, dtype=float)
    at = np.atleast_1d(np.asarray(at_s, dtype=float))
    out = np.stack(
        [
            np.interp(at, time_s, values[:, i], left=np.nan, right=np.nan)
            for i in range(values.shape[1])
        ],
        axis=-1,
    )
    return out if np.ndim(at_s) else out[0]


@dataclass(frozen=True)
class Step:
    """One step, ending with the heel strike of ``side`` (the front foot) [s]."""

    side: Side
    start_s: float
    heel_strike_s: float
    toe_off_s: float | None  # toe off of ``side`` inside the step: end of double support

    @property
    def duration_s(self) -> float:
        return self.heel_strike_s - self.start_s

    @property
    def double_support_s(self) -> float | None:
        return None if self.toe_off_s is None else self.toe_off_s - self.start_s

    @property
    def single_support_s(self) -> float | None:
        return None if self.toe_off_s is None else self.heel_strike_s - self.toe_off_s


def steps_from_events(events: Sequence[GaitEvent]) -> list[Step]:
    """Steps between consecutive heel strikes of opposite feet (same-foot pairs are skipped)."""
    strikes = sorted((e.time_s, e.side) for e in events if e.kind is EventKind.HEEL_STRIKE)
    steps = []
    for (t0, s0), (t1, s1) in zip(strikes, strikes[1:], strict=False):
        if s0 is s1:
            continue
        offs = [t for t in events_of(events, EventKind.TOE_OFF, s1) if t0 < t < t1]
        steps.append(Step(s1, t0, t1, offs[0] if offs else None))
    return steps


@dataclass(frozen=True)
class StepParameters:
    """Spatial and temporal parameters of one step (eqs. 1.1-1.4) [m], [s], [m/s]."""

    step: Step
    length_m: float  # (1.1) heel_front,x - heel_rear,x
    width_m: float  # |(1.2)| |heel_front,y - heel_rear,y|
    front_foot_outreach_m: float  # (1.4) heel_front,x - com,x at the heel strike
    rear_foot_outreach_m: float  # (1.3) com,x - heel_rear,x at the heel strike
    mean_com_velocity_m_s: float  # mean forward COM velocity over the step


@dataclass(frozen=True)
class GaitParameters:
    """Table 5.5: gait velocity and per-side means of the step parameters.

    ``per_side[side]`` maps parameter names (``step_length_m``, ``step_width_m``,
    ``single_support_s``, ``double_support_s``, ``stance_fraction``, ``swing_fraction``,
    ``front_foot_outreach_m``, ``rear_foot_outreach_m``, ``step_duration_s``) to the mean over
    that side's steps (NaN if none); ``steps`` has every step.
    """

    gait_velocity_m_s: float
    per_side: dict[Side, dict[str, float]]
    steps: tuple[StepParameters, ...]
    stance_fractions: dict[Side, tuple[float, ...]] = field(default_factory=dict)


def stance_fractions(events: Sequence[GaitEvent], side: Side) -> list[float]:
    """Stance / stride duration of one foot for each stride heel strike -> heel strike."""
    strikes = events_of(events, EventKind.HEEL_STRIKE, side)
    offs = events_of(events, EventKind.TOE_OFF, side)
    fractions = []
    for a, b in zip(strikes, strikes[1:], strict=False):
        inside = [t for t in offs if a < t < b]
        if inside:
            fractions.append((inside[0] - a) / (b - a))
    return fractions


def gait_parameters(
    events: Sequence[GaitEvent],
    time_s,
    com_m,
    com_velocity_m_s,
    heel_m: Mapping[Side, np.ndarray],
) -> GaitParameters:
    """Gait parameters of Table 5.5 from events, the COM and the heel trajectories.

    Gait velocity: forward COM displacement over the time between the first and the last heel
    strike at which the COM is known [m/s]. Step length and width: eqs. (1.1)-(1.2) between the
    heel-strike locations of consecutive steps (width as a positive distance, as the table
    lists it). FFO and RFO: eqs. (1.3)-(1.4) with the COM at the front heel strike and the
    rear heel at its own heel strike, so that FFO + RFO = step length. Without a COM
    (``com_m`` None) the COM-based parameters are NaN and the others are still given.
    """
    time_s = np.asarray(time_s, dtype=float)
    steps = steps_from_events(events)
    records = []
    for step in steps:
        front = interpolate(time_s, heel_m[step.side], step.heel_strike_s)
        rear = interpolate(time_s, heel_m[other(step.side)], step.start_s)
        if com_m is None:
            com = np.full(3, np.nan)
            velocity = np.array([np.nan])
        else:
            com = interpolate(time_s, com_m, step.heel_strike_s)
            inside = (time_s >= step.start_s) & (time_s <= step.heel_strike_s)
            velocity = np.asarray(com_velocity_m_s)[inside, 0]
        records.append(
            StepParameters(
                step,
                front[0] - rear[0],
                abs(front[1] - rear[1]),
                front[0] - com[0],
                com[0] - rear[0],
                float(np.nanmean(velocity)) if np.isfinite(velocity).any() else float("nan"),
            )
        )
    strikes = sorted(e.time_s for e in events if e.kind is EventKind.HEEL_STRIKE)
    com_x = np.array(
        [np.nan if com_m is None else interpolate(time_s, com_m, t)[0] for t in strikes]
    )
    known = [t for t, x in zip(strikes, com_x, strict=True) if np.isfinite(x)]
    velocity = float("nan")
    if len(known) >= 2:
        x0, x1 = (interpolate(time_s, com_m, t)[0] for t in (known[0], known[-1]))
        velocity = (x1 - x0) / (known[-1] - known[0])
    fractions = {side: tuple(stance_fractions(events, side)) for side in SIDES}
    per_side = {}
    for side in SIDES:
        own = [r for r in records if r.step.side is side]

        def mean(values):
            values = [v for v in values if v is not None and np.isfinite(v)]
            return float(np.mean(values)) if values else float("nan")

        stance = mean(fractions[side])
        per_side[side] = {
            "step_length_m": mean(r.length_m for r in own),
            "step_width_m": mean(r.width_m for r in own),
            "step_duration_s": mean(r.step.duration_s for r in own),
            "single_support_s": mean(r.step.single_support_s for r in own),
            "double_support_s": mean(r.step.double_support_s for r in own),
            "stance_fraction": stance,
            "swing_fraction": 1.0 - stance,
            "front_foot_outreach_m": mean(r.front_foot_outreach_m for r in own),
            "rear_foot_outreach_m": mean(r.rear_foot_outreach_m for r in own),
            "n_steps": float(len(own)),
        }
    return GaitParameters(velocity, per_side, tuple(records), fractions)


#: A foot's pendulum base: (side, times (n,)) -> ((n, 3) ground point [m], source per time).
FootBase = Callable[[Side, np.ndarray], tuple[np.ndarray, list[str]]]


class PendulumBase(StrEnum):
    """Where the LIPM of a support phase has its base (the r_cop of eq. 4.26).

    The thesis switches the base at each heel strike from the rear foot to the front foot and
    measures the distances r_com,x - r_cop,x as the foot outreaches RFO and FFO of eqs.
    (1.3)-(1.4) (Fig. 5.18, eq. 5.3): the base is the heel-strike location of the supporting
    foot, fixed during its support phase. The alternative follows the supporting foot's CoP.
    """

    HEEL_STRIKE_LOCATION = "heel_strike_location"
    CENTRE_OF_PRESSURE = "centre_of_pressure"


def heel_strike_base(events: Sequence[GaitEvent], time_s, heel_m: Mapping[Side, np.ndarray]):
    """A :data:`FootBase`: the ground location of the foot's latest heel strike at each time."""

    def base(side: Side, at) -> tuple[np.ndarray, list[str]]:
        at = np.atleast_1d(np.asarray(at, dtype=float))
        strikes = np.array(events_of(events, EventKind.HEEL_STRIKE, side))
        points = np.full((at.size, 3), np.nan)
        if side in heel_m and strikes.size:
            index = np.searchsorted(strikes, at + 1e-9) - 1
            known = index >= 0
            places = interpolate(time_s, heel_m[side], strikes)
            points[known] = places[index[known]]
            points[:, 2] = 0.0
        return points, ["heel strike"] * at.size

    return base


class PostImpact(StrEnum):
    """When the state "right after the impact" of a heel strike is taken (§5.3.4).

    A reconstruction with an impact model has the post-impact state at the heel strike itself;
    in a recording the collision is spread over the loading response, which ends with the
    double support (the other foot's toe off).
    """

    HEEL_STRIKE = "heel_strike"
    END_OF_DOUBLE_SUPPORT = "end_of_double_support"


@dataclass(frozen=True)
class HeelStrikeEnergy:
    """Residual instantaneous orbital energy around one heel strike (Table 5.6).

    Energies [m^2/s^2] are the sagittal (x) and lateral (y) components of E_inst; ``before``
    uses the rear foot's CoP as the pendulum base at the heel strike, ``after`` the front foot's
    at the post-impact time (eq. 5.2, Fig. 5.18). ``loss = after - before`` (negative when
    energy is lost, as Table 5.6 lists it). ``velocity_loss_m_s`` is v_com,x before minus after
    (Fig. 5.16). Capture points (4.28) and the gCOM at the heel strike are ground points [m].
    """

    side: Side
    heel_strike_s: float
    post_impact_s: float
    energy_before: np.ndarray
    energy_after: np.ndarray
    base_before_m: np.ndarray
    base_after_m: np.ndarray
    base_sources: tuple[str, str]
    capture_point_before_m: np.ndarray
    capture_point_after_m: np.ndarray
    gcom_m: np.ndarray
    velocity_before_m_s: float
    velocity_after_m_s: float

    @property
    def loss(self) -> np.ndarray:
        return self.energy_after - self.energy_before

    @property
    def velocity_loss_m_s(self) -> float:
        return self.velocity_before_m_s - self.velocity_after_m_s


def heel_strike_energies(
    events: Sequence[GaitEvent],
    time_s,
    com_m,
    com_velocity_m_s,
    foot_base: FootBase,
    post_impact: PostImpact = PostImpact.HEEL_STRIKE,
    gravity: float = GRAVITY,
) -> list[HeelStrikeEnergy]:
    """E_res,inst before and after each heel strike preceded by the other foot's strike.

    Heel strikes whose COM or bases are unknown give NaN energies rather than being dropped.
    """
    time_s = np.asarray(time_s, dtype=float)
    results = []
    for step in steps_from_events(events):
        t_hs = step.heel_strike_s
        offs = [t for t in events_of(events, EventKind.TOE_OFF, other(step.side)) if t > t_hs]
        t_ds = offs[0] if offs else float("nan")  # end of the double support
        t_post = t_hs if post_impact is PostImpact.HEEL_STRIKE else t_ds
        com = interpolate(time_s, com_m, [t_hs, t_post])
        velocity = interpolate(time_s, com_velocity_m_s, [t_hs, t_post])
        forward = interpolate(time_s, com_velocity_m_s, [t_hs, t_ds])[:, 0]
        base_rear, source_rear = foot_base(other(step.side), np.array([t_hs]))
        base_front, source_front = foot_base(step.side, np.array([t_post]))
        before = instantaneous_orbital_energy(com[0], velocity[0], base_rear[0], gravity)
        after = instantaneous_orbital_energy(com[1], velocity[1], base_front[0], gravity)
        omega = eigenfrequency(com[:, 2], gravity)
        points = capture_point(com, velocity, omega)
        results.append(
            HeelStrikeEnergy(
                step.side,
                t_hs,
                t_post,
                before,
                after,
                base_rear[0],
                base_front[0],
                (source_rear[0], source_front[0]),
                points[0],
                points[1],
                ground_projection(com[0]),
                float(forward[0]),
                float(forward[1]),
            )
        )
    return results


def support_phase_energy(
    events: Sequence[GaitEvent],
    time_s,
    com_m,
    com_velocity_m_s,
    foot_base: FootBase,
    gravity: float = GRAVITY,
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """E_inst over time with the pendulum base switched at each heel strike, eq. (5.2).

    From a heel strike of foot F to the next heel strike, the base is F's CoP (Fig. 5.17).

    Returns:
        ``(energy (n, 2) [m^2/s^2], supporting side per sample as a string array ("" before
        the first heel strike), base source per sample)``.
    """
    time_s = np.asarray(time_s, dtype=float)
    strikes = sorted((e.time_s, e.side) for e in events if e.kind is EventKind.HEEL_STRIKE)
    support = np.full(time_s.size, "", dtype=object)
    for k, (t, side) in enumerate(strikes):
        end = strikes[k + 1][0] if k + 1 < len(strikes) else np.inf
        support[(time_s >= t) & (time_s < end)] = str(side)
    base = np.full((time_s.size, 3), np.nan)
    sources = [""] * time_s.size
    for side in SIDES:
        mask = support == str(side)
        if mask.any():
            points, source = foot_base(side, time_s[mask])
            base[mask] = points
            for index, s in zip(np.flatnonzero(mask), source, strict=True):
                sources[index] = s
    energy = instantaneous_orbital_energy(com_m, com_velocity_m_s, base, gravity)
    return energy, support.astype(str), sources

"""The optional and pairwise terms of a gait reconstruction's objective, added to the
study's problem by :class:`~.problem.GaitReconstruction`: the measured markers and plate
forces (off by default), each foot's ground-force rate, and the smooth-transition prior of
double support (off by default). The per-node fit, its regularisations and the IK-implied
ground force are the study's own ``fit`` terms (docs/reconstruction.md, "Objective")."""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from humoc.mocap import Side
from humoc.ocp import (
    ConsecutiveNodes,
    LeastSquares,
    OptimalControlProblem,
    PairLeastSquares,
    PhaseSwitch,
)
from humoc.stability.contact import foot_loads
from humoc.studies.gait_reconstruction.reference import Reference
from humoc.studies.gait_reconstruction.settings import DoubleSupportRate
from humoc.studies.gait_reconstruction.stages import (
    DoubleSupport,
    _axis,
    double_supports,
    trailing_share,
)
from humoc.studies.gait_reconstruction.validation import LOADED_N, _assign_plates

if TYPE_CHECKING:
    from humoc.studies.gait_reconstruction.problem import GaitReconstruction


def add_marker_terms(study: GaitReconstruction, problem: OptimalControlProblem) -> tuple[str, ...]:
    """``marker_weight * (p_i(q) - m_i(t))`` for the model markers recorded in at least
    90 % of the stride's frames (gaps linearly interpolated); returns their names."""
    markers = study.markers
    clock = markers.first_time_s + np.arange(markers.positions_m.shape[0]) / markers.rate_hz
    window = (clock >= study.start_s - 0.05) & (clock <= study.end_s + 0.05)
    names = set(study.functions.point_names)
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
        return ()
    reference = Reference.fit(
        clock[window],
        np.hstack(columns),
        study.start_s - 0.05,
        study.end_s + 0.05,
    )
    indices = [study.functions.point_index(n) for n in chosen]
    weight, t0 = study.settings.marker_weight, study.start_s
    for stage in study.stages:
        problem.add_objective(
            f"markers/{stage.name}",
            LeastSquares(
                lambda n: (
                    weight
                    * (
                        ca.vec(study.functions.marker_positions(n.q)[:, indices])
                        - reference(n.t + t0)
                    )
                ),
                stage.name,
            ),
        )
    return tuple(chosen)


def add_plate_force_terms(study: GaitReconstruction, problem: OptimalControlProblem) -> None:
    """``grf_weight / BW * (sum of the foot's vertical forces - plate's)`` on the stages
    where the foot is in contact and its plate reads over ``LOADED_N`` throughout."""
    t = study.ik_time_s
    assignment = _assign_plates(study.functions, t, study.ik_q, study.plates)
    loads = foot_loads(study.plates, assignment, t)
    weight = study.settings.grf_weight / study.body_weight_n
    t0 = study.start_s
    for side, load in loads.items():
        reference = Reference.fit(
            t,
            load.force_n[:, 2:3],
            study.start_s - 0.05,
            study.end_s + 0.05,
        )
        for stage in study.stages:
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


def add_force_rate_terms(study: GaitReconstruction, problem: OptimalControlProblem) -> None:
    """``w * int |dF_foot/dt / BW|^2 dt`` for each foot's total ground force F_foot (the
    sum over its contact points, per axis), ``w = force_rate_regularisation``: within each
    phase the differences of consecutive nodes over ``sqrt(h)``; across each phase switch
    the difference between the last node before and the first node after it (a foot not
    in contact has F = 0), over the next phase's ``sqrt(h)``. Impulses of the impacts are
    separate variables and are not charged. Objectives ``force_rate/<phase>`` and
    ``force_rate/<before>-><after>``."""
    weight = study.settings.force_rate_regularisation
    scale = 1.0 / study.body_weight_n
    both = {st.name for st in study.stages if all(st.support.get(x) for x in Side)}
    total = study.settings.double_support_force_rate is DoubleSupportRate.TOTAL

    def foot_sum(axes, summed):  # (6, n_axes): rows right x y z, left x y z
        rows = np.zeros((6, len(axes)))
        for column, (point, axis) in enumerate(axes):
            side = 0 if summed or point.endswith(f"_{Side.RIGHT}") else 3
            rows[side + _axis(axis), column] = 1.0
        return ca.DM(rows)

    def rate(pair):  # with TOTAL, a pair touching a double support: both feet summed
        summed = total and (pair.first.phase in both or pair.second.phase in both)
        first = ca.mtimes(foot_sum(pair.first.contact_axes, summed), pair.first.contact_forces)
        second = ca.mtimes(foot_sum(pair.second.contact_axes, summed), pair.second.contact_forces)
        return scale * (second - first) / ca.sqrt(pair.step)

    phases = problem.phases
    for index, phase in enumerate(phases):
        if phase.contact_axes:
            problem.add_objective(
                f"force_rate/{phase.name}",
                PairLeastSquares(rate, ConsecutiveNodes(phase.name)),
                weight,
            )
        before = phases[index - 1] if index else None
        if before is not None and (before.contact_axes or phase.contact_axes):
            problem.add_objective(
                f"force_rate/{before.name}->{phase.name}",
                PairLeastSquares(rate, PhaseSwitch(before.name, phase.name)),
                weight,
            )


def add_share_terms(study: GaitReconstruction, problem: OptimalControlProblem) -> None:
    """The smooth-transition prior of each double support (:func:`double_supports`):
    at its every node ``(F_trail - s(tau) (F_trail + F_lead)) / BW``, weight
    ``double_support_share_weight``, with F the feet's vertical forces (sums over their
    contact points), ``s`` = :func:`trailing_share` and ``tau`` the node's time as a
    fraction of the double support's initial span (heel strike to toe off of the events;
    the solved switches stay within ``EVENT_TOLERANCE_S`` of them). Objectives
    ``share/<phase>``."""
    s = study.settings
    for support in double_supports(study.stages):
        for index in support.stages:
            stage = study.stages[index]
            problem.add_objective(
                f"share/{stage.name}",
                LeastSquares(
                    lambda n, d=support: share_residual(
                        n, d, study.start_s, study.body_weight_n, s.double_support_share_decay
                    ),
                    stage.name,
                ),
                s.double_support_share_weight,
            )


def share_residual(
    node, support: DoubleSupport, clock_offset_s: float, body_weight_n: float, decay: float
):
    """The smooth-transition residual of a node of a double support, ``(F_trail - s(tau)
    (F_trail + F_lead)) / BW`` [1], F the vertical forces of the trailing and leading feet
    (sums over each foot's contact points, told apart by their ``_right`` / ``_left``
    suffix), ``s`` = :func:`trailing_share` with ``decay``, ``tau = (t - start) / (end -
    start)`` on the double support's initial span and ``t = node.t + clock_offset_s`` [s]
    (``node.t`` counts from the problem's start)."""

    def vertical(side):
        return sum(
            (
                node.contact_forces[k]
                for k, (point, axis) in enumerate(node.contact_axes)
                if axis == "z" and point.endswith(f"_{side}")
            ),
            ca.SX(0),
        )

    trailing, leading = vertical(support.trailing), vertical(support.leading)
    tau = (node.t + clock_offset_s - support.start_s) / (support.end_s - support.start_s)
    return (trailing - trailing_share(tau, decay) * (trailing + leading)) / body_weight_n

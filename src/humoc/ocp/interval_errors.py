"""How well a solution satisfies the dynamics between its nodes.

The implicit formulations enforce the equations of motion at the nodes (and, for
``IMPLICIT_SIMPSON``, at the interval midpoints); between them the states follow the closed-form
shooting map. This module re-integrates every shooting interval of a solved phase from its
first node by a fine fixed-step RK4 integrator of the model's forward dynamics, under the
solution's joint torques, contact forces and external forces interpolated over the interval
as the phase's controls are (linearly for ``PIECEWISE_LINEAR``, held at the interval's first
value for ``PIECEWISE_CONSTANT``), and reports how far the integrated end misses the next
node: per degree of freedom, and per contact axis for the contact points' positions.

The contact forces enter as given generalized forces ``J_c^T lambda`` (open loop): a contact
point that the re-integration moves has received forces between the nodes that do not hold it
where the node constraints put it. Small values show that the grid resolves the dynamics and
the optimiser has not exploited the discretisation; large values show where it has.

For ``IMPLICIT_SIMPSON`` the midpoint values are not part of a :class:`PhaseSolution`, so the
forces are interpolated linearly between the nodes (the formulation's quadratic profile is
then approximated; the errors of both are of the same order).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from humoc.errors import InputError
from humoc.model import DofKind
from humoc.ocp.phase import ControlInterpolation, Phase
from humoc.ocp.solution import PhaseSolution, Solution

#: RK4 steps per shooting interval (an interval of 20 ms gives 0.5 ms steps).
DEFAULT_SUBSTEPS = 40


@dataclass(frozen=True)
class IntervalErrors:
    """The interval errors of one phase (SI units).

    Attributes:
        phase: the phase's name.
        q: (nq, intervals) integrated q at each interval's end minus the next node's q
            [rad for rotations, m for translations].
        qdot: (nq, intervals) the same for the velocities [rad/s, m/s].
        contact: (contact axes, intervals) the same for the positions of the phase's contact
            points along their constrained axes [m].
        contact_axes: the ``(point, axis)`` pairs of the rows of ``contact``.
        rotation: (nq,) True for the rows of ``q`` that are rotations.
        substeps: RK4 steps per interval.
    """

    phase: str
    q: np.ndarray
    qdot: np.ndarray
    contact: np.ndarray
    contact_axes: tuple[tuple[str, str], ...]
    rotation: np.ndarray
    substeps: int = DEFAULT_SUBSTEPS

    @property
    def intervals(self) -> int:
        return self.q.shape[1]

    def max_joint_angle_rad(self) -> float:
        """Largest |error| of a rotational degree of freedom over all intervals [rad]."""
        return _max_abs(self.q[self.rotation])

    def max_translation_m(self) -> float:
        """Largest |error| of a translational degree of freedom over all intervals [m]."""
        return _max_abs(self.q[~self.rotation])

    def max_contact_m(self) -> float:
        """Largest |error| of a contact point along a constrained axis [m] (0 without
        contacts)."""
        return _max_abs(self.contact)

    def joint_angle_rad_per_interval(self) -> np.ndarray:
        """(intervals,) largest |error| of a rotation in each interval [rad]."""
        if not self.rotation.any():
            return np.zeros(self.intervals)
        return np.max(np.abs(self.q[self.rotation]), axis=0)

    def summary(self) -> dict:
        return {
            "intervals": self.intervals,
            "max_joint_angle_rad": self.max_joint_angle_rad(),
            "max_translation_m": self.max_translation_m(),
            "max_contact_point_m": self.max_contact_m(),
        }


def _max_abs(values: np.ndarray) -> float:
    return float(np.max(np.abs(values))) if values.size else 0.0


def interval_errors(
    phase: Phase, solution: PhaseSolution, substeps: int = DEFAULT_SUBSTEPS
) -> IntervalErrors:
    """Re-integrate every interval of ``phase`` from its first node of ``solution`` (module
    docstring) with ``substeps`` RK4 steps per interval.

    Raises:
        InputError: for a phase whose model takes design parameters (not supported), or a
            solution that does not belong to the phase.
    """
    if phase.model_parameter is not None:
        raise InputError(
            f"phase {phase.name}",
            "interval errors of a model with design parameters are not supported",
        )
    if solution.name != phase.name or np.asarray(solution.q).shape[1] != phase.n_nodes:
        raise InputError(
            f"phase {phase.name}",
            f"the solution {solution.name!r} does not match the phase "
            f"({np.asarray(solution.q).shape[1]} nodes, the phase has {phase.n_nodes})",
        )
    if not isinstance(substeps, int) or substeps < 1:
        raise InputError("substeps", f"must be a positive integer, got {substeps!r}")
    functions = phase.model
    nq, intervals = functions.nq, phase.intervals
    linear = phase.controls is ControlInterpolation.PIECEWISE_LINEAR
    q = np.asarray(solution.q, dtype=float)
    qdot = np.asarray(solution.qdot, dtype=float)
    steps = np.diff(np.asarray(solution.time, dtype=float)) / substeps
    forces = [
        _ends(np.asarray(values, dtype=float), intervals, linear)
        for values in (solution.tau, solution.contact_forces, solution.external_forces)
    ]
    step = _rk4_step(phase).map(intervals)
    state = np.vstack([q[:, :-1], qdot[:, :-1]])
    for k in range(substeps):
        state = np.asarray(
            step(
                state,
                *[v for pair in forces for v in pair],
                steps[None, :],
                k / substeps,
                1.0 / substeps,
            )
        )
    contact_rows = _contact_positions(phase)
    contact = np.zeros((0, intervals))
    if contact_rows is not None:
        reached = np.asarray(contact_rows.map(intervals)(state[:nq]))
        contact = reached - np.asarray(contact_rows.map(intervals)(q[:, 1:]))
    return IntervalErrors(
        phase=phase.name,
        q=state[:nq] - q[:, 1:],
        qdot=state[nq:] - qdot[:, 1:],
        contact=contact,
        contact_axes=phase.contact_axes,
        rotation=np.array([d.kind is DofKind.ROTATION for d in functions.tree.dofs]),
        substeps=substeps,
    )


def problem_interval_errors(
    problem, solution: Solution, substeps: int = DEFAULT_SUBSTEPS
) -> dict[str, IntervalErrors]:
    """:func:`interval_errors` of every phase of ``problem`` (an
    :class:`~humoc.ocp.OptimalControlProblem`) in ``solution``, by phase name."""
    return {
        phase.name: interval_errors(phase, solution.phase(phase.name), substeps)
        for phase in problem.phases
    }


def errors_summary(errors: dict[str, IntervalErrors]) -> dict:
    """The JSON entry of :func:`problem_interval_errors`: the largest errors over all phases
    and per phase."""
    phases = {name: e.summary() for name, e in errors.items()}
    keys = ("max_joint_angle_rad", "max_translation_m", "max_contact_point_m")
    overall = {key: max((p[key] for p in phases.values()), default=0.0) for key in keys}
    substeps = sorted({e.substeps for e in errors.values()})
    return {**overall, "integrator": "rk4", "substeps": substeps, "phases": phases}


def _ends(values: np.ndarray, intervals: int, linear: bool) -> tuple[np.ndarray, np.ndarray]:
    """The values at the start and end of each interval ((rows, intervals) each): node values
    for linear interpolation, the interval's first value twice when held constant."""
    if values.shape[1] == 0 or values.shape[0] == 0:
        empty = np.zeros((values.shape[0], intervals))
        return empty, empty
    start = values[:, :intervals]
    if linear and values.shape[1] == intervals + 1:
        return start, values[:, 1 : intervals + 1]
    return start, start


def _contact_positions(phase: Phase) -> ca.Function | None:
    if not phase.contact_axes:
        return None
    rows = phase.model.axis_rows(phase.contact_axes)
    q = ca.SX.sym("q", phase.model.nq)
    return ca.Function("contact_positions", [q], [rows(q, ca.SX.zeros(phase.model.nq))[0]])


def _rk4_step(phase: Phase) -> ca.Function:
    """One RK4 step in one interval: ``(x, tau0, tau1, lambda0, lambda1, f0, f1, h, s, w) ->
    x(t + h)``, the forces blended linearly from their start to their end value over the
    interval, ``s`` the step's start and ``w`` its length as fractions of the interval."""
    functions = phase.model
    nq = functions.nq
    actuated = list(functions.actuated)
    selection = np.zeros((nq, len(actuated)))
    selection[actuated, range(len(actuated))] = 1.0
    contact_rows = functions.axis_rows(phase.contact_axes) if phase.contact_axes else None
    external_rows = functions.axis_rows(phase.external_axes) if phase.external_axes else None
    x = ca.MX.sym("x", 2 * nq)
    tau = [ca.MX.sym(f"tau{i}", len(actuated)) for i in range(2)]
    lam = [ca.MX.sym(f"lambda{i}", len(phase.contact_axes)) for i in range(2)]
    ext = [ca.MX.sym(f"f{i}", len(phase.external_axes)) for i in range(2)]
    h, s = ca.MX.sym("h"), ca.MX.sym("s")

    def blended(pair, fraction):
        return pair[0] + fraction * (pair[1] - pair[0])

    def rhs(state, fraction):
        q, qd = state[:nq], state[nq:]
        generalized = ca.mtimes(selection, blended(tau, fraction))
        for rows, pair in ((contact_rows, lam), (external_rows, ext)):
            if rows is not None:
                jacobian = rows(q, qd)[1]
                generalized += ca.mtimes(jacobian.T, blended(pair, fraction))
        return ca.vertcat(qd, functions.forward_dynamics(q, qd, generalized))

    width = ca.MX.sym("width")  # the step as a fraction of the interval
    k1 = rhs(x, s)
    k2 = rhs(x + h / 2 * k1, s + width / 2)
    k3 = rhs(x + h / 2 * k2, s + width / 2)
    k4 = rhs(x + h * k3, s + width)
    end = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("rk4_step", [x, *tau, *lam, *ext, h, s, width], [end])


__all__ = [
    "DEFAULT_SUBSTEPS",
    "IntervalErrors",
    "errors_summary",
    "interval_errors",
    "problem_interval_errors",
]

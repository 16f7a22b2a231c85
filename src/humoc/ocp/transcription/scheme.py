"""What a formulation contributes to a transcription: its per-node variables, its dynamics
constraints, the completion of a phase's initial guess and the quadrature of Lagrange terms.

:class:`Scheme` is the interface; :mod:`~humoc.ocp.transcription.implicit`,
:mod:`~humoc.ocp.transcription.simpson` and :mod:`~humoc.ocp.transcription.explicit`
implement it, one per :class:`~humoc.ocp.transcription.Formulation`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from humoc.ocp.phase import ControlInterpolation, Phase
from humoc.ocp.transcription.variables import ObjectiveTerm, PhaseVariables

if TYPE_CHECKING:
    from humoc.ocp.transcription.core import Transcription


class Scheme:
    """The formulation-specific steps of a transcription (the defaults do nothing)."""

    def node_variables(self, transcription: Transcription, phase: Phase):
        """(qddot, contact_forces) decision variables of ``phase`` at its nodes, or
        (None, an empty matrix) where the formulation has none."""
        raise NotImplementedError

    def interval_variables(self, transcription: Transcription, v: PhaseVariables) -> None:
        """Variables inside the intervals (none by default)."""

    def complete_guess(self, transcription: Transcription, v: PhaseVariables, given) -> None:
        """Derive the guesses not ``given`` from the guessed positions (none by default)."""

    def finish_guess(self, transcription: Transcription, v: PhaseVariables) -> None:
        """Bounds and guesses of interval variables from the nodes' (none by default)."""

    def dynamics(self, transcription: Transcription, v: PhaseVariables) -> None:
        """Add the equations of motion and the shooting continuity of ``v``."""
        raise NotImplementedError

    def lagrange_samples(
        self,
        transcription: Transcription,
        v: PhaseVariables,
        function: ca.Function,
        args_at,
        weight: float,
    ) -> ca.MX:
        """The quadrature of ``integral function dt`` over the phase (sum of its samples),
        with its node terms appended to the transcription's objective parts: the trapezoidal
        rule over nodes for piecewise-linear controls, the rectangle rule over intervals with
        each interval's control for piecewise-constant ones."""
        n = v.phase.n_nodes
        if v.phase.controls is ControlInterpolation.PIECEWISE_LINEAR:
            rule = np.ones(n)
            rule[[0, -1]] = 0.5
        else:
            rule = np.r_[np.ones(n - 1), 0.0]
        return node_rule_samples(transcription, v, function, args_at, rule, weight)


def node_rule_samples(transcription, v, function, args_at, rule, weight) -> ca.MX:
    """``sum_k h w_k integrand(node k)`` with the weights ``rule`` over the nodes."""
    n, n_intervals = v.phase.n_nodes, v.phase.intervals
    args = [
        *args_at(list(range(n))),
        ca.repmat(v.duration / n_intervals, 1, n),
        ca.DM(rule).T,
    ]
    wrapper = scalar_wrapper(function, "lagrange")
    samples, node = transcription._apply(wrapper, args, n)
    transcription.objective_parts.append(ObjectiveTerm(node, weight))
    return ca.sum2(samples)


def scalar_wrapper(function: ca.Function, kind: str) -> ca.Function:
    """A per-node scalar from a node function: the integrand times ``h * w`` (Lagrange),
    the sum of its rows (Mayer) or its squared norm (least squares)."""
    inputs = [ca.SX.sym(f"z{i}", function.size_in(i)) for i in range(function.n_in())]
    value = function(*inputs)
    extra = []
    if kind == "lagrange":
        h, w = ca.SX.sym("h"), ca.SX.sym("w")
        extra = [h, w]
        value = h * w * value
    elif kind == "mayer":
        value = ca.sum1(value)
    else:
        value = ca.sumsqr(value)
    return ca.Function(f"{function.name()}_{kind}", [*inputs, *extra], [value])

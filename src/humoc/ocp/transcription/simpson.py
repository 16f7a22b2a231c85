"""``Formulation.IMPLICIT_SIMPSON``: the implicit form with the equations of motion also at
the interval midpoints.

As ``IMPLICIT``, and the equations of motion (and contact accelerations) also hold at every
interval midpoint, where the accelerations and contact forces are extra variables; the
acceleration is quadratic through the three values, so the state integrates exactly with
fourth-order accuracy (a Hermite-Simpson-type scheme), and Lagrange terms use Simpson's rule
with the integrand evaluated at the midpoints too. Controls must be piecewise linear. It costs
one more inverse dynamics per interval. Neither implicit form by itself stops an optimiser
from exploiting fast modes that a coarse grid does not resolve; bounding the accelerations
does (``docs/ocp.md``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from humoc.errors import InputError
from humoc.ocp.phase import ControlInterpolation
from humoc.ocp.transcription.implicit import ImplicitScheme
from humoc.ocp.transcription.scheme import node_rule_samples
from humoc.ocp.transcription.variables import ObjectiveTerm, PhaseVariables

if TYPE_CHECKING:
    from humoc.ocp.transcription.core import Transcription


class SimpsonScheme(ImplicitScheme):
    """``Formulation.IMPLICIT_SIMPSON`` (module docstring)."""

    def interval_variables(self, t: Transcription, v: PhaseVariables) -> None:
        phase, p = v.phase, v.phase.name
        if phase.controls is not ControlInterpolation.PIECEWISE_LINEAR:
            raise InputError(
                f"phase {p}: controls",
                "IMPLICIT_SIMPSON needs continuous piecewise-linear controls",
                "use ControlInterpolation.PIECEWISE_LINEAR or Formulation.IMPLICIT",
            )
        m = phase.intervals
        v.qddot_mid = t._variable(
            f"{p}/qddot_mid",
            phase.model.nq,
            m,
            -np.inf,
            np.inf,
            0.0,
            scale=10.0 if t.scaling else 1.0,
        )
        v.contact_forces_mid = ca.MX(0, m)
        if phase.contact_axes:
            force_block = t.block(f"{p}/contact_forces")
            v.contact_forces_mid = t._variable(
                f"{p}/contact_forces_mid",
                len(phase.contact_axes),
                m,
                force_block.lower[:, :1],
                np.inf,
                0.0,
                scale=force_block.scale,
            )

    def finish_guess(self, t: Transcription, v: PhaseVariables) -> None:
        """Midpoint guesses (IMPLICIT_SIMPSON) are the means of the neighbouring nodes'."""
        if v.qddot_mid is None:
            return
        p = v.phase.name
        for node_name, mid_name in (
            ("qddot", "qddot_mid"),
            ("contact_forces", "contact_forces_mid"),
        ):
            try:
                mid = t.block(f"{p}/{mid_name}")
            except KeyError:
                continue
            nodes = t.block(f"{p}/{node_name}")
            # the looser of the neighbouring nodes' bounds (user bounds apply to nodes)
            mid.lower = np.minimum(nodes.lower[:, :-1], nodes.lower[:, 1:])
            mid.upper = np.maximum(nodes.upper[:, :-1], nodes.upper[:, 1:])
            initial = 0.5 * (nodes.initial[:, :-1] + nodes.initial[:, 1:])
            mid.initial = np.clip(initial, mid.lower, mid.upper)

    def intervals(self, t: Transcription, v: PhaseVariables, node: ca.Function) -> None:
        """Quadratic acceleration through the node and midpoint values; the equations of
        motion also hold at every interval midpoint (IMPLICIT_SIMPSON).

        With ``a(s) = a0 L0(s) + am Lm(s) + a1 L1(s)`` on ``s in [0, 1]`` (Lagrange basis at
        0, 1/2, 1) the state integrates exactly to ``qdot1 = qdot0 + h (a0 + 4 am + a1) / 6``,
        ``q1 = q0 + h qdot0 + h^2 (a0 + 2 am) / 6`` and, at the midpoint,
        ``qdot_m = qdot0 + h (5 a0 + 8 am - a1) / 24``,
        ``q_m = q0 + h qdot0 / 2 + h^2 (7 a0 + 6 am - a1) / 96``. The controls at the midpoint
        are the mean of the interval's ends.
        """
        phase, model = v.phase, v.phase.model
        nq, m = model.nq, phase.intervals
        q0, qd0, a0, am, a1, q1, qd1 = (
            ca.SX.sym(s, nq) for s in ("q0", "qd0", "a0", "am", "a1", "q1", "qd1")
        )
        h = ca.SX.sym("h")
        gap = ca.vertcat(
            q1 - (q0 + h * qd0 + h**2 * (a0 + 2 * am) / 6),
            qd1 - (qd0 + h * (a0 + 4 * am + a1) / 6),
        )
        shoot = ca.Function("simpson_gap", [q0, qd0, a0, am, a1, q1, qd1, h], [gap])
        step = ca.repmat(v.duration / m, 1, m)
        gaps, term = t._apply(
            shoot,
            [
                v.q[:, :-1],
                v.qdot[:, :-1],
                v.qddot[:, :-1],
                v.qddot_mid,
                v.qddot[:, 1:],
                v.q[:, 1:],
                v.qdot[:, 1:],
                step,
            ],
            m,
        )
        t.add_constraint(f"{phase.name}/continuity", gaps, term=term)

        tau = ca.SX.sym("tau", len(model.actuated))
        lam = ca.SX.sym("lam", len(phase.contact_axes))
        ext = ca.SX.sym("ext", len(phase.external_axes))
        p = ca.SX.sym("p", v.model_parameter.numel())
        q_mid = q0 + h * qd0 / 2 + h**2 * (7 * a0 + 6 * am - a1) / 96
        qd_mid = qd0 + h * (5 * a0 + 8 * am - a1) / 24
        midpoint = ca.Function(
            "midpoint_dynamics",
            [q0, qd0, a0, am, a1, h, tau, lam, ext, p],
            [node(q_mid, qd_mid, am, tau, lam, ext, p)],
        )
        tau_mid = 0.5 * (v.tau[:, :-1] + v.tau[:, 1:])
        ext_mid = 0.5 * (v.external_forces[:, :-1] + v.external_forces[:, 1:])
        v.tau_mid, v.external_mid = tau_mid, ext_mid
        values, term = t._apply(
            midpoint,
            [
                v.q[:, :-1],
                v.qdot[:, :-1],
                v.qddot[:, :-1],
                v.qddot_mid,
                v.qddot[:, 1:],
                step,
                tau_mid,
                v.contact_forces_mid,
                ext_mid,
                ca.repmat(v.model_parameter, 1, m),
            ],
            m,
        )
        t.add_constraint(f"{phase.name}/midpoint_dynamics", values, term=term)

    def lagrange_samples(self, t, v, function, args_at, weight) -> ca.MX:
        """Simpson's rule, ``h/6 (f0 + 4 f_mid + f1)`` per interval."""
        n = v.phase.n_nodes
        rule = np.full(n, 2.0 / 6.0)
        rule[[0, -1]] = 1.0 / 6.0
        samples, node = self._midpoint_lagrange(t, v, function)
        t.objective_parts.append(ObjectiveTerm(node, weight))
        return ca.sum2(samples) + node_rule_samples(t, v, function, args_at, rule, weight)

    def _midpoint_lagrange(self, t: Transcription, v: PhaseVariables, function: ca.Function):
        """The midpoint samples ``4 h / 6 * integrand(midpoint)`` of Simpson's rule; the
        midpoint state is computed inside the node function from the interval's node values,
        so that every argument stays linear in the decision variables."""
        phase, model = v.phase, v.phase.model
        nq, m = model.nq, phase.intervals
        q0, qd0, a0, am, a1 = (ca.SX.sym(s, nq) for s in ("q0", "qd0", "a0", "am", "a1"))
        h, t0, duration = ca.SX.sym("h"), ca.SX.sym("t0"), ca.SX.sym("duration")
        tau = ca.SX.sym("tau", len(model.actuated))
        lam = ca.SX.sym("lam", len(phase.contact_axes))
        ext = ca.SX.sym("ext", len(phase.external_axes))
        parameters = [ca.SX.sym(p, s.numel()) for p, s in t.parameter_symbols.items()]
        q_mid = q0 + h * qd0 / 2 + h**2 * (7 * a0 + 6 * am - a1) / 96
        qd_mid = qd0 + h * (5 * a0 + 8 * am - a1) / 24
        value = function(t0 + h / 2, duration, q_mid, qd_mid, am, tau, lam, ext, *parameters)
        wrapped = ca.Function(
            f"{function.name()}_midpoint_lagrange",
            [q0, qd0, a0, am, a1, h, t0, duration, tau, lam, ext, *parameters],
            [h * 4.0 / 6.0 * value],
        )
        times = v.times(np.linspace(0.0, 1.0, phase.n_nodes)[:-1])
        args = [
            v.q[:, :-1],
            v.qdot[:, :-1],
            v.qddot[:, :-1],
            v.qddot_mid,
            v.qddot[:, 1:],
            ca.repmat(v.duration / m, 1, m),
            times,
            ca.repmat(v.duration, 1, m),
            v.tau_mid,
            v.contact_forces_mid,
            v.external_mid,
            *[ca.repmat(t.parameter_symbols[p], 1, m) for p in t.parameter_symbols],
        ]
        return t._apply(wrapped, args, m)

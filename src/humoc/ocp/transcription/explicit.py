"""``Formulation.EXPLICIT_RK4``: forward dynamics inside a fixed-step RK4 integrator.

The classical form: ``substeps`` RK4 steps per interval, controls piecewise constant or
linear over the interval. Phases with rigid contacts are not supported in this form. It is the
reference for accuracy and the naive baseline of the benchmarks.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca

from humoc.errors import InputError
from humoc.ocp.phase import ControlInterpolation, Phase
from humoc.ocp.transcription.scheme import Scheme
from humoc.ocp.transcription.variables import PhaseVariables

if TYPE_CHECKING:
    from humoc.ocp.transcription.core import Transcription


class ExplicitRk4Scheme(Scheme):
    """``Formulation.EXPLICIT_RK4`` (module docstring)."""

    def node_variables(self, t: Transcription, phase: Phase):
        if phase.contacts:
            raise InputError(
                f"phase {phase.name}",
                "has rigid contacts, which the explicit RK4 formulation does not support",
                "use Formulation.IMPLICIT or IMPLICIT_SIMPSON",
            )
        return None, ca.MX(0, phase.n_nodes)

    def dynamics(self, t: Transcription, v: PhaseVariables) -> None:
        phase, model = v.phase, v.phase.model
        if phase.model_parameter is not None:
            raise InputError(
                f"phase {phase.name}: model_parameter",
                "the explicit RK4 formulation does not take model parameters",
                "use Formulation.IMPLICIT or IMPLICIT_SIMPSON",
            )
        nq, n_intervals = model.nq, phase.intervals
        q, qd = ca.SX.sym("q", nq), ca.SX.sym("qd", nq)
        nu, ne = len(model.actuated), len(phase.external_axes)
        u0, u1 = ca.SX.sym("u0", nu), ca.SX.sym("u1", nu)
        e0, e1 = ca.SX.sym("e0", ne), ca.SX.sym("e1", ne)
        h = ca.SX.sym("h")
        generalized = t._generalized_force(phase)

        def rhs(qq, vv, uu, ee):
            return vv, model.forward_dynamics(qq, vv, generalized(qq, uu, ee, ca.SX(0, 1)))

        linear = phase.controls is ControlInterpolation.PIECEWISE_LINEAR
        x_q, x_v = q, qd
        dt = h / t.substeps
        for s in range(t.substeps):

            def control(fraction, s=s):
                if not linear:
                    return u0, e0
                w = (s + fraction) / t.substeps
                return (1 - w) * u0 + w * u1, (1 - w) * e0 + w * e1

            k1 = rhs(x_q, x_v, *control(0.0))
            k2 = rhs(x_q + dt / 2 * k1[0], x_v + dt / 2 * k1[1], *control(0.5))
            k3 = rhs(x_q + dt / 2 * k2[0], x_v + dt / 2 * k2[1], *control(0.5))
            k4 = rhs(x_q + dt * k3[0], x_v + dt * k3[1], *control(1.0))
            x_q = x_q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            x_v = x_v + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        q1, qd1 = ca.SX.sym("q1", nq), ca.SX.sym("qd1", nq)
        shoot = ca.Function(
            "rk4_gap", [q, qd, u0, u1, e0, e1, q1, qd1, h], [ca.vertcat(q1 - x_q, qd1 - x_v)]
        )
        v.node_tau = t._node_controls(phase, v.tau)
        v.node_external = t._node_controls(phase, v.external_forces)
        if linear:
            u_start, u_end = v.tau[:, :-1], v.tau[:, 1:]
            e_start, e_end = v.external_forces[:, :-1], v.external_forces[:, 1:]
        else:
            u_start = u_end = v.tau
            e_start = e_end = v.external_forces
        gaps = t.map_over_nodes(shoot, n_intervals)(
            v.q[:, :-1],
            v.qdot[:, :-1],
            u_start,
            u_end,
            e_start,
            e_end,
            v.q[:, 1:],
            v.qdot[:, 1:],
            ca.repmat(v.duration / n_intervals, 1, n_intervals),
        )
        t.add_constraint(f"{phase.name}/continuity", gaps)
        tau_all = ca.SX.sym("tau", nu)
        ext_all = ca.SX.sym("ext", ne)
        accel = ca.Function(
            "acceleration",
            [q, qd, tau_all, ext_all],
            [model.forward_dynamics(q, qd, generalized(q, tau_all, ext_all, ca.SX(0, 1)))],
        )
        v.node_qddot = t.map_over_nodes(accel, phase.n_nodes)(
            v.q, v.qdot, v.node_tau, v.node_external
        )

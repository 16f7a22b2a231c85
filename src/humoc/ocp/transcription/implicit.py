"""``Formulation.IMPLICIT``: the equations of motion as constraints at the nodes.

Every node carries the accelerations and the contact forces as variables. The equations of
motion enter as constraints at the nodes in inverse-dynamics form,
``ID(q, qdot, qddot) - S^T tau - J_c^T lambda - J_e^T f_ext = 0``, together with the contact
acceleration constraints ``J_c qddot + dJ_c/dt qdot = 0`` (2.22). Over an interval the
acceleration is interpolated like the controls, so the shooting map is exact and closed-form:
linear (continuous piecewise-linear controls, second-order accurate)
``qdot+ = qdot + h (a0 + a1) / 2``, ``q+ = q + h qdot + h^2 (2 a0 + a1) / 6``; or constant
(piecewise-constant controls, first-order accurate) ``qdot+ = qdot + h a0``,
``q+ = q + h qdot + h^2 a0 / 2``.

Contact constraints hold at the acceleration level at the nodes; the position and velocity
invariants (2.24, 2.25) are stated where a contact starts, by an impact transition or by the
user's point constraints, and between them the contact velocity drifts by O(h^2)
(``docs/ocp.md``). Nothing evaluates forward dynamics or inverts a constrained mass matrix.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from humoc.ocp.phase import ControlInterpolation, Phase, bind_parameters
from humoc.ocp.transcription.scheme import Scheme
from humoc.ocp.transcription.variables import NodePart, PhaseVariables

if TYPE_CHECKING:
    from humoc.ocp.transcription.core import Transcription


class ImplicitScheme(Scheme):
    """``Formulation.IMPLICIT`` (module docstring)."""

    def node_variables(self, t: Transcription, phase: Phase):
        p, model = phase.name, phase.model
        qddot = t._variable(
            f"{p}/qddot",
            model.nq,
            phase.n_nodes,
            -np.inf,
            np.inf,
            0.0,
            scale=10.0 if t.scaling else 1.0,
        )
        contact = ca.MX(0, phase.n_nodes)
        axes = phase.contact_axes
        if axes:
            unilateral = {(c.point, c.unilateral_axis) for c in phase.contacts}
            c_low = np.array([[0.0 if a in unilateral else -np.inf] for a in axes])
            contact = t._variable(
                f"{p}/contact_forces",
                len(axes),
                phase.n_nodes,
                c_low,
                np.inf,
                0.0,
                scale=t._force_scale(model),
            )
        return qddot, contact

    def complete_guess(self, t: Transcription, v: PhaseVariables, given) -> None:
        """Fill the guesses the user left out from the guessed positions: velocities and
        accelerations by finite differences over the node times, then controls and contact
        forces from the inverse dynamics at each node: the contact forces balance the
        unactuated rows (least squares, minimum norm), the controls take the rest; all are
        clipped to their bounds. Guesses the user gave are kept."""
        phase = v.phase
        value = None
        if phase.model_parameter is not None:
            value = t.block(f"parameter_{phase.model_parameter}").initial.ravel()
        model = bind_parameters(phase.model, value)
        q = t.block(f"{phase.name}/q").initial
        times = np.linspace(0.0, phase.initial_duration, phase.n_nodes)
        qdot = (
            np.gradient(q, times, axis=1)
            if "qdot" not in given
            else t.block(f"{phase.name}/qdot").initial
        )
        qddot = np.gradient(qdot, times, axis=1)
        if "qdot" not in given:
            t.block(f"{phase.name}/qdot").initial = qdot
        if "qddot" not in given:
            t.block(f"{phase.name}/qddot").initial = qddot
        if "tau" in given:
            return
        actuated = list(model.actuated)
        unactuated = [i for i in range(model.nq) if i not in set(actuated)]
        rows = model.axis_rows(phase.contact_axes) if phase.contact_axes else None
        force_block = t.block(f"{phase.name}/contact_forces") if rows is not None else None
        tau = np.zeros((len(actuated), phase.n_nodes))
        forces = np.zeros((len(phase.contact_axes), phase.n_nodes))
        for k in range(phase.n_nodes):
            generalized = np.asarray(
                model.inverse_dynamics(q[:, k], qdot[:, k], qddot[:, k])
            ).ravel()
            if rows is not None:
                jacobian = np.asarray(rows(q[:, k], qdot[:, k])[1])
                if "contact_forces" in given:
                    forces[:, k] = force_block.initial[:, k]
                elif unactuated:
                    # the contact forces carry what the actuators cannot (the floating base)
                    forces[:, k] = np.linalg.lstsq(
                        jacobian[:, unactuated].T, generalized[unactuated], rcond=None
                    )[0]
                generalized = generalized - jacobian.T @ forces[:, k]
            tau[:, k] = generalized[actuated]
        tau_block = t.block(f"{phase.name}/tau")
        columns = tau_block.initial.shape[1]
        tau_block.initial = np.clip(tau[:, :columns], tau_block.lower, tau_block.upper)
        if force_block is not None and "contact_forces" not in given:
            force_block.initial = np.clip(forces, force_block.lower, force_block.upper)

    # --- dynamics ---------------------------------------------------------------------------

    def dynamics(self, t: Transcription, v: PhaseVariables) -> None:
        """Inverse dynamics and contact accelerations at the nodes (module docstring), then
        the shooting continuity of :meth:`intervals`."""
        phase = v.phase
        p, parameter = t._model_parameter(phase)
        model = bind_parameters(phase.model, p if phase.model_parameter else None)
        nq, n = model.nq, phase.n_nodes
        q, qd, a = (ca.SX.sym(s, nq) for s in ("q", "qd", "a"))
        tau = ca.SX.sym("tau", len(model.actuated))
        lam = ca.SX.sym("lam", len(phase.contact_axes))
        ext = ca.SX.sym("ext", len(phase.external_axes))
        force = t._generalized_force(phase)(q, tau, ext, p)
        residual = model.inverse_dynamics(q, qd, a) - force
        outputs = [residual]
        if phase.contact_axes:
            _, jacobian, bias = model.axis_rows(phase.contact_axes)(q, qd)
            residual = residual - ca.mtimes(jacobian.T, lam)
            outputs = [residual, ca.mtimes(jacobian, a) + bias]
        node = ca.Function("dynamics", [q, qd, a, tau, lam, ext, p], [ca.vertcat(*outputs)])
        v.node_qddot = v.qddot
        v.node_tau = t._node_controls(phase, v.tau)
        v.node_external = t._node_controls(phase, v.external_forces)
        v.model_parameter = parameter
        values, term = t._apply(
            node,
            [
                v.q,
                v.qdot,
                v.qddot,
                v.node_tau,
                v.contact_forces,
                v.node_external,
                ca.repmat(parameter, 1, n),
            ],
            n,
        )
        if not phase.external_axes and phase.model_parameter is None:
            term.parts = dynamics_parts(t, phase)
        t.add_constraint(f"{phase.name}/dynamics", values, term=term)
        self.intervals(t, v, node)

    def intervals(self, t: Transcription, v: PhaseVariables, node: ca.Function) -> None:
        """The closed-form shooting map of the interpolated acceleration (module docstring);
        ``node`` is the dynamics residual of one node."""
        phase, model = v.phase, v.phase.model
        nq, n_intervals = model.nq, phase.intervals
        q, qd, a = (ca.SX.sym(s, nq) for s in ("q", "qd", "a"))
        h = ca.SX.sym("h")
        a1, q1, qd1 = ca.SX.sym("a1", nq), ca.SX.sym("q1", nq), ca.SX.sym("qd1", nq)
        if phase.controls is ControlInterpolation.PIECEWISE_LINEAR:
            # acceleration linear over the interval, like the controls
            gap = ca.vertcat(
                q1 - (q + h * qd + h**2 * (2 * a + a1) / 6),
                qd1 - (qd + h * (a + a1) / 2),
            )
        else:
            # acceleration constant over the interval, like the controls
            gap = ca.vertcat(q1 - (q + h * qd + h**2 * a / 2), qd1 - (qd + h * a))
        shoot = ca.Function("shooting_gap", [q, qd, a, a1, q1, qd1, h], [gap])
        step = v.duration / n_intervals
        gaps, term = t._apply(
            shoot,
            [
                v.q[:, :-1],
                v.qdot[:, :-1],
                v.qddot[:, :-1],
                v.qddot[:, 1:],
                v.q[:, 1:],
                v.qdot[:, 1:],
                ca.repmat(step, 1, n_intervals),
            ],
            n_intervals,
        )
        t.add_constraint(f"{phase.name}/continuity", gaps, term=term)


def dynamics_parts(t: Transcription, phase: Phase) -> tuple:
    """The implicit dynamics ``[ID(q, qd, a) - S tau - J^T lam; J a + b]`` as the sum of the
    inverse dynamics, the actuation and one part per contact point (its rows of J and b)."""
    model = phase.model
    nq, nu = model.nq, len(model.actuated)
    everything = tuple(range(nq))
    key = id(model)

    def inverse_dynamics():
        q, qd, a = (ca.SX.sym(s, nq) for s in ("q", "qd", "a"))
        return ca.Function("inverse_dynamics_part", [q, qd, a], [model.inverse_dynamics(q, qd, a)])

    def actuation():
        tau = ca.SX.sym("tau", nu)
        selection = np.zeros((nq, nu))
        for column, dof in enumerate(model.actuated):
            selection[dof, column] = -1.0
        return ca.Function("actuation_part", [tau], [ca.mtimes(ca.DM(selection), tau)])

    parts = [
        NodePart(
            t._part(("inverse_dynamics", key), inverse_dynamics),
            ((0, everything), (1, everything), (2, everything)),
            everything,
        )
    ]
    if nu:
        parts.append(
            NodePart(t._part(("actuation", key), actuation), ((3, tuple(range(nu))),), everything)
        )
    for point, (names, rows) in t._point_groups(phase.contact_axes).items():

        def contact(point=point, names=names):
            q, qd, a = (ca.SX.sym(s, nq) for s in ("q", "qd", "a"))
            lam = ca.SX.sym("lam", len(names))
            _, jacobian, bias = model.axis_rows(tuple((point, n) for n in names))(q, qd)
            return ca.Function(
                f"contact_part_{point}_{''.join(names)}",
                [q, qd, a, lam],
                [ca.vertcat(-ca.mtimes(jacobian.T, lam), ca.mtimes(jacobian, a) + bias)],
            )

        parts.append(
            NodePart(
                t._part(("contact", key, point, names), contact),
                ((0, everything), (1, everything), (2, everything), (4, rows)),
                everything + tuple(nq + r for r in rows),
            )
        )
    return tuple(parts)

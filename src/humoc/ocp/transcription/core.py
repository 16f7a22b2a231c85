"""Direct multiple shooting of a multi-phase problem into one NLP (thesis §3.2).

:class:`Transcription` creates the decision variables of every phase, joins the phases by
their transitions and adds the problem's constraints and objectives
(:mod:`~humoc.ocp.transcription.user_terms`); the formulation's :class:`Scheme` adds the
dynamics inside the shooting intervals (:mod:`~humoc.ocp.transcription.implicit`,
:mod:`~humoc.ocp.transcription.simpson`, :mod:`~humoc.ocp.transcription.explicit`).

Node functions (dynamics, continuity, user terms) are built once per phase as CasADi functions
of one node's symbols and evaluated over the nodes with ``Function.map`` (optionally in
threads). The NLP (``x``, ``f``, ``g``, bounds, initial guess) is reachable through
:attr:`Transcription.nlp` and :meth:`Transcription.add_constraint`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from humoc.errors import InputError
from humoc.ocp.phase import ControlInterpolation, Phase, bind_parameters
from humoc.ocp.solvers import Ipopt, solve_transcription
from humoc.ocp.terms import LeastSquares, select_nodes
from humoc.ocp.transcription.explicit import ExplicitRk4Scheme
from humoc.ocp.transcription.implicit import ImplicitScheme
from humoc.ocp.transcription.scheme import Scheme, scalar_wrapper
from humoc.ocp.transcription.simpson import SimpsonScheme
from humoc.ocp.transcription.user_terms import add_constraint_term, add_objective_terms
from humoc.ocp.transcription.variables import (
    ConstraintBlock,
    Formulation,
    NodePart,
    NodeTerm,
    ObjectiveTerm,
    PhaseVariables,
    VariableBlock,
)
from humoc.ocp.transitions import Continuous, FreeJump, Impact
from humoc.options import choice

if TYPE_CHECKING:
    from humoc.ocp.problem import OptimalControlProblem


#: The scheme of each formulation.
SCHEMES: dict[Formulation, type[Scheme]] = {
    Formulation.IMPLICIT: ImplicitScheme,
    Formulation.IMPLICIT_SIMPSON: SimpsonScheme,
    Formulation.EXPLICIT_RK4: ExplicitRk4Scheme,
}


@dataclass
class Transcription:
    """The NLP of an :class:`OptimalControlProblem` and the map back to its variables."""

    problem: OptimalControlProblem
    formulation: Formulation = Formulation.IMPLICIT
    substeps: int = 4
    parallel_threads: int = 1
    scaling: bool = True
    codegen: bool | str = False  # True, False or "cached" (OptimalControlProblem.transcribe)
    blocks: list[VariableBlock] = field(default_factory=list)
    constraint_blocks: list[ConstraintBlock] = field(default_factory=list)
    objective_terms: dict[str, ca.MX] = field(default_factory=dict)
    objective_parts: list[ObjectiveTerm] = field(default_factory=list)
    phases: list[PhaseVariables] = field(default_factory=list)
    impulses: dict[int, ca.MX] = field(default_factory=dict)
    parameter_symbols: dict[str, ca.MX] = field(default_factory=dict)
    build_seconds: float = 0.0
    _parts: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        self.formulation = choice(Formulation, self.formulation, "formulation")
        self.scheme = SCHEMES[self.formulation]()
        started = time.perf_counter()
        self._build()
        self.build_seconds = time.perf_counter() - started

    # --- variables --------------------------------------------------------------------------

    def _variable(self, name, rows, cols, lower, upper, initial, scale=1.0) -> ca.MX:
        """A block of decision variables; returns it in physical units.

        The NLP works with the block divided by ``scale`` (a typical magnitude: body weight
        for contact forces, the torque bound for controls), which keeps the KKT system of
        mixed units (metres, radians, newtons) well conditioned. Bounds and guesses are kept in
        physical units; :attr:`nlp` divides them by the scale.
        """
        symbol = ca.MX.sym(name, rows, cols)
        shape = (rows, cols)
        block = VariableBlock(
            name,
            symbol,
            np.broadcast_to(np.asarray(lower, float), shape).copy(),
            np.broadcast_to(np.asarray(upper, float), shape).copy(),
            np.broadcast_to(np.asarray(initial, float), shape).copy(),
            float(scale),
        )
        self.blocks.append(block)
        return symbol * block.scale if block.scale != 1.0 else symbol

    def _force_scale(self, model) -> float:
        """Body weight [N] of ``model`` (1 when scaling is off or the model is weightless)."""
        weight = model.tree.gravity_m_s2 * model.tree.total_mass_kg
        return weight if self.scaling and weight > 0 else 1.0

    def block(self, name: str) -> VariableBlock:
        for b in self.blocks:
            if b.name == name:
                return b
        raise KeyError(name)

    def add_constraint(self, name: str, expression, lower=0.0, upper=0.0, term=None) -> None:
        """Add ``lower <= expression <= upper`` to the NLP (the escape hatch).

        ``expression`` is built from the symbols of :attr:`phases` (``PhaseVariables``),
        :attr:`parameter_symbols` and :attr:`impulses`.
        """
        expression = ca.vec(ca.MX(expression))
        shape = (expression.numel(),)
        self.constraint_blocks.append(
            ConstraintBlock(
                name,
                expression,
                np.broadcast_to(np.asarray(lower, float), shape).copy(),
                np.broadcast_to(np.asarray(upper, float), shape).copy(),
                term,
            )
        )

    def add_least_squares(
        self, name: str, function: ca.Function, args: list, count: int, weight: float = 1.0
    ) -> None:
        """Add ``weight * sum_k |function(args[:, k])|^2`` to the objective (the escape hatch
        for terms that couple nodes, e.g. differences of consecutive nodes' forces).

        ``function`` is an SX function of one column of each argument; ``args`` are MX
        matrices with ``count`` columns built from the symbols of :attr:`phases`. Arguments
        linear in the decision variables keep the node-structured derivatives exact.
        """
        if name in self.objective_terms:
            raise InputError("objective", f"duplicate name {name!r}", "give each term its own name")
        samples, node = self._apply(scalar_wrapper(function, "least_squares"), args, count)
        _, residual = self._apply(function, args, count)
        self.objective_parts.append(ObjectiveTerm(node, float(weight), residual))
        value = ca.sum2(samples)
        self.objective_terms[name] = value
        self.objective = self.objective + float(weight) * value

    def _apply(self, function: ca.Function, args: list, count: int):
        """Evaluate ``function`` over ``count`` columns of ``args``; returns (values, term)."""
        values = self.map_over_nodes(function, count)(*args)
        return values, NodeTerm(function, list(args), count)

    # --- building ---------------------------------------------------------------------------

    def _build(self) -> None:
        problem = self.problem
        for name, parameter in problem.parameters.items():
            initial, lower, upper = parameter.arrays()
            self.parameter_symbols[name] = self._variable(
                f"parameter_{name}",
                parameter.size,
                1,
                lower[:, None],
                upper[:, None],
                initial[:, None],
            )
        start_time, chained = ca.MX(0), []
        for phase in problem.phases:
            if not start_time.is_constant():
                # the phase's start as a variable tied to the previous phase's end by one
                # linear row: each node then depends on its own phase's start and duration
                # only, not on every earlier duration, so the Hessian's node blocks stay local
                # and grow linearly with the phases (docs/ocp.md, "Free phase durations")
                symbol = self._variable(f"{phase.name}/start_time", 1, 1, -np.inf, np.inf, 0.0)
                chained.append((symbol, start_time))
                start_time = symbol
            variables = self._phase_variables(phase, start_time)
            self.phases.append(variables)
            start_time = start_time + variables.duration
        self._apply_overrides()
        for symbol, previous_end in chained:
            self.block(symbol.name()).initial[:] = self._initial_value(previous_end)
            self.add_constraint(f"start_time/{symbol.name().split('/')[0]}", symbol - previous_end)
        for variables in self.phases:
            self.scheme.dynamics(self, variables)
        for index, transition in enumerate(problem.transitions):
            self._transition(index, transition)
        for name, constraint in problem.constraints.items():
            add_constraint_term(self, name, constraint)
        add_objective_terms(self)
        self._impulse_terms()
        self._check_constraint_rows()

    def _initial_value(self, expression) -> float:
        """``expression`` (of variable blocks) at the blocks' initial values."""
        symbols = [b.symbol for b in self.blocks]
        values = [b.initial / b.scale for b in self.blocks]
        value = ca.Function("initial", symbols, [expression])(*values)
        return float(value)

    def _check_constraint_rows(self) -> None:
        """Refuse user constraint rows that depend on no decision variable: they make the KKT
        matrix singular (for example the y of a point in a planar model)."""
        x = ca.vertcat(*[ca.vec(b.symbol) for b in self.blocks])
        for block in self.constraint_blocks:
            if not block.name.startswith("constraint/"):
                continue
            pattern = ca.jacobian_sparsity(block.expression, x)
            rows = np.zeros(block.expression.numel(), dtype=bool)
            rows[np.unique(np.asarray(pattern.get_triplet()[0], dtype=int))] = True
            if not rows.all():
                first = int(np.flatnonzero(~rows)[0])
                raise InputError(
                    block.name.removeprefix("constraint/"),
                    f"row {first} of the stacked node values depends on no decision variable",
                    "drop constant rows, e.g. the y of a point in a planar model",
                )

    def _phase_variables(self, phase: Phase, start_time) -> PhaseVariables:
        model = phase.model
        tree = model.tree
        nq, n, nu = model.nq, phase.n_nodes, phase.n_control_nodes
        actuated = model.actuated
        p = phase.name
        q_low = np.array([d.position_bounds[0] for d in tree.dofs])[:, None]
        q_high = np.array([d.position_bounds[1] for d in tree.dofs])[:, None]
        v_low = np.array([d.velocity_bounds[0] for d in tree.dofs])[:, None]
        v_high = np.array([d.velocity_bounds[1] for d in tree.dofs])[:, None]
        dofs = tree.dofs
        u_low = np.array([dofs[i].torque_bounds[0] for i in actuated]).reshape(-1, 1)
        u_high = np.array([dofs[i].torque_bounds[1] for i in actuated]).reshape(-1, 1)
        q0 = np.clip(0.0, q_low, q_high)
        u0 = np.clip(0.0, u_low, u_high)
        q = self._variable(f"{p}/q", nq, n, q_low, q_high, q0)
        qdot = self._variable(f"{p}/qdot", nq, n, v_low, v_high, 0.0)
        qddot, contact = self.scheme.node_variables(self, phase)
        finite = np.abs(np.r_[u_low.ravel(), u_high.ravel()])
        finite = finite[np.isfinite(finite)]
        tau_scale = float(finite.max()) if finite.size and self.scaling else 1.0
        tau = self._variable(f"{p}/tau", len(actuated), nu, u_low, u_high, u0, scale=tau_scale)
        n_ext = len(phase.external_axes)
        external = (
            self._variable(f"{p}/external_forces", n_ext, nu, -np.inf, np.inf, 0.0)
            if n_ext
            else ca.MX(0, nu)
        )
        if phase.free_duration:
            d = phase.duration
            duration = self._variable(f"{p}/duration", 1, 1, d.lower, d.upper, d.initial)
        else:
            duration = ca.MX(float(phase.duration))
        variables = PhaseVariables(
            phase, q, qdot, qddot, tau, contact, external, duration, start_time
        )
        self.scheme.interval_variables(self, variables)
        return variables

    def _apply_overrides(self) -> None:
        problem = self.problem
        for override in problem.bounds:
            block = self.block(f"{override.phase}/{override.variable}")
            columns = select_nodes(
                override.nodes,
                block.lower.shape[1],
                f"bounds of {override.phase}/{override.variable}",
            )
            for array, value in ((block.lower, override.lower), (block.upper, override.upper)):
                if value is not None:
                    array[:, columns] = np.broadcast_to(
                        value.reshape(-1, 1) if value.ndim else value, (array.shape[0], 1)
                    )
        for (phase, variable), guess in problem.guesses.items():
            name = f"{phase}/{variable}"
            try:
                block = self.block(name)
            except KeyError:
                continue  # e.g. qddot guesses in the explicit formulation
            block.initial = guess.resample(block.lower.shape[0], block.lower.shape[1], name)
        for v in self.phases:
            if v.phase.name not in problem.derived_guesses:
                continue
            given = {variable for (phase, variable) in problem.guesses if phase == v.phase.name}
            self.scheme.complete_guess(self, v, given)
        for v in self.phases:
            self.scheme.finish_guess(self, v)

    # --- dynamics ---------------------------------------------------------------------------

    @staticmethod
    def _node_controls(phase: Phase, controls: ca.MX) -> ca.MX:
        """Controls at every node: piecewise constant ones hold the last value at the end."""
        if phase.controls is ControlInterpolation.PIECEWISE_LINEAR:
            return controls
        if controls.shape[0] == 0:
            return ca.MX(0, phase.n_nodes)
        return ca.horzcat(controls, controls[:, -1])

    def map_over_nodes(self, function: ca.Function, count: int) -> ca.Function:
        """``function`` mapped over ``count`` columns, in threads if the transcription asks."""
        if self.parallel_threads > 1:
            return function.map(count, "thread", self.parallel_threads)
        return function.map(count)

    def _model_parameter(self, phase: Phase):
        """(SX symbol, MX decision variable) of the phase's model parameter; empty if none."""
        if phase.model_parameter is None:
            return ca.SX.sym("p", 0), ca.MX(0, 1)
        if phase.model_parameter not in self.parameter_symbols:
            raise InputError(
                f"phase {phase.name}: model_parameter",
                f"no shared parameter named {phase.model_parameter!r}",
                "add it with problem.add_parameter(SharedParameter(...)) first",
            )
        symbol = self.parameter_symbols[phase.model_parameter]
        return ca.SX.sym("p", symbol.numel()), symbol

    def _generalized_force(self, phase: Phase):
        """SX function (q, tau, f_ext, p) -> S^T tau + J_e^T f_ext."""
        model = bind_parameters(phase.model, None)
        q = ca.SX.sym("q", model.nq)
        tau = ca.SX.sym("tau", len(model.actuated))
        external = ca.SX.sym("f", len(phase.external_axes))
        p, _ = self._model_parameter(phase)
        model = bind_parameters(phase.model, p if phase.model_parameter else None)
        selection = np.zeros((model.nq, len(model.actuated)))
        for column, dof in enumerate(model.actuated):
            selection[dof, column] = 1.0
        force = ca.mtimes(selection, tau)
        if phase.external_axes:
            _, jacobian, _ = model.axis_rows(phase.external_axes)(q, ca.SX.zeros(model.nq))
            force = force + ca.mtimes(jacobian.T, external)
        return ca.Function("generalized_force", [q, tau, external, p], [force])

    def _part(self, key, build) -> ca.Function:
        """The part function of ``key``, built once per transcription (so its derivatives are
        generated once for every phase that uses it)."""
        if key not in self._parts:
            self._parts[key] = build()
        return self._parts[key]

    @staticmethod
    def _point_groups(axes) -> dict:
        """point -> (its axes, their rows in ``axes``), in order of first appearance."""
        groups: dict = {}
        for row, (point, axis) in enumerate(axes):
            names, rows = groups.setdefault(point, ([], []))
            names.append(axis)
            rows.append(row)
        return {p: (tuple(a), tuple(r)) for p, (a, r) in groups.items()}

    # --- transitions ------------------------------------------------------------------------

    def _transition(self, index: int, transition) -> None:
        before, after = self.phases[index], self.phases[index + 1]
        name = f"{before.phase.name}->{after.phase.name}"
        if isinstance(transition, FreeJump):
            return
        self.add_constraint(f"{name}/positions", after.q[:, 0] - before.q[:, -1])
        if isinstance(transition, Continuous):
            self.add_constraint(f"{name}/velocities", after.qdot[:, 0] - before.qdot[:, -1])
            return
        assert isinstance(transition, Impact)
        phase = after.phase
        contacts = transition.contacts or phase.contacts
        for contact in contacts:
            if contact.point not in phase.model.point_names:
                raise InputError(f"transition {name}", f"unknown point {contact.point!r}")
        axes = tuple((c.point, a) for c in contacts for a in c.axes)
        if not axes:
            raise InputError(
                f"transition {name}",
                "an impact needs contacts",
                "give the next phase contacts or Impact(contacts=...)",
            )
        unilateral = {(c.point, c.unilateral_axis) for c in contacts}
        low = np.array([[0.0 if a in unilateral else -np.inf] for a in axes])
        impulse = self._variable(
            f"{name}/impulses",
            len(axes),
            1,
            low,
            np.inf,
            0.0,
            scale=self._force_scale(phase.model) * 0.1,
        )
        self.impulses[index] = impulse
        p, parameter = self._model_parameter(phase)
        model = bind_parameters(phase.model, p if phase.model_parameter else None)
        q, v_minus, v_plus = (ca.SX.sym(s, model.nq) for s in ("q", "v_minus", "v_plus"))
        lam = ca.SX.sym("impulse", len(axes))
        _, jacobian, _ = model.axis_rows(axes)(q, ca.SX.zeros(model.nq))
        e = transition.restitution
        impact = ca.Function(
            "impact_map",
            [q, v_minus, v_plus, lam, p],
            [
                ca.vertcat(
                    ca.mtimes(model.mass_matrix(q), v_plus - v_minus) - ca.mtimes(jacobian.T, lam),
                    ca.mtimes(jacobian, v_plus) + e * ca.mtimes(jacobian, v_minus),
                )
            ],
        )
        values, term = self._apply(
            impact, [before.q[:, -1], before.qdot[:, -1], after.qdot[:, 0], impulse, parameter], 1
        )
        if phase.model_parameter is None:
            term.parts = self._impact_parts(phase.model, axes, e)
        self.add_constraint(f"{name}/impact", values, term=term)

    def _impulse_terms(self) -> None:
        """``impulse_weight * |Lambda|^2`` of every impact that charges its impulses."""
        for index, transition in enumerate(self.problem.transitions):
            if isinstance(transition, Impact) and transition.impulse_weight > 0:
                impulse = self.impulses[index]
                before, after = self.phases[index].phase.name, self.phases[index + 1].phase.name
                symbol = ca.SX.sym("impulse", impulse.numel())
                self.add_least_squares(
                    f"impulse/{before}->{after}",
                    ca.Function("impulse", [symbol], [symbol]),
                    [impulse],
                    1,
                    transition.impulse_weight,
                )

    def _impact_parts(self, model, axes, restitution: float) -> tuple:
        """The impact map (2.27) as the sum of ``M(q) (v+ - v-)`` and one part per contact
        point (``-J^T Lambda`` and ``J v+ + e J v-`` on its rows)."""
        nq = model.nq
        everything = tuple(range(nq))
        key = id(model)

        def momentum():
            q, v0, v1 = (ca.SX.sym(s, nq) for s in ("q", "v_minus", "v_plus"))
            return ca.Function(
                "impact_momentum_part", [q, v0, v1], [ca.mtimes(model.mass_matrix(q), v1 - v0)]
            )

        parts = [
            NodePart(
                self._part(("impact_momentum", key), momentum),
                ((0, everything), (1, everything), (2, everything)),
                everything,
            )
        ]
        for point, (names, rows) in self._point_groups(axes).items():

            def contact(point=point, names=names):
                q, v0, v1 = (ca.SX.sym(s, nq) for s in ("q", "v_minus", "v_plus"))
                lam = ca.SX.sym("impulse", len(names))
                _, jacobian, _ = model.axis_rows(tuple((point, n) for n in names))(
                    q, ca.SX.zeros(nq)
                )
                return ca.Function(
                    f"impact_part_{point}_{''.join(names)}",
                    [q, v0, v1, lam],
                    [
                        ca.vertcat(
                            -ca.mtimes(jacobian.T, lam),
                            ca.mtimes(jacobian, v1) + restitution * ca.mtimes(jacobian, v0),
                        )
                    ],
                )

            parts.append(
                NodePart(
                    self._part(("impact", key, point, names, restitution), contact),
                    ((0, everything), (1, everything), (2, everything), (3, rows)),
                    everything + tuple(nq + r for r in rows),
                )
            )
        return tuple(parts)

    # --- the NLP ----------------------------------------------------------------------------

    @property
    def nlp(self) -> dict:
        """``{"x", "f", "g"}`` and numeric ``lbx, ubx, x0, lbg, ubg`` of the NLP."""
        x = ca.vertcat(*[ca.vec(b.symbol) for b in self.blocks])
        g = (
            ca.vertcat(*[c.expression for c in self.constraint_blocks])
            if self.constraint_blocks
            else ca.MX(0, 1)
        )

        def stack(arrays):
            return np.concatenate([a.ravel(order="F") for a in arrays]) if arrays else np.zeros(0)

        return {
            "x": x,
            "f": self.objective,
            "g": g,
            "lbx": stack([b.lower / b.scale for b in self.blocks]),
            "ubx": stack([b.upper / b.scale for b in self.blocks]),
            "x0": stack([b.initial / b.scale for b in self.blocks]),
            "lbg": stack([c.lower for c in self.constraint_blocks]),
            "ubg": stack([c.upper for c in self.constraint_blocks]),
        }

    @property
    def is_least_squares(self) -> bool:
        return bool(self.problem.objectives) and all(
            isinstance(w.term, LeastSquares) for w in self.problem.objectives.values()
        )

    def solve(self, solver=None, initial=None, progress=None):
        """Solve with ``solver`` (default :class:`Ipopt`), from ``initial`` x if given;
        ``progress`` receives a :class:`~humoc.ocp.solvers.SolverProgress` per iteration."""
        return solve_transcription(self, solver or Ipopt(), initial, progress)

"""Direct multiple shooting of a multi-phase problem into one NLP (thesis §3.2).

Two formulations of the dynamics inside the shooting intervals:

``Formulation.IMPLICIT`` (default)
    Every node carries the accelerations and the contact forces as variables. The equations
    of motion enter as constraints at the nodes in inverse-dynamics form,
    ``ID(q, qdot, qddot) - S^T tau - J_c^T lambda - J_e^T f_ext = 0``, together with the
    contact acceleration constraints ``J_c qddot + dJ_c/dt qdot = 0`` (2.22). Over an interval
    the acceleration is interpolated like the controls, so the shooting map is exact and
    closed-form: linear (continuous piecewise-linear controls, second-order accurate)
    ``qdot+ = qdot + h (a0 + a1) / 2``, ``q+ = q + h qdot + h^2 (2 a0 + a1) / 6``; or constant
    (piecewise-constant controls, first-order accurate) ``qdot+ = qdot + h a0``,
    ``q+ = q + h qdot + h^2 a0 / 2``.
    Contact constraints hold at the acceleration level at the nodes; the position and
    velocity invariants (2.24, 2.25) are stated where a contact starts, by an impact
    transition or by the user's point constraints, and between them the contact velocity drifts
    by O(h^2) (about 1e-3 m/s in the stepping-biped test with h = 25 ms).
    Nothing evaluates forward dynamics or inverts a constrained mass matrix: inverse dynamics
    of the 34-DoF model is about 2.7k SX nodes against about 200k for biorbd's contact forward
    dynamics, and its Jacobian costs well under a millisecond.

``Formulation.IMPLICIT_SIMPSON``
    As ``IMPLICIT``, and the equations of motion (and contact accelerations) also hold at
    every interval midpoint, where the accelerations and contact forces are extra variables;
    the acceleration is quadratic through the three values, so the state integrates exactly
    with fourth-order accuracy (a Hermite-Simpson-type scheme), and Lagrange terms use
    Simpson's rule with the integrand evaluated at the midpoints too. Controls must be
    piecewise linear. It costs one more inverse dynamics per interval. Neither implicit form
    by itself stops an optimiser from exploiting fast modes that a coarse grid does not
    resolve; bounding the accelerations does (see ``docs/ocp.md``).

``Formulation.EXPLICIT_RK4``
    The classical form: forward dynamics inside a fixed-step RK4 integrator (``substeps`` per
    interval), controls piecewise constant or linear over the interval. Phases with rigid
    contacts are not supported in this form. It is the reference for accuracy and the naive
    baseline of the benchmarks.

Node functions (dynamics, continuity, user terms) are built once per phase as CasADi functions
of one node's symbols and evaluated over the nodes with ``Function.map`` (optionally in
threads). The NLP (``x``, ``f``, ``g``, bounds, initial guess) is reachable through
:attr:`Transcription.nlp` and :meth:`Transcription.add_constraint`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from humoc.errors import InputError
from humoc.ocp.phase import ControlInterpolation, Phase, bind_parameters
from humoc.ocp.solvers import Ipopt, solve_transcription
from humoc.ocp.terms import Lagrange, LeastSquares, Mayer, NodeConstraint, NodeView, select_nodes
from humoc.ocp.transitions import Continuous, FreeJump, Impact

if TYPE_CHECKING:
    from humoc.ocp.problem import OptimalControlProblem


class Formulation(StrEnum):
    IMPLICIT = "implicit"
    IMPLICIT_SIMPSON = "implicit_simpson"
    EXPLICIT_RK4 = "explicit_rk4"

    @property
    def implicit(self) -> bool:
        return self is not Formulation.EXPLICIT_RK4


@dataclass
class _Block:
    """A named block of decision variables (rows x columns) inside ``x``."""

    name: str
    symbol: ca.MX
    lower: np.ndarray
    upper: np.ndarray
    initial: np.ndarray
    scale: float = 1.0


@dataclass(frozen=True)
class NodePart:
    """One summand of a node function: ``function`` of chosen rows of chosen arguments
    (``inputs``: (argument index, row indices) pairs, in order) adds to the output rows
    ``outputs``. A node function given as a sum of parts has its node derivatives built part
    by part (:mod:`humoc.ocp.hessian`), and a part shared by several phases (the inverse
    dynamics of one model, one contact point) is differentiated once."""

    function: ca.Function
    inputs: tuple
    outputs: tuple


@dataclass
class _NodeTerm:
    """``function`` evaluated column by column on ``args`` (MX, ``count`` columns each);
    ``parts``, if given, sum to ``function`` (:class:`NodePart`)."""

    function: ca.Function
    args: list
    count: int
    parts: tuple = ()
    #: d(args)/dx once computed (:func:`humoc.ocp.hessian._linear_map`; False: not linear).
    argument_map: object = field(default=None, repr=False, compare=False)


@dataclass
class _ConstraintBlock:
    name: str
    expression: ca.MX
    lower: np.ndarray
    upper: np.ndarray
    term: _NodeTerm | None = None


@dataclass
class _ObjectiveTerm:
    """A scalar node function summed over nodes, scaled by ``weight``; for a least-squares
    term also its residual function (for the Gauss-Newton Hessian)."""

    node: _NodeTerm
    weight: float
    residual: _NodeTerm | None = None


@dataclass
class PhaseVariables:
    """The decision-variable symbols of one phase (columns are nodes or control nodes)."""

    phase: Phase
    q: ca.MX
    qdot: ca.MX
    qddot: ca.MX | None
    tau: ca.MX
    contact_forces: ca.MX
    external_forces: ca.MX
    duration: ca.MX
    start_time: ca.MX
    node_qddot: ca.MX = None  # accelerations at the nodes (variables or expressions)
    node_tau: ca.MX = None  # controls evaluated at every node
    node_external: ca.MX = None
    qddot_mid: ca.MX | None = None  # IMPLICIT_SIMPSON: accelerations at interval midpoints
    contact_forces_mid: ca.MX | None = None
    tau_mid: ca.MX | None = None  # controls at the midpoints (expressions)
    external_mid: ca.MX | None = None
    model_parameter: ca.MX | None = None  # the shared parameter the model functions take


@dataclass
class Transcription:
    """The NLP of an :class:`OptimalControlProblem` and the map back to its variables."""

    problem: OptimalControlProblem
    formulation: Formulation = Formulation.IMPLICIT
    substeps: int = 4
    parallel_threads: int = 1
    scaling: bool = True
    codegen: bool = False
    blocks: list[_Block] = field(default_factory=list)
    constraint_blocks: list[_ConstraintBlock] = field(default_factory=list)
    objective_terms: dict[str, ca.MX] = field(default_factory=dict)
    objective_parts: list[_ObjectiveTerm] = field(default_factory=list)
    phases: list[PhaseVariables] = field(default_factory=list)
    impulses: dict[int, ca.MX] = field(default_factory=dict)
    parameter_symbols: dict[str, ca.MX] = field(default_factory=dict)
    build_seconds: float = 0.0
    _parts: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        self.formulation = Formulation(self.formulation)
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
        block = _Block(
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
        weight = 9.81 * model.tree.total_mass_kg
        return weight if self.scaling and weight > 0 else 1.0

    def block(self, name: str) -> _Block:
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
            _ConstraintBlock(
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
        samples, node = self._apply(self._scalar_wrapper(function, "least_squares"), args, count)
        _, residual = self._apply(function, args, count)
        self.objective_parts.append(_ObjectiveTerm(node, float(weight), residual))
        value = ca.sum2(samples)
        self.objective_terms[name] = value
        self.objective = self.objective + float(weight) * value

    def _apply(self, function: ca.Function, args: list, count: int):
        """Evaluate ``function`` over ``count`` columns of ``args``; returns (values, term)."""
        values = self.map_over_nodes(function, count)(*args)
        return values, _NodeTerm(function, list(args), count)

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
        start_time = ca.MX(0)
        for phase in problem.phases:
            variables = self._phase_variables(phase, start_time)
            self.phases.append(variables)
            start_time = start_time + variables.duration
        self._apply_overrides()
        for variables in self.phases:
            if self.formulation.implicit:
                self._implicit_dynamics(variables)
            else:
                self._explicit_dynamics(variables)
        for index, transition in enumerate(problem.transitions):
            self._transition(index, transition)
        for name, constraint in problem.constraints.items():
            self._node_constraint(name, constraint)
        self._objectives()
        self._check_constraint_rows()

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
        qddot = None
        contact = ca.MX(0, n)
        if self.formulation.implicit:
            qddot = self._variable(
                f"{p}/qddot", nq, n, -np.inf, np.inf, 0.0, scale=10.0 if self.scaling else 1.0
            )
            axes = phase.contact_axes
            if axes:
                unilateral = {(c.point, c.unilateral_axis) for c in phase.contacts}
                c_low = np.array([[0.0 if a in unilateral else -np.inf] for a in axes])
                contact = self._variable(
                    f"{p}/contact_forces",
                    len(axes),
                    n,
                    c_low,
                    np.inf,
                    0.0,
                    scale=self._force_scale(model),
                )
        elif phase.contacts:
            raise InputError(
                f"phase {p}",
                "has rigid contacts, which the explicit RK4 formulation does not support",
                "use Formulation.IMPLICIT or IMPLICIT_SIMPSON",
            )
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
        if self.formulation is Formulation.IMPLICIT_SIMPSON:
            if phase.controls is not ControlInterpolation.PIECEWISE_LINEAR:
                raise InputError(
                    f"phase {p}: controls",
                    "IMPLICIT_SIMPSON needs continuous piecewise-linear controls",
                    "use ControlInterpolation.PIECEWISE_LINEAR or Formulation.IMPLICIT",
                )
            m = phase.intervals
            variables.qddot_mid = self._variable(
                f"{p}/qddot_mid", nq, m, -np.inf, np.inf, 0.0, scale=10.0 if self.scaling else 1.0
            )
            variables.contact_forces_mid = ca.MX(0, m)
            if phase.contact_axes:
                force_block = self.block(f"{p}/contact_forces")
                variables.contact_forces_mid = self._variable(
                    f"{p}/contact_forces_mid",
                    len(phase.contact_axes),
                    m,
                    force_block.lower[:, :1],
                    np.inf,
                    0.0,
                    scale=force_block.scale,
                )
        return variables

    def _midpoint_guess(self, v: PhaseVariables) -> None:
        """Midpoint guesses (IMPLICIT_SIMPSON) are the means of the neighbouring nodes'."""
        if v.qddot_mid is None:
            return
        p = v.phase.name
        for node_name, mid_name in (
            ("qddot", "qddot_mid"),
            ("contact_forces", "contact_forces_mid"),
        ):
            try:
                mid = self.block(f"{p}/{mid_name}")
            except KeyError:
                continue
            nodes = self.block(f"{p}/{node_name}")
            # the looser of the neighbouring nodes' bounds (user bounds apply to nodes)
            mid.lower = np.minimum(nodes.lower[:, :-1], nodes.lower[:, 1:])
            mid.upper = np.maximum(nodes.upper[:, :-1], nodes.upper[:, 1:])
            initial = 0.5 * (nodes.initial[:, :-1] + nodes.initial[:, 1:])
            mid.initial = np.clip(initial, mid.lower, mid.upper)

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
            if self.formulation.implicit:
                self._complete_guess(v, given)
        for v in self.phases:
            self._midpoint_guess(v)

    def _complete_guess(self, v: PhaseVariables, given: set[str]) -> None:
        """Fill the guesses the user left out from the guessed positions: velocities and
        accelerations by finite differences over the node times, then controls and contact
        forces from the inverse dynamics at each node: the contact forces balance the
        unactuated rows (least squares, minimum norm), the controls take the rest; all are
        clipped to their bounds. Guesses the user gave are kept."""
        phase = v.phase
        value = None
        if phase.model_parameter is not None:
            value = self.block(f"parameter_{phase.model_parameter}").initial.ravel()
        model = bind_parameters(phase.model, value)
        q = self.block(f"{phase.name}/q").initial
        times = np.linspace(0.0, phase.initial_duration, phase.n_nodes)
        qdot = (
            np.gradient(q, times, axis=1)
            if "qdot" not in given
            else self.block(f"{phase.name}/qdot").initial
        )
        qddot = np.gradient(qdot, times, axis=1)
        if "qdot" not in given:
            self.block(f"{phase.name}/qdot").initial = qdot
        if "qddot" not in given:
            self.block(f"{phase.name}/qddot").initial = qddot
        if "tau" in given:
            return
        actuated = list(model.actuated)
        unactuated = [i for i in range(model.nq) if i not in set(actuated)]
        rows = model.axis_rows(phase.contact_axes) if phase.contact_axes else None
        force_block = self.block(f"{phase.name}/contact_forces") if rows is not None else None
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
        tau_block = self.block(f"{phase.name}/tau")
        columns = tau_block.initial.shape[1]
        tau_block.initial = np.clip(tau[:, :columns], tau_block.lower, tau_block.upper)
        if force_block is not None and "contact_forces" not in given:
            force_block.initial = np.clip(forces, force_block.lower, force_block.upper)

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

    def _implicit_dynamics(self, v: PhaseVariables) -> None:
        phase = v.phase
        p, parameter = self._model_parameter(phase)
        model = bind_parameters(phase.model, p if phase.model_parameter else None)
        nq, n, n_intervals = model.nq, phase.n_nodes, phase.intervals
        q, qd, a = (ca.SX.sym(s, nq) for s in ("q", "qd", "a"))
        tau = ca.SX.sym("tau", len(model.actuated))
        lam = ca.SX.sym("lam", len(phase.contact_axes))
        ext = ca.SX.sym("ext", len(phase.external_axes))
        force = self._generalized_force(phase)(q, tau, ext, p)
        residual = model.inverse_dynamics(q, qd, a) - force
        outputs = [residual]
        if phase.contact_axes:
            _, jacobian, bias = model.axis_rows(phase.contact_axes)(q, qd)
            residual = residual - ca.mtimes(jacobian.T, lam)
            outputs = [residual, ca.mtimes(jacobian, a) + bias]
        node = ca.Function("dynamics", [q, qd, a, tau, lam, ext, p], [ca.vertcat(*outputs)])
        v.node_qddot = v.qddot
        v.node_tau = self._node_controls(phase, v.tau)
        v.node_external = self._node_controls(phase, v.external_forces)
        v.model_parameter = parameter
        values, term = self._apply(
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
            term.parts = self._dynamics_parts(phase)
        self.add_constraint(f"{phase.name}/dynamics", values, term=term)

        h = ca.SX.sym("h")
        a1, q1, qd1 = ca.SX.sym("a1", nq), ca.SX.sym("q1", nq), ca.SX.sym("qd1", nq)
        if self.formulation is Formulation.IMPLICIT_SIMPSON:
            self._simpson_intervals(v, node)
            return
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
        gaps, term = self._apply(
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
        self.add_constraint(f"{phase.name}/continuity", gaps, term=term)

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

    def _dynamics_parts(self, phase: Phase) -> tuple:
        """The implicit dynamics ``[ID(q, qd, a) - S tau - J^T lam; J a + b]`` as the sum of the
        inverse dynamics, the actuation and one part per contact point (its rows of J and b)."""
        model = phase.model
        nq, nu = model.nq, len(model.actuated)
        everything = tuple(range(nq))
        key = id(model)

        def inverse_dynamics():
            q, qd, a = (ca.SX.sym(s, nq) for s in ("q", "qd", "a"))
            return ca.Function(
                "inverse_dynamics_part", [q, qd, a], [model.inverse_dynamics(q, qd, a)]
            )

        def actuation():
            tau = ca.SX.sym("tau", nu)
            selection = np.zeros((nq, nu))
            for column, dof in enumerate(model.actuated):
                selection[dof, column] = -1.0
            return ca.Function("actuation_part", [tau], [ca.mtimes(ca.DM(selection), tau)])

        parts = [
            NodePart(
                self._part(("inverse_dynamics", key), inverse_dynamics),
                ((0, everything), (1, everything), (2, everything)),
                everything,
            )
        ]
        if nu:
            parts.append(
                NodePart(
                    self._part(("actuation", key), actuation), ((3, tuple(range(nu))),), everything
                )
            )
        for point, (names, rows) in self._point_groups(phase.contact_axes).items():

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
                    self._part(("contact", key, point, names), contact),
                    ((0, everything), (1, everything), (2, everything), (4, rows)),
                    everything + tuple(nq + r for r in rows),
                )
            )
        return tuple(parts)

    def _simpson_intervals(self, v: PhaseVariables, node: ca.Function) -> None:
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
        gaps, term = self._apply(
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
        self.add_constraint(f"{phase.name}/continuity", gaps, term=term)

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
        values, term = self._apply(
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
        self.add_constraint(f"{phase.name}/midpoint_dynamics", values, term=term)

    def _explicit_dynamics(self, v: PhaseVariables) -> None:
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
        generalized = self._generalized_force(phase)

        def rhs(qq, vv, uu, ee):
            return vv, model.forward_dynamics(qq, vv, generalized(qq, uu, ee, ca.SX(0, 1)))

        linear = phase.controls is ControlInterpolation.PIECEWISE_LINEAR
        x_q, x_v = q, qd
        dt = h / self.substeps
        for s in range(self.substeps):

            def control(fraction, s=s):
                if not linear:
                    return u0, e0
                w = (s + fraction) / self.substeps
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
        v.node_tau = self._node_controls(phase, v.tau)
        v.node_external = self._node_controls(phase, v.external_forces)
        if linear:
            u_start, u_end = v.tau[:, :-1], v.tau[:, 1:]
            e_start, e_end = v.external_forces[:, :-1], v.external_forces[:, 1:]
        else:
            u_start = u_end = v.tau
            e_start = e_end = v.external_forces
        gaps = self.map_over_nodes(shoot, n_intervals)(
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
        self.add_constraint(f"{phase.name}/continuity", gaps)
        tau_all = ca.SX.sym("tau", nu)
        ext_all = ca.SX.sym("ext", ne)
        accel = ca.Function(
            "acceleration",
            [q, qd, tau_all, ext_all],
            [model.forward_dynamics(q, qd, generalized(q, tau_all, ext_all, ca.SX(0, 1)))],
        )
        v.node_qddot = self.map_over_nodes(accel, phase.n_nodes)(
            v.q, v.qdot, v.node_tau, v.node_external
        )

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

    # --- user terms -------------------------------------------------------------------------

    def _node_function(self, v: PhaseVariables, term, name: str):
        """Trace ``term`` on one node's symbols; returns (Function, mapper over columns)."""
        phase, model = v.phase, v.phase.model
        symbols = {
            "t": ca.SX.sym("t"),
            "duration": ca.SX.sym("duration"),
            "q": ca.SX.sym("q", model.nq),
            "qdot": ca.SX.sym("qdot", model.nq),
            "qddot": ca.SX.sym("qddot", model.nq),
            "tau": ca.SX.sym("tau", len(model.actuated)),
            "contact_forces": ca.SX.sym("lam", len(phase.contact_axes)),
            "external_forces": ca.SX.sym("ext", len(phase.external_axes)),
        }
        parameters = {p: ca.SX.sym(p, s.numel()) for p, s in self.parameter_symbols.items()}
        bound = model
        if phase.model_parameter is not None:
            bound = bind_parameters(model, parameters[phase.model_parameter])
        view = NodeView(
            phase=phase.name,
            model=bound,
            parameters=parameters,
            contact_axes=phase.contact_axes,
            external_axes=phase.external_axes,
            **symbols,
        )
        try:
            value = ca.vec(ca.SX(term(view)))
        except InputError:
            raise
        except Exception as error:
            raise InputError(
                name, f"could not be evaluated on phase {phase.name}: {error}"
            ) from error
        inputs = [*symbols.values(), *parameters.values()]
        function = ca.Function(name.replace("/", "_"), inputs, [value])
        times = v.start_time + v.duration * np.linspace(0.0, 1.0, phase.n_nodes)[None, :]
        columns = [
            times,
            ca.repmat(v.duration, 1, phase.n_nodes),
            v.q,
            v.qdot,
            v.node_qddot,
            v.node_tau,
            v.contact_forces,
            v.node_external,
        ]

        def args_at(nodes: list[int]) -> list:
            args = [c[:, nodes] for c in columns]
            args += [ca.repmat(self.parameter_symbols[p], 1, len(nodes)) for p in parameters]
            return args

        return function, args_at

    def _node_constraint(self, name: str, constraint: NodeConstraint) -> None:
        v = self._phase_of(constraint.phase)
        nodes = select_nodes(constraint.nodes, v.phase.n_nodes, f"constraint {name}")
        function, args_at = self._node_function(v, constraint.function, f"constraint/{name}")
        values, term = self._apply(function, args_at(nodes), len(nodes))
        rows = values.shape[0]
        lower = np.broadcast_to(
            np.asarray(constraint.lower, float).reshape(-1, 1)
            if np.ndim(constraint.lower)
            else constraint.lower,
            (rows, len(nodes)),
        )
        upper = np.broadcast_to(
            np.asarray(constraint.upper, float).reshape(-1, 1)
            if np.ndim(constraint.upper)
            else constraint.upper,
            (rows, len(nodes)),
        )
        self.add_constraint(
            f"constraint/{name}",
            values,
            lower.ravel(order="F"),
            upper.ravel(order="F"),
            term=term,
        )

    def _phase_of(self, name: str) -> PhaseVariables:
        for v in self.phases:
            if v.phase.name == name:
                return v
        raise InputError("phase", f"no phase named {name!r}")

    def _midpoint_lagrange(self, v: PhaseVariables, function: ca.Function):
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
        parameters = [ca.SX.sym(p, s.numel()) for p, s in self.parameter_symbols.items()]
        q_mid = q0 + h * qd0 / 2 + h**2 * (7 * a0 + 6 * am - a1) / 96
        qd_mid = qd0 + h * (5 * a0 + 8 * am - a1) / 24
        value = function(t0 + h / 2, duration, q_mid, qd_mid, am, tau, lam, ext, *parameters)
        wrapped = ca.Function(
            f"{function.name()}_midpoint_lagrange",
            [q0, qd0, a0, am, a1, h, t0, duration, tau, lam, ext, *parameters],
            [h * 4.0 / 6.0 * value],
        )
        times = v.start_time + v.duration * np.linspace(0.0, 1.0, phase.n_nodes)[None, :-1]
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
            *[ca.repmat(self.parameter_symbols[p], 1, m) for p in self.parameter_symbols],
        ]
        return self._apply(wrapped, args, m)

    @staticmethod
    def _scalar_wrapper(function: ca.Function, kind: str) -> ca.Function:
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

    def _objectives(self) -> None:
        total = ca.MX(0)
        for name, weighted in self.problem.objectives.items():
            term, weight = weighted.term, weighted.weight
            value = ca.MX(0)
            where = f"objective/{name}"
            if isinstance(term, Lagrange):
                phase_names = term.phases or [v.phase.name for v in self.phases]
                for phase_name in phase_names:
                    v = self._phase_of(phase_name)
                    n, n_intervals = v.phase.n_nodes, v.phase.intervals
                    function, args_at = self._node_function(v, term.integrand, where)
                    if function.numel_out(0) != 1:
                        raise InputError(f"objective {name}", "a Lagrange integrand is a scalar")
                    if self.formulation is Formulation.IMPLICIT_SIMPSON:
                        # Simpson's rule: h/6 (f0 + 4 f_mid + f1) per interval
                        rule = np.full(n, 2.0 / 6.0)
                        rule[[0, -1]] = 1.0 / 6.0
                        samples, node = self._midpoint_lagrange(v, function)
                        self.objective_parts.append(_ObjectiveTerm(node, weight))
                        value += ca.sum2(samples)
                    elif v.phase.controls is ControlInterpolation.PIECEWISE_LINEAR:
                        rule = np.ones(n)
                        rule[[0, -1]] = 0.5
                    else:
                        rule = np.r_[np.ones(n - 1), 0.0]
                    args = [
                        *args_at(list(range(n))),
                        ca.repmat(v.duration / n_intervals, 1, n),
                        ca.DM(rule).T,
                    ]
                    samples, node = self._apply(self._scalar_wrapper(function, "lagrange"), args, n)
                    self.objective_parts.append(_ObjectiveTerm(node, weight))
                    value += ca.sum2(samples)
            elif isinstance(term, Mayer | LeastSquares):
                phase_name = term.phase
                v = self._phase_of(phase_name)
                selection = term.node if isinstance(term, Mayer) else term.nodes
                nodes = select_nodes(selection, v.phase.n_nodes, f"objective {name}")
                body = term.value if isinstance(term, Mayer) else term.residual
                function, args_at = self._node_function(v, body, where)
                args = args_at(nodes)
                kind = "mayer" if isinstance(term, Mayer) else "least_squares"
                samples, node = self._apply(self._scalar_wrapper(function, kind), args, len(nodes))
                residual_term = None
                if kind == "least_squares":
                    _, residual_term = self._apply(function, args, len(nodes))
                self.objective_parts.append(_ObjectiveTerm(node, weight, residual_term))
                value = ca.sum2(samples)
            else:
                raise InputError(f"objective {name}", f"unknown term type {type(term).__name__}")
            self.objective_terms[name] = value
            total = total + weight * value
        self.objective = total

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

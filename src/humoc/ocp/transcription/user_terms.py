"""The problem's own constraints and objectives in the NLP: node terms traced once on one
node's symbols and mapped over the nodes they apply to, cross-node terms traced on the symbols
of two nodes and mapped over their pairs."""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from humoc.errors import InputError
from humoc.ocp.phase import bind_parameters
from humoc.ocp.terms import (
    ConsecutiveNodes,
    Lagrange,
    LeastSquares,
    Mayer,
    NodeConstraint,
    NodePair,
    NodeView,
    PairConstraint,
    PairLeastSquares,
    PhaseSwitch,
    select_nodes,
)
from humoc.ocp.transcription.scheme import scalar_wrapper
from humoc.ocp.transcription.variables import ObjectiveTerm, PhaseVariables

if TYPE_CHECKING:
    from humoc.ocp.transcription.core import Transcription


def phase_of(t: Transcription, name: str) -> PhaseVariables:
    for v in t.phases:
        if v.phase.name == name:
            return v
    raise InputError("phase", f"no phase named {name!r}")


def _node_symbols(t: Transcription, v: PhaseVariables, parameters: dict, suffix: str = ""):
    """The SX symbols of one node of ``v`` and the :class:`NodeView` over them."""
    phase, model = v.phase, v.phase.model
    symbols = {
        "t": ca.SX.sym("t" + suffix),
        "duration": ca.SX.sym("duration" + suffix),
        "q": ca.SX.sym("q" + suffix, model.nq),
        "qdot": ca.SX.sym("qdot" + suffix, model.nq),
        "qddot": ca.SX.sym("qddot" + suffix, model.nq),
        "tau": ca.SX.sym("tau" + suffix, len(model.actuated)),
        "contact_forces": ca.SX.sym("lam" + suffix, len(phase.contact_axes)),
        "external_forces": ca.SX.sym("ext" + suffix, len(phase.external_axes)),
    }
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
    return symbols, view


def _node_columns(v: PhaseVariables) -> list:
    """The MX values of :func:`_node_symbols`'s symbols at every node of ``v`` (columns)."""
    return [
        v.times(np.linspace(0.0, 1.0, v.phase.n_nodes)),
        ca.repmat(v.duration, 1, v.phase.n_nodes),
        v.q,
        v.qdot,
        v.node_qddot,
        v.node_tau,
        v.contact_forces,
        v.node_external,
    ]


def _evaluate(term, view, name: str, phase: str) -> ca.SX:
    try:
        return ca.vec(ca.SX(term(view)))
    except InputError:
        raise
    except Exception as error:
        raise InputError(name, f"could not be evaluated on phase {phase}: {error}") from error


def node_function(t: Transcription, v: PhaseVariables, term, name: str):
    """Trace ``term`` on one node's symbols; returns (Function, columns of the nodes)."""
    parameters = {p: ca.SX.sym(p, s.numel()) for p, s in t.parameter_symbols.items()}
    symbols, view = _node_symbols(t, v, parameters)
    value = _evaluate(term, view, name, v.phase.name)
    inputs = [*symbols.values(), *parameters.values()]
    function = ca.Function(name.replace("/", "_"), inputs, [value])
    columns = _node_columns(v)

    def args_at(nodes: list[int]) -> list:
        args = [c[:, nodes] for c in columns]
        args += [ca.repmat(t.parameter_symbols[p], 1, len(nodes)) for p in parameters]
        return args

    return function, args_at


def pair_function(t: Transcription, pairs, term, name: str):
    """Trace the cross-node ``term`` on the symbols of two nodes; returns (Function, its MX
    arguments over the pairs, the number of pairs). Only the inputs the term depends on are
    kept, so its node derivatives stay as small as the term."""
    if isinstance(pairs, ConsecutiveNodes):
        first = second = phase_of(t, pairs.phase)
        m = first.phase.intervals
        first_nodes, second_nodes = list(range(m)), list(range(1, m + 1))
        step = first.duration / m
    elif isinstance(pairs, PhaseSwitch):
        first, second = phase_of(t, pairs.before), phase_of(t, pairs.after)
        index = t.phases.index(first)
        if index + 1 >= len(t.phases) or t.phases[index + 1] is not second:
            raise InputError(
                name,
                f"phase {pairs.after!r} does not follow {pairs.before!r}",
                "a PhaseSwitch joins a phase to the one after it",
            )
        m = 1
        first_nodes, second_nodes = [first.phase.n_nodes - 1], [0]
        step = second.duration / second.phase.intervals
    else:
        raise InputError(name, f"unknown node pairs {type(pairs).__name__}")
    parameters = {p: ca.SX.sym(p, s.numel()) for p, s in t.parameter_symbols.items()}
    first_symbols, first_view = _node_symbols(t, first, parameters, "_0")
    second_symbols, second_view = _node_symbols(t, second, parameters, "_1")
    h = ca.SX.sym("h")
    value = _evaluate(
        term, NodePair(first_view, second_view, h), name, f"{first.phase.name}/{second.phase.name}"
    )
    first_columns, second_columns = _node_columns(first), _node_columns(second)
    candidates = [
        *zip(first_symbols.values(), [c[:, first_nodes] for c in first_columns], strict=True),
        *zip(second_symbols.values(), [c[:, second_nodes] for c in second_columns], strict=True),
        (h, ca.repmat(step, 1, m)),
        *[(s, ca.repmat(t.parameter_symbols[p], 1, m)) for p, s in parameters.items()],
    ]
    used = [(s, a) for s, a in candidates if s.numel() and ca.depends_on(value, s)]
    function = ca.Function(_function_name(name), [s for s, _ in used], [value])
    return function, [a for _, a in used], m


def _function_name(name: str) -> str:
    """``name`` as a CasADi function name: letters, digits and single underscores."""
    return "_".join(filter(None, re.split(r"[^A-Za-z0-9]+", name)))


def _bounds(value, rows: int, count: int) -> np.ndarray:
    array = np.asarray(value, float).reshape(-1, 1) if np.ndim(value) else value
    return np.broadcast_to(array, (rows, count)).ravel(order="F")


def add_constraint_term(t: Transcription, name: str, constraint) -> None:
    """Add a :class:`NodeConstraint` or :class:`PairConstraint` of the problem."""
    where = f"constraint/{name}"
    if isinstance(constraint, PairConstraint):
        function, args, count = pair_function(t, constraint.pairs, constraint.function, where)
    elif isinstance(constraint, NodeConstraint):
        v = phase_of(t, constraint.phase)
        nodes = select_nodes(constraint.nodes, v.phase.n_nodes, f"constraint {name}")
        function, args_at = node_function(t, v, constraint.function, where)
        args, count = args_at(nodes), len(nodes)
    else:
        raise InputError(f"constraint {name}", f"unknown type {type(constraint).__name__}")
    values, term = t._apply(function, args, count)
    rows = values.shape[0]
    t.add_constraint(
        where,
        values,
        _bounds(constraint.lower, rows, count),
        _bounds(constraint.upper, rows, count),
        term=term,
    )


def _least_squares(t: Transcription, function, args, count: int, weight: float) -> ca.MX:
    samples, node = t._apply(scalar_wrapper(function, "least_squares"), args, count)
    _, residual_term = t._apply(function, args, count)
    t.objective_parts.append(ObjectiveTerm(node, weight, residual_term))
    return ca.sum2(samples)


def add_objective_terms(t: Transcription) -> None:
    """The weighted sum of the problem's objectives, each also kept by name in
    ``t.objective_terms``."""
    total = ca.MX(0)
    for name, weighted in t.problem.objectives.items():
        term, weight = weighted.term, weighted.weight
        value = ca.MX(0)
        where = f"objective/{name}"
        if isinstance(term, Lagrange):
            for phase_name in term.phases or [v.phase.name for v in t.phases]:
                v = phase_of(t, phase_name)
                function, args_at = node_function(t, v, term.integrand, where)
                if function.numel_out(0) != 1:
                    raise InputError(f"objective {name}", "a Lagrange integrand is a scalar")
                value += t.scheme.lagrange_samples(t, v, function, args_at, weight)
        elif isinstance(term, Mayer):
            v = phase_of(t, term.phase)
            nodes = select_nodes(term.node, v.phase.n_nodes, f"objective {name}")
            function, args_at = node_function(t, v, term.value, where)
            samples, node = t._apply(scalar_wrapper(function, "mayer"), args_at(nodes), len(nodes))
            t.objective_parts.append(ObjectiveTerm(node, weight))
            value = ca.sum2(samples)
        elif isinstance(term, LeastSquares):
            v = phase_of(t, term.phase)
            nodes = select_nodes(term.nodes, v.phase.n_nodes, f"objective {name}")
            function, args_at = node_function(t, v, term.residual, where)
            value = _least_squares(t, function, args_at(nodes), len(nodes), weight)
        elif isinstance(term, PairLeastSquares):
            function, args, count = pair_function(t, term.pairs, term.residual, where)
            value = _least_squares(t, function, args, count, weight)
        else:
            raise InputError(f"objective {name}", f"unknown term type {type(term).__name__}")
        t.objective_terms[name] = value
        total = total + weight * value
    t.objective = total

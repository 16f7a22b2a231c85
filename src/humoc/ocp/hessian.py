"""Hessians of the Lagrangian that exploit the node structure of the transcription.

Every constraint block and objective part of the implicit transcription is one small SX node
function evaluated over the columns of its arguments, and every argument is linear in the
decision vector ``x`` (slices of variable matrices, durations scaled by constants). So

    d2/dx2 sum_k mu_k^T F(z_k)  =  A^T blockdiag_k( d2/dz2 mu_k^T F(z_k) ) A,

with ``A = dz/dx`` a constant sparse matrix. The node Hessian is generated once per node
function on a graph of a few thousand SX nodes and evaluated over the nodes in one map call.
CasADi's generic MX Hessian of the whole Lagrangian computes the same matrix by graph colouring
over the full decision vector, which for the 34-DoF model costs about 1.5 s per evaluation
against tens of milliseconds here. Blocks whose arguments are not linear in ``x`` (the
explicit formulation) fall back to the generic Hessian of their own part only.

The Gauss-Newton variant replaces the Lagrangian's Hessian by ``2 sum w J_r^T J_r`` of the
least-squares residuals, built the same way.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from humoc.ocp.codegen import compiled_derivative


def _derivative(transcription, function: ca.Function, kind: str, cache: dict) -> ca.Function:
    """The node ``kind`` ('hessian', 'gauss_newton' or 'jacobian') of ``function``, built once
    per function object; with code generation compiled and cached by the function itself
    (:func:`humoc.ocp.codegen.compiled_derivative`), so a cached one is never rebuilt."""
    key = (id(function), kind)
    if key not in cache:
        build = {
            "hessian": lambda f: _node_hessian(f, False),
            "gauss_newton": lambda f: _node_hessian(f, True),
            "jacobian": _node_jacobian,
        }[kind]
        if getattr(transcription, "codegen", False):
            derivative = compiled_derivative(function, kind, build)
        else:
            derivative = build(function)
        cache[key] = (function, derivative)
    return cache[key][1]


def _node_hessian(function: ca.Function, gauss_newton: bool) -> ca.Function:
    """(z_1, ..., z_m, mu) -> d2/dz2 mu^T F(z), or 2 J^T J for Gauss-Newton (mu ignored)."""
    inputs = [ca.SX.sym(f"z{i}", function.size_in(i)) for i in range(function.n_in())]
    mu = ca.SX.sym("mu", function.numel_out(0))
    z = ca.vertcat(*[ca.vec(i) for i in inputs])
    value = ca.vec(function(*inputs))
    if gauss_newton:
        jacobian = ca.jacobian(value, z)
        hessian = 2 * ca.mtimes(jacobian.T, jacobian)
    else:
        hessian, _ = ca.hessian(ca.dot(mu, value), z)
    kind = "gauss_newton" if gauss_newton else "hessian"
    return ca.Function(f"{function.name()}_{kind}", [*inputs, mu], [hessian])


def _stacked(term) -> ca.MX:
    """The arguments of every column stacked node after node: [z_1; z_2; ...]."""
    return ca.vec(ca.vertcat(*term.args)) if term.args else ca.MX(0, 1)


def _linear_map(term, x: ca.MX):
    """A = dz/dx as a constant sparse DM if the stacked arguments are linear in x, else None."""
    stacked = _stacked(term)
    if stacked.numel() and not ca.is_linear(stacked, x):
        return None
    jacobian = ca.Function("argument_map", [x], [ca.jacobian(stacked, x)])
    return ca.DM(jacobian(np.zeros(x.numel())))


def _argument_offsets(term) -> list[int]:
    sizes = [term.function.size1_in(i) for i in range(term.function.n_in())]
    return [0, *np.cumsum(sizes).tolist()]


def _part_rows(term, part) -> np.ndarray:
    """Rows of the stacked arguments [z_1; z_2; ...] that ``part`` reads, node after node."""
    offsets = _argument_offsets(term)
    local = np.concatenate([offsets[i] + np.asarray(rows, dtype=int) for i, rows in part.inputs])
    return (np.arange(term.count)[:, None] * offsets[-1] + local[None, :]).ravel()


def _part_args(term, part) -> list:
    return [term.args[i][list(rows), :] for i, rows in part.inputs]


def _parts_contribution(term, multipliers, a, transcription, cache: dict):
    """sum over parts of A_p^T blockdiag(H_p,k) A_p, each part's node Hessian built once."""
    total = ca.MX(a.shape[1], a.shape[1])
    for part in term.parts:
        hessian = _derivative(transcription, part.function, "hessian", cache)
        mapped = transcription.map_over_nodes(hessian, term.count)
        blocks = mapped(*_part_args(term, part), multipliers[list(part.outputs), :])
        size = blocks.shape[0]
        if size == 0 or blocks.nnz() == 0:
            continue
        diagonal = ca.diagcat(*ca.horzsplit(blocks, list(range(0, size * term.count + 1, size))))
        rows = a[_part_rows(term, part).tolist(), :]
        total = total + ca.mtimes(rows.T, ca.mtimes(diagonal, rows))
    return total


def _contribution(term, multipliers: ca.MX, x: ca.MX, gauss_newton: bool, transcription, cache):
    """A^T blockdiag(H_k) A for one node term with per-column multipliers (n_out x count)."""
    a = _linear_map(term, x)
    if a is None:
        return None
    if term.parts and not gauss_newton:
        return _parts_contribution(term, multipliers, a, transcription, cache)
    kind = "gauss_newton" if gauss_newton else "hessian"
    hessian = transcription.map_over_nodes(
        _derivative(transcription, term.function, kind, cache), term.count
    )
    blocks = hessian(*term.args, multipliers)
    size = blocks.shape[0]
    if size == 0:
        return ca.MX(x.numel(), x.numel())
    diagonal = ca.diagcat(*ca.horzsplit(blocks, list(range(0, size * term.count + 1, size))))
    return ca.mtimes(a.T, ca.mtimes(diagonal, a))


def lagrangian_hessian(
    transcription, gauss_newton: bool = False, upper_triangle: bool = True
) -> ca.Function:
    """A ``hess_lag`` function for ``nlpsol``: (x, p, lam_f, lam_g) -> triu(H), or the whole
    symmetric H with ``upper_triangle=False``."""
    nlp = transcription.nlp
    x, g = nlp["x"], nlp["g"]
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", g.numel())
    total = ca.MX(x.numel(), x.numel())
    cache: dict = {}  # node Hessians of shared parts, by function
    if not gauss_newton:
        offset = 0
        for block in transcription.constraint_blocks:
            size = block.expression.numel()
            multipliers = lam_g[offset : offset + size]
            offset += size
            part = None
            if block.term is not None:
                shaped = ca.reshape(multipliers, block.term.function.numel_out(0), block.term.count)
                part = _contribution(block.term, shaped, x, gauss_newton, transcription, cache)
            if part is None:
                if ca.is_linear(block.expression, x):
                    continue
                part, _ = ca.hessian(ca.dot(multipliers, block.expression), x)
            total = total + part
    for objective in transcription.objective_parts:
        if gauss_newton:
            if objective.residual is None:
                continue
            term = objective.residual
            weight = lam_f * objective.weight
            rows = term.function.numel_out(0)
            part = _contribution(term, ca.MX.zeros(rows, term.count), x, True, transcription, cache)
            if part is None:
                raise ValueError("Gauss-Newton needs residuals linear in their arguments")
            total = total + weight * part
            continue
        term = objective.node
        multipliers = ca.repmat(lam_f * objective.weight, 1, term.count)
        part = _contribution(term, multipliers, x, False, transcription, cache)
        if part is None:
            stacked = ca.sum2(transcription.map_over_nodes(term.function, term.count)(*term.args))
            part, _ = ca.hessian(lam_f * objective.weight * stacked, x)
        total = total + part
    p = ca.MX.sym("p", 0)
    return ca.Function(
        "nlp_hess_l",
        [x, p, lam_f, lam_g],
        [ca.triu(total) if upper_triangle else total],
        ["x", "p", "lam_f", "lam_g"],
        ["hess_gamma_x_x"],
    )


def _node_jacobian(function: ca.Function) -> ca.Function:
    inputs = [ca.SX.sym(f"z{i}", function.size_in(i)) for i in range(function.n_in())]
    z = ca.vertcat(*[ca.vec(i) for i in inputs])
    return ca.Function(
        f"{function.name()}_jacobian", inputs, [ca.jacobian(ca.vec(function(*inputs)), z)]
    )


def _parts_jacobian(term, a, transcription, cache: dict):
    """sum over parts of R_p^T blockdiag(dF_p/dz_p) A_p, with R_p placing the part's output
    rows among the term's (node after node)."""
    n_out = term.function.numel_out(0)
    total = ca.MX(n_out * term.count, a.shape[1])
    for part in term.parts:
        jacobian = _derivative(transcription, part.function, "jacobian", cache)
        blocks = transcription.map_over_nodes(jacobian, term.count)(*_part_args(term, part))
        outputs = np.asarray(part.outputs, dtype=int)
        nz = blocks.shape[1] // term.count if term.count else 0
        if nz == 0 or outputs.size == 0:
            continue
        pieces = ca.horzsplit(blocks, list(range(0, nz * term.count + 1, nz)))
        placed = (np.arange(term.count)[:, None] * n_out + outputs[None, :]).ravel()
        scatter = ca.DM(
            ca.Sparsity.triplet(
                n_out * term.count, placed.size, placed.tolist(), list(range(placed.size))
            ),
            1.0,
        )
        rows = a[_part_rows(term, part).tolist(), :]
        total = total + ca.mtimes(scatter, ca.mtimes(ca.diagcat(*pieces), rows))
    return total


def constraint_jacobian(transcription) -> ca.Function:
    """A ``jac_g`` function for ``nlpsol``: (x, p) -> (g, dg/dx), assembled block by block as
    ``blockdiag_k(dF/dz(z_k)) A`` where the arguments are linear in x."""
    nlp = transcription.nlp
    x = nlp["x"]
    rows = []
    cache: dict = {}  # node Jacobians of shared parts, by function
    for block in transcription.constraint_blocks:
        term = block.term
        a = None if term is None else _linear_map(term, x)
        if a is None:
            rows.append(ca.jacobian(block.expression, x))
            continue
        if term.parts:
            rows.append(_parts_jacobian(term, a, transcription, cache))
            continue
        jacobians = transcription.map_over_nodes(
            _derivative(transcription, term.function, "jacobian", cache), term.count
        )(*term.args)
        n_out = term.function.numel_out(0)
        nz = jacobians.shape[1] // term.count if term.count else 0
        if n_out == 0:
            rows.append(ca.MX(0, x.numel()))
            continue
        pieces = (
            ca.horzsplit(jacobians, list(range(0, nz * term.count + 1, nz)))
            if nz
            else [ca.MX(n_out, 0)] * term.count
        )
        rows.append(ca.mtimes(ca.diagcat(*pieces), a))
    jacobian = ca.vertcat(*rows) if rows else ca.MX(0, x.numel())
    p = ca.MX.sym("p", 0)
    return ca.Function("nlp_jac_g", [x, p], [nlp["g"], jacobian], ["x", "p"], ["g", "jac_g_x"])

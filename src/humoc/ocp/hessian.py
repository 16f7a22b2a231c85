"""Hessians of the Lagrangian that exploit the node structure of the transcription.

Every constraint block and objective part of the implicit transcription is one small SX node
function evaluated over the columns of its arguments, and every argument is linear in the
decision vector ``x`` (slices of variable matrices, durations scaled by constants). So

    d2/dx2 sum_k mu_k^T F(z_k)  =  A^T blockdiag_k( d2/dz2 mu_k^T F(z_k) ) A,

with ``A = dz/dx`` a constant sparse matrix. The node Hessian is generated once per node
function on a graph of a few thousand SX nodes and evaluated over the nodes in one map call.
CasADi's generic MX Hessian of the whole Lagrangian computes the same matrix by graph colouring
over the full decision vector, far slower on a human-sized model (docs/ocp.md). Blocks whose
arguments are not linear in ``x`` (the
explicit formulation) fall back to the generic Hessian of their own part only.

The products ``A^T D A`` (and ``D A`` for the constraint Jacobian) are not formed at every
evaluation: each nonzero of the result is a fixed linear combination of the node blocks'
nonzeros, so one constant sparse matrix maps the stacked block nonzeros to the result's
(:class:`_Assembly`).

The Gauss-Newton variant replaces the Lagrangian's Hessian by ``2 sum w J_r^T J_r`` of the
least-squares residuals, built the same way.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse

from humoc.ocp.codegen import compiled_derivative

#: How each kind of node derivative is built (looked up at call time); ``fixed`` trailing
#: inputs are not differentiated and follow the derivative's own inputs (the constants of a
#: node function lifted by :func:`humoc.ocp.codegen.lift_constants`).
BUILDERS = {
    "hessian": lambda f, fixed=0: _node_hessian(f, False, fixed),
    "gauss_newton": lambda f, fixed=0: _node_hessian(f, True, fixed),
    "jacobian": lambda f, fixed=0: _node_jacobian(f, fixed),
}


def _derivative(transcription, function: ca.Function, kind: str, cache: dict) -> ca.Function:
    """The node ``kind`` ('hessian', 'gauss_newton' or 'jacobian') of ``function``, built once
    per function object; with code generation (``transcription.codegen is True``; a
    ``"cached"`` setting the solver has not resolved counts as off, so nothing is compiled
    unasked) compiled and cached by the function itself
    (:func:`humoc.ocp.codegen.compiled_derivative`), so a cached one is never rebuilt."""
    key = (id(function), kind)
    if key not in cache:
        build = BUILDERS[kind]
        if getattr(transcription, "codegen", False) is True:
            derivative = compiled_derivative(function, kind, build)
        else:
            derivative = build(function)
        cache[key] = (function, derivative)
    return cache[key][1]


def derivative_requests(transcription, kinds: set[str]) -> list[tuple]:
    """The (function, kind, build) of every node derivative that :func:`lagrangian_hessian`
    (kinds 'hessian' or 'gauss_newton') and :func:`constraint_jacobian` ('jacobian') of
    ``transcription`` will ask for, for :func:`humoc.ocp.codegen.compile_derivatives`."""
    x = transcription.nlp["x"]
    out = []

    def add(term, kind):
        if term is None or _linear_map(term, x) is None:
            return
        parts = term.parts if kind != "gauss_newton" else ()
        for function in [p.function for p in parts] or [term.function]:
            out.append((function, kind, BUILDERS[kind]))

    for block in transcription.constraint_blocks:
        for kind in kinds & {"jacobian", "hessian"}:
            add(block.term, kind)
    for objective in transcription.objective_parts:
        if "hessian" in kinds:
            add(objective.node, "hessian")
        if "gauss_newton" in kinds:
            add(objective.residual, "gauss_newton")
    return out


def _fixed_inputs(function: ca.Function, fixed: int) -> list:
    n = function.n_in() - fixed
    return [ca.SX.sym(f"c{i}", function.sparsity_in(n + i)) for i in range(fixed)]


def _node_hessian(function: ca.Function, gauss_newton: bool, fixed: int = 0) -> ca.Function:
    """(z_1, ..., z_m, mu, c...) -> d2/dz2 mu^T F(z, c), or 2 J^T J for Gauss-Newton (mu
    ignored); the last ``fixed`` inputs ``c`` of F are not differentiated."""
    n = function.n_in() - fixed
    inputs = [ca.SX.sym(f"z{i}", function.size_in(i)) for i in range(n)]
    extra = _fixed_inputs(function, fixed)
    mu = ca.SX.sym("mu", function.numel_out(0))
    z = ca.vertcat(*[ca.vec(i) for i in inputs])
    value = ca.vec(function(*inputs, *extra))
    if gauss_newton:
        jacobian = ca.jacobian(value, z)
        hessian = 2 * ca.mtimes(jacobian.T, jacobian)
    else:
        hessian, _ = ca.hessian(ca.dot(mu, value), z)
    kind = "gauss_newton" if gauss_newton else "hessian"
    return ca.Function(f"{function.name()}_{kind}", [*inputs, mu, *extra], [hessian])


class _Assembly:
    """A sparse MX matrix assembled from node blocks by one constant sparse map.

    Each added ``blocks`` (the mapped node derivatives, node after node) contributes
    ``L^T blockdiag_k(B_k) R`` with constant sparse ``L`` and ``R`` (rows: the blocks' rows and
    columns, node after node). Every nonzero of the result is a fixed linear combination of the
    blocks' nonzeros, so :meth:`matrix` evaluates the whole sum as ``M @ nz(blocks)`` with M
    computed here once, instead of sparse products and sums of MX matrices at every call."""

    def __init__(self, shape: tuple[int, int]):
        self.shape = shape
        self.values: list[ca.MX] = []
        self.offset = 0
        self.rows: list[np.ndarray] = []
        self.cols: list[np.ndarray] = []
        self.coefficients: list[np.ndarray] = []
        self.sources: list[np.ndarray] = []
        self.extra = ca.MX(*shape)

    def add(self, blocks: ca.MX, count: int, left, right) -> None:
        """``left`` (rows of blocks x shape[0]) and ``right`` (columns x shape[1]) as scipy
        CSR matrices."""
        if count == 0 or blocks.nnz() == 0:
            return
        block_rows, block_cols = (
            np.asarray(v, dtype=np.int64) for v in blocks.sparsity().get_triplet()
        )
        width = blocks.shape[1] // count
        p = (block_cols // width) * blocks.shape[0] + block_rows  # row of blockdiag
        q = block_cols  # column of blockdiag
        source = self.offset + np.arange(block_rows.size)
        first, i, left_values = _expand(left, p)
        second, j, right_values = _expand(right, q[first])
        self.rows.append(i[second])
        self.cols.append(j)
        self.coefficients.append(left_values[second] * right_values)
        self.sources.append(source[first[second]])
        self.values.append(ca.vec(blocks.nz[:]))
        self.offset += block_rows.size

    def add_matrix(self, matrix: ca.MX) -> None:
        self.extra = self.extra + matrix

    def matrix(self, upper_triangle: bool = False) -> ca.MX:
        extra = ca.triu(self.extra) if upper_triangle else self.extra
        if not self.values:
            return extra
        rows, cols = np.concatenate(self.rows), np.concatenate(self.cols)
        coefficients, sources = np.concatenate(self.coefficients), np.concatenate(self.sources)
        if upper_triangle:
            keep = rows <= cols
            rows, cols, coefficients, sources = (
                v[keep] for v in (rows, cols, coefficients, sources)
            )
        n_rows = self.shape[0]
        keys, position = np.unique(cols * n_rows + rows, return_inverse=True)
        sparsity = ca.Sparsity.triplet(
            n_rows, self.shape[1], (keys % n_rows).tolist(), (keys // n_rows).tolist()
        )
        weights = scipy.sparse.csc_matrix(
            (coefficients, (position, sources)), shape=(keys.size, self.offset)
        )
        weights.sum_duplicates()
        constant = ca.DM(
            ca.Sparsity(keys.size, self.offset, weights.indptr.tolist(), weights.indices.tolist()),
            weights.data,
        )
        nonzeros = ca.mtimes(constant, ca.vertcat(*self.values))
        return ca.MX(sparsity, nonzeros) + extra


def _expand(matrix, rows: np.ndarray):
    """For each entry of ``rows``, every nonzero of that row of the CSR ``matrix``: (index of
    the entry, column, value), entry after entry."""
    starts = matrix.indptr[rows]
    counts = matrix.indptr[rows + 1] - starts
    entry = np.repeat(np.arange(rows.size), counts)
    within = np.arange(entry.size) - np.repeat(np.cumsum(counts) - counts, counts)
    positions = starts[entry] + within
    return entry, matrix.indices[positions], matrix.data[positions]


def _stacked(term) -> ca.MX:
    """The arguments of every column stacked node after node: [z_1; z_2; ...]."""
    return ca.vec(ca.vertcat(*term.args)) if term.args else ca.MX(0, 1)


def _linear_map(term, x: ca.MX):
    """A = dz/dx as a constant scipy CSR matrix if the stacked arguments are linear in x, else
    None; computed once per term (the Hessian and the Jacobian both need it)."""
    if term.argument_map is None:
        stacked = _stacked(term)
        if stacked.numel() and not ca.is_linear(stacked, x):
            term.argument_map = False
        else:
            function = ca.Function("argument_map", [x], [ca.jacobian(stacked, x), stacked])
            matrix, offset = function(np.zeros(x.numel()))
            term.argument_map = scipy.sparse.csr_matrix(ca.DM(matrix).sparse())
            _check_linear_map(term, function, term.argument_map, np.asarray(offset).ravel())
    return term.argument_map if term.argument_map is not False else None


def _check_linear_map(term, function: ca.Function, a, offset: np.ndarray) -> None:
    """Refuse a map A whose ``A x + b`` is not the stacked arguments at a random ``x``: the
    node derivatives assembled with it would be silently wrong (CasADi 3.8 differentiates an
    MX scalar broadcast in a sum wrongly, see
    :meth:`humoc.ocp.transcription.variables.PhaseVariables.times`)."""
    point = np.random.default_rng(0).uniform(-1.0, 1.0, a.shape[1])
    expected = np.asarray(function(point)[1]).ravel()
    error = np.abs(a @ point + offset - expected)
    if np.any(error > 1e-9 * (1.0 + np.abs(expected))):
        raise RuntimeError(
            f"node term {term.function.name()}: the derivative of its arguments does not "
            f"reproduce them (largest error {error.max():.3g}); the structured derivatives "
            "would be wrong. Build the arguments without broadcasting an MX scalar in a sum "
            "(ca.repmat it first)."
        )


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


def _parts_contribution(term, multipliers, a, transcription, cache: dict, assembly) -> None:
    """sum over parts of A_p^T blockdiag(H_p,k) A_p, each part's node Hessian built once."""
    for part in term.parts:
        hessian = _derivative(transcription, part.function, "hessian", cache)
        mapped = transcription.map_over_nodes(hessian, term.count)
        blocks = mapped(*_part_args(term, part), multipliers[list(part.outputs), :])
        rows = a[_part_rows(term, part)]
        assembly.add(blocks, term.count, rows, rows)


def _contribution(
    term, multipliers: ca.MX, x: ca.MX, gauss_newton: bool, transcription, cache, assembly, scale=1
) -> bool:
    """Add A^T blockdiag(H_k) A of one node term with per-column multipliers (n_out x count)
    to ``assembly`` (Gauss-Newton: ``scale`` times its 2 J^T J blocks, which take no
    multipliers); False, adding nothing, if its arguments are not linear in x."""
    a = _linear_map(term, x)
    if a is None:
        return False
    if term.parts and not gauss_newton:
        _parts_contribution(term, multipliers, a, transcription, cache, assembly)
        return True
    kind = "gauss_newton" if gauss_newton else "hessian"
    hessian = transcription.map_over_nodes(
        _derivative(transcription, term.function, kind, cache), term.count
    )
    assembly.add(scale * hessian(*term.args, multipliers), term.count, a, a)
    return True


def lagrangian_hessian(
    transcription, gauss_newton: bool = False, upper_triangle: bool = True
) -> ca.Function:
    """A ``hess_lag`` function for ``nlpsol``: (x, p, lam_f, lam_g) -> triu(H), or the whole
    symmetric H with ``upper_triangle=False``."""
    nlp = transcription.nlp
    x, g = nlp["x"], nlp["g"]
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", g.numel())
    cache: dict = {}  # node Hessians of shared parts, by function
    assembly = _Assembly((x.numel(), x.numel()))
    if not gauss_newton:
        offset = 0
        for block in transcription.constraint_blocks:
            size = block.expression.numel()
            multipliers = lam_g[offset : offset + size]
            offset += size
            if block.term is not None:
                shaped = ca.reshape(multipliers, block.term.function.numel_out(0), block.term.count)
                if _contribution(
                    block.term, shaped, x, gauss_newton, transcription, cache, assembly
                ):
                    continue
            if ca.is_linear(block.expression, x):
                continue
            part, _ = ca.hessian(ca.dot(multipliers, block.expression), x)
            assembly.add_matrix(part)
    for objective in transcription.objective_parts:
        if gauss_newton:
            if objective.residual is None:
                continue
            term = objective.residual
            rows = term.function.numel_out(0)
            zeros = ca.MX.zeros(rows, term.count)
            scale = lam_f * objective.weight
            if not _contribution(term, zeros, x, True, transcription, cache, assembly, scale):
                raise ValueError("Gauss-Newton needs residuals linear in their arguments")
            continue
        term = objective.node
        multipliers = ca.repmat(lam_f * objective.weight, 1, term.count)
        if _contribution(term, multipliers, x, False, transcription, cache, assembly):
            continue
        stacked = ca.sum2(transcription.map_over_nodes(term.function, term.count)(*term.args))
        part, _ = ca.hessian(lam_f * objective.weight * stacked, x)
        assembly.add_matrix(part)
    p = ca.MX.sym("p", 0)
    return ca.Function(
        "nlp_hess_l",
        [x, p, lam_f, lam_g],
        [assembly.matrix(upper_triangle)],
        ["x", "p", "lam_f", "lam_g"],
        ["hess_gamma_x_x"],
    )


def _node_jacobian(function: ca.Function, fixed: int = 0) -> ca.Function:
    n = function.n_in() - fixed
    inputs = [ca.SX.sym(f"z{i}", function.size_in(i)) for i in range(n)]
    extra = _fixed_inputs(function, fixed)
    z = ca.vertcat(*[ca.vec(i) for i in inputs])
    return ca.Function(
        f"{function.name()}_jacobian",
        [*inputs, *extra],
        [ca.jacobian(ca.vec(function(*inputs, *extra)), z)],
    )


def _placement(rows: int, placed: np.ndarray):
    """The CSR matrix (placed.size x rows) with a one at (k, placed[k])."""
    return scipy.sparse.csr_matrix(
        (np.ones(placed.size), (np.arange(placed.size), placed)), shape=(placed.size, rows)
    )


def _parts_jacobian(term, a, transcription, cache: dict, assembly) -> None:
    """sum over parts of P_p blockdiag(dF_p/dz_p) A_p, with P_p placing the part's output rows
    among the term's (node after node)."""
    n_out = term.function.numel_out(0)
    for part in term.parts:
        jacobian = _derivative(transcription, part.function, "jacobian", cache)
        blocks = transcription.map_over_nodes(jacobian, term.count)(*_part_args(term, part))
        outputs = np.asarray(part.outputs, dtype=int)
        if outputs.size == 0:
            continue
        placed = (np.arange(term.count)[:, None] * n_out + outputs[None, :]).ravel()
        rows = a[_part_rows(term, part)]
        assembly.add(blocks, term.count, _placement(n_out * term.count, placed), rows)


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
        n_out = term.function.numel_out(0)
        assembly = _Assembly((n_out * term.count, x.numel()))
        if term.parts:
            _parts_jacobian(term, a, transcription, cache, assembly)
        else:
            jacobians = transcription.map_over_nodes(
                _derivative(transcription, term.function, "jacobian", cache), term.count
            )(*term.args)
            identity = _placement(n_out * term.count, np.arange(n_out * term.count))
            assembly.add(jacobians, term.count, identity, a)
        rows.append(assembly.matrix())
    jacobian = ca.vertcat(*rows) if rows else ca.MX(0, x.numel())
    p = ca.MX.sym("p", 0)
    return ca.Function("nlp_jac_g", [x, p], [nlp["g"], jacobian], ["x", "p"], ["g", "jac_g_x"])

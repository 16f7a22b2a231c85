"""The transcription's NLP in stage order, for structure-exploiting solvers (fatrop).

Fatrop solves optimal control problems of the form (stage ``k = 0 .. N``)

    min sum_k l_k(x_k, u_k)   s.t.  x_{k+1} = F_k(x_k, u_k),  g_k(x_k, u_k) = 0 or in bounds,

with the decision vector ordered ``x_0, u_0, x_1, u_1, ..., x_N, u_N``, the constraints ordered
``gap_0, path_0, gap_1, ..., path_N`` (the gap rows are ``x_{k+1} - F_k``) and the Hessian of
the Lagrangian block diagonal by stage. Its Riccati recursion then factorises the KKT system
in ``O(N (n_x + n_u)^3)``.

The transcription orders its variables by block (all positions of a phase, then all
velocities, ...), and its couplings between neighbouring nodes are implicit (the continuity
rows of the implicit formulation contain ``a_{k+1}``, an impact contains ``qdot^+``). The
reordering here is generic, built from the node structure:

* every node of every phase is one stage; a variable column belongs to the stage of its node
  (interval columns, midpoints and piecewise-constant controls to the interval's first node,
  an impulse to the last node before its impact). Phase durations, phase start times and
  shared parameters are global;
* each node term column (dynamics, continuity, user terms, objective parts) and each row of
  the other constraints belongs to the first stage it touches; it may touch the next stage too,
  never more;
* the state ``x_k`` of stage ``k`` holds the variables ``Y_k`` of stage ``k`` that the terms of
  stage ``k - 1`` touch, and a copy ``G_k`` of the globals (``G_0`` are the globals
  themselves). A row ``y - F(...)`` with coefficient exactly 1 on one such ``y`` that no other
  row reads (the position and velocity rows of continuity) is a gap row as it stands; every
  other variable of ``Y_{k+1}`` (the next node's acceleration, a post-impact velocity) gets a
  copy ``W_k`` among the controls ``u_k`` (with the rest of stage ``k``'s variables), with the
  gap row ``y - w = 0``; the globals have the gap rows ``G_{k+1} - G_k = 0``;
* every term of stage ``k`` reads ``W_k`` for the copied variables and ``G_k`` for the
  globals, so that the Hessian is block diagonal by stage.

Each copy costs one variable and one linear equality; the copies are exactly equal to their
originals at a feasible point, so the solution maps back by reading the originals. Node terms
keep their node functions (the arguments are still linear in the decision vector), so the
node-structured Hessian and Jacobian of :mod:`humoc.ocp.hessian` apply unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from humoc.errors import InputError

GLOBAL = -1


@dataclass
class _Term:
    function: ca.Function
    args: list
    count: int


@dataclass
class _Block:
    name: str
    expression: ca.MX
    term: _Term | None = None


@dataclass
class _Objective:
    node: _Term
    weight: float
    residual: _Term | None = None


@dataclass
class StagedNLP:
    """The stage-ordered NLP and the maps back to the transcription's variables.

    ``x`` is the stage-ordered decision vector; ``g`` the stage-ordered constraints; ``nx``,
    ``nu``, ``ng`` the stage sizes (length ``N + 1``); ``original`` the index in ``x`` of
    every transcription variable (``x_transcription = x[original]``); ``row`` the index in
    ``g`` of every transcription constraint row (``position``: of every row of
    ``g_blocks``, the gaps included). ``constraint_blocks`` and
    ``objective_parts`` describe the unordered constraints ``g_blocks`` (``g =
    g_blocks[order]``) for :mod:`humoc.ocp.hessian`."""

    x: ca.MX
    f: ca.MX
    g: ca.MX
    g_blocks: ca.MX
    order: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    x0: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    nx: list[int]
    nu: list[int]
    ng: list[int]
    original: np.ndarray
    row: np.ndarray
    position: np.ndarray
    constraint_blocks: list = field(default_factory=list)
    objective_parts: list = field(default_factory=list)
    map_over_nodes: object = None

    @property
    def nlp(self) -> dict:
        """The unordered form, for :func:`humoc.ocp.hessian.lagrangian_hessian`."""
        return {"x": self.x, "f": self.f, "g": self.g_blocks}

    def expand(self, x: np.ndarray) -> np.ndarray:
        """A stage-ordered vector from a transcription vector (copies take their originals)."""
        return np.asarray(x, dtype=float)[self._source]

    _source: np.ndarray = None


def _variable_stages(transcription) -> tuple[np.ndarray, int]:
    """Stage of every transcription variable (GLOBAL for durations, phase start times and
    parameters)."""
    offsets, start = {}, 0
    for v in transcription.phases:
        offsets[v.phase.name] = (start, v.phase.n_nodes)
        start += v.phase.n_nodes
    names = [v.phase.name for v in transcription.phases]
    impulses = {
        f"{names[i]}->{names[i + 1]}/impulses": offsets[names[i]][0] + offsets[names[i]][1] - 1
        for i in transcription.impulses
    }
    stages = []
    for block in transcription.blocks:
        rows, cols = block.lower.shape
        if block.name.startswith("parameter_") or block.name.endswith(("/duration", "/start_time")):
            column_stage = np.full(cols, GLOBAL)
        elif block.name in impulses:
            column_stage = np.full(cols, impulses[block.name])
        else:
            phase = block.name.rsplit("/", 1)[0]
            if phase not in offsets or cols > offsets[phase][1]:
                raise InputError(
                    "solver", f"fatrop cannot place the variables {block.name!r} in a stage"
                )
            column_stage = offsets[phase][0] + np.arange(cols)
        stages.append(np.repeat(column_stage, rows))  # column-major: rows of a column together
    return (np.concatenate(stages) if stages else np.zeros(0, int)), start


def _stacked(term) -> ca.MX:
    return ca.vec(ca.vertcat(*term.args)) if term.args else ca.MX(0, 1)


def _affine(expression: ca.MX, x: ca.MX):
    """(A, b) with expression = A x + b as sparse DM, or None if not affine in x."""
    if expression.numel() and not ca.is_linear(expression, x):
        return None
    function = ca.Function("affine", [x], [ca.jacobian(expression, x), expression])
    a, b = function(np.zeros(x.numel()))
    return ca.sparsify(ca.DM(a)), np.asarray(ca.DM(b), dtype=float).ravel()


def _triplets(matrix: ca.DM):
    rows, cols = matrix.sparsity().get_triplet()
    return np.asarray(rows, dtype=int), np.asarray(cols, dtype=int), np.asarray(matrix.nonzeros())


def _dynamic_rows(transcription, row_stage, stage, is_global, objective_touched, nlp):
    """Rows of the form ``y - F(...)`` for one variable ``y`` of the next stage (coefficient
    exactly 1 at two points, no other row reading ``y``): they are fatrop's gap rows as they
    stand, and ``y`` needs no copy. Returns, per stage k, those rows (gaps into stage k) and
    their variables, in the same order."""
    from humoc.ocp.hessian import constraint_jacobian

    n_stages = len(objective_touched)
    empty = [np.zeros(0, int) for _ in range(n_stages)]
    if row_stage.size == 0:
        return empty, [e.copy() for e in empty]
    jacobian = constraint_jacobian(transcription)
    rng = np.random.default_rng(0)
    point = np.nan_to_num(np.clip(nlp["x0"], nlp["lbx"], nlp["ubx"]))
    values = []
    for shift in (0.0, 0.1):
        j = jacobian(point + shift * rng.normal(size=point.size), [])[1]
        values.append(np.asarray(j.nonzeros(), dtype=float))
        rows, cols = (np.asarray(i, dtype=int) for i in j.sparsity().get_triplet())
    v0, v1 = values
    k = row_stage[rows]
    nxt = (~is_global[cols]) & (stage[cols] == k + 1)
    readers = np.bincount(cols[nxt], minlength=stage.size)
    dynamic_rows = [[] for _ in range(n_stages)]
    dynamic = [[] for _ in range(n_stages)]
    used_rows = set()
    for r, c, a, b, s_ in zip(rows[nxt], cols[nxt], v0[nxt], v1[nxt], k[nxt], strict=True):
        if a != 1.0 or b != 1.0 or readers[c] != 1 or r in used_rows:
            continue
        if c in objective_touched[s_ + 1]:
            continue  # an objective term of the previous stage reads it too
        used_rows.add(int(r))
        dynamic_rows[s_ + 1].append(int(r))
        dynamic[s_ + 1].append(int(c))
    # no other row reads a dynamic variable, so every other next-stage variable a dynamic row
    # reads is a copy, and the row is x_{k+1} - F(x_k, u_k) as fatrop requires
    return (
        [np.asarray(r, dtype=int) for r in dynamic_rows],
        [np.asarray(d, dtype=int) for d in dynamic],
    )


def stage_order(transcription) -> StagedNLP:
    """The stage-ordered form of ``transcription``'s NLP (see the module docstring)."""
    nlp = transcription.nlp
    x = nlp["x"]
    n = x.numel()
    stage, n_stages = _variable_stages(transcription)
    is_global = stage == GLOBAL
    globals_ = np.flatnonzero(is_global)

    # --- which stage each term column and each other constraint row belongs to -------------
    def column_stages(a: ca.DM, rows_per_column: int, count: int, where: str) -> np.ndarray:
        rows, cols, _ = _triplets(a)
        first = np.full(count, n_stages, dtype=int)
        last = np.full(count, -1, dtype=int)
        local = ~is_global[cols]
        column = rows[local] // max(rows_per_column, 1)
        np.minimum.at(first, column, stage[cols[local]])
        np.maximum.at(last, column, stage[cols[local]])
        first[last < 0] = 0  # touches only globals: the first stage
        if np.any(last - first > 1):
            bad = int(np.flatnonzero(last - first > 1)[0])
            raise InputError(
                where,
                f"column {bad} couples stages {first[bad]} and {last[bad]}, which fatrop's "
                "stage structure cannot hold",
                "use Ipopt()",
            )
        return first

    jobs = []  # (kind, item, affine map, per-row or per-column stage)
    touched = [set() for _ in range(n_stages + 1)]  # Y_k: stage-k variables read at stage k-1

    def note(a: ca.DM, row_stage: np.ndarray, also=None):
        rows, cols, _ = _triplets(a)
        k = row_stage[rows]
        later = (~is_global[cols]) & (stage[cols] == k + 1)
        for s, c in zip(k[later], cols[later], strict=True):
            touched[s + 1].add(int(c))
            if also is not None:
                also[s + 1].add(int(c))

    original_row_stage = []
    for block in transcription.constraint_blocks:
        term = block.term
        affine = _affine(_stacked(term), x) if term is not None else None
        if affine is not None:
            size = sum(a.shape[0] for a in term.args)
            first = column_stages(affine[0], size, term.count, block.name)
            note(affine[0], np.repeat(first, size))
            jobs.append(("term", block, affine, first))
            original_row_stage.append(np.repeat(first, term.function.numel_out(0)))
            continue
        expression = block.expression
        pattern = ca.jacobian_sparsity(expression, x)
        rows, cols = (np.asarray(i, dtype=int) for i in pattern.get_triplet())
        dummy = ca.DM(pattern, 1.0)
        first = column_stages(dummy, 1, expression.numel(), block.name)
        note(dummy, first)
        jobs.append(("rows", block, _affine(expression, x), first))
        original_row_stage.append(first)
    original_row_stage = (
        np.concatenate(original_row_stage) if original_row_stage else np.zeros(0, int)
    )
    objective_touched = [set() for _ in range(n_stages + 1)]
    objective_jobs = []
    for part in transcription.objective_parts:
        stages_of = []
        for term in (part.node, part.residual):
            if term is None:
                stages_of.append(None)
                continue
            affine = _affine(_stacked(term), x)
            if affine is None:
                raise InputError(
                    "solver", "fatrop needs objective terms whose arguments are linear in x"
                )
            size = sum(a.shape[0] for a in term.args)
            first = column_stages(affine[0], size, term.count, "objective")
            note(affine[0], np.repeat(first, size), objective_touched)
            stages_of.append((affine, first, size))
        objective_jobs.append((part, stages_of))

    # --- the stage-ordered variables ------------------------------------------------------
    own = [np.flatnonzero(stage == k) for k in range(n_stages)]
    dynamic_rows, dynamic = _dynamic_rows(
        transcription, original_row_stage, stage, is_global, objective_touched, nlp
    )
    copied = [
        np.array(sorted(touched[k] - set(dynamic[k].tolist())), dtype=int) for k in range(n_stages)
    ]
    states = [np.r_[dynamic[k], copied[k]].astype(int) for k in range(n_stages)]
    controls = [np.setdiff1d(own[k], states[k]) for k in range(n_stages)]
    source, new_index = [], np.full(n, -1, dtype=int)
    copy_of_next, global_copy = [], []  # per stage: new indices of W_k, G_k
    position = 0
    for k in range(n_stages):
        global_here = np.arange(
            position + len(states[k]), position + len(states[k]) + globals_.size
        )
        new_index[states[k]] = np.arange(position, position + len(states[k]))
        if k == 0:
            new_index[globals_] = global_here
        source += [*states[k], *globals_]
        position += len(states[k]) + globals_.size
        global_copy.append(global_here)
        new_index[controls[k]] = np.arange(position, position + len(controls[k]))
        source += list(controls[k])
        position += len(controls[k])
        following = copied[k + 1] if k + 1 < n_stages else np.zeros(0, int)
        copy_of_next.append(np.arange(position, position + len(following)))
        source += list(following)
        position += len(following)
    n_new = position
    source = np.asarray(source, dtype=int)
    x_new = ca.MX.sym("x_staged", n_new)
    nx = [len(states[k]) + globals_.size for k in range(n_stages)]
    nu = [len(controls[k]) + len(copy_of_next[k]) for k in range(n_stages)]

    # where stage k reads each transcription variable
    def reading(k: int, cols: np.ndarray) -> np.ndarray:
        out = new_index[cols].copy()
        g = is_global[cols]
        out[g] = global_copy[k][np.searchsorted(globals_, cols[g])]
        later = (~g) & (stage[cols] == k + 1)
        if np.any(later):
            later &= np.isin(cols, copied[k + 1])  # the dynamic ones read the next state itself
            out[later] = copy_of_next[k][np.searchsorted(copied[k + 1], cols[later])]
        return out

    def substituted(affine, row_stage: np.ndarray) -> ca.MX:
        a, b = affine
        rows, cols, values = _triplets(a)
        new_cols = np.empty_like(cols)
        for k in np.unique(row_stage[rows]) if rows.size else []:
            mask = row_stage[rows] == k
            new_cols[mask] = reading(int(k), cols[mask])
        matrix = ca.DM.triplet(rows.tolist(), new_cols.tolist(), ca.DM(values), a.shape[0], n_new)
        return ca.mtimes(ca.sparsify(matrix), x_new) + ca.DM(b)

    def restaged_term(term, affine, first, size) -> _Term:
        stacked = substituted(affine, np.repeat(first, size))
        matrix = ca.reshape(stacked, size, term.count)
        offsets = np.cumsum([0] + [a.shape[0] for a in term.args]).tolist()
        return _Term(term.function, list(ca.vertsplit(matrix, offsets)), term.count)

    blocks, row_stage_all = [], []
    for kind, block, affine, first in jobs:
        if kind == "term":
            term = block.term
            size = sum(a.shape[0] for a in term.args)
            new_term = restaged_term(term, affine, first, size)
            values = transcription.map_over_nodes(term.function, term.count)(*new_term.args)
            blocks.append(_Block(block.name, ca.vec(values), new_term))
            rows_per_column = term.function.numel_out(0)
            row_stage_all.append(np.repeat(first, rows_per_column))
        elif affine is not None:
            blocks.append(_Block(block.name, substituted(affine, first)))
            row_stage_all.append(first)
        else:  # nonlinear rows: substitute stage by stage
            expression = block.expression
            evaluate = ca.Function("rows", [x], [expression])
            pieces, rows = [], []
            for k in np.unique(first):
                mapping = new_index.copy()
                cols = np.arange(n)
                following = states[k + 1] if k + 1 < n_stages else np.zeros(0, int)
                readable = is_global | (stage == k) | np.isin(cols, following)
                mapping[readable] = reading(int(k), cols[readable])
                here = np.flatnonzero(first == k)
                pieces.append(evaluate(x_new[mapping.tolist()])[here.tolist()])
                rows += here.tolist()
            pieces = ca.vertcat(*pieces)[np.argsort(rows).tolist()]
            blocks.append(_Block(block.name, pieces))
            row_stage_all.append(first)
    n_rows = sum(b.expression.numel() for b in blocks)
    gap_rows = []
    for k in range(n_stages - 1):
        following = np.r_[new_index[copied[k + 1]], global_copy[k + 1]].astype(int)
        here = np.r_[copy_of_next[k], global_copy[k]].astype(int)
        if following.size:
            blocks.append(
                _Block(f"stage_{k}/gap", x_new[following.tolist()] - x_new[here.tolist()])
            )
        # the dynamic rows (x_{k+1} - F) first, then the copies' rows
        gap_rows.append(np.r_[dynamic_rows[k + 1], np.arange(n_rows, n_rows + following.size)])
        n_rows += following.size
    row_stage = np.concatenate(row_stage_all) if row_stage_all else np.zeros(0, int)
    n_original_rows = row_stage.size

    is_dynamic = np.zeros(row_stage.size, dtype=bool)
    for rows in dynamic_rows:
        is_dynamic[rows.astype(int)] = True
    by_stage = [np.flatnonzero((row_stage == k) & ~is_dynamic) for k in range(n_stages)]
    order = []
    # gap_k (x_{k+1} - F(x_k, u_k)) comes first among stage k's rows, then its path rows
    for k in range(n_stages):
        if k < n_stages - 1:
            order += gap_rows[k].astype(int).tolist()
        order += list(by_stage[k])
    order = np.asarray(order, dtype=int)
    position_of = np.empty(n_rows, dtype=int)
    position_of[order] = np.arange(n_rows)

    g_blocks = ca.vertcat(*[b.expression for b in blocks]) if blocks else ca.MX(0, 1)
    lbg = np.concatenate([nlp["lbg"], np.zeros(n_rows - n_original_rows)])[order]
    ubg = np.concatenate([nlp["ubg"], np.zeros(n_rows - n_original_rows)])[order]
    lbx = np.full(n_new, -np.inf)
    ubx = np.full(n_new, np.inf)
    lbx[new_index] = nlp["lbx"]
    ubx[new_index] = nlp["ubx"]

    objective_parts, f = [], ca.MX(0)
    for part, stages_of in objective_jobs:
        terms = []
        for term, info in zip((part.node, part.residual), stages_of, strict=True):
            if term is None:
                terms.append(None)
                continue
            affine, first, size = info
            terms.append(restaged_term(term, affine, first, size))
        node = terms[0]
        f = f + part.weight * ca.sum2(
            transcription.map_over_nodes(node.function, node.count)(*node.args)
        )
        objective_parts.append(_Objective(node, part.weight, terms[1]))

    staged = StagedNLP(
        x=x_new,
        f=f,
        g=g_blocks[order.tolist()] if n_rows else g_blocks,
        g_blocks=g_blocks,
        order=order,
        lbx=lbx,
        ubx=ubx,
        x0=nlp["x0"][source],
        lbg=lbg,
        ubg=ubg,
        nx=nx,
        nu=nu,
        ng=[len(r) for r in by_stage],
        original=new_index,
        row=position_of[:n_original_rows],
        position=position_of,
        constraint_blocks=blocks,
        objective_parts=objective_parts,
        map_over_nodes=transcription.map_over_nodes,
    )
    staged._source = source
    return staged

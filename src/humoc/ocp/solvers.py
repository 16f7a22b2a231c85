"""NLP solvers for a transcribed problem: IPOPT and CasADi's SQP method.

* :class:`Ipopt`: interior point with MUMPS; ``hessian="exact"`` or ``"limited-memory"``.
* :class:`Fatrop`: fatrop, an interior point method whose Riccati recursion exploits the
  stage structure of an optimal control problem; the NLP is reordered stage by stage first
  (:mod:`humoc.ocp.staging`).
* :class:`Sqp`: CasADi ``sqpmethod`` with a QP solver (``qrqp`` by default, or ``osqp``,
  ``qpoases``, ``hpipm``); ``hessian="gauss-newton"`` for least-squares objectives (the
  Hessian of the Lagrangian is replaced by ``2 J_r^T J_r`` of the stacked residuals, as
  MUSCOD-II does for tracking), ``"exact"`` or ``"limited-memory"``.

A run that does not converge returns a :class:`Solution` with ``success = False``, the solver's
status and the last iterate; it is never reported as a success.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import StrEnum

import casadi as ca
import numpy as np

from humoc.errors import InputError
from humoc.ocp import codegen
from humoc.ocp.codegen import compile_derivatives
from humoc.ocp.hessian import constraint_jacobian, derivative_requests, lagrangian_hessian
from humoc.ocp.solution import PhaseSolution, Solution
from humoc.ocp.staging import stage_order
from humoc.options import choice


class Hessian(StrEnum):
    """The Hessian a solver uses (``hessian`` of :class:`Ipopt` and :class:`Sqp`)."""

    EXACT = "exact"
    LIMITED_MEMORY = "limited-memory"
    GAUSS_NEWTON = "gauss-newton"  # least-squares objectives only


class QpSolver(StrEnum):
    """The QP solvers of :class:`Sqp`: CasADi's plugins, or IPOPT on each QP."""

    QRQP = "qrqp"
    OSQP = "osqp"
    QPOASES = "qpoases"
    HPIPM = "hpipm"
    IPQP = "ipqp"
    IPOPT = "ipopt"


def _hessian_option(solver) -> None:
    object.__setattr__(solver, "hessian", choice(Hessian, solver.hessian, "hessian"))


@dataclass(frozen=True)
class Ipopt:
    """IPOPT with MUMPS. ``hessian``: ``"exact"``, ``"limited-memory"`` or ``"gauss-newton"``
    (least-squares objectives only: ``2 J_r^T J_r`` of the stacked residuals, no constraint
    curvature); ``structured_hessian`` assembles the exact Hessian node by node
    (:mod:`humoc.ocp.hessian`) instead of CasADi's generic one; ``expand`` turns the NLP into
    SX before solving (slower to set up, faster to evaluate)."""

    hessian: Hessian = Hessian.EXACT
    max_iterations: int = 1000
    tolerance: float = 1e-8
    print_level: int = 0
    expand: bool = False
    structured_hessian: bool = True
    options: dict = field(default_factory=dict)

    name = "ipopt"

    def __post_init__(self):
        _hessian_option(self)

    def nlpsol_options(self) -> dict:
        ipopt = {
            "max_iter": self.max_iterations,
            "tol": self.tolerance,
            "print_level": self.print_level,
            "hessian_approximation": "limited-memory"
            if self.hessian == "limited-memory"
            else "exact",
            "linear_solver": "mumps",
            "mu_strategy": "adaptive",
            "sb": "yes",  # no banner on stdout
        }
        ipopt.update(self.options)
        return {"ipopt": ipopt, "print_time": False, "expand": self.expand}


@dataclass(frozen=True)
class Fatrop:
    """fatrop (CasADi's ``fatrop`` plugin) on the stage-ordered NLP
    (:mod:`humoc.ocp.staging`), with the exact Hessian. CasADi's fatrop interface takes no
    user derivative functions, so the derivatives are CasADi's generic ones of the staged NLP
    (``expand=True`` builds them in SX: slower to set up, faster to evaluate); ``options`` go
    to fatrop itself (IPOPT-like names: ``mu_init``, ``bound_push``, ``acceptable_tol``)."""

    max_iterations: int = 1000
    tolerance: float = 1e-8
    print_level: int = 0
    expand: bool = False
    options: dict = field(default_factory=dict)

    name = "fatrop"
    hessian = Hessian.EXACT

    def nlpsol_options(self) -> dict:
        fatrop = {"max_iter": self.max_iterations, "tol": self.tolerance}
        fatrop["print_level"] = self.print_level
        fatrop.update(self.options)
        return {
            "fatrop": fatrop,
            "print_time": False,
            "structure_detection": "manual",
            "expand": self.expand,
        }


#: IPOPT's settings for one SQP subproblem: a convex QP, so its Hessian and Jacobian are
#: constant and it is solved to a tolerance below the SQP's.
QP_IPOPT = {
    "print_level": 0,
    "sb": "yes",
    "linear_solver": "mumps",
    "tol": 1e-10,
    "mu_strategy": "adaptive",
    "hessian_constant": "yes",
    "jac_c_constant": "yes",
    "jac_d_constant": "yes",
    "max_iter": 500,
}


@dataclass(frozen=True)
class Sqp:
    """CasADi's ``sqpmethod`` (line search on the l1 merit function). ``hessian``:
    ``"gauss-newton"`` (least-squares objectives only; the QP Hessian is ``2 J_r^T J_r``, as
    MUSCOD-II uses for tracking problems), ``"exact"`` (node-structured) or
    ``"limited-memory"``. ``qp_solver`` names a CasADi QP plugin (``"qrqp"``, ``"osqp"``,
    ...) or ``"ipopt"``: each sparse QP solved by IPOPT with MUMPS (CasADi's ``nlpsol`` QP
    plugin with :data:`QP_IPOPT`, updated by ``qp_options``). ``options`` go to
    ``sqpmethod`` itself (``max_iter_ls``, ``second_order_corrections``, ...)."""

    hessian: Hessian = Hessian.GAUSS_NEWTON
    qp_solver: QpSolver = QpSolver.QRQP
    max_iterations: int = 200
    structured_hessian: bool = True
    tolerance: float = 1e-8
    verbose: bool = False
    options: dict = field(default_factory=dict)
    qp_options: dict = field(default_factory=dict)

    name = "sqpmethod"

    def __post_init__(self):
        _hessian_option(self)
        object.__setattr__(self, "qp_solver", choice(QpSolver, self.qp_solver, "qp_solver"))

    def nlpsol_options(self) -> dict:
        qpsol, qp_options = str(self.qp_solver), dict(self.qp_options)
        if qpsol == "qrqp":
            quiet = {"print_iter": False, "print_header": False, "print_info": False}
            qp_options = {**quiet, "error_on_fail": False, **qp_options}
        elif qpsol == "ipopt":
            qpsol = "nlpsol"
            qp_options = {
                "nlpsol": "ipopt",
                "error_on_fail": False,
                "nlpsol_options": {"ipopt": {**QP_IPOPT, **qp_options}, "print_time": False},
            }
        options = {
            "qpsol": qpsol,
            "qpsol_options": qp_options,
            "max_iter": self.max_iterations,
            "tol_pr": self.tolerance,
            "tol_du": self.tolerance,
            "print_header": self.verbose,
            "print_iteration": self.verbose,
            "print_status": self.verbose,
            "print_time": False,
            "error_on_fail": False,
        }
        if self.hessian == "limited-memory":
            options["hessian_approximation"] = "limited-memory"
        options.update(self.options)
        return options


def _constraint_violation(nlp: dict, x: np.ndarray, g: np.ndarray) -> float:
    violation = [
        np.maximum(nlp["lbx"] - x, 0),
        np.maximum(x - nlp["ubx"], 0),
        np.maximum(nlp["lbg"] - g, 0),
        np.maximum(g - nlp["ubg"], 0),
    ]
    values = np.concatenate([np.nan_to_num(v, nan=np.inf) for v in violation])
    return float(values.max()) if values.size else 0.0


@dataclass(frozen=True)
class SolverProgress:
    """One iterate, as a solver reports it: iteration number, objective, largest violation
    of the constraints ``lbg <= g <= ubg`` and seconds since the solve started."""

    iteration: int
    objective: float
    constraint_violation: float
    elapsed_s: float


class _IterationCallback(ca.Callback):
    """CasADi's ``iteration_callback``: turns each iterate into a :class:`SolverProgress`."""

    def __init__(self, nx: int, lbg: np.ndarray, ubg: np.ndarray, report):
        ca.Callback.__init__(self)
        self.nx, self.ng = nx, lbg.size
        self.lbg, self.ubg, self.report = lbg, ubg, report
        self.iteration = 0
        self.started = time.perf_counter()
        self.construct("humoc_progress", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        sizes = {"f": 1, "x": self.nx, "lam_x": self.nx, "g": self.ng, "lam_g": self.ng}
        return ca.Sparsity.dense(sizes[name], 1) if name in sizes else ca.Sparsity(0, 0)

    def eval(self, arg):
        g = np.asarray(arg[ca.nlpsol_out().index("g")]).ravel()
        gaps = np.r_[np.maximum(self.lbg - g, 0.0), np.maximum(g - self.ubg, 0.0)]
        violation = float(np.nan_to_num(gaps, nan=np.inf).max()) if gaps.size else 0.0
        f = float(np.asarray(arg[ca.nlpsol_out().index("f")]).ravel()[0])
        self.report(
            SolverProgress(self.iteration, f, violation, time.perf_counter() - self.started)
        )
        self.iteration += 1
        return [0]


def solve_transcription(transcription, solver, initial=None, progress=None) -> Solution:
    """Solve ``transcription`` with ``solver`` (an :class:`Ipopt` or :class:`Sqp`).

    ``initial`` is a raw decision vector or a previous :class:`Solution` of the same
    transcription; a solution also warm-starts IPOPT's multipliers. ``progress``, if given,
    is called with a :class:`SolverProgress` at every iteration."""
    if solver.name == "fatrop":
        return _solve_staged(transcription, solver, initial, progress)
    started = time.perf_counter()
    nlp = transcription.nlp
    options = solver.nlpsol_options()
    callback = None
    if progress is not None:
        callback = _IterationCallback(nlp["x"].numel(), nlp["lbg"], nlp["ubg"], progress)
        options["iteration_callback"] = callback
    # IPOPT reads the upper triangle; sqpmethod wants the whole symmetric matrix
    triangle = solver.name != "sqpmethod"
    if transcription.codegen == codegen.CACHED:  # resolved here, before any derivative
        transcription.codegen = codegen.all_cached(_derivative_requests(transcription, solver))
    if transcription.codegen is True:
        _compile_node_derivatives(transcription, solver)
    if solver.hessian == "gauss-newton":
        if not transcription.is_least_squares:
            raise InputError(
                "hessian",
                "Gauss-Newton needs every objective to be LeastSquares",
                "use hessian='exact' or 'limited-memory'",
            )
        options["hess_lag"] = lagrangian_hessian(
            transcription, gauss_newton=True, upper_triangle=triangle
        )
    elif solver.hessian == "exact" and getattr(solver, "structured_hessian", False):
        options["hess_lag"] = lagrangian_hessian(transcription, upper_triangle=triangle)
    if solver.name == "ipopt" and getattr(solver, "structured_hessian", False):
        options["jac_g"] = constraint_jacobian(transcription)
    if solver.name == "sqpmethod" and getattr(solver, "structured_hessian", False):
        x, p = nlp["x"], ca.MX.sym("p", 0)
        g, jacobian = constraint_jacobian(transcription)(x, p)
        options["jac_fg"] = ca.Function(
            "nlp_jac_fg",
            [x, p],
            [nlp["f"], ca.gradient(nlp["f"], x), g, jacobian],
            ["x", "p"],
            ["f", "grad_f_x", "g", "jac_g_x"],
        )
    if isinstance(initial, Solution) and initial.multipliers and solver.name == "ipopt":
        options["ipopt"].update(
            warm_start_init_point="yes",
            warm_start_bound_push=1e-9,
            warm_start_mult_bound_push=1e-9,
            mu_init=1e-6,
        )
    problem = {"x": nlp["x"], "f": nlp["f"], "g": nlp["g"]}
    nlpsol = ca.nlpsol("humoc", solver.name, problem, options)
    setup = time.perf_counter() - started
    arguments = {"x0": nlp["x0"]}
    if isinstance(initial, Solution):
        arguments["x0"] = initial.x
        if initial.multipliers and solver.name == "ipopt":
            arguments.update(
                lam_x0=initial.multipliers["lam_x"], lam_g0=initial.multipliers["lam_g"]
            )
    elif initial is not None:
        arguments["x0"] = np.asarray(initial, dtype=float)
    started = time.perf_counter()
    result = nlpsol(**arguments, lbx=nlp["lbx"], ubx=nlp["ubx"], lbg=nlp["lbg"], ubg=nlp["ubg"])
    solve_seconds = time.perf_counter() - started
    stats = nlpsol.stats()
    x = np.asarray(result["x"]).ravel()
    g = np.asarray(result["g"]).ravel()
    solution = extract_solution(
        transcription,
        x,
        g,
        nlp,
        status=str(stats.get("return_status", "unknown")),
        success=bool(stats.get("success", False)),
        iterations=int(stats.get("iter_count", -1)),
        timings={"build": transcription.build_seconds, "setup": setup, "solve": solve_seconds},
        solver=f"{solver.name}({getattr(solver, 'hessian', '')}"
        + (", compiled node derivatives)" if transcription.codegen is True else ")"),
    )
    solution.multipliers = {
        "lam_x": np.asarray(result["lam_x"]).ravel(),
        "lam_g": np.asarray(result["lam_g"]).ravel(),
    }
    return solution


def _derivative_requests(transcription, solver) -> list[tuple]:
    """The node derivatives the Hessian and Jacobian of this solve will ask for."""
    structured = getattr(solver, "structured_hessian", False)
    kinds = set()
    if solver.hessian == "gauss-newton":
        kinds.add("gauss_newton")
    elif solver.hessian == "exact" and structured:
        kinds.add("hessian")
    if structured and solver.name in ("ipopt", "sqpmethod"):
        kinds.add("jacobian")
    return derivative_requests(transcription, kinds)


def _compile_node_derivatives(transcription, solver) -> None:
    """Compile the node derivatives this solve will use that the cache lacks, all at once
    and in parallel (one compiler per core), before the Hessian and Jacobian are built."""
    compile_derivatives(_derivative_requests(transcription, solver))


def _staged_start(staged, initial) -> np.ndarray:
    if isinstance(initial, Solution):
        return staged.expand(initial.x)
    if initial is not None:
        return staged.expand(np.asarray(initial, dtype=float))
    return staged.x0


def _solve_staged(transcription, solver, initial, progress) -> Solution:
    """Solve the stage-ordered form of the NLP with fatrop and map the result back."""
    started = time.perf_counter()
    staged = stage_order(transcription)
    options = solver.nlpsol_options()
    options.update(N=len(staged.nx) - 1, nx=staged.nx, nu=staged.nu, ng=staged.ng)
    x0 = _staged_start(staged, initial)
    # IPOPT's gradient-based objective scaling, which fatrop lacks: the largest gradient
    # entry at the initial point becomes at most 100
    gradient = ca.Function("gradient", [staged.x], [ca.gradient(staged.f, staged.x)])
    largest = float(np.max(np.abs(np.asarray(gradient(x0))), initial=0.0))
    scale = min(1.0, 100.0 / largest) if largest > 0 else 1.0
    problem = {"x": staged.x, "f": scale * staged.f, "g": staged.g}
    nlpsol = ca.nlpsol("humoc", "fatrop", problem, options)
    setup = time.perf_counter() - started
    started = time.perf_counter()
    result = nlpsol(x0=x0, lbx=staged.lbx, ubx=staged.ubx, lbg=staged.lbg, ubg=staged.ubg)
    solve_seconds = time.perf_counter() - started
    stats = nlpsol.stats()
    success, returned = bool(stats.get("success", False)), stats.get("return_status", "unknown")
    x_opt = np.asarray(result["x"]).ravel()[staged.original]
    g_opt = np.asarray(result["g"]).ravel()[staged.row]
    solution = extract_solution(
        transcription,
        x_opt,
        g_opt,
        transcription.nlp,
        status=f"fatrop_return_status_{returned}",  # as fatrop gave it: 0 is success
        success=success,
        iterations=int(stats.get("iter_count", -1)),
        timings={"build": transcription.build_seconds, "setup": setup, "solve": solve_seconds},
        solver="fatrop(exact)",
    )
    if progress is not None:  # fatrop calls no iteration callback: report the last iterate
        progress(
            SolverProgress(
                solution.iterations,
                solution.objective,
                solution.max_constraint_violation,
                solve_seconds,
            )
        )
    solution.multipliers = {
        "lam_x": np.asarray(result["lam_x"]).ravel()[staged.original] / scale,
        "lam_g": np.asarray(result["lam_g"]).ravel()[staged.row] / scale,
    }
    return solution


def extract_solution(
    transcription, x, g, nlp, *, status, success, iterations, timings, solver
) -> Solution:
    """Evaluate every named block at ``x`` and assemble the :class:`Solution`."""
    outputs = []
    for v in transcription.phases:
        outputs += [
            v.q,
            v.qdot,
            v.node_qddot,
            v.tau,
            v.contact_forces,
            v.external_forces,
            v.duration,
            v.start_time,
        ]
    outputs += list(transcription.parameter_symbols.values()) + list(
        transcription.impulses.values()
    )
    outputs.append(transcription.objective)
    outputs += list(transcription.objective_terms.values())
    values = ca.Function("extract", [nlp["x"]], [ca.MX(o) for o in outputs])(x)
    values = [np.asarray(value, dtype=float) for value in values]
    phases = []
    for index, v in enumerate(transcription.phases):
        q, qd, qdd, tau, lam, ext, duration, start = values[8 * index : 8 * index + 8]
        duration, start = duration.item(), start.item()
        n = v.phase.n_nodes
        phases.append(
            PhaseSolution(
                name=v.phase.name,
                duration=duration,
                time=start + duration * np.linspace(0, 1, n),
                q=q,
                qdot=qd,
                qddot=qdd,
                tau=tau,
                contact_forces=lam.reshape(-1, n),
                external_forces=ext.reshape(-1, v.phase.n_control_nodes),
                dof_names=v.phase.model.dof_names,
                contact_axes=v.phase.contact_axes,
                external_axes=v.phase.external_axes,
            )
        )
    rest = values[8 * len(transcription.phases) :]
    parameters = {}
    for name in transcription.parameter_symbols:
        parameters[name] = rest.pop(0).ravel()
    impulses = {}
    names = [p.name for p in transcription.problem.phases]
    for index in transcription.impulses:
        impulses[f"{names[index]}->{names[index + 1]}"] = rest.pop(0).ravel()
    objective = rest.pop(0).item()
    terms = {name: rest.pop(0).item() for name in transcription.objective_terms}
    return Solution(
        status=status,
        success=success,
        iterations=iterations,
        objective=objective,
        objective_terms=terms,
        max_constraint_violation=_constraint_violation(nlp, x, g),
        phases=phases,
        parameters=parameters,
        impulses=impulses,
        timings_s=timings,
        solver=solver,
        x=x,
    )

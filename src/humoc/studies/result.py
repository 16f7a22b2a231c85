"""The shape every study's result shares: the solution, the solve's figures as a typed
summary, and ``to_dict()`` of the study's own summary. The files are written by the caller
(the ``*_files`` modules)."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from humoc.ocp import Solution


def timed_solve(problem, solver, progress, *, formulation=None, parallel_threads=1, codegen=False):
    """Solve an :class:`~humoc.ocp.OptimalControlProblem` as it stands, the one solve every
    study's ``solve`` makes; returns ``(solution, wall_s)``, the wall time [s] covering the
    transcription and the solve."""
    started = time.perf_counter()
    solution = problem.solve(
        solver,
        formulation=formulation,
        parallel_threads=parallel_threads,
        codegen=codegen,
        progress=progress,
    )
    return solution, time.perf_counter() - started


@dataclass(frozen=True)
class SolveSummary:
    """How a solve went: status, iterations, objective, largest constraint violation and
    wall time [s] of the study's solve (transcription included)."""

    converged: bool
    solver_status: str
    iterations: int
    objective: float
    max_constraint_violation: float
    wall_s: float

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def plain(value):
    """``value`` with numpy arrays and scalars turned into lists and Python numbers, and enum
    members and tuples into strings and lists (ready for JSON)."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, str):
        return str(value)
    return value


class StudyResult:
    """Base of the studies' results; a subclass has ``solution`` and ``wall_s`` and defines
    :meth:`summary` (the figures of its ``results.json``)."""

    solution: Solution
    wall_s: float

    @property
    def converged(self) -> bool:
        return bool(self.solution.success)

    @property
    def phase_durations_s(self) -> dict[str, float]:
        return {p.name: float(p.duration) for p in self.solution.phases}

    @property
    def solve_summary(self) -> SolveSummary:
        s = self.solution
        return SolveSummary(
            self.converged,
            str(s.status),
            int(s.iterations),
            float(s.objective),
            float(s.max_constraint_violation),
            float(self.wall_s),
        )

    def summary(self) -> dict:
        raise NotImplementedError

    def to_dict(self) -> dict:
        """:meth:`summary` ready for JSON."""
        return plain(self.summary())

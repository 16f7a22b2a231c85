"""A solved sit-to-stand and the quantities of Tables 6.2/6.4 and Figs 6.3-6.8."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from humoc.ocp import Solution
from humoc.ocp.interval_errors import problem_interval_errors
from humoc.studies.result import StudyResult
from humoc.studies.sit_to_stand.cases import PREPARATION, SUPPORT_POINTS

if TYPE_CHECKING:
    from humoc.studies.sit_to_stand.problem import SitToStand


@dataclass
class SitToStandResult(StudyResult):
    """A solved sit-to-stand: the solution and the quantities of Tables 6.2/6.4 and Figs
    6.3-6.8 (SI units; node columns of both phases side by side, the shared boundary node
    appearing once per phase)."""

    study: SitToStand
    solution: Solution
    wall_s: float

    @property
    def phase_durations_s(self) -> dict[str, float]:
        return self.solution.durations

    @property
    def dof_names(self) -> tuple[str, ...]:
        return self.study.functions.dof_names

    def time_s(self) -> np.ndarray:
        return np.concatenate([p.time for p in self.solution.phases])

    def phase_of_node(self) -> list[str]:
        return [p.name for p in self.solution.phases for _ in p.time]

    def stacked(self, variable: str) -> np.ndarray:
        """``variable`` of both phases, one column per node."""
        return np.hstack([np.asarray(getattr(p, variable)) for p in self.solution.phases])

    def peak_torques_nm(self) -> dict[str, float]:
        tau = self.stacked("tau")
        names = [self.dof_names[i] for i in self.study.functions.actuated]
        return {name: float(np.max(np.abs(row))) for name, row in zip(names, tau, strict=True)}

    def point_trajectories_m(self, names=SUPPORT_POINTS) -> dict[str, np.ndarray]:
        """Ground-frame (x, z) of named points at every node, each (2, nodes)."""
        f = self.study.functions
        positions = np.stack(
            [np.asarray(f.marker_positions(q)) for q in self.stacked("q").T], axis=2
        )  # (3, points, nodes)
        return {name: positions[[0, 2], f.point_index(name), :] for name in names}

    def support_forces_n(self) -> dict[str, np.ndarray]:
        """(x, z) support force at each support point, each (2, nodes); empty unassisted."""
        if not self.study.assistance:
            return {}
        forces = self.stacked("external_forces")
        axes = self.solution.phases[0].external_axes
        return {
            point: forces[[axes.index((point, "x")), axes.index((point, "z"))], :]
            for point in self.study.assistance.points
        }

    def peak_support_forces_n(self) -> dict[str, dict[str, float]]:
        return {
            point: {"x": float(np.max(np.abs(f[0]))), "z": float(np.max(np.abs(f[1])))}
            for point, f in self.support_forces_n().items()
        }

    def chair_force_n(self) -> np.ndarray:
        """(x, z) chair force on the pelvis over the preparation's nodes."""
        return np.asarray(self.solution.phase(PREPARATION).contact_forces)

    def interval_errors(self) -> dict[str, np.ndarray]:
        """Per phase, the largest joint-angle error [rad] at the end of each interval when the
        interval is re-integrated from its first node (:mod:`humoc.ocp.interval_errors`: RK4,
        40 steps per interval) under the solution's torques, support forces and chair
        forces, interpolated like the controls. Small values show that the grid resolves the
        dynamics and the optimiser has not exploited the discretisation."""
        errors = problem_interval_errors(self.study.problem, self.solution)
        return {name: e.joint_angle_rad_per_interval() for name, e in errors.items()}

    def summary(self) -> dict:
        """The ``results.json`` entry of this case."""
        s = self.solution
        q = self.stacked("q")
        return {
            "subject": self.study.model.subject.to_dict(),
            "level": str(self.study.level),
            "converged": self.converged,
            "solver_status": s.status,
            "iterations": s.iterations,
            "wall_s": self.wall_s,
            "objective": s.objective,
            "objective_terms": dict(s.objective_terms),
            "max_constraint_violation": s.max_constraint_violation,
            "phase_durations_s": self.phase_durations_s,
            "total_duration_s": float(sum(self.phase_durations_s.values())),
            "peak_torques_nm": self.peak_torques_nm(),
            "peak_support_forces_n": self.peak_support_forces_n(),
            "range_of_motion_rad": {
                name: float(np.ptp(row)) for name, row in zip(self.dof_names, q, strict=True)
            },
            "chair": {"seat_x_m": self.study.chair.seat_x_m, "seat_z_m": self.study.chair.seat_z_m},
            "weights": dataclasses.asdict(self.study.weights),
            "intervals": list(self.study.settings.intervals),
            "formulation": str(self.study.settings.formulation),
            "problem": str(self.study.settings.problem),
            "duration_bounds_s": list(self.study.settings.duration_bounds_s),
        }

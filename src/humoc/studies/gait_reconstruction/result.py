"""A solved reconstruction and its figures of merit."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from humoc.mocap import GaitEvent, Side
from humoc.ocp import Solution
from humoc.ocp.interval_errors import IntervalErrors, errors_summary, problem_interval_errors
from humoc.studies.gait_reconstruction.foot_slip import slip_summary
from humoc.studies.gait_reconstruction.stages import _axis
from humoc.studies.result import StudyResult

if TYPE_CHECKING:
    from humoc.studies.gait_reconstruction.problem import GaitReconstruction


@dataclass
class ReconstructionResult(StudyResult):
    """A solved (or failed) reconstruction with its figures of merit."""

    study: GaitReconstruction
    solution: Solution
    wall_s: float
    extras: dict = field(default_factory=dict)

    def stacked(self, variable: str) -> np.ndarray:
        """(rows, nodes) of ``variable`` over all phases (the shared node between phases is
        repeated, as at an impact velocities jump)."""
        return np.hstack([np.asarray(getattr(p, variable)) for p in self.solution.phases])

    @property
    def time_s(self) -> np.ndarray:
        """Absolute node times [s] on the trial's clock."""
        return self.study.start_s + np.concatenate([p.time for p in self.solution.phases])

    def joint_errors_deg(self) -> dict[str, float]:
        """RMS over the nodes of the difference to IK per rotational DoF [deg]."""
        q = self.stacked("q")
        ik = np.vstack(
            [np.interp(self.time_s, self.study.ik_time_s, row) for row in self.study.ik_q.T]
        )
        out = {}
        for i, dof in enumerate(self.study.model.tree.dofs):
            if dof.kind == "rotation":
                out[dof.name] = float(np.degrees(np.sqrt(np.mean((q[i] - ik[i]) ** 2))))
        return out

    def joint_rms_deg(self) -> float:
        """RMS over rotational DoFs and nodes of the difference to IK [deg]."""
        errors = np.array(list(self.joint_errors_deg().values()))
        return float(np.sqrt(np.mean(errors**2)))

    def pelvis_torque_max(self) -> float:
        """Largest pelvis generalized force [N, N m]: zero by construction (no controls),
        returned from the dynamics residual of the solution as a check."""
        functions = self.study.functions
        unactuated = [i for i in range(functions.nq) if i not in set(functions.actuated)]
        worst = 0.0
        for phase in self.solution.phases:
            axes = phase.contact_axes
            rows = functions.axis_rows(axes) if axes else None
            for k in range(phase.q.shape[1]):
                q, qd, a = phase.q[:, k], phase.qdot[:, k], phase.qddot[:, k]
                force = np.asarray(functions.inverse_dynamics(q, qd, a)).ravel()
                if rows is not None:
                    jacobian = np.asarray(rows(q, qd)[1])
                    force = force - jacobian.T @ phase.contact_forces[:, k]
                worst = max(worst, float(np.abs(force[unactuated]).max()))
        return worst

    def foot_forces_n(self) -> dict[Side, np.ndarray]:
        """Ground force on each foot at the nodes, (nodes, 3) [N] (sum over its points)."""
        out = {s: [] for s in (Side.RIGHT, Side.LEFT)}
        for phase in self.solution.phases:
            n = phase.q.shape[1]
            for side in out:
                force = np.zeros((n, 3))
                for row, (point, axis) in enumerate(phase.contact_axes):
                    if point.endswith(f"_{side}"):
                        force[:, _axis(axis)] += phase.contact_forces[row]
                out[side].append(force)
        return {s: np.vstack(v) for s, v in out.items()}

    def foot_centre_of_pressure_m(self) -> dict[Side, np.ndarray]:
        """Each foot's centre of pressure on the floor z = 0, (nodes, 3) [m]: where the
        resultant of its contact forces crosses the floor, sum_i (f_iz p_i - p_iz f_i) /
        sum_i f_iz over its contact points i (the vertical-force-weighted mean of the points
        where they are on the floor; a hinge above the floor shifts it by its horizontal
        force). NaN where the foot's vertical force is under 20 N."""
        functions = self.study.functions
        out = {s: [] for s in (Side.RIGHT, Side.LEFT)}
        for phase in self.solution.phases:
            n = phase.q.shape[1]
            points = np.asarray(functions.marker_positions.map(n)(phase.q)).reshape(3, n, -1)
            for side in out:
                weighted, total = np.zeros((n, 3)), np.zeros(n)
                for row, (point, axis) in enumerate(phase.contact_axes):
                    if not point.endswith(f"_{side}"):
                        continue
                    place = points[:, :, functions.point_index(point)].T  # (n, 3)
                    force = phase.contact_forces[row]
                    if axis == "z":
                        weighted += force[:, None] * place
                        total += force
                    else:  # a horizontal force at height z moves the crossing by -z f / f_z
                        weighted[:, _axis(axis)] -= place[:, 2] * force
                cop = np.full((n, 3), np.nan)
                loaded = total > 20.0
                cop[loaded] = weighted[loaded] / total[loaded, None]
                cop[loaded, 2] = 0.0
                out[side].append(cop)
        return {s: np.vstack(v) for s, v in out.items()}

    def reconstructed_events(self) -> tuple[GaitEvent, ...]:
        """The strides' events at the solved phase boundaries."""
        out = []
        clock = self.study.start_s
        for stage, phase in zip(self.study.stages, self.solution.phases, strict=True):
            event = self.study.stride_event_sets[stage.stride].get(stage.spec.start_event)
            if event is not None:
                out.append(GaitEvent(event.kind, event.side, clock, "reconstruction"))
            clock += float(phase.duration)
        last = self.study.stride_event_sets[-1]["toe_off_A_end"]
        out.append(GaitEvent(last.kind, last.side, clock, "reconstruction"))
        return tuple(sorted(out, key=lambda e: e.time_s))

    def summary(self) -> dict:
        """The figures of merit of results.json (README)."""
        solution = self.solution
        study = self.study
        lower, upper = study.position_bounds
        dofs = study.model.tree.dofs
        return {
            "converged": self.converged,
            "solver_status": solution.status,
            "solver": solution.solver,
            "iterations": solution.iterations,
            "solve_s": self.wall_s,
            "objective": solution.objective,
            "max_defect": solution.max_constraint_violation,
            "joint_rms_deg": self.joint_rms_deg(),
            "joint_rms_by_dof_deg": self.joint_errors_deg(),
            "pelvis_residual_max": self.pelvis_torque_max(),
            "min_vertical_contact_force_n": min(
                float(p.contact_force(pt, "z").min())
                for p in solution.phases
                for pt, axis in p.contact_axes
                if axis == "z"
            ),
            "sequence": study.settings.sequence,
            "stride_s": [study.start_s, study.start_s + sum(self.phase_durations_s.values())],
            "stride_events": {
                k: {"time_s": e.time_s, "side": str(e.side), "source": e.source}
                for k, e in study.events.items()
            },
            "contact_times_s": study.contact_times_s,
            "joint_strides": len(study.stride_event_sets),
            "stages": [
                {
                    "name": stage.name,
                    "contacts": [f"{c.point}:{''.join(c.axes)}" for c in stage.contacts()],
                    "impact_before": stage.spec.impact,
                    "initial_duration_s": stage.duration_s,
                    "duration_bounds_s": [stage.lower_s, stage.upper_s],
                    "intervals": stage.intervals,
                }
                for stage in study.stages
            ],
            "phase_durations_s": self.phase_durations_s,
            "impulses_n_s": {
                str(k): np.asarray(v).ravel().tolist() for k, v in solution.impulses.items()
            },
            "contact_point_shifts_m": study.contact_shifts_m,
            "forefoot_contact": study.settings.forefoot_contact,
            "forefoot_hinges": study.hinges,
            "heel_contact": study.settings.heel_contact,
            "heel_strike_points": study.heel_strike_points,
            "heel_strike_timing": study.settings.heel_strike_timing,
            "heel_strike_moves_s": study.heel_strike_moves_s,
            "ik_contact_slip": {
                **slip_summary(study.ik_contact_slip),
                "spans": [span.as_dict() for span in study.ik_contact_slip],
            },
            "bounds": {
                "torque_limit_nm": study.settings.torque_limit_nm,
                "velocity_limit": float(max(abs(b) for d in dofs for b in d.velocity_bounds)),
                "position_rad_or_m": {
                    d.name: [float(lower[i]), float(upper[i])] for i, d in enumerate(dofs)
                },
                "pelvis": "unactuated (no controls on its six DoFs)",
            },
            "weights": {
                "rotation_per_rad": 1.0,
                "translation_per_m": study.settings.translation_weight,
                "acceleration_regularisation_s4": study.settings.acceleration_regularisation,
                "torque_regularisation_per_nm2": study.settings.torque_regularisation,
                "force_regularisation_per_bw2": study.settings.force_regularisation,
                "force_rate_regularisation_per_bw2_s": study.settings.force_rate_regularisation,
                "double_support_share_per_bw2": study.settings.double_support_share_weight,
                "double_support_share_decay": study.settings.double_support_share_decay,
                "double_support_force_rate": str(study.settings.double_support_force_rate),
                "reference_trend": str(study.settings.reference_trend),
            },
            "nodes": int(sum(s.intervals + 1 for s in study.stages)),
            "interval_errors": errors_summary(self.interval_errors()),
        }

    def interval_errors(self) -> dict[str, IntervalErrors]:
        """Every shooting interval re-integrated from its first node under the solution's
        torques and contact forces (:mod:`humoc.ocp.interval_errors`), by phase."""
        return problem_interval_errors(self.study.problem, self.solution)

    def sampled(self, rate_hz: float = 200.0) -> tuple[np.ndarray, np.ndarray]:
        """The reconstructed q on a uniform clock (linear between nodes), (n,), (n, nq)."""
        t = self.time_s
        keep = np.r_[np.diff(t) > 1e-9, True]  # at an impact keep the node after it
        t, q = t[keep], self.stacked("q")[:, keep]
        clock = np.arange(t[0], t[-1] + 1e-9, 1.0 / rate_hz)
        return clock, np.vstack([np.interp(clock, t, row) for row in q]).T

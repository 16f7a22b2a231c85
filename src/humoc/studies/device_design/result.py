"""A solved device design: parameters, tracking errors, torques, actuators and wheels."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from humoc.model.devices import (
    per_side,
)
from humoc.ocp import (
    Solution,
)
from humoc.studies.device_design.scenarios import PARAMETER, Scenario
from humoc.studies.result import StudyResult

if TYPE_CHECKING:
    from humoc.studies.device_design.problem import DeviceDesign


@dataclass
class DesignResult(StudyResult):
    """A solved device design: parameters, tracking errors, torques and efforts."""

    design: DeviceDesign
    solution: Solution
    wall_s: float
    extras: dict = field(default_factory=dict)

    @property
    def parameters(self) -> np.ndarray:
        return np.asarray(self.solution.parameters[PARAMETER], float).ravel()

    def parameters_dict(self) -> dict[str, float]:
        return self.design.device.parameters_dict(self.parameters)

    def phases(self, scenario: Scenario):
        return [self.solution.phase(self.design._phase_name(scenario, j)) for j in range(2)]

    def stacked(self, scenario: Scenario, variable: str) -> np.ndarray:
        return np.hstack([np.asarray(getattr(ph, variable)) for ph in self.phases(scenario)])

    def time_s(self, scenario: Scenario) -> np.ndarray:
        first, second = self.phases(scenario)
        return np.r_[
            np.asarray(first.time) - first.time[0], np.asarray(second.time) - first.time[0]
        ]

    def tracking_errors_m(self) -> dict[str, dict[str, float]]:
        """Largest distance between each device support point and its desired position, per
        scenario, over the tracked axes [m]."""
        device, p = self.design.device, self.parameters
        errors = {}
        for scenario in self.design.scenarios:
            q = self.stacked(scenario, "q")
            errors[scenario.name] = {}
            for point, (source, axes) in self.design.supports.items():
                i = device.point_index(point)
                worst = 0.0
                for k in range(q.shape[1]):
                    positions = np.asarray(device.marker_positions(q[:, k], p))
                    actual = positions[[{"x": 0, "z": 2}[a] for a in axes], i]
                    desired = scenario.positions_m[source][["xz".index(a) for a in axes], k]
                    worst = max(worst, float(np.linalg.norm(actual - desired)))
                errors[scenario.name][point] = worst
        return errors

    @property
    def max_tracking_error_m(self) -> float:
        return max(max(v.values()) for v in self.tracking_errors_m().values())

    @property
    def squared_torque_integral(self) -> float:
        """The integral of the squared joint torques over all scenarios (7.3a) [N^2 m^2 s]."""
        return float(self.solution.objective_terms.get("torque", self.solution.objective))

    def actuator_motion(self, scenario: Scenario) -> dict[str, np.ndarray]:
        """Linear actuators (rollator, §7.4): ``force_n`` (merged sides, torque / lever arm),
        ``velocity_m_s`` (lever arm times joint velocity), ``length_m`` and ``lever_arm_m``,
        each actuators x nodes; empty for a device driven by rotary joints."""
        device, p = self.design.device, self.parameters
        q, qdot = self.stacked(scenario, "q"), self.stacked(scenario, "qdot")
        if not hasattr(device, "lever_arms"):
            empty = np.zeros((0, q.shape[1]))
            return {"force_n": empty, "velocity_m_s": empty, "length_m": empty}
        arms = np.column_stack([np.asarray(device.lever_arms(c, p)).ravel() for c in q.T])
        lengths = np.column_stack([np.asarray(device.actuator_lengths(c, p)).ravel() for c in q.T])
        tau = self.stacked(scenario, "tau")
        return {
            "force_n": tau / arms,
            "velocity_m_s": arms * qdot,
            "length_m": lengths,
            "lever_arm_m": arms,
        }

    def per_side_torques_nm(self, scenario: Scenario) -> np.ndarray:
        return per_side(self.stacked(scenario, "tau"))

    def wheel_loads_n(self, scenario: Scenario) -> np.ndarray:
        """Rollator: vertical loads on the rear and front wheels, 2 x nodes [N] (both
        sides; negative: the base tips)."""
        device, p = self.design.device, self.parameters
        columns = [self.stacked(scenario, v) for v in ("q", "qdot", "qddot", "external_forces")]
        loads = [
            np.asarray(device.wheel_loads(*(c[:, k] for c in columns), p)).ravel()
            for k in range(columns[0].shape[1])
        ]
        return np.column_stack(loads)

    def summary(self) -> dict:
        return {
            "converged": self.converged,
            "status": self.solution.status,
            "iterations": self.solution.iterations,
            "wall_s": self.wall_s,
            "parameters": self.parameters_dict(),
            "objective": self.solution.objective,
            "objective_terms": dict(self.solution.objective_terms),
            "max_tracking_error_m": self.max_tracking_error_m,
            "tracking_errors_m": self.tracking_errors_m(),
            "scenarios": [s.name for s in self.design.scenarios],
        }

"""The stacked multi-scenario design problem of §7.1.2 / §7.3.2, common to the devices."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from humoc.errors import InputError
from humoc.model.devices import (
    PlanarDevice,
)
from humoc.ocp import (
    Continuous,
    ExternalForce,
    FreeJump,
    Ipopt,
    Lagrange,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    SharedParameter,
    guess,
)
from humoc.studies.device_design.result import DesignResult
from humoc.studies.device_design.scenarios import (
    PARAMETER,
    PHASES,
    Scenario,
    _identifier,
    _selector,
)
from humoc.studies.result import timed_solve

#: The solver :meth:`DeviceDesign.solve` uses unless given one.
DEFAULT_SOLVER = Ipopt(tolerance=1e-8, max_iterations=1000)


class DeviceDesign:
    """The stacked multi-scenario problem of §7.1.2 / §7.3.2 for one device.

    ``problem`` is the :class:`~humoc.ocp.OptimalControlProblem` (add terms by name before
    :meth:`solve`). ``fixed_design=True`` bounds ``p`` to its initial value (the initial
    design's effort on the same trajectories).
    """

    device: PlanarDevice
    supports: dict[str, tuple[str, str]]
    #: The result class :meth:`solve` returns.
    result_type: type[DesignResult] = DesignResult

    def __init__(
        self,
        scenarios: Sequence[Scenario],
        initial_design: Sequence[float] | None = None,
        *,
        fixed_design: bool = False,
    ):
        if not scenarios:
            raise InputError("scenarios", "none given", "give at least one requirements file")
        self.scenarios = tuple(scenarios)
        names = [s.name for s in self.scenarios]
        if len(set(names)) != len(names):
            raise InputError("scenarios", f"names repeat: {names}")
        self.initial_design = np.asarray(
            self.device.nominal_parameters if initial_design is None else initial_design, float
        )
        self.fixed_design = fixed_design
        self.problem = self._build()

    @classmethod
    def fixed_initial(cls, scenarios: Sequence[Scenario], **options) -> DeviceDesign:
        """The initial design with its parameters fixed on the same trajectories (the
        effort that the optimised design is compared with)."""
        return cls(scenarios, fixed_design=True, **options)

    # --- building ------------------------------------------------------------------------

    def parameter_bounds(self) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover
        raise NotImplementedError

    def _initial_q(self, scenario: Scenario) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def reach_deficit_m(self) -> float:
        """How far the initial design falls short of the support paths [m] (0: it reaches)."""
        return 0.0

    def _phase_name(self, scenario: Scenario, index: int) -> str:
        return f"{_identifier(scenario.name)}/{PHASES[index]}"

    def _build(self) -> OptimalControlProblem:
        problem = OptimalControlProblem()
        low, high = self.parameter_bounds()
        p0 = self.initial_design
        if self.fixed_design:
            low, high = p0, p0
        elif np.any(p0 < low) or np.any(p0 > high):
            raise InputError("initial design", "lies outside the parameter bounds")
        problem.add_parameter(SharedParameter(PARAMETER, len(p0), p0, low, high))
        external = tuple(ExternalForce(point, "xz") for point in self.supports)
        start = 0.0
        for i, scenario in enumerate(self.scenarios):
            for j in range(len(PHASES)):
                name = self._phase_name(scenario, j)
                phase = Phase(
                    name,
                    self.device,
                    scenario.node_counts[j] - 1,
                    scenario.durations_s[j],
                    external_forces=external,
                    model_parameter=PARAMETER,
                )
                transition = None if i == 0 and j == 0 else (FreeJump() if j == 0 else Continuous())
                if transition is None:
                    problem.add_phase(phase)
                else:
                    problem.add_phase(phase, transition)
                self._fix_forces(problem, scenario, j, name)
                self._track(problem, scenario, j, name, start)
                start += scenario.durations_s[j]
            first, last = self._phase_name(scenario, 0), self._phase_name(scenario, 1)
            problem.add_constraint(
                f"{_identifier(scenario.name)}/start_at_rest",
                NodeConstraint(lambda n: n.qdot, first, "start"),
            )
            problem.add_constraint(
                f"{_identifier(scenario.name)}/end_at_rest",
                NodeConstraint(lambda n: n.qdot, last, "end"),
            )
            self._initial_guess(problem, scenario)
        self._objectives(problem)
        self._device_constraints(problem)
        return problem

    def _fix_forces(self, problem, scenario: Scenario, index: int, name: str) -> None:
        nodes = scenario.phase_slice(index)
        reaction = -np.vstack([scenario.forces_n[self.supports[p][0]] for p in self.supports])
        for k, column in enumerate(reaction[:, nodes].T):
            problem.set_bounds(name, "external_forces", column, column, nodes=k)

    def _track(self, problem, scenario: Scenario, index: int, name: str, start: float) -> None:
        nodes = scenario.phase_slice(index)
        times = scenario.phase_times_s[index] + start
        for point, (source, axes) in self.supports.items():
            rows = ["xz".index(a) for a in axes]
            desired = scenario.positions_m[source][rows][:, nodes]
            model_rows = [{"x": 0, "z": 2}[a] for a in axes]

            def residual(n, point=point, desired=desired, model_rows=model_rows):
                return n.point_position(point)[model_rows] - _selector(n.t, times, desired)

            # the transfer's first node is the preparation's last (continuity): not twice
            selection = "all" if index == 0 else list(range(1, len(times)))
            problem.add_constraint(
                f"{name}/track_{point}", NodeConstraint(residual, name, selection)
            )

    def _initial_guess(self, problem, scenario: Scenario) -> None:
        q = self._initial_q(scenario)
        for j in range(len(PHASES)):
            name = self._phase_name(scenario, j)
            nodes = scenario.phase_slice(j)
            times = scenario.phase_times_s[j]
            qj = q[:, nodes]
            qdot = np.gradient(qj, times, axis=1)
            problem.set_initial_guess(name, "q", guess.trajectory(times, qj))
            problem.set_initial_guess(name, "qdot", guess.trajectory(times, qdot))
            problem.set_initial_guess(
                name, "qddot", guess.trajectory(times, np.gradient(qdot, times, axis=1))
            )
            reaction = -np.vstack([scenario.forces_n[self.supports[p][0]] for p in self.supports])
            problem.set_initial_guess(
                name, "external_forces", guess.trajectory(times, reaction[:, nodes])
            )
            problem.set_initial_guess(
                name, "tau", self._torque_guess(qj, qdot, times, reaction, nodes)
            )

    def _torque_guess(self, q, qdot, times, reaction, nodes):
        qddot = np.gradient(qdot, times, axis=1)
        p = self.initial_design
        axes = tuple((point, a) for point in self.supports for a in "xz")
        rows = self.device.axis_rows(axes)
        tau = np.zeros_like(q)
        for k in range(q.shape[1]):
            _, jac, _ = rows(q[:, k], qdot[:, k], p)
            generalized = np.asarray(
                self.device.inverse_dynamics(q[:, k], qdot[:, k], qddot[:, k], p)
            )
            tau[:, k] = generalized.ravel() - np.asarray(jac).T @ reaction[:, nodes][:, k]
        return guess.trajectory(times, tau)

    def _objectives(self, problem) -> None:
        problem.add_objective("torque", Lagrange(lambda n: ca.sumsqr(n.tau)), 1.0)

    def _device_constraints(self, problem) -> None:
        pass

    # --- solving -------------------------------------------------------------------------

    def solve(
        self, solver=None, progress=None, *, parallel_threads: int = 1, codegen: bool = False
    ) -> DesignResult:
        """Solve :attr:`problem` as it stands with ``solver`` (default
        :data:`DEFAULT_SOLVER`); ``progress`` receives a :class:`~humoc.ocp.SolverProgress`
        per iteration; ``parallel_threads`` and ``codegen`` as for
        :meth:`humoc.ocp.OptimalControlProblem.solve`."""
        solution, wall_s = timed_solve(
            self.problem,
            solver or DEFAULT_SOLVER,
            progress,
            parallel_threads=parallel_threads,
            codegen=codegen,
        )
        return self.result_type(self, solution, wall_s)

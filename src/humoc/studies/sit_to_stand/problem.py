"""The two-phase sit-to-stand problem (thesis §6.2) and its settings."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.model import HumanModel
from humoc.ocp import (
    Contact,
    Continuous,
    Formulation,
    FreeDuration,
    Ipopt,
    Lagrange,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    guess,
)
from humoc.options import choice
from humoc.studies.result import timed_solve
from humoc.studies.sit_to_stand.cases import (
    BODY_JOINTS,
    CHAIR_FRICTION,
    MODERATELY_IMPAIRED_WEIGHTS,
    POWER_SMOOTHING_W,
    PREPARATION,
    TABLE_6_1,
    THESIS_DURATION_BOUNDS_S,
    THESIS_INTERVALS,
    TRANSFER,
    Chair,
    CostWeights,
    HandleAssistance,
    MobilityLevel,
    NurseAssistance,
    ProblemVariant,
    _marker_at_zero,
    default_chair,
    sitting_pose_on,
)
from humoc.studies.sit_to_stand.result import SitToStandResult


@dataclass(frozen=True)
class SitToStandSettings:
    """Grid (intervals of preparation and transfer), initial durations and duration bounds
    [s] of both phases, the acceleration bound and the formulation (see the module
    docstring for the choice). The solver is given to :meth:`SitToStand.solve`.

    Raises:
        InputError: an unknown ``formulation`` or ``problem``.
    """

    intervals: tuple[int, int] = (30, 40)
    initial_durations_s: tuple[float, float] = (0.25, 0.8)
    duration_bounds_s: tuple[float, float] = (0.1, 1.2)
    acceleration_limit_rad_s2: float = 150.0
    """Bound on every joint acceleration [rad/s^2] (see the module docstring)."""
    formulation: Formulation = Formulation.IMPLICIT
    problem: ProblemVariant = ProblemVariant.DEFAULT
    """Without given weights, ``THESIS`` drops the duration cost (:class:`ProblemVariant`)."""

    def __post_init__(self):
        object.__setattr__(
            self, "formulation", choice(Formulation, self.formulation, "formulation")
        )
        object.__setattr__(self, "problem", choice(ProblemVariant, self.problem, "problem"))

    @classmethod
    def for_problem(cls, problem: ProblemVariant | str, **changes) -> SitToStandSettings:
        """The settings of ``problem``: for ``THESIS`` its grid and duration bounds, ``changes``
        (any field) applied last."""
        problem = choice(ProblemVariant, problem, "problem")
        if problem is ProblemVariant.THESIS:
            changes = {
                "intervals": THESIS_INTERVALS,
                "duration_bounds_s": THESIS_DURATION_BOUNDS_S,
                **changes,
            }
        return cls(problem=problem, **changes)


#: The solver :meth:`SitToStand.solve` uses unless given one.
DEFAULT_SOLVER = Ipopt(tolerance=1e-6, max_iterations=500)


def _smooth_abs(value):
    return ca.sqrt(value**2 + POWER_SMOOTHING_W**2) - POWER_SMOOTHING_W


def _planar_direction(node, start: str, end: str):
    return node.point_position(end) - node.point_position(start)


class SitToStand:
    """The two-phase sit-to-stand problem of §6.2 for one model and mobility level.

    ``problem`` is the :class:`~humoc.ocp.OptimalControlProblem` (add constraints or change
    weights by name before :meth:`solve`).
    """

    def __init__(
        self,
        model: HumanModel,
        level: MobilityLevel | str,
        *,
        chair: Chair | None = None,
        weights: CostWeights | None = None,
        assistance: NurseAssistance | HandleAssistance | None = None,
        settings: SitToStandSettings | None = None,
    ):
        self.model = model
        self.level = choice(MobilityLevel, level, "mobility level")
        self.functions = ModelFunctions(model)
        self.chair = chair or default_chair(self.functions)
        if self.level is MobilityLevel.MODERATELY_IMPAIRED:
            self.weights = weights or MODERATELY_IMPAIRED_WEIGHTS
            assistance = assistance or HandleAssistance()
        else:
            self.weights = weights or TABLE_6_1[self.level]
        if assistance is None and self.level is MobilityLevel.SEVERELY_IMPAIRED:
            assistance = NurseAssistance()
        self.assistance = assistance
        self.settings = settings or SitToStandSettings()
        if weights is None and self.settings.problem is ProblemVariant.THESIS:
            self.weights = dataclasses.replace(self.weights, duration=0.0)  # (6.2a) as written
        self.sitting_pose = sitting_pose_on(self.functions, self.chair)
        self.body_weight_n = model.tree.total_mass_kg * model.tree.gravity_m_s2
        self.problem = self._build()

    # --- problem -------------------------------------------------------------------------

    def _build(self) -> OptimalControlProblem:
        s, f = self.settings, self.functions
        forces = self.assistance.forces() if self.assistance else ()
        low, high = s.duration_bounds_s
        problem = OptimalControlProblem()
        problem.add_phase(
            Phase(
                PREPARATION,
                f,
                s.intervals[0],
                FreeDuration(s.initial_durations_s[0], low, high),
                contacts=(Contact("chair_contact", "xz", unilateral_axis="z"),),
                external_forces=forces,
            )
        )
        problem.add_phase(
            Phase(
                TRANSFER,
                f,
                s.intervals[1],
                FreeDuration(s.initial_durations_s[1], low, high),
                external_forces=forces,
            ),
            Continuous(),
        )
        for phase in (PREPARATION, TRANSFER):
            limit = s.acceleration_limit_rad_s2
            problem.set_bounds(phase, "qddot", -limit, limit)
        self._objectives(problem)
        self._boundary_conditions(problem)
        self._chair_constraints(problem)
        if self.assistance:
            self._assistance(problem)
        self._initial_guess(problem)
        return problem

    def _objectives(self, problem: OptimalControlProblem) -> None:
        w = self.weights
        actuated = list(self.functions.actuated)
        head_chain = [self.functions.dof_names.index(f"{j}_rotY") for j in BODY_JOINTS]
        problem.add_objective("torque", Lagrange(lambda n: ca.sumsqr(n.tau)), w.torque)

        def power(n):
            return ca.sum1(_smooth_abs(n.tau * n.qdot[actuated]))

        problem.add_objective("power", Lagrange(power), w.power)

        def head(n):
            return ca.sum1(n.qdot[head_chain]) ** 2

        problem.add_objective("head_velocity", Lagrange(head), w.head_velocity)
        if w.duration > 0:
            problem.add_objective("duration", Lagrange(lambda n: n.t * 0 + 1), w.duration)
        if self.assistance:
            problem.add_objective(
                "external_force",
                Lagrange(lambda n: ca.sumsqr(n.external_forces)),
                w.external_force,
            )

    def _boundary_conditions(self, problem: OptimalControlProblem) -> None:
        sit = self.sitting_pose
        names = self.functions.dof_names
        if self.assistance:
            # the arms rest on the support from start to end (§6.4.1), so only the legs,
            # trunk and head take the poses of §6.2.1
            fixed = [names.index(f"{j}_rotY") for j in BODY_JOINTS]
        else:
            fixed = list(range(self.functions.nq))
        problem.add_constraint(
            "sitting_at_rest",
            NodeConstraint(
                lambda n: ca.vertcat(n.q[fixed] - sit[fixed], n.qdot), PREPARATION, "start"
            ),
        )
        problem.add_constraint(
            "standing_at_rest",
            NodeConstraint(lambda n: ca.vertcat(n.q[fixed], n.qdot), TRANSFER, "end"),
        )

    def _chair_constraints(self, problem: OptimalControlProblem) -> None:
        mu = CHAIR_FRICTION
        problem.add_constraint(
            "chair_friction",
            NodeConstraint(
                lambda n: ca.vertcat(
                    mu * n.contact_force("chair_contact", "z")
                    - n.contact_force("chair_contact", "x"),
                    mu * n.contact_force("chair_contact", "z")
                    + n.contact_force("chair_contact", "x"),
                ),
                PREPARATION,
                "all",
                lower=0.0,
                upper=np.inf,
            ),
        )
        problem.add_constraint(
            "lift_off",
            NodeConstraint(lambda n: n.contact_force("chair_contact", "z"), PREPARATION, "end"),
        )

    def _assistance(self, problem: OptimalControlProblem) -> None:
        a = self.assistance
        if isinstance(a, HandleAssistance):
            self._handle(problem)
            return
        low, high = a.force_bounds(self.body_weight_n)
        low_tan, high_tan = (math.tan(math.radians(x)) for x in a.forearm_angle_deg)
        for phase in (PREPARATION, TRANSFER):
            problem.set_bounds(phase, "external_forces", low, high)

            def posture(n):
                forearm = _planar_direction(n, "elbow", "wrist")
                upper_arm = _planar_direction(n, "shoulder", "elbow")
                wrist_below = n.point_position("shoulder")[2] - n.point_position("wrist")[2]
                return ca.vertcat(
                    forearm[2] - low_tan * forearm[0],
                    high_tan * forearm[0] - forearm[2],
                    forearm[0],
                    upper_arm[0] - a.upper_arm_forward_min_m,
                    wrist_below,
                )

            problem.add_constraint(
                f"{phase}/arm_on_support",
                NodeConstraint(posture, phase, "all", lower=0.0, upper=np.inf),
            )

    def _handle(self, problem: OptimalControlProblem) -> None:
        """Stretched arms and a handle force along them (:class:`HandleAssistance`)."""
        low, high = self.assistance.force_bounds(self.body_weight_n)
        elbow = self.functions.dof_names.index("elbow_rotY")
        toe_x = _marker_at_zero(self.functions, "toe")[0] + self.assistance.ahead_of_toes_m
        for phase in (PREPARATION, TRANSFER):
            problem.set_bounds(phase, "external_forces", low, high)

            def along_arm(n):
                arm = _planar_direction(n, "wrist", "shoulder")
                force = n.external_forces
                return ca.vertcat(n.q[elbow], force[0] * arm[2] - force[1] * arm[0])

            def pushes(n):
                arm = _planar_direction(n, "wrist", "shoulder")
                return n.external_forces[0] * arm[0] + n.external_forces[1] * arm[2]

            problem.add_constraint(f"{phase}/stretched_arm", NodeConstraint(along_arm, phase))
            problem.add_constraint(
                f"{phase}/handle_in_front",
                NodeConstraint(
                    lambda n: n.point_position("wrist")[0] - toe_x,
                    phase,
                    "all",
                    lower=0.0,
                    upper=np.inf,
                ),
            )
            problem.add_constraint(
                f"{phase}/handle_pushes",
                NodeConstraint(pushes, phase, "all", lower=0.0, upper=np.inf),
            )

    def _initial_guess(self, problem: OptimalControlProblem) -> None:
        sit = self.sitting_pose
        stand = np.zeros(self.functions.nq)
        if isinstance(self.assistance, HandleAssistance):
            sit, stand = sit.copy(), stand.copy()
            shoulder = self.functions.dof_names.index("shoulder_rotY")
            # the stretched arms reach forward to the handle
            sit[shoulder] = -1.2 - float(np.sum(sit[:5]))
            stand[shoulder] = -0.9
        elif self.assistance:
            arms = self._arms_on_support(stand)
            sit, stand = sit.copy(), stand.copy()
            sit[-2:] = self._arms_on_support(sit)[-2:]
            stand[-2:] = arms[-2:]
        # the preparation leans the trunk forward over the feet; the transfer rises
        lean = sit.copy()
        lean[2] += 0.5
        problem.set_initial_guess(PREPARATION, "q", guess.linear(sit, lean))
        problem.set_initial_guess(TRANSFER, "q", guess.linear(lean, stand))
        body_weight = self.body_weight_n
        chair_share = np.array([0.0, 0.6 * body_weight])
        problem.set_initial_guess(PREPARATION, "contact_forces", guess.constant(chair_share))

    def _arms_on_support(self, pose: np.ndarray) -> np.ndarray:
        """``pose`` with shoulder and elbow set so that the upper arm points slightly forward
        and the forearm 13.5 degrees above the horizontal."""
        trunk = float(np.sum(pose[:5]))  # absolute tilt of the upper trunk
        names = self.functions.dof_names
        result = pose.copy()
        shoulder, elbow = names.index("shoulder_rotY"), names.index("elbow_rotY")
        # absolute arm angles measured like the joints (positive = the segment above tilts
        # forward for the trunk chain; the arms hang, so forward is negative)
        upper_arm_absolute = -0.3
        mid = math.radians(sum(self.assistance.forearm_angle_deg) / 2)
        forearm_absolute = -(math.pi / 2 + mid)
        result[shoulder] = upper_arm_absolute - trunk
        result[elbow] = forearm_absolute - upper_arm_absolute
        return result

    # --- solve ---------------------------------------------------------------------------

    def start_from(self, previous: SitToStandResult) -> None:
        """Take every node value of a previous result (same grid) as the initial guess, for
        example the neighbouring percentile subject's solution."""
        for phase in previous.solution.phases:
            for variable in ("q", "qdot", "qddot", "tau", "contact_forces", "external_forces"):
                values = np.asarray(getattr(phase, variable))
                if values.size:
                    self.problem.set_initial_guess(
                        phase.name, variable, guess.from_solution(phase, variable)
                    )

    def solve(
        self, solver=None, progress=None, *, parallel_threads: int = 1, codegen: bool = False
    ) -> SitToStandResult:
        """Solve :attr:`problem` as it stands with ``solver`` (default
        :data:`DEFAULT_SOLVER`); ``progress`` receives a :class:`~humoc.ocp.SolverProgress`
        per iteration; ``parallel_threads`` and ``codegen`` as for
        :meth:`humoc.ocp.OptimalControlProblem.solve`."""
        solution, wall_s = timed_solve(
            self.problem,
            solver or DEFAULT_SOLVER,
            progress,
            formulation=self.settings.formulation,
            parallel_threads=parallel_threads,
            codegen=codegen,
        )
        return SitToStandResult(self, solution, wall_s)


def solve_series(
    models: Sequence[HumanModel],
    level: MobilityLevel | str,
    settings: SitToStandSettings | None = None,
    on_result: Callable[[SitToStandResult], None] | None = None,
    progress: Callable | None = None,
) -> list[SitToStandResult]:
    """Solve one level for several subjects (the six percentiles of Table 6.3), each started
    from the previous converged solution (same grid) with its durations; the first from the
    default guess. ``on_result`` is called after each solve, ``progress`` at each solver
    iteration."""
    settings = settings or SitToStandSettings()
    results: list[SitToStandResult] = []
    previous = None
    for model in models:
        case_settings = settings
        if previous is not None:
            durations = previous.phase_durations_s
            low, high = settings.duration_bounds_s
            # IPOPT may end a hair outside a bound; the next start must lie within them
            start = tuple(min(max(durations[p], low), high) for p in (PREPARATION, TRANSFER))
            case_settings = dataclasses.replace(settings, initial_durations_s=start)
        study = SitToStand(model, level, settings=case_settings)
        if previous is not None:
            study.start_from(previous)
        result = study.solve(progress=progress)
        if not result.converged and previous is not None:
            # a poor neighbour is worse than the default guess
            result = SitToStand(model, level, settings=settings).solve(progress=progress)
        results.append(result)
        if on_result:
            on_result(result)
        if result.converged:
            previous = result
    return results

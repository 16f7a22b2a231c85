"""Optimal sit-to-stand of the planar 8-DoF model (thesis Chapter 6).

Two phases (§6.2.1):

* ``preparation``: the pelvis on the chair (rigid contact ``chair_contact`` along x and z,
  the vertical force unilateral), starting from the straight sitting pose at rest; it ends when
  the vertical chair force vanishes (the switching function of §6.2.1).
* ``transfer``: no chair contact; it ends in the upright standing pose at rest.

Both durations are free. The objective is (6.2a)::

    integral of  sum_j (alpha u_j^2 + beta |u_j qdot_j|) + gamma qdot_head^2
                 + delta sum_k u_ext,k^2  dt

with the weights of Table 6.1 per mobility level. ``qdot_head`` is the absolute angular
velocity of the head in the sagittal plane (the sum of the joint velocities from the ankle to
the cervicale, since every joint of the model turns about the same axis).

The absolute value of the joint power is not differentiable where the power changes sign, which
happens at every reversal of a joint, and IPOPT's Newton steps need second derivatives. It is
replaced by the smooth ``sqrt(p^2 + eps^2) - eps`` with ``eps = POWER_SMOOTHING_W`` = 10 W. It
underestimates ``|p|`` by less than ``eps`` per joint; at ``|p| = x eps`` it falls short by the
fraction ``(1 + x - sqrt(1 + x^2)) / x``, which shrinks as ``x`` grows: 22% at ``4 eps``, under
10% beyond ``10 eps``, under 2.5% only beyond ``39.5 eps`` (395 W). Its curvature, ``1/eps`` at
``p = 0``, is what costs iterations: with 1 W IPOPT needed several hundred iterations, with
10 W about sixty. The exact split form
(``p = p+ - p-`` with non-negative slack controls) would add 16 controls per node.

Three choices that the thesis does not state, each needed for a well-posed problem:

* ``DURATION_COST`` per second of motion: standing upright at rest costs nothing in (6.2a),
  and a slower transfer costs a little less, so without it the transfer runs to the upper
  bound of its duration. At 100 per second the objective was still so flat in the transfer's
  length that the node-only formulation ran it to its bound; at 300 both formulations agree
  within 0.1 s. :attr:`ProblemVariant.THESIS` drops it (docs/sit-to-stand.md: the
  measurements).
* The grid and the accelerations: the light pelvis between hip and lumbo-sacral joint gives
  the model fast modes (unstable passive modes up to about 28 1/s at standing). On intervals
  of 30-80 ms the optimiser finds node-to-node oscillations of pelvis and trunk that the
  discretisation does not charge for: re-simulating them interval by interval with an
  accurate integrator misses the next node by tenths of a radian. Dynamics at the midpoints
  too (``IMPLICIT_SIMPSON``) did not prevent it; bounding every joint acceleration at
  150 rad/s^2 did. The defaults (``IMPLICIT`` with that bound, 30 and 40 intervals, durations
  at most 1.2 s) give interval errors of a few milliradians, which
  :meth:`SitToStandResult.interval_errors` checks by re-simulating every interval.
* Chair friction: a seat cannot hold the thighs horizontally without limit; the horizontal
  chair force is kept within ``CHAIR_FRICTION`` times the vertical one.

Severely impaired subjects are assisted (§6.4.1) by three external forces, which are controls:
a drag at the mid-trunk origin (vertical part at most half the body weight), a push at the knee
(``-50 N <= f_x <= 0``, ``|f_z| <= 5 N``) and a forearm support 0.2 m from the elbow
(``0 <= f_z <= 100 N``). The forearm is kept 12-15 degrees above the horizontal pointing
forward, the upper arm slightly forward and the wrist below the shoulder, at every node. So
the arms rest on the support from the first node to the last, and the start and end poses of
§6.2.1 fix only the legs, trunk and head (the thesis's zero shoulder and elbow angles at the
start would leave the forearm hanging, against the support constraint). The drag's horizontal
part is limited to one body weight and the forearm's to 50 N (not given in the thesis).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import casadi as ca
import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.model import HumanModel
from humoc.ocp import (
    Contact,
    Continuous,
    ExternalForce,
    Formulation,
    FreeDuration,
    Ipopt,
    Lagrange,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    Solution,
    guess,
)
from humoc.ocp.interval_errors import problem_interval_errors

GRAVITY = 9.81

#: Smoothing of |u qdot| in (6.2a) [W] (see the module docstring).
POWER_SMOOTHING_W = 10.0

#: Coulomb friction coefficient between the thighs and the seat (not in the thesis; a seat
#: cannot pull the pelvis horizontally without limit).
CHAIR_FRICTION = 0.8

#: Cost per second of motion (not in the thesis). Standing upright at rest costs nothing in
#: (6.2a), so without it the transfer could end in any length of standing still, and the rise
#: would be squeezed into the first intervals of a stretched grid.
DURATION_COST = 300.0

#: The joints of the leg-trunk-head chain (the arms are the shoulder and elbow).
BODY_JOINTS = ("ankle", "knee", "hip", "lumbo_sacral", "xiphoid", "cervicale")

#: Table 6.2: (preparation, transfer) durations [s] of the 50th-percentile elderly male.
THESIS_TABLE_6_2: dict[str, tuple[float, float]] = {
    "high-dynamic": (0.91, 0.67),
    "unimpaired": (1.09, 0.78),
    "severely-impaired": (0.22, 0.74),
}

#: Table 6.4: (preparation, transfer) durations [s] of the assisted percentile subjects. (The
#: printed total of the 80th-percentile male, 1.10 s, is not the sum of its phases, 1.01 s.)
THESIS_TABLE_6_4: dict[str, tuple[float, float]] = {
    "elderly-female-p20": (0.20, 0.90),
    "elderly-female-p50": (0.21, 0.71),
    "elderly-female-p80": (0.23, 0.72),
    "elderly-male-p20": (0.22, 0.71),
    "elderly-male-p50": (0.23, 0.73),
    "elderly-male-p80": (0.25, 0.76),
}

#: The support-force application points of §6.4.1.
SUPPORT_POINTS = ("support_mid_trunk", "support_knee", "support_forearm")

PREPARATION, TRANSFER = "preparation", "transfer"


class ProblemVariant(StrEnum):
    """Which sit-to-stand problem to solve (docs/sit-to-stand.md compares both).

    ``DEFAULT``: (6.2a) plus ``DURATION_COST`` per second, each phase at most 1.2 s, on 30 + 40
    intervals. ``THESIS``: (6.2a) and §6.2 as written, without a duration term; the phase
    durations are bounded only by ``THESIS_DURATION_BOUNDS_S`` (the thesis states no bounds; a
    finite NLP needs some), on ``THESIS_INTERVALS`` so that a transfer at its upper bound is
    still resolved (25 ms intervals). Both keep the chair friction, the acceleration bound and
    the assisted arm posture of the module docstring."""

    DEFAULT = "default"
    THESIS = "thesis"


#: Phase-duration bounds [s] of :attr:`ProblemVariant.THESIS`.
THESIS_DURATION_BOUNDS_S = (0.1, 3.0)

#: Shooting intervals (preparation, transfer) of :attr:`ProblemVariant.THESIS`.
THESIS_INTERVALS = (30, 120)


class MobilityLevel(StrEnum):
    HIGH_DYNAMIC = "high-dynamic"
    UNIMPAIRED = "unimpaired"
    SEVERELY_IMPAIRED = "severely-impaired"
    MODERATELY_IMPAIRED = "moderately-impaired"


@dataclass(frozen=True)
class CostWeights:
    """The weights of (6.2a): torque (alpha), power (beta), head velocity (gamma) and
    external forces (delta)."""

    torque: float
    power: float
    head_velocity: float
    external_force: float = 0.0
    duration: float = DURATION_COST


#: Table 6.1.
TABLE_6_1: dict[MobilityLevel, CostWeights] = {
    MobilityLevel.HIGH_DYNAMIC: CostWeights(0.4, 5.0, 15.0),
    MobilityLevel.UNIMPAIRED: CostWeights(0.4, 10.0, 15.0),
    MobilityLevel.SEVERELY_IMPAIRED: CostWeights(0.4, 15.0, 15.0, 0.05),
}


#: Weights of the moderately impaired level (§7.3, computed in [103]; not in Table 6.1): the
#: severely impaired weights, the external-force weight applying to the handle force.
MODERATELY_IMPAIRED_WEIGHTS = CostWeights(0.4, 15.0, 15.0, 0.05)


@dataclass(frozen=True)
class Chair:
    """Where the pelvis rests: the ground-frame position of the model's ``chair_contact``
    point (the ischial support) in the sitting pose [m]; x forward from the ankle, z up."""

    seat_x_m: float
    seat_z_m: float


@dataclass(frozen=True)
class NurseAssistance:
    """The support of §6.4.1 as external forces and arm-posture constraints (SI units)."""

    drag_vertical_max_bw: float = 0.5
    knee_push_min_n: float = -50.0
    knee_vertical_max_n: float = 5.0
    forearm_vertical_max_n: float = 100.0
    forearm_horizontal_max_n: float = 50.0
    forearm_angle_deg: tuple[float, float] = (12.0, 15.0)
    upper_arm_forward_min_m: float = 0.01

    points: tuple[str, ...] = SUPPORT_POINTS

    def forces(self) -> tuple[ExternalForce, ...]:
        return tuple(ExternalForce(point, "xz") for point in self.points)

    def force_bounds(self, body_weight_n: float) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of (drag x, drag z, knee x, knee z, forearm x, forearm z)."""
        lower = np.array(
            [
                0.0,
                0.0,
                self.knee_push_min_n,
                -self.knee_vertical_max_n,
                -self.forearm_horizontal_max_n,
                0.0,
            ]
        )
        upper = np.array(
            [
                body_weight_n,
                self.drag_vertical_max_bw * body_weight_n,
                0.0,
                self.knee_vertical_max_n,
                self.forearm_horizontal_max_n,
                self.forearm_vertical_max_n,
            ]
        )
        return lower, upper


@dataclass(frozen=True)
class HandleAssistance:
    """The support of moderately impaired subjects (§7.3): the hands (the ``wrist`` point)
    grasp a handle with stretched arms (elbow angle 0) and the handle force on the subject
    points along the arm, from the hand to the shoulder (the most effective transfer through
    stretched arms). Its vertical part is at most ``vertical_max_bw`` body weights (an
    assumption of this level: a reduced amount of assistance), its horizontal part at most
    ``horizontal_max_bw``. The handle stands in front of the feet, as a rollator does: the
    hands stay ``ahead_of_toes_m`` in front of the toes."""

    vertical_max_bw: float = 0.3
    horizontal_max_bw: float = 0.3
    ahead_of_toes_m: float = 0.05
    points: tuple[str, ...] = ("wrist",)

    def forces(self) -> tuple[ExternalForce, ...]:
        return (ExternalForce("wrist", "xz"),)

    def force_bounds(self, body_weight_n: float) -> tuple[np.ndarray, np.ndarray]:
        horizontal = self.horizontal_max_bw * body_weight_n
        return (
            np.array([-horizontal, 0.0]),
            np.array([horizontal, self.vertical_max_bw * body_weight_n]),
        )


@dataclass(frozen=True)
class SitToStandSettings:
    """Grid (intervals of preparation and transfer), initial durations and duration bounds
    [s] of both phases, solver and formulation (see the module docstring for the choice)."""

    intervals: tuple[int, int] = (30, 40)
    initial_durations_s: tuple[float, float] = (0.25, 0.8)
    duration_bounds_s: tuple[float, float] = (0.1, 1.2)
    acceleration_limit_rad_s2: float = 150.0
    """Bound on every joint acceleration [rad/s^2] (see the module docstring)."""
    solver: Ipopt = field(default_factory=lambda: Ipopt(tolerance=1e-6, max_iterations=500))
    formulation: Formulation = Formulation.IMPLICIT
    problem: ProblemVariant = ProblemVariant.DEFAULT
    """Without given weights, ``THESIS`` drops the duration cost (:class:`ProblemVariant`)."""

    def __post_init__(self):
        object.__setattr__(self, "problem", ProblemVariant(self.problem))

    @classmethod
    def for_problem(cls, problem: ProblemVariant | str, **changes) -> SitToStandSettings:
        """The settings of ``problem``: for ``THESIS`` its grid and duration bounds, ``changes``
        (any field) applied last."""
        problem = ProblemVariant(problem)
        if problem is ProblemVariant.THESIS:
            changes = {
                "intervals": THESIS_INTERVALS,
                "duration_bounds_s": THESIS_DURATION_BOUNDS_S,
                **changes,
            }
        return cls(problem=problem, **changes)


def sitting_pose_on(model: ModelFunctions, chair: Chair) -> np.ndarray:
    """The straight sitting pose of §6.2.1 on ``chair``: pelvis upright (ankle + knee + hip =
    0), trunk, head and arms at zero, the chair contact point on the seat.

    Raises:
        InputError: if no such pose exists within the joint bounds (the seat is out of reach).
    """
    a, k = ca.SX.sym("ankle"), ca.SX.sym("knee")
    q = ca.vertcat(a, k, -(a + k), ca.SX.zeros(model.nq - 3))
    seat = model.point_position(q, "chair_contact")
    residual = ca.vertcat(seat[0] - chair.seat_x_m, seat[2] - chair.seat_z_m)
    solve = ca.rootfinder("seat", "newton", ca.Function("r", [ca.vertcat(a, k)], [residual]))
    try:
        ankle, knee = np.asarray(solve(ca.DM([0.3, -1.9]))).ravel()
    except RuntimeError as error:
        raise InputError(
            "chair", f"no sitting pose puts the pelvis on the seat at {chair}", str(error)
        ) from None
    pose = np.r_[ankle, knee, -(ankle + knee), np.zeros(model.nq - 3)]
    bounds = np.array([d.position_bounds for d in model.tree.dofs])
    if np.any(pose < bounds[:, 0] - 1e-9) or np.any(pose > bounds[:, 1] + 1e-9):
        raise InputError(
            "chair",
            f"the sitting pose on {chair} leaves the joint ranges "
            f"(ankle {ankle:.2f} rad, knee {knee:.2f} rad)",
            "move the seat closer to the knees' reach or change its height",
        )
    return pose


def _thighs_horizontal(model: ModelFunctions, ankle: float) -> np.ndarray:
    return np.r_[ankle, -math.pi / 2 - ankle, math.pi / 2, np.zeros(model.nq - 3)]


def default_chair(model: ModelFunctions) -> Chair:
    """A seat whose height puts the thighs horizontal with the knees right above the toes
    (the natural initial pose of §6.4.1; the toes are the model's ``toe`` marker)."""
    toe_x = _marker_at_zero(model, "toe")[0]
    shank = model.tree.segment("thigh").joint_position[2]  # the knee sits one shank up
    pose = _thighs_horizontal(model, math.asin(min(1.0, toe_x / shank)))
    seat = np.asarray(model.point_position(pose, "chair_contact")).ravel()
    return Chair(float(seat[0]), float(seat[2]))


def chair_for_knee_flexion(model: ModelFunctions, knee_flexion_rad: float) -> Chair:
    """The seat on which the thighs are horizontal with the knee flexed by
    ``knee_flexion_rad`` (the shank then tilts forward by ``knee_flexion - pi/2``).

    Raises:
        InputError: if that shank tilt leaves the ankle's range.
    """
    tilt = knee_flexion_rad - math.pi / 2
    low, high = model.tree.dofs[0].position_bounds
    if not low <= tilt <= high:
        raise InputError(
            "knee flexion",
            f"{math.degrees(knee_flexion_rad):.0f} deg needs an ankle angle outside its range",
            f"give {math.degrees(low + math.pi / 2):.0f} to {math.degrees(high + math.pi / 2):.0f}"
            " deg",
        )
    seat = np.asarray(model.point_position(_thighs_horizontal(model, tilt), "chair_contact"))
    return Chair(float(seat[0].item()), float(seat[2].item()))


def chair_of_height(model: ModelFunctions, seat_z_m: float) -> Chair:
    """The seat at height ``seat_z_m`` [m] with the thighs horizontal on it (the shank tilt
    follows from the height).

    Raises:
        InputError: if no shank tilt within the ankle's range gives that height.
    """
    ankle = ca.SX.sym("ankle")
    q = ca.vertcat(ankle, -math.pi / 2 - ankle, math.pi / 2, ca.SX.zeros(model.nq - 3))
    height = model.point_position(q, "chair_contact")[2]
    solve = ca.rootfinder("height", "newton", ca.Function("r", [ankle], [height - seat_z_m]))
    low, high = model.tree.dofs[0].position_bounds
    try:
        tilt = float(solve(0.3))
    except RuntimeError:
        tilt = math.nan
    if not low <= tilt <= high:
        raise InputError(
            "seat height",
            f"{seat_z_m:.3f} m cannot be reached with horizontal thighs",
            f"give a height the model's knees reach (default chair: "
            f"{default_chair(model).seat_z_m:.3f} m)",
        )
    seat = np.asarray(model.point_position(_thighs_horizontal(model, tilt), "chair_contact"))
    return Chair(float(seat[0].item()), float(seat[2].item()))


def _marker_at_zero(model: ModelFunctions, name: str) -> np.ndarray:
    return np.asarray(model.point_position(np.zeros(model.nq), name)).ravel()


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
        self.level = MobilityLevel(level)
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
        self.body_weight_n = model.tree.total_mass_kg * GRAVITY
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

    def solve(self, solver: Ipopt | None = None, progress=None) -> SitToStandResult:
        """Solve; ``progress`` receives a :class:`~humoc.ocp.SolverProgress` per iteration."""
        start = time.perf_counter()
        solution = self.problem.solve(
            solver or self.settings.solver,
            formulation=self.settings.formulation,
            progress=progress,
        )
        return SitToStandResult(self, solution, time.perf_counter() - start)


@dataclass
class SitToStandResult:
    """A solved sit-to-stand: the solution and the quantities of Tables 6.2/6.4 and Figs
    6.3-6.8 (SI units; node columns of both phases side by side, the shared boundary node
    appearing once per phase)."""

    study: SitToStand
    solution: Solution
    wall_s: float

    @property
    def converged(self) -> bool:
        return self.solution.success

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


__all__ = [
    "CHAIR_FRICTION",
    "POWER_SMOOTHING_W",
    "TABLE_6_1",
    "Chair",
    "CostWeights",
    "ProblemVariant",
    "THESIS_DURATION_BOUNDS_S",
    "THESIS_INTERVALS",
    "HandleAssistance",
    "MobilityLevel",
    "NurseAssistance",
    "SitToStand",
    "SitToStandResult",
    "SUPPORT_POINTS",
    "SitToStandSettings",
    "THESIS_TABLE_6_2",
    "THESIS_TABLE_6_4",
    "solve_series",
    "chair_for_knee_flexion",
    "chair_of_height",
    "default_chair",
    "sitting_pose_on",
]

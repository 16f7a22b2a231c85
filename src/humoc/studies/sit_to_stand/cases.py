"""The cases of the sit-to-stand (thesis §6.2-6.4): mobility levels and their weights
(Table 6.1), chairs and the sitting pose, the assistance of severely and moderately impaired
subjects, and the thesis's tables to compare with."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

import casadi as ca
import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.ocp import (
    ExternalForce,
)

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
    the assisted arm posture of the package docstring."""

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

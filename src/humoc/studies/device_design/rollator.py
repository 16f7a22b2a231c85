"""The rollator-type device for the moderately impaired scenarios (§7.3-7.4)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import casadi as ca
import numpy as np

from humoc.errors import InputError
from humoc.model.devices import (
    ACTUATOR_FORCE_MAX_N,
    ACTUATOR_HOUSING_M,
    TABLE_7_3_INITIAL,
    RollatorDevice,
)
from humoc.ocp import (
    Lagrange,
    Mayer,
    NodeConstraint,
)
from humoc.studies.device_design.problem import DeviceDesign
from humoc.studies.device_design.result import DesignResult
from humoc.studies.device_design.scenarios import (
    PARAMETER,
    ROLLATOR_SUPPORTS,
    SINGULARITY_MARGIN_RAD,
    Scenario,
    two_lever_angles,
)

#: Weights of (7.5a): squared joint torques [1] and squared lever arms [N^2] (the thesis
#: gives no values). A torque u = f r of an actuator force f weighs as much as the lever arm
#: term when f = sqrt(beta / alpha) = 100 N: the torques decide where Joint 1 and the segments
#: go, as §7.4 says, and the lever arms decide the attachment points. (With beta = 1e5 the
#: lever arms pulled Joint 1 off the torque optimum so far that the restored prototype needed
#: less squared torque than the optimum.)
ROLLATOR_ALPHA = 1.0
ROLLATOR_BETA = 1.0e4
#: Weight of the squared actuator strokes [N^2 m^2 s / m^2] (an addition to (7.5a)): a
#: shorter actuator is lighter and smaller; without it the strokes and the far attachment
#: point A are not unique.
ROLLATOR_GAMMA = 1.0e4
#: Weight of the squared distance of the attachment points A-D from the prototype's
#: (Table 7.3) [N^2 m^2 s / m^2]: many attachment points give nearly the same lever arms, and
#: this small term picks the one nearest to the prototype (a unique, order-invariant optimum).
ROLLATOR_DELTA = 1.0e3
#: The shortest lever arm an actuator may have about its joint [m].
LEVER_ARM_MIN_M = 0.01
#: The smallest transmission angle between a linear actuator and its crank [rad] (the usual
#: rule for linkages, 40 degrees): a lever arm stays at least sin(40 deg) = 0.64 of its crank
#: radius, so no actuator works near its dead centre.
TRANSMISSION_ANGLE_MIN_RAD = math.radians(40.0)
#: Smoothing [m] of the crank radius in the transmission-angle row (it adds under 1e-7 m to a
#: radius of 5 cm).
RADIUS_SMOOTHING_M = 1e-4
#: How far the restored prototype's Joint 3 stays inside its stretched and folded reach [m]:
#: closer, the levers swing past 10 rad/s where the handle path passes near Joint 1.
REACH_MARGIN_M = 0.05


class RollatorResult(DesignResult):
    """A solved rollator design: :class:`DesignResult` with the effort (7.5a) and the checks
    of §7.4."""

    @property
    def design_effort(self) -> float:
        """The rollator's (7.5a): ``alpha int u^2 + beta int r_act^2`` over all scenarios."""
        terms = self.solution.objective_terms
        return ROLLATOR_ALPHA * terms["torque"] + ROLLATOR_BETA * terms["lever_arm"]

    def rollator_checks(self) -> dict:
        """What the rollator's constraints ask, measured on the solution over every node of
        every scenario: ``max_actuator_force_per_side_n`` (per actuator, at most 550),
        ``min_length_margin_m`` (the smaller of ``l - s - 0.170`` and ``2 s + 0.170 - l``,
        per actuator; negative: the actuator cannot take that length), ``min_lever_arm_m``
        (signed as in the initial design), ``min_transmission_ratio`` (lever arm over crank
        radius, at least ``sin(TRANSMISSION_ANGLE_MIN_RAD)``), ``min_wheel_load_n`` (rear,
        front; at least 0: the base does not tip), ``max_actuator_velocity_m_s``."""
        device, p = self.design.device, self.parameters
        signs = getattr(self.design, "lever_arm_signs", np.ones(2))
        radii = np.asarray(device.crank_radii(p)).ravel()
        strokes = p[12:14, None]
        force, margin, arm, ratio, wheel, speed = [], [], [], [], [], []
        for scenario in self.design.scenarios:
            motion = self.actuator_motion(scenario)
            lengths = motion["length_m"]
            force.append((np.abs(motion["force_n"]) / 2).max(axis=1))
            margin.append(
                np.minimum(
                    lengths - strokes - ACTUATOR_HOUSING_M,
                    2 * strokes + ACTUATOR_HOUSING_M - lengths,
                ).min(axis=1)
            )
            signed = motion["lever_arm_m"] * signs[:, None]
            arm.append(signed.min(axis=1))
            ratio.append((signed / radii[:, None]).min(axis=1))
            wheel.append(self.wheel_loads_n(scenario).min(axis=1))
            speed.append(np.abs(motion["velocity_m_s"]).max(axis=1))

        def worst(values, largest=False):
            stacked = np.vstack(values)
            return [float(v) for v in (stacked.max(axis=0) if largest else stacked.min(axis=0))]

        return {
            "max_actuator_force_per_side_n": worst(force, largest=True),
            "min_length_margin_m": worst(margin),
            "min_lever_arm_m": worst(arm),
            "min_transmission_ratio": worst(ratio),
            "min_wheel_load_n": worst(wheel),
            "max_actuator_velocity_m_s": worst(speed, largest=True),
        }

    def summary(self) -> dict:
        extra = {"design_effort": self.design_effort, "checks": self.rollator_checks()}
        return extra | super().summary()


class RollatorDesign(DeviceDesign):
    """The rollator-type device for the moderately impaired scenarios (§7.3-7.4, (7.5)):
    the mid-handle follows the hands (the sit-to-stand's ``wrist`` point), the handle force
    acts on it, Table 7.3's initial values are the initial design. Per node: actuator lengths
    ``s + 0.170 <= l <= 2 s + 0.170``, per-side forces ``|f| <= 550 N`` with lever arms of
    the sign they have in the initial design, at least ``LEVER_ARM_MIN_M`` and at least
    ``sin(TRANSMISSION_ANGLE_MIN_RAD)`` of their crank radius, and both wheel pairs of the
    base loaded (it does not tip, 7.5f).

    Table 7.3's prototype (``prototype``) cannot follow the handle paths (§7.3.1). The
    initial design it is compared with (:meth:`fixed_initial`) is :func:`reach_restored_design`:
    the prototype with Joint 1 and the segment lengths moved as little as needed to reach
    every handle position. The solver starts from that design with its attachment points and
    strokes moved by :func:`actuator_restored_design` (no actuator passes through zero length
    or lever arm there).
    ``evaluate=True`` (with ``fixed_design=True``) drops the actuator and tipping
    constraints: the design is only moved along the handle paths, and
    :meth:`RollatorResult.rollator_checks` reports what it violates."""

    result_type = RollatorResult

    supports = ROLLATOR_SUPPORTS
    level = "moderately-impaired"

    def __init__(self, scenarios, initial_design=None, *, evaluate: bool = False, **options):
        self.device = RollatorDevice()
        self.prototype = np.asarray(TABLE_7_3_INITIAL, float)
        self.evaluate = evaluate
        if initial_design is None:
            reached = reach_restored_design(scenarios, self.prototype)
            initial_design = actuator_restored_design(scenarios, reached)
        super().__init__(scenarios, initial_design, **options)

    def parameter_bounds(self):
        """Joint 1 within 1 m ahead of the ankle and 1.2 m of the floor, segments 0.1-0.8 m,
        A on the STS frame 5-50 cm above the floor and 0-60 cm ahead of the ankle, B-D within
        25 cm of their joints along and across the segment, strokes 5-25 cm (the size of a
        rollator's frame and of Table 7.3's actuators)."""
        low = [0.0, 0.0, 0.1, 0.1, 0.0, 0.05, -0.25, -0.25, -0.25, -0.25, -0.25, -0.25, 0.05, 0.05]
        high = [1.0, 1.2, 0.8, 0.8, 0.6, 0.5, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25, 0.25]
        return np.array(low), np.array(high)

    def _initial_q(self, scenario):
        return rollator_angles(self.initial_design, scenario, clip=True)

    def _build(self):
        problem = super()._build()
        margin = SINGULARITY_MARGIN_RAD
        for phase in problem.phases:
            problem.set_bounds(phase.name, "q", [-math.inf, margin - math.pi], [math.inf, -margin])
        return problem

    @classmethod
    def fixed_initial(cls, scenarios, **options):
        """The reach-restored prototype, fixed, moved along the handle paths without the
        actuator and tipping constraints (``evaluate=True``): the prototype's actuators
        cannot drive it, and :meth:`RollatorResult.rollator_checks` says by how much."""
        restored = reach_restored_design(scenarios, TABLE_7_3_INITIAL)
        return cls(scenarios, restored, fixed_design=True, evaluate=True, **options)

    def reach_deficit_m(self, p=None) -> float:
        """How far the levers of ``p`` (default: Table 7.3's prototype) miss the Joint 3
        positions, stretched or folded (0 when every node is within reach) [m]."""
        return reach_deficit_m(self.scenarios, self.prototype if p is None else p)

    def _objectives(self, problem):
        device = self.device
        problem.add_objective("torque", Lagrange(lambda n: ca.sumsqr(n.tau)), ROLLATOR_ALPHA)

        def arms(n):
            return ca.sumsqr(device.lever_arms(n.q, n.parameters[PARAMETER]))

        problem.add_objective("lever_arm", Lagrange(arms), ROLLATOR_BETA)
        first = problem.phases[0].name
        problem.add_objective(
            "stroke",
            Mayer(lambda n: ca.sumsqr(n.parameters[PARAMETER][12:14]), first, "start"),
            ROLLATOR_GAMMA,
        )
        prototype = ca.DM(self.prototype[4:12])
        problem.add_objective(
            "attachment_change",
            Mayer(lambda n: ca.sumsqr(n.parameters[PARAMETER][4:12] - prototype), first, "start"),
            ROLLATOR_DELTA,
        )

    def _device_constraints(self, problem):
        device, p0 = self.device, self.initial_design
        q0 = self._initial_q(self.scenarios[0])[:, 0]
        signs = np.sign(np.asarray(device.lever_arms(q0, p0)).ravel())
        signs[signs == 0] = 1.0
        self.lever_arm_signs = signs
        limit = 2.0 * ACTUATOR_FORCE_MAX_N  # merged left and right actuators
        if self.evaluate:
            return

        def actuators(n):
            p = n.parameters[PARAMETER]
            arms = device.lever_arms(n.q, p) * signs
            tau = n.tau * signs
            return ca.vertcat(
                _kinematic_actuator_rows(device, n.q, p, signs),
                limit * arms - tau,
                limit * arms + tau,
            )

        def wheels(n):
            p = n.parameters[PARAMETER]
            return device.wheel_loads(n.q, n.qdot, n.qddot, n.external_forces, p)

        for phase in problem.phases:
            problem.add_constraint(
                f"{phase.name}/actuators",
                NodeConstraint(actuators, phase.name, "all", lower=0.0, upper=np.inf),
            )
            problem.add_constraint(
                f"{phase.name}/no_tipping",
                NodeConstraint(wheels, phase.name, "all", lower=0.0, upper=np.inf),
            )


def rollator_angles(p, scenario: Scenario, clip: bool = False) -> np.ndarray:
    """Joint 1 and 2 angles (2 x nodes) that put the mid-handle on the hands (closed-form; the
    middle joint in front of the line Joint 1 -> Joint 3). ``clip``: stretch or fold the
    levers where the handle is out of reach (an initial guess)."""
    p = np.asarray(p, float)
    joint3 = scenario.positions_m["wrist"] + np.array([[RollatorDevice.HANDLE_HALF_M], [0.0]])
    first, relative = two_lever_angles(p[0:2], p[2], p[3], joint3, -1.0, clip=clip)
    margin = SINGULARITY_MARGIN_RAD
    return np.vstack([first, np.clip(relative, margin - math.pi, -margin)])


def _joint3_paths(scenarios: Sequence[Scenario]) -> np.ndarray:
    """Joint 3 positions of every node of ``scenarios`` (2 x nodes) [m]."""
    offset = np.array([[RollatorDevice.HANDLE_HALF_M], [0.0]])
    return np.hstack([s.positions_m["wrist"] + offset for s in scenarios])


def _reach_limits(l1, l2):
    """Nearest and farthest Joint 3 distances from Joint 1 with the middle joint at least
    ``SINGULARITY_MARGIN_RAD`` from folded and stretched [m] (numbers or CasADi)."""
    c = math.cos(SINGULARITY_MARGIN_RAD)
    return (l1**2 + l2**2 - 2 * l1 * l2 * c) ** 0.5, (l1**2 + l2**2 + 2 * l1 * l2 * c) ** 0.5


def reach_deficit_m(scenarios: Sequence[Scenario], p, margin_m: float = 0.0) -> float:
    """How far Joint 3 of the rollator design ``p`` misses its positions [m] (0: it reaches
    all, the middle joint within the singularity margins, ``margin_m`` inside them)."""
    p = np.asarray(p, float)
    d = np.sqrt(np.sum((_joint3_paths(scenarios) - p[0:2, None]) ** 2, axis=0))
    near, far = _reach_limits(p[2], p[3])
    return float(max(0.0, np.max(d - far + margin_m), np.max(near + margin_m - d)))


def reach_restored_design(scenarios: Sequence[Scenario], p, margin_m: float = REACH_MARGIN_M):
    """The rollator design nearest to ``p`` (least squares, in metres) whose levers reach
    every Joint 3 position of ``scenarios`` with ``margin_m`` to spare: only Joint 1 and the
    segment lengths move, the actuator attachments and strokes keep their values. ``p``
    itself when it reaches already."""
    p = np.asarray(p, float)
    if reach_deficit_m(scenarios, p, margin_m) == 0.0:
        return p.copy()
    x = ca.SX.sym("x", 4)
    points = _joint3_paths(scenarios)
    d = ca.sqrt((ca.DM(points[0]) - x[0]) ** 2 + (ca.DM(points[1]) - x[1]) ** 2)
    near, far = _reach_limits(x[2], x[3])
    g = ca.vertcat(d - near - margin_m, far - margin_m - d)
    x0 = p[0:4]
    solver = ca.nlpsol(
        "reach",
        "ipopt",
        {"x": x, "f": ca.sumsqr(x - x0), "g": g},
        {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}},
    )
    low, high = RollatorDesign.parameter_bounds(None)
    # start beside the paths, where Joint 1 can reach them all
    start = np.array([points[0].max() + 0.2, points[1].min(), x0[2] * 2, x0[3] * 2])
    found = solver(x0=start, lbx=low[:4], ubx=high[:4], lbg=0.0, ubg=np.inf)
    if not solver.stats()["success"]:
        raise InputError("design", "no Joint 1 and segment lengths reach every handle position")
    restored = p.copy()
    restored[0:4] = np.asarray(found["x"]).ravel()
    return restored


def _kinematic_actuator_rows(device: RollatorDevice, q, p, signs, transmission=True):
    """The actuator rows of the rollator's constraints that need no forces (all >= 0):
    lever arm sign and minimum, transmission angle, lengths within the stroke.

    The transmission angle's row is ``arm - sin(angle_min) sqrt(radius^2 + eps^2)``
    (``eps = RADIUS_SMOOTHING_M``, smooth where a crank radius is 0), linear in the lever
    arm, which the row before keeps positive. Its squared form ``arm^2 - sin^2 radius^2``
    holds the same set but, with the arm's gradient vanishing toward small arms, made the
    six-scenario design take 114 iterations and 164 s of inertia corrections instead of 91
    and 10 s (benchmarks/RESULTS.md, device_design)."""
    arms = device.lever_arms(q, p) * signs
    lengths = device.actuator_lengths(q, p)
    strokes = p[12:14]
    radii2 = ca.vertcat(ca.sumsqr(p[6:8]), ca.sumsqr(p[10:12]))
    rows = [arms - LEVER_ARM_MIN_M]
    if transmission:
        radii = ca.sqrt(radii2 + RADIUS_SMOOTHING_M**2)
        rows.append(arms - math.sin(TRANSMISSION_ANGLE_MIN_RAD) * radii)
    rows += [lengths - strokes - ACTUATOR_HOUSING_M, 2 * strokes + ACTUATOR_HOUSING_M - lengths]
    return ca.vertcat(*rows)


def actuator_restored_design(scenarios: Sequence[Scenario], p) -> np.ndarray:
    """The design nearest to ``p`` (least squares, in metres) whose actuators can follow the
    motion of ``p``'s levers along the handle paths: A-D and the strokes move, Joint 1 and
    the segments stay, until at every node the lever arms keep the sign they have at the
    first node and are at least ``LEVER_ARM_MIN_M``, and the lengths lie within
    ``s + 0.170 .. 2 s + 0.170``. Neither the transmission angle (the restored prototype's
    Joint 2 swings through more than 100 deg) nor the forces are bounded here: this is the
    optimisation's starting point, where no actuator length or lever arm passes through 0."""
    p = np.asarray(p, float)
    device = RollatorDevice()
    q = np.hstack([rollator_angles(p, s) for s in scenarios])
    signs = np.sign(np.asarray(device.lever_arms(q[:, 0], p)).ravel())
    signs[signs == 0] = 1.0
    qs, ps = ca.SX.sym("q", 2), ca.SX.sym("p", len(p))
    rows = ca.Function(
        "rows", [qs, ps], [_kinematic_actuator_rows(device, qs, ps, signs, transmission=False)]
    )
    x = ca.SX.sym("x", 10)
    full = ca.vertcat(ca.DM(p[0:4]), x)
    g = ca.vec(rows.map(q.shape[1])(ca.DM(q), ca.repmat(full, 1, q.shape[1])))
    solver = ca.nlpsol(
        "actuators",
        "ipopt",
        {"x": x, "f": ca.sumsqr(x - p[4:14]), "g": g},
        {"print_time": False, "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10}},
    )
    low, high = RollatorDesign.parameter_bounds(None)
    found = solver(x0=p[4:14], lbx=low[4:], ubx=high[4:], lbg=0.0, ubg=np.inf)
    if not solver.stats()["success"]:
        raise InputError("design", "no actuator attachments follow the restored prototype")
    restored = p.copy()
    restored[4:14] = np.asarray(found["x"]).ravel()
    return restored

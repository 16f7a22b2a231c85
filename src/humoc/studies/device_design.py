"""Design optimisation of sit-to-stand assistance devices (thesis §7.1-7.4).

The support trajectories and forces of the six percentile subjects' sit-to-stand solutions
(requirements files of :mod:`humoc.studies.sit_to_stand_files`) are imposed on a device model
(:mod:`humoc.model.devices`) whose design parameters ``p`` are one
:class:`~humoc.ocp.SharedParameter` for all scenarios. The scenarios are stacked in time
(Fig. 7.2): each has its preparation and transfer phase (durations and node counts of the
requirements, continuous between them), and the five jumps between scenarios are
:class:`~humoc.ocp.FreeJump` transitions, where positions, velocities and controls restart
freely: 12 model stages and 5 transition stages, the 17 stages of (7.3) and (7.5).

At every node:

* the support forces act on the device as the reaction of the forces on the subject
  (``-f``, eq. 7.2's ``tau_ext``): external forces fixed by equal bounds at every node;
* the support points coincide with the desired ones (7.4, 7.6). The nurse's knee pad is one
  lever on one joint, so it follows the knee horizontally (the push, §6.4.1) and is kept within
  ``KNEE_PAD_HALF_HEIGHT_M`` of the knee's height (the pad is that tall);
* the devices start and end each scenario at rest (7.3e).

Objectives: the nurse minimises the integrated squared joint torques (7.3a); the rollator
``alpha u^2 + beta r_act^2`` (7.5a), with small terms on the strokes and on the attachment
points' distance from Table 7.3's, and its actuator constraints (force at most 550 N,
``s + 0.170 <= l <= 2 s + 0.170``, transmission angle at least 40 deg) and the base's
unilateral wheel contacts (it does not tip, 7.5f). The middle joints (AS2, MTS2, Joint 2)
are bounded away from the stretched and folded configurations (``SINGULARITY_MARGIN_RAD``),
where the tracking constraint would ask for unbounded velocities, and the branch of each
two-lever chain is fixed (the middle joint on the upper side of the line from the base joint
to the support point).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from humoc.errors import InputError
from humoc.model.devices import (
    ACTUATOR_FORCE_MAX_N,
    ACTUATOR_HOUSING_M,
    TABLE_7_3_INITIAL,
    NurseDevice,
    PlanarDevice,
    RollatorDevice,
    per_side,
)
from humoc.ocp import (
    Continuous,
    ExternalForce,
    FreeJump,
    Ipopt,
    Lagrange,
    Mayer,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    SharedParameter,
    Solution,
    guess,
)
from humoc.studies.result import StudyResult

PARAMETER = "design"
#: The solver :meth:`DeviceDesign.solve` uses unless given one.
DEFAULT_SOLVER = Ipopt(tolerance=1e-8, max_iterations=1000)
PHASES = ("preparation", "transfer")
#: Half the height of the nurse's knee pad [m]: how far the knee may sit above or below it.
KNEE_PAD_HALF_HEIGHT_M = 0.08
#: How far a base joint stays in front of its chain's support points [m].
CLEARANCE_M = 0.05
#: The shortest lever 5: from in front of the chest to the mid-trunk [m] (an assumption).
TRUNK_DEPTH_M = 0.20
#: How far the middle joint of a two-lever chain stays from 0 and pi [rad].
SINGULARITY_MARGIN_RAD = 0.25
#: Nurse supports: device point -> (requirements point, tracked axes).
NURSE_SUPPORTS = {
    "support_forearm": ("support_forearm", "xz"),
    "support_mid_trunk": ("support_mid_trunk", "xz"),
    "support_knee": ("support_knee", "x"),
}
#: Rollator: the mid-handle follows the hand's handle point of the requirements.
ROLLATOR_SUPPORTS = {"handle": ("wrist", "xz")}


@dataclass(frozen=True)
class Scenario:
    """One subject's requirements: phase durations [s], node times per phase [s] (from 0 in
    the phase), desired support-point positions and forces on the subject (2 x nodes over
    both phases, the boundary node in both) per requirements point."""

    name: str
    durations_s: tuple[float, ...]
    phase_times_s: tuple[np.ndarray, ...]
    positions_m: dict[str, np.ndarray]
    forces_n: dict[str, np.ndarray]

    @property
    def node_counts(self) -> tuple[int, ...]:
        return tuple(len(t) for t in self.phase_times_s)

    def phase_slice(self, index: int) -> slice:
        start = sum(self.node_counts[:index])
        return slice(start, start + self.node_counts[index])


def scenario_from_requirements(data: dict, name: str, source: str = "") -> Scenario:
    """A :class:`Scenario` from a read requirements file (``read_requirements``)."""
    phases = data["phases"]
    if [p["name"] for p in phases] != list(PHASES):
        raise InputError(
            "phases",
            f"are {[p['name'] for p in phases]}, expected {list(PHASES)}",
            source=source,
        )
    times = []
    for p in phases:
        t = np.asarray(p["time_s"], dtype=float)
        t = t - t[0]
        if len(t) < 2 or np.ptp(np.diff(t)) > 1e-9 * max(1.0, t[-1]):
            raise InputError(f"phases.{p['name']}.time_s", "is no uniform grid", source=source)
        times.append(t)
    points = data["support_points"]
    return Scenario(
        name,
        tuple(float(p["duration_s"]) for p in phases),
        tuple(times),
        {k: np.asarray(v["position_m"], dtype=float).T for k, v in points.items()},
        {k: np.asarray(v["force_n"], dtype=float).T for k, v in points.items()},
    )


def _identifier(name: str) -> str:
    """``name`` as a CasADi function-name part (letters, digits, single underscores)."""
    return "_".join(filter(None, "".join(c if c.isalnum() else "_" for c in name).split("_")))


def _selector(t, times, values):
    """``values[:, k]`` at the node whose time is ``t`` (a symbol fixed to node times)."""
    h = times[1] - times[0]
    out = 0
    for k, tk in enumerate(times):
        out = out + ca.DM(values[:, k]) * ca.if_else(ca.fabs(t - tk) < h / 2, 1, 0)
    return out


def two_lever_angles(base, l1, l2, target, sign=1.0, clip=False):
    """Closed-form inverse kinematics of a two-lever chain: absolute angle of lever 1 and
    relative angle of lever 2 [rad] putting the tip at ``target`` (2 x N); ``sign`` picks the
    branch (+1: the middle joint on the left of the line base -> target)."""
    d = np.asarray(target, float) - np.asarray(base, float).reshape(2, 1)
    distance2 = np.sum(d**2, axis=0)
    cosine = (distance2 - l1**2 - l2**2) / (2 * l1 * l2)
    if clip:
        cosine = np.clip(cosine, -1.0, 1.0)
    if np.any(np.abs(cosine) > 1):
        raise InputError(
            "design", f"levers of {l1:.3f} and {l2:.3f} m cannot reach every support point"
        )
    relative = sign * np.arccos(cosine)
    first = np.arctan2(d[1], d[0]) - np.arctan2(l2 * np.sin(relative), l1 + l2 * np.cos(relative))
    return np.unwrap(first), relative


# --- the device problems -------------------------------------------------------------------


class DeviceDesign:
    """The stacked multi-scenario problem of §7.1.2 / §7.3.2 for one device.

    ``problem`` is the :class:`~humoc.ocp.OptimalControlProblem` (add terms by name before
    :meth:`solve`). ``fixed_design=True`` bounds ``p`` to its initial value (the initial
    design's effort on the same trajectories).
    """

    device: PlanarDevice
    supports: dict[str, tuple[str, str]]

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
        started = time.perf_counter()
        solution = self.problem.solve(
            solver or DEFAULT_SOLVER,
            parallel_threads=parallel_threads,
            codegen=codegen,
            progress=progress,
        )
        return DesignResult(self, solution, time.perf_counter() - started)


class NurseDesign(DeviceDesign):
    """The nurse-type device for the severely impaired scenarios (§7.1-7.2, (7.3))."""

    supports = NURSE_SUPPORTS
    level = "severely-impaired"

    def __init__(self, scenarios, initial_design=None, **options):
        self.device = NurseDevice()
        if initial_design is None:
            initial_design = initial_nurse_design(scenarios)
        super().__init__(scenarios, initial_design, **options)

    def parameter_bounds(self):
        """Levers 0.05-1 m, lever 5 at least ``TRUNK_DEPTH_M`` (it reaches from in front of
        the chest to the mid-trunk); base joints within 1.6 m of the floor and at least
        ``CLEARANCE_M`` in front of every support point of their chain (the device stands in
        front of the subject), KS1 also in front of the knee."""

        def front(point):
            return max(s.positions_m[point][0].max() for s in self.scenarios) + CLEARANCE_M

        low = np.array([0.05] * 6 + [front("support_forearm"), 0.0])
        low = np.r_[low, front("support_mid_trunk") + TRUNK_DEPTH_M, 0.0]
        low = np.r_[low, front("support_knee"), 0.0]
        low[4] = TRUNK_DEPTH_M
        high = np.array([1.0] * 6 + [1.5, 1.6] * 3)
        return low, high

    def _initial_q(self, scenario):
        return nurse_angles(self.initial_design, scenario)

    def _build(self):
        problem = super()._build()
        margin = SINGULARITY_MARGIN_RAD
        # the middle joints bend clockwise (the branch of nurse_angles)
        low = np.array([-math.inf, margin - math.pi, -math.inf, margin - math.pi, -math.pi])
        high = np.array([math.inf, -margin, math.inf, -margin, 0.0])
        for phase in problem.phases:
            problem.set_bounds(phase.name, "q", low, high)
        return problem

    def _device_constraints(self, problem):
        for scenario in self.scenarios:
            for j in range(len(PHASES)):
                name = self._phase_name(scenario, j)
                nodes = scenario.phase_slice(j)
                knee_z = scenario.positions_m["support_knee"][1:2, nodes]
                times = scenario.phase_times_s[j] + self._phase_start(name)

                def pad(n, knee_z=knee_z, times=times):
                    return n.point_position("support_knee")[2] - _selector(n.t, times, knee_z)

                problem.add_constraint(
                    f"{name}/knee_on_pad",
                    NodeConstraint(
                        pad, name, "all", -KNEE_PAD_HALF_HEIGHT_M, KNEE_PAD_HALF_HEIGHT_M
                    ),
                )

    def _phase_start(self, name: str) -> float:
        start = 0.0
        for scenario in self.scenarios:
            for j in range(len(PHASES)):
                if self._phase_name(scenario, j) == name:
                    return start
                start += scenario.durations_s[j]
        raise KeyError(name)


def initial_nurse_design(scenarios: Sequence[Scenario]) -> np.ndarray:
    """A design that reaches every support point of ``scenarios`` (the thesis gives no initial
    nurse design): each chain's base joint 0.25 m in front of its support points' farthest x
    at the height of their middle, equal levers stretched to 85% at the farthest point; lever
    5 0.30 m; KS1 0.10 m in front of the knee, the pad hanging back from it on lever 6
    through the middle of the knee paths, at the pivot height (1 cm grid) that keeps the pad
    closest to the knee heights."""
    design = []

    def cloud(point):
        return np.hstack([s.positions_m[point] for s in scenarios])

    def chain(points):
        base = np.array([points[0].max() + 0.25, 0.5 * (points[1].min() + points[1].max())])
        reach = np.sqrt(np.sum((points - base[:, None]) ** 2, axis=0)).max()
        return base, reach / (2 * 0.85)

    arm_base, arm_lever = chain(cloud("support_forearm"))
    l5 = 0.30  # more than TRUNK_DEPTH_M
    trunk = cloud("support_mid_trunk") + np.array([[l5], [0.0]])
    trunk_base, trunk_lever = chain(trunk)
    # KS1 in front of (CLEARANCE_M + 0.05 m) and above the knee, lever 6 hanging back to it
    # through the middle of the knee paths; the pivot height with the smallest largest
    # vertical offset between pad and knee (a grid of 1 cm)
    knee = cloud("support_knee")
    xc = knee[0].max() + CLEARANCE_M + 0.05
    middle = 0.5 * (knee.min(axis=1) + knee.max(axis=1))
    best = None
    for zc in np.arange(middle[1] + 0.10, 2.0, 0.01):
        lever = math.hypot(xc - middle[0], zc - middle[1])
        pad = zc - np.sqrt(np.maximum(lever**2 - (knee[0] - xc) ** 2, 0.0))
        worst = np.abs(pad - knee[1]).max()
        if best is None or worst < best[0]:
            best = (worst, zc, lever)
    knee_base = np.array([xc, best[1]])
    l6 = float(best[2])
    design = [arm_lever, arm_lever, trunk_lever, trunk_lever, l5, l6]
    design += [*arm_base, *trunk_base, *knee_base]
    return np.asarray(design, float)


def nurse_angles(p, scenario: Scenario) -> np.ndarray:
    """Joint angles (5 x nodes) that put the nurse device's supports on the scenario's
    support points (closed-form inverse kinematics; the knee horizontally)."""
    p = np.asarray(p, float)
    l1, l2, l3, l4, l5, l6 = p[:6]
    # the base joints lie in front (+x) of the supports: the middle joint above the line
    # from base to support is the right-hand side of that line, sign -1
    arm = two_lever_angles(p[6:8], l1, l2, scenario.positions_m["support_forearm"], -1.0)
    mts3 = scenario.positions_m["support_mid_trunk"] + np.array([[l5], [0.0]])
    trunk = two_lever_angles(p[8:10], l3, l4, mts3, -1.0)
    dx = scenario.positions_m["support_knee"][0] - p[10]
    if np.any(np.abs(dx) > l6):
        raise InputError("design", "lever 6 cannot reach the knee")
    knee = -np.arccos(dx / l6)  # the pad below and behind KS1
    return np.vstack([arm[0], arm[1], trunk[0], trunk[1], knee])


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
#: How far the restored prototype's Joint 3 stays inside its stretched and folded reach [m]:
#: closer, the levers swing past 10 rad/s where the handle path passes near Joint 1.
REACH_MARGIN_M = 0.05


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
    :meth:`DesignResult.rollator_checks` reports what it violates."""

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
        cannot drive it, and :meth:`DesignResult.rollator_checks` says by how much."""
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
    lever arm sign and minimum, transmission angle (squared: smooth where a crank radius is
    0), lengths within the stroke."""
    arms = device.lever_arms(q, p) * signs
    lengths = device.actuator_lengths(q, p)
    strokes = p[12:14]
    radii2 = ca.vertcat(ca.sumsqr(p[6:8]), ca.sumsqr(p[10:12]))
    rows = [arms - LEVER_ARM_MIN_M]
    if transmission:
        rows.append(arms**2 - math.sin(TRANSMISSION_ANGLE_MIN_RAD) ** 2 * radii2)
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


#: The device design problems by command name.
DEVICES: dict[str, type[DeviceDesign]] = {"nurse": NurseDesign, "rollator": RollatorDesign}


# --- results -------------------------------------------------------------------------------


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
        extra = {}
        if isinstance(self.design, RollatorDesign):
            extra = {"design_effort": self.design_effort, "checks": self.rollator_checks()}
        return extra | {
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


__all__ = [
    "DEVICES",
    "ACTUATOR_FORCE_MAX_N",
    "ACTUATOR_HOUSING_M",
    "TABLE_7_3_INITIAL",
    "DesignResult",
    "DeviceDesign",
    "NurseDesign",
    "RollatorDesign",
    "RollatorDevice",
    "rollator_angles",
    "reach_deficit_m",
    "reach_restored_design",
    "actuator_restored_design",
    "Scenario",
    "initial_nurse_design",
    "nurse_angles",
    "scenario_from_requirements",
    "two_lever_angles",
]

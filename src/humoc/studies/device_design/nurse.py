"""The nurse-type device for the severely impaired scenarios (§7.1-7.2)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from humoc.errors import InputError
from humoc.model.devices import (
    NurseDevice,
)
from humoc.ocp import (
    NodeConstraint,
)
from humoc.studies.device_design.problem import DeviceDesign
from humoc.studies.device_design.scenarios import (
    CLEARANCE_M,
    KNEE_PAD_HALF_HEIGHT_M,
    NURSE_SUPPORTS,
    PHASES,
    SINGULARITY_MARGIN_RAD,
    TRUNK_DEPTH_M,
    Scenario,
    _selector,
    two_lever_angles,
)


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

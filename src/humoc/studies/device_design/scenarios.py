"""The requirements of the device design: scenarios read from the sit-to-stand requirements
files, the constants shared by the devices, and the two-lever inverse kinematics."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from humoc.errors import InputError

PARAMETER = "design"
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

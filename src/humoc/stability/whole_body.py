"""Whole-body centre of mass and centroidal momentum of a model motion (thesis §4.1, §5.3.3).

* :func:`weighted_centre_of_mass` is eq. (4.1), for numbers or symbols.
* :class:`CentroidalFunctions` gives CasADi functions of a model's COM position, velocity and
  acceleration and of its angular momentum about the COM and its rate, as needed by the ZMP
  (4.10). The angular momentum comes from the generalized momentum ``M(q) qdot`` of the
  floating base (no call to biorbd here): for the root's translations it is the linear
  momentum, for its rotations the projections of the angular momentum about the root origin
  on the rotation axes.
* :func:`com_trajectory` evaluates a model motion q(t) and differentiates the COM by
  second-order central differences.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import casadi as ca
import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.model import HumanModel, Marker, SegmentTree

#: Name prefix of the markers that :func:`with_segment_com_markers` adds.
SEGMENT_COM_PREFIX = "com_"


def weighted_centre_of_mass(masses, segment_positions):
    """Whole-body COM as the mass-weighted mean of segment COMs, eq. (4.1) [m].

    Args:
        masses: segment masses m_seg,i [kg].
        segment_positions: one COM position r_scom,i per segment, each a point or trajectory
            (numpy, last axis xyz) or a CasADi column.
    """
    total = sum(masses)
    weighted = sum(m * r for m, r in zip(masses, segment_positions, strict=True))
    return weighted / total


def with_segment_com_markers(tree: SegmentTree) -> SegmentTree:
    """The tree with one marker ``com_<segment>`` at each massive segment's COM."""
    extra = tuple(
        Marker(SEGMENT_COM_PREFIX + s.name, s.name, s.com, group="segment_com")
        for s in tree.segments
        if s.mass_kg > 0
    )
    return replace(tree, markers=tree.markers + extra)


def differentiate(values, time_s) -> np.ndarray:
    """Time derivative along axis 0 by second-order central differences (numpy.gradient).

    One-sided second-order differences at both ends; a NaN sample spoils its neighbours only.
    """
    return np.gradient(
        np.asarray(values, dtype=float), np.asarray(time_s, dtype=float), axis=0, edge_order=2
    )


def _rotation(axis: str, angle):
    c, s = ca.cos(angle), ca.sin(angle)
    if axis == "x":
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
    if axis == "y":
        return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


_UNIT = {"x": ca.DM([1, 0, 0]), "y": ca.DM([0, 1, 0]), "z": ca.DM([0, 0, 1])}


@dataclass(frozen=True)
class _Root:
    translations: tuple[int, int, int]  # DoF indices of x, y, z translations
    rotations: tuple[tuple[int, str], ...]  # (DoF index, axis) in Cardan order
    origin: tuple[float, float, float]


def _floating_root(tree: SegmentTree) -> _Root:
    root = tree.segments[0]
    axes = [str(a) for a in root.translations]
    if sorted(axes) != ["x", "y", "z"] or len(root.rotations) != 3:
        raise ValueError(
            f"root segment {root.name!r} is not a floating base (3 translations and 3 rotations)"
        )
    translations = tuple(axes.index(a) for a in "xyz")
    rotations = tuple((3 + k, str(a)) for k, a in enumerate(root.rotations))
    return _Root(translations, rotations, root.joint_position)


class CentroidalFunctions:
    """CasADi functions of a floating-base model's centroidal quantities.

    Attributes (``casadi.Function``, SX):
        com: q -> r_com (3,) [m].
        com_velocity: (q, qdot) -> v_com (3,) [m/s].
        com_acceleration: (q, qdot, qddot) -> a_com (3,) [m/s^2].
        angular_momentum: (q, qdot) -> H_com, angular momentum about the COM (3,) [N m s].
        angular_momentum_rate: (q, qdot, qddot) -> dH_com/dt (3,) [N m].
        centroidal_inertia: q -> inertia of the whole body, locked in pose q, about the COM in
            the ground frame (3 x 3) [kg m^2], from the root rotation block of M(q).
        root_wrench: (q, tau_root) -> (force (3,) [N], moment about the ground origin (3,)
            [N m]): the external wrench whose generalized force on the root DoFs is
            ``tau_root`` (e.g. the root rows of inverse dynamics: the total contact wrench).
    """

    def __init__(self, functions: ModelFunctions | HumanModel | SegmentTree):
        if not isinstance(functions, ModelFunctions):
            functions = ModelFunctions(functions)
        self.functions = functions
        tree = functions.tree
        self.mass_kg = tree.total_mass_kg
        root = _floating_root(tree)
        nq = functions.nq
        q, qdot, qddot = (ca.SX.sym(n, nq) for n in ("q", "qdot", "qddot"))
        com = functions.centre_of_mass(q)
        com_velocity = ca.jtimes(com, q, qdot)
        com_acceleration = ca.jtimes(com_velocity, q, qdot) + ca.jtimes(com_velocity, qdot, qddot)
        axes, origin = self._root_axes(q, root)
        momentum = ca.mtimes(functions.mass_matrix(q), qdot)
        rotational = ca.vertcat(*[momentum[i] for i, _ in root.rotations])
        about_origin = ca.solve(axes, rotational)
        angular = about_origin - ca.cross(com - origin, self.mass_kg * com_velocity)
        rate = ca.jtimes(angular, q, qdot) + ca.jtimes(angular, qdot, qddot)
        # composite inertia of the locked body: the root rotation block of M is A I_p A^T
        rows = [i for i, _ in root.rotations]
        block = functions.mass_matrix(q)[rows, rows]
        axes_inverse = ca.inv(axes)
        about_origin_inertia = ca.mtimes([axes_inverse, block, axes_inverse.T])
        offset = com - origin
        inertia = about_origin_inertia - self.mass_kg * (
            ca.dot(offset, offset) * ca.SX.eye(3) - ca.mtimes(offset, offset.T)
        )
        self.centroidal_inertia = ca.Function("centroidal_inertia", [q], [inertia])
        self.com = ca.Function("com", [q], [com], ["q"], ["com"])
        self.com_velocity = ca.Function("com_velocity", [q, qdot], [com_velocity])
        self.com_acceleration = ca.Function(
            "com_acceleration", [q, qdot, qddot], [com_acceleration]
        )
        self.angular_momentum = ca.Function("angular_momentum", [q, qdot], [angular])
        self.angular_momentum_rate = ca.Function("angular_momentum_rate", [q, qdot, qddot], [rate])
        tau_root = ca.SX.sym("tau_root", 6)
        force = ca.vertcat(*[tau_root[i] for i in root.translations])
        moment_origin = ca.solve(axes, ca.vertcat(*[tau_root[i] for i, _ in root.rotations]))
        moment = moment_origin + ca.cross(origin, force)
        self.root_wrench = ca.Function("root_wrench", [q, tau_root], [force, moment])

    @staticmethod
    def _root_axes(q, root: _Root):
        """Rows: the ground-frame unit axes of the root's three Cardan rotations; its origin."""
        rotation = ca.SX.eye(3)
        rows = []
        for index, axis in root.rotations:
            rows.append(ca.mtimes(rotation, _UNIT[axis]).T)
            rotation = ca.mtimes(rotation, _rotation(axis, q[index]))
        origin = ca.DM(root.origin) + ca.vertcat(*[q[i] for i in root.translations])
        return ca.vertcat(*rows), origin


@dataclass(frozen=True)
class ComTrajectory:
    """A COM trajectory with its velocity: time (n,) [s], position and velocity (n, 3)."""

    time_s: np.ndarray
    position_m: np.ndarray
    velocity_m_s: np.ndarray
    source: str


def com_trajectory(functions: ModelFunctions, q, time_s, source: str = "model") -> ComTrajectory:
    """Whole-body COM of a model motion q(t) (n, nq) and its velocity.

    The COM is ModelFunctions.centre_of_mass (eq. 4.1 over the model's segments); its velocity
    is differentiated by second-order central differences (:func:`differentiate`).
    """
    q = np.asarray(q, dtype=float)
    evaluate = functions.centre_of_mass.map(q.shape[0])
    position = np.asarray(evaluate(q.T)).T
    return ComTrajectory(
        np.asarray(time_s, float), position, differentiate(position, time_s), source
    )


def segment_com_trajectories(model: HumanModel | SegmentTree, q) -> dict[str, np.ndarray]:
    """Each massive segment's COM along a motion q(t): name -> (n, 3) [m]."""
    tree = model.tree if isinstance(model, HumanModel) else model
    functions = ModelFunctions(with_segment_com_markers(tree))
    q = np.asarray(q, dtype=float)
    points = functions.marker_positions.map(q.shape[0])(q.T)  # 3 x (n_points * n)
    points = np.asarray(points).reshape(3, q.shape[0], -1)
    return {
        name[len(SEGMENT_COM_PREFIX) :]: points[:, :, functions.point_index(name)].T
        for name in functions.point_names
        if name.startswith(SEGMENT_COM_PREFIX)
    }

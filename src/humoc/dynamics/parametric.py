"""Kinematics and dynamics with the body's numbers as an input: one function for every subject.

:class:`ParametricModelFunctions` builds CasADi SX functions from the *structure* of a
:class:`~humoc.model.SegmentTree` alone (its segments, parents, DoF kinds and axes, and which
segment carries each point) with humoc's own recursive algorithms. Every number of a subject
enters through one vector ``theta`` laid out by :class:`ParameterLayout`:

* per segment, in the tree's order: ``joint_position`` (3) [m], ``mass`` [kg], ``com`` (3) [m],
  ``inertia`` (Ixx, Iyy, Izz) [kg m^2];
* per point (markers, then contact points, as the bioMod writer orders them): its position in
  its segment's frame (3) [m];
* the gravity vector (3) [m/s^2].

So two subjects with the same tree structure share every function (and every compiled
derivative of it), and a design or identification problem can make ``theta`` (or a part of it)
a decision variable (:func:`humoc.ocp.phase.bind_parameters` takes this class as a parametric
model).

Conventions are those of the tree (and of biorbd reading its bioMod): a segment's frame origin
is its joint, at ``joint_position`` in the parent frame shifted by the joint's translations
along the parent axes; the rotations follow in their order, each about an axis of the frame
produced by the previous ones (intrinsic Cardan angles).

Algorithms (every vector in the ground frame):

* forward kinematics: ``R_i = R_parent R_1(q_1) ... R_k(q_k)``,
  ``o_i = o_parent + R_parent (r_i + sum_j t_j e_j)``;
* inverse dynamics: the recursive Newton-Euler algorithm; the outward pass carries angular
  velocity and acceleration and the origin's linear acceleration (starting from ``-g`` at the
  ground, which accounts for gravity), the inward pass sums each subtree's force and moment
  about the joint; a rotation's generalised force is the moment about its axis, a
  translation's the force along it;
* the mass matrix: the inverse dynamics' derivative with respect to the accelerations at rest
  without gravity (exact, since inverse dynamics is affine in the accelerations);
* point Jacobians and the bias accelerations ``d(J)/dt qdot``: automatic differentiation of
  the point positions, as in :meth:`humoc.dynamics.ModelFunctions.axis_rows`.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from humoc.model import DofKind, HumanModel, SegmentTree

_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}
SEGMENT_FIELDS = (
    ("joint_position", 3),
    ("mass", 1),
    ("com", 3),
    ("inertia", 3),
)
SEGMENT_SIZE = sum(size for _, size in SEGMENT_FIELDS)


def _tree_of(model: HumanModel | SegmentTree) -> SegmentTree:
    return model.tree if isinstance(model, HumanModel) else model


def structure_text(tree: SegmentTree) -> str:
    """The tree without its numbers: segments with parents and DoF kinds/axes, points with
    their segments. Two trees with equal texts share every parametric function."""
    lines = []
    for segment in tree.segments:
        dofs = " ".join(f"{d.kind.value[0]}{d.axis}" for d in segment.dofs)
        lines.append(f"segment {segment.name} parent={segment.parent} dofs={dofs}")
    for point in (*tree.markers, *tree.contact_points):
        lines.append(f"point {point.name} on={point.segment}")
    return "\n".join(lines)


@dataclass(frozen=True)
class ParameterLayout:
    """Where each number of a tree sits in ``theta`` (see the module docstring)."""

    segments: tuple[str, ...]
    points: tuple[str, ...]

    @classmethod
    def of(cls, tree: SegmentTree) -> ParameterLayout:
        points = tuple(p.name for p in (*tree.markers, *tree.contact_points))
        return cls(tuple(s.name for s in tree.segments), points)

    @property
    def size(self) -> int:
        return SEGMENT_SIZE * len(self.segments) + 3 * len(self.points) + 3

    def segment_offset(self, name: str) -> int:
        return SEGMENT_SIZE * self.segments.index(name)

    def point_offset(self, name: str) -> int:
        return SEGMENT_SIZE * len(self.segments) + 3 * self.points.index(name)

    @property
    def gravity_offset(self) -> int:
        return self.size - 3

    @property
    def names(self) -> tuple[str, ...]:
        """A name per entry, e.g. ``"thigh_right/com_z"``, ``"point/heel_left_x"``."""
        names = []
        for segment in self.segments:
            for field, size in SEGMENT_FIELDS:
                suffixes = ("x", "y", "z") if size == 3 else ("",)
                if field == "inertia":
                    suffixes = ("xx", "yy", "zz")
                names += [f"{segment}/{field}" + (f"_{s}" if s else "") for s in suffixes]
        for point in self.points:
            names += [f"point/{point}_{a}" for a in "xyz"]
        return (*names, "gravity_x", "gravity_y", "gravity_z")

    def vector(self, tree: SegmentTree) -> np.ndarray:
        """The numbers of ``tree`` (whose structure this layout describes) as ``theta``."""
        if ParameterLayout.of(tree) != self:
            raise ValueError("the tree's segments or points differ from this layout's")
        values = []
        for segment in tree.segments:
            values += [*segment.joint_position, segment.mass_kg, *segment.com, *segment.inertia]
        for point in (*tree.markers, *tree.contact_points):
            values += list(point.position)
        values += list(tree.gravity)
        return np.asarray(values, dtype=float)


def parameter_vector(model: HumanModel | SegmentTree) -> np.ndarray:
    """``theta`` of a model: its segments', points' and gravity's numbers (SI units)."""
    tree = _tree_of(model)
    return ParameterLayout.of(tree).vector(tree)


def _rotation(axis: str, angle):
    c, s = ca.cos(angle), ca.sin(angle)
    if axis == "x":
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
    if axis == "y":
        return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def _unit(axis: str) -> ca.DM:
    e = np.zeros(3)
    e[_AXIS_INDEX[axis]] = 1.0
    return ca.DM(e)


@dataclass
class _SegmentState:
    rotation: ca.SX  # ground from segment frame
    origin: ca.SX  # joint position in the ground frame [m]
    omega: ca.SX | None = None  # angular velocity [rad/s]
    alpha: ca.SX | None = None  # angular acceleration [rad/s^2]
    acceleration: ca.SX | None = None  # the origin's acceleration minus gravity [m/s^2]
    velocity: ca.SX | None = None  # the origin's velocity [m/s]


class ParametricModelFunctions:
    """SX functions of a tree structure, each taking ``theta`` as its last argument.

    Attributes (each a ``casadi.Function``; ``theta`` as :class:`ParameterLayout` lays out):
        inverse_dynamics: (q, qdot, qddot, theta) -> generalised forces [N, N m].
        mass_matrix: (q, theta) -> M(q) (nq x nq).
        forward_dynamics: (q, qdot, tau, theta) -> qddot (tau over all DoFs).
        marker_positions: (q, theta) -> every point (3 x n_points) [m].
        centre_of_mass: (q, theta) -> whole-body COM (3,) [m].
        segment_frames: (q, theta) -> every segment frame as a 4x4 transform, stacked.

    ``tree`` is the tree the structure came from; its numbers are used by nothing here except
    :attr:`reference_theta`, so it serves as the template of bounds and names.
    """

    def __init__(self, model: HumanModel | SegmentTree):
        self.tree = _tree_of(model)
        self.layout = ParameterLayout.of(self.tree)
        self.structure = structure_text(self.tree)
        self.point_names = self.layout.points
        self.actuated = tuple(i for i, d in enumerate(self.tree.dofs) if d.actuated)
        self._point_segment = {
            p.name: p.segment for p in (*self.tree.markers, *self.tree.contact_points)
        }

    @property
    def nq(self) -> int:
        return self.tree.nq

    @property
    def dof_names(self) -> tuple[str, ...]:
        return self.tree.dof_names

    @property
    def n_parameters(self) -> int:
        return self.layout.size

    @property
    def structure_key(self) -> str:
        """SHA-256 (24 hex digits) of :func:`structure_text`."""
        return hashlib.sha256(self.structure.encode()).hexdigest()[:24]

    @cached_property
    def reference_theta(self) -> np.ndarray:
        return self.layout.vector(self.tree)

    def point_index(self, name: str) -> int:
        try:
            return self.point_names.index(name)
        except ValueError:
            raise KeyError(
                f"no point {name!r} in the model; known points: {', '.join(self.point_names)}"
            ) from None

    # --- the algorithms on symbols ----------------------------------------------------------

    def _segment_numbers(self, theta, name: str):
        k = self.layout.segment_offset(name)
        return theta[k : k + 3], theta[k + 3], theta[k + 4 : k + 7], theta[k + 7 : k + 10]

    def _point_position(self, theta, name: str):
        k = self.layout.point_offset(name)
        return theta[k : k + 3]

    def _states(self, q, theta, qdot=None, qddot=None, gravity=None) -> dict[str, _SegmentState]:
        """Every segment's frame; with ``qdot`` and ``qddot`` also its velocities and
        accelerations (the origin's minus ``gravity``, default theta's)."""
        moving = qdot is not None
        zero = ca.SX.zeros(3, 1)
        if gravity is None:
            gravity = theta[self.layout.gravity_offset : self.layout.gravity_offset + 3]
        ground = _SegmentState(ca.SX.eye(3), zero, zero, zero, -gravity, zero)
        states: dict[str, _SegmentState] = {}
        index = 0
        for segment in self.tree.segments:
            parent = ground if segment.parent is None else states[segment.parent]
            joint, _, _, _ = self._segment_numbers(theta, segment.name)
            offset = joint
            shift_rate, shift_acceleration = zero, zero
            rotation = parent.rotation
            omega, alpha = parent.omega, parent.alpha
            for dof in segment.dofs:
                if dof.kind is DofKind.TRANSLATION:
                    e = _unit(dof.axis)
                    offset = offset + e * q[index]
                    if moving:
                        shift_rate = shift_rate + e * qdot[index]
                        shift_acceleration = shift_acceleration + e * qddot[index]
                index += 1
            origin_local = ca.mtimes(parent.rotation, offset)
            origin = parent.origin + origin_local
            state = _SegmentState(rotation, origin)
            if moving:
                rate = ca.mtimes(parent.rotation, shift_rate)
                state.velocity = parent.velocity + ca.cross(parent.omega, origin_local) + rate
                state.acceleration = (
                    parent.acceleration
                    + ca.cross(parent.alpha, origin_local)
                    + ca.cross(parent.omega, ca.cross(parent.omega, origin_local))
                    + 2 * ca.cross(parent.omega, rate)
                    + ca.mtimes(parent.rotation, shift_acceleration)
                )
            index -= len(segment.dofs)
            for dof in segment.dofs:
                if dof.kind is DofKind.ROTATION:
                    if moving:
                        u = ca.mtimes(rotation, _unit(dof.axis))
                        alpha = alpha + u * qddot[index] + ca.cross(omega, u) * qdot[index]
                        omega = omega + u * qdot[index]
                    rotation = ca.mtimes(rotation, _rotation(str(dof.axis), q[index]))
                index += 1
            state.rotation = rotation
            state.omega, state.alpha = omega, alpha
            states[segment.name] = state
        return states

    def _inverse_dynamics(self, q, qdot, qddot, theta, gravity=None):
        states = self._states(q, theta, qdot, qddot, gravity)
        force: dict[str, ca.SX] = {}
        moment: dict[str, ca.SX] = {}  # about the segment's origin
        for segment in self.tree.segments:
            s = states[segment.name]
            _, mass, com, inertia = self._segment_numbers(theta, segment.name)
            arm = ca.mtimes(s.rotation, com)
            com_acceleration = (
                s.acceleration + ca.cross(s.alpha, arm) + ca.cross(s.omega, ca.cross(s.omega, arm))
            )
            f = mass * com_acceleration
            body_omega = ca.mtimes(s.rotation.T, s.omega)
            body_alpha = ca.mtimes(s.rotation.T, s.alpha)
            body_moment = inertia * body_alpha + ca.cross(body_omega, inertia * body_omega)
            force[segment.name] = f
            moment[segment.name] = ca.mtimes(s.rotation, body_moment) + ca.cross(arm, f)
        tau = [None] * self.nq
        offsets = np.cumsum([0] + [len(s.dofs) for s in self.tree.segments])
        for position in range(len(self.tree.segments) - 1, -1, -1):
            segment = self.tree.segments[position]
            s = states[segment.name]
            f, n = force[segment.name], moment[segment.name]
            parent_rotation = (
                states[segment.parent].rotation if segment.parent is not None else ca.SX.eye(3)
            )
            # the rotations' axes, frame by frame from the parent's
            rotation = parent_rotation
            index = int(offsets[position])
            for dof in segment.dofs:
                if dof.kind is DofKind.TRANSLATION:
                    tau[index] = ca.dot(ca.mtimes(parent_rotation, _unit(dof.axis)), f)
                else:
                    u = ca.mtimes(rotation, _unit(dof.axis))
                    tau[index] = ca.dot(u, n)
                    rotation = ca.mtimes(rotation, _rotation(str(dof.axis), q[index]))
                index += 1
            if segment.parent is not None:
                arm = s.origin - states[segment.parent].origin
                force[segment.parent] = force[segment.parent] + f
                moment[segment.parent] = moment[segment.parent] + n + ca.cross(arm, f)
        return ca.vertcat(*tau) if tau else ca.SX(0, 1)

    def _points(self, q, theta):
        states = self._states(q, theta)
        columns = []
        for name in self.point_names:
            s = states[self._point_segment[name]]
            columns.append(s.origin + ca.mtimes(s.rotation, self._point_position(theta, name)))
        return ca.horzcat(*columns) if columns else ca.SX(3, 0)

    # --- the functions ----------------------------------------------------------------------

    def _symbols(self, *names):
        return [ca.SX.sym(n, self.nq) for n in names] + [ca.SX.sym("theta", self.n_parameters)]

    @cached_property
    def inverse_dynamics(self) -> ca.Function:
        q, qdot, qddot, theta = self._symbols("q", "qdot", "qddot")
        return ca.Function(
            "inverse_dynamics",
            [q, qdot, qddot, theta],
            [self._inverse_dynamics(q, qdot, qddot, theta)],
            ["q", "qdot", "qddot", "theta"],
            ["tau"],
        )

    @cached_property
    def mass_matrix(self) -> ca.Function:
        q, qddot, theta = self._symbols("q", "qddot")
        tau = self._inverse_dynamics(q, ca.SX.zeros(self.nq), qddot, theta, ca.SX.zeros(3))
        return ca.Function(
            "mass_matrix", [q, theta], [ca.jacobian(tau, qddot)], ["q", "theta"], ["M"]
        )

    @cached_property
    def forward_dynamics(self) -> ca.Function:
        q, qdot, tau, theta = self._symbols("q", "qdot", "tau")
        bias = self._inverse_dynamics(q, qdot, ca.SX.zeros(self.nq), theta)
        qddot = ca.solve(self.mass_matrix(q, theta), tau - bias)
        return ca.Function(
            "forward_dynamics",
            [q, qdot, tau, theta],
            [qddot],
            ["q", "qdot", "tau", "theta"],
            ["qddot"],
        )

    @cached_property
    def marker_positions(self) -> ca.Function:
        q, theta = self._symbols("q")
        return ca.Function(
            "marker_positions", [q, theta], [self._points(q, theta)], ["q", "theta"], ["points"]
        )

    @cached_property
    def centre_of_mass(self) -> ca.Function:
        q, theta = self._symbols("q")
        states = self._states(q, theta)
        weighted, total = ca.SX.zeros(3, 1), 0
        for segment in self.tree.segments:
            s = states[segment.name]
            _, mass, com, _ = self._segment_numbers(theta, segment.name)
            weighted = weighted + mass * (s.origin + ca.mtimes(s.rotation, com))
            total = total + mass
        return ca.Function(
            "centre_of_mass", [q, theta], [weighted / total], ["q", "theta"], ["com"]
        )

    @cached_property
    def segment_frames(self) -> ca.Function:
        """(q, theta) -> every segment frame's 4x4 transform in the ground frame, stacked
        (4 n_segments x 4), in the tree's segment order."""
        q, theta = self._symbols("q")
        states = self._states(q, theta)
        blocks = [
            ca.vertcat(ca.horzcat(s.rotation, s.origin), ca.DM([[0, 0, 0, 1]]))
            for s in (states[segment.name] for segment in self.tree.segments)
        ]
        return ca.Function(
            "segment_frames", [q, theta], [ca.vertcat(*blocks)], ["q", "theta"], ["frames"]
        )

    def axis_rows(self, point_axes) -> ca.Function:
        """``(q, qdot, theta) -> (position, jacobian, bias)`` of chosen point axes, as
        :meth:`humoc.dynamics.ModelFunctions.axis_rows` with ``theta`` last."""
        q, qdot, theta = self._symbols("q", "qdot")
        states = self._states(q, theta)
        rows = []
        for name, axis in point_axes:
            s = states[self._point_segment[name]] if name in self._point_segment else None
            if s is None:
                self.point_index(name)  # raises KeyError with the known points
            point = s.origin + ca.mtimes(s.rotation, self._point_position(theta, name))
            rows.append(point[_AXIS_INDEX[str(axis)]])
        position = ca.vertcat(*rows) if rows else ca.SX(0, 1)
        jacobian = ca.jacobian(position, q)
        velocity = ca.mtimes(jacobian, qdot)
        bias = ca.mtimes(ca.jacobian(velocity, q), qdot)
        return ca.Function(
            "axis_rows",
            [q, qdot, theta],
            [position, jacobian, bias],
            ["q", "qdot", "theta"],
            ["position", "jacobian", "bias"],
        )

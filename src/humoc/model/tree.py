"""An immutable tree of rigid segments with their degrees of freedom, markers and contact points.

Builders (`gait3d.py`, `sts2d.py`) produce a :class:`SegmentTree`; the bioMod writer and the
dynamics layer read it. Nothing here is mutated after construction: a changed model is a new
tree (use :func:`dataclasses.replace`).

Conventions (SI units throughout):

* Every segment frame is parallel to its parent's at q = 0; with the pelvis level, all frames
  are parallel to the global frame: x anterior, y to the left, z up (a right-handed frame).
* A segment's joint is at ``joint_position`` in its parent's frame. Its translational DoFs come
  first, then the rotations in the order given (the Cardan sequence of eq. 2.32 is y, x, z:
  sagittal, frontal, transversal), as biorbd orders its generalized coordinates.
* Generalized coordinates are ordered segment by segment in the order of ``segments``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

Vector3 = tuple[float, float, float]

#: Standard gravity [m/s^2]: the default of every model, and the value used where no model
#: is at hand.
STANDARD_GRAVITY_M_S2 = 9.81
Bounds = tuple[float, float]


class Axis(StrEnum):
    X = "x"
    Y = "y"
    Z = "z"


class DofKind(StrEnum):
    TRANSLATION = "translation"
    ROTATION = "rotation"


class Side(StrEnum):
    """A side of the body (of a limb, a foot, a gait event); segment, marker and contact point
    names of a limb end in it (``thigh_left``, ``heel_right``)."""

    LEFT = "left"
    RIGHT = "right"


@dataclass(frozen=True)
class DegreeOfFreedom:
    """One generalized coordinate.

    Attributes:
        name: unique name, e.g. ``"hip_right_rotY"``.
        kind: translation [m] or rotation [rad] about/along ``axis`` of the parent frame
            (rotated by the preceding rotations of the same joint).
        position_bounds: [m] or [rad]; velocity_bounds: [m/s] or [rad/s].
        torque_bounds: actuator limits [N] or [N m]; ``None`` for an unactuated DoF.
        description: what the DoF is, in the thesis's words where it has them.
    """

    name: str
    kind: DofKind
    axis: Axis
    position_bounds: Bounds
    velocity_bounds: Bounds
    torque_bounds: Bounds | None
    description: str = ""

    @property
    def actuated(self) -> bool:
        return self.torque_bounds is not None

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "kind": str(self.kind),
            "axis": str(self.axis),
            "position_bounds": list(self.position_bounds),
            "velocity_bounds": list(self.velocity_bounds),
            "torque_bounds": None if self.torque_bounds is None else list(self.torque_bounds),
            "description": self.description,
        }


@dataclass(frozen=True)
class Segment:
    """A rigid body attached to its parent by a joint with zero or more DoFs.

    Attributes:
        name: unique segment name.
        parent: name of the parent segment; ``None`` for the root (attached to the ground).
        joint_position: joint (= segment frame origin) in the parent frame at q = 0 [m].
        dofs: the joint's DoFs, translations first, then rotations in Cardan order.
        mass_kg: mass [kg] (may be 0 for a massless frame).
        com: centre of mass in the segment frame [m].
        inertia: principal moments about the COM along the segment axes (Ixx, Iyy, Izz) [kg m^2].
    """

    name: str
    parent: str | None
    joint_position: Vector3
    dofs: tuple[DegreeOfFreedom, ...]
    mass_kg: float
    com: Vector3
    inertia: Vector3

    @property
    def translations(self) -> tuple[Axis, ...]:
        return tuple(d.axis for d in self.dofs if d.kind is DofKind.TRANSLATION)

    @property
    def rotations(self) -> tuple[Axis, ...]:
        return tuple(d.axis for d in self.dofs if d.kind is DofKind.ROTATION)


@dataclass(frozen=True)
class Marker:
    """A named point fixed in a segment frame [m] (a skin marker or a landmark).

    ``group`` tells what the point is for: ``"plug-in-gait"`` skin markers, ``"contact"``
    points, ``"support"`` force application points, ``"landmark"`` other anatomical points.
    """

    name: str
    segment: str
    position: Vector3
    group: str = "landmark"


@dataclass(frozen=True)
class ContactPoint:
    """A point that can make rigid contact with the environment, constrained along ``axes``."""

    name: str
    segment: str
    position: Vector3
    axes: tuple[Axis, ...] = (Axis.X, Axis.Y, Axis.Z)

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "segment": self.segment,
            "position_m": list(self.position),
            "axes": [str(a) for a in self.axes],
        }


@dataclass(frozen=True)
class SegmentTree:
    """A validated tree of segments with markers and contact points.

    Raises:
        ValueError: on duplicate names, a parent declared after its child or unknown, a point
            on an unknown segment, or a non-finite or negative inertial parameter. These are
            builder bugs, not user input, hence not :class:`humoc.errors.InputError`.
    """

    segments: tuple[Segment, ...]
    markers: tuple[Marker, ...] = ()
    contact_points: tuple[ContactPoint, ...] = ()
    gravity: Vector3 = (0.0, 0.0, -STANDARD_GRAVITY_M_S2)
    _index: dict = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        index: dict[str, int] = {}
        for position, segment in enumerate(self.segments):
            if segment.name in index:
                raise ValueError(f"duplicate segment name {segment.name!r}")
            if segment.parent is not None and segment.parent not in index:
                raise ValueError(
                    f"segment {segment.name!r}: parent {segment.parent!r} must come before it"
                )
            values = (segment.mass_kg, *segment.com, *segment.inertia, *segment.joint_position)
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"segment {segment.name!r} has a non-finite parameter")
            if segment.mass_kg < 0 or min(segment.inertia) < 0:
                raise ValueError(f"segment {segment.name!r} has negative mass or inertia")
            index[segment.name] = position
        names = [d.name for d in self.dofs]
        if len(set(names)) != len(names):
            raise ValueError("duplicate DoF names")
        points = [m.name for m in self.markers] + [c.name for c in self.contact_points]
        if len(set(points)) != len(points):
            raise ValueError("duplicate marker or contact point names")
        for point in (*self.markers, *self.contact_points):
            if point.segment not in index:
                raise ValueError(f"point {point.name!r} is on unknown segment {point.segment!r}")
        object.__setattr__(self, "_index", index)

    def segment(self, name: str) -> Segment:
        return self.segments[self._index[name]]

    def has_segment(self, name: str) -> bool:
        return name in self._index

    @property
    def dofs(self) -> tuple[DegreeOfFreedom, ...]:
        return tuple(d for s in self.segments for d in s.dofs)

    @property
    def dof_names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.dofs)

    @property
    def nq(self) -> int:
        return len(self.dofs)

    @property
    def total_mass_kg(self) -> float:
        return sum(s.mass_kg for s in self.segments)

    @property
    def gravity_m_s2(self) -> float:
        """The magnitude of the tree's gravity [m/s^2]."""
        return math.hypot(*self.gravity)

    def marker(self, name: str) -> Marker:
        for m in self.markers:
            if m.name == name:
                return m
        raise KeyError(name)

    def contact_point(self, name: str) -> ContactPoint:
        for c in self.contact_points:
            if c.name == name:
                return c
        raise KeyError(name)

    def chain(self, name: str) -> tuple[str, ...]:
        """Segment names from the root down to ``name``."""
        path = []
        current: str | None = name
        while current is not None:
            path.append(current)
            current = self.segment(current).parent
        return tuple(reversed(path))

    def dof_indices_affecting(self, segment: str) -> tuple[int, ...]:
        """Indices of the generalized coordinates that move ``segment`` (its chain's DoFs)."""
        chain = set(self.chain(segment))
        indices = []
        k = 0
        for s in self.segments:
            for _ in s.dofs:
                if s.name in chain:
                    indices.append(k)
                k += 1
        return tuple(indices)

"""Writes a :class:`SegmentTree` as an OpenSim model file (``.osim``, OpenSim 4 format).

The XML is written directly, so no OpenSim installation is needed to write it; OpenSim 4.6
loads it (``opensim.Model(path)``) with the same kinematics and inertia as biorbd's model of
the same tree. What maps to what:

* each segment is a ``Body`` with the segment's mass, centre of mass and inertia about the
  centre of mass (diagonal, along the segment axes), shown as its inertia ellipsoid;
* each segment's joint is a ``CustomJoint`` from a ``PhysicalOffsetFrame`` of the parent at
  ``joint_position`` (no rotation) to the body's own frame. Its ``SpatialTransform`` uses
  ``rotation1..3`` for the segment's rotational DoFs in their Cardan order (each about the
  axis of the frame turned by the rotations before it, as in the bioMod; unused rotation
  axes are constant zero) and ``translation1..3`` along the parent's x, y, z for its
  translational DoFs. OpenSim lists a CustomJoint's rotations before its translations, so a
  segment with both (the pelvis) becomes two joints: ``pelvis_translation`` (three
  translations) from the ground to a massless body ``pelvis_translation``, then ``pelvis``
  (three rotations) to the pelvis. A segment without DoFs hangs from its parent by a
  ``WeldJoint`` (``<segment>_weld``); the root (parent ``None``) hangs from ``ground``;
* each DoF is a ``Coordinate`` named as the DoF (the columns of humoc's ``.mot`` files),
  ranged by its position bounds [rad or m], not clamped, its default value 0 moved into the
  range (an inverse-kinematics model instead ranges and clamps its joint coordinates by the
  IK's bounds, ``clamp``, so that OpenSim's IK keeps them where humoc's IK does); the model's
  coordinate set lists them in humoc's order of generalized coordinates (Simbody's own
  mobility order may differ: address coordinates by name);
* every marker and every contact point is a ``Marker`` on its segment's body (contact points
  keep their names, e.g. ``heel_right``); no contact force elements are written: the
  reconstructed ground forces travel as external loads (``humoc.mocap.external_loads``);
* no actuators and no muscles: the model carries the skeleton's dynamics only.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from xml.etree import ElementTree

from humoc.model.tree import Axis, DegreeOfFreedom, DofKind, Segment, SegmentTree

#: The OpenSim document version written (4.6's own).
DOCUMENT_VERSION = "40600"
GROUND = "ground"
#: Suffix of the massless body that carries a segment's translations (the pelvis's).
TRANSLATION_SUFFIX = "_translation"

_UNIT = {Axis.X: (1.0, 0.0, 0.0), Axis.Y: (0.0, 1.0, 0.0), Axis.Z: (0.0, 0.0, 1.0)}
_ORDER = (Axis.X, Axis.Y, Axis.Z)


def _fmt(value: float) -> str:
    text = repr(float(value))
    return "0" if text in ("-0.0", "0.0") else text.removesuffix(".0")


def _vector(values) -> str:
    return " ".join(_fmt(v) for v in values)


def _child(parent: ElementTree.Element, tag: str, text: str | None = None, **attributes):
    element = ElementTree.SubElement(parent, tag, attributes)
    if text is not None:
        element.text = text
    return element


def joint_name(segment: Segment) -> str:
    """The joint's name: the DoFs' common prefix (``hip_right`` for ``hip_right_rotY``), or
    ``<segment>_weld`` for a segment without DoFs."""
    prefixes = {d.name.rsplit("_", 1)[0] for d in segment.dofs}
    if len(prefixes) == 1:
        return prefixes.pop()
    if not segment.dofs:
        return f"{segment.name}_weld"
    return f"{segment.name}_joint"


def _default_value(bounds: tuple[float, float]) -> float:
    low, high = bounds
    return min(max(0.0, low), high)


def _frame(parent: ElementTree.Element, name: str, socket: str, translation) -> None:
    frame = _child(parent, "PhysicalOffsetFrame", name=name)
    _child(frame, "socket_parent", socket)
    _child(frame, "translation", _vector(translation))
    _child(frame, "orientation", "0 0 0")


def _body_path(name: str | None) -> str:
    return f"/{GROUND}" if name is None else f"/bodyset/{name}"


def _joint_frames(joint: ElementTree.Element, segment: Segment) -> None:
    parent_name = GROUND if segment.parent is None else segment.parent
    _child(joint, "socket_parent_frame", f"{parent_name}_offset")
    _child(joint, "socket_child_frame", f"{segment.name}_offset")
    frames = _child(joint, "frames")
    _frame(frames, f"{parent_name}_offset", _body_path(segment.parent), segment.joint_position)
    _frame(frames, f"{segment.name}_offset", _body_path(segment.name), (0.0, 0.0, 0.0))


def _transform_axis(parent, name: str, axis, coordinate: str | None) -> None:
    element = _child(parent, "TransformAxis", name=name)
    _child(element, "coordinates", coordinate or "")
    _child(element, "axis", _vector(axis))
    if coordinate is None:
        _child(_child(element, "Constant", name="function"), "value", "0")
    else:
        _child(_child(element, "LinearFunction", name="function"), "coefficients", "1 0")


def _spatial_transform(joint: ElementTree.Element, dofs: tuple[DegreeOfFreedom, ...]) -> None:
    transform = _child(joint, "SpatialTransform")
    rotations = [d for d in dofs if d.kind is DofKind.ROTATION]
    used = [d.axis for d in rotations]
    # Unused rotation slots take the remaining axes so that the three stay independent.
    spare = [a for a in _ORDER if a not in used]
    for slot in range(3):
        if slot < len(rotations):
            axis, coordinate = rotations[slot].axis, rotations[slot].name
        else:
            axis, coordinate = spare.pop(0), None
        _transform_axis(transform, f"rotation{slot + 1}", _UNIT[axis], coordinate)
    translations = {d.axis: d.name for d in dofs if d.kind is DofKind.TRANSLATION}
    for slot, axis in enumerate(_ORDER):
        _transform_axis(transform, f"translation{slot + 1}", _UNIT[axis], translations.get(axis))


def _check_axes(segment: Segment) -> None:
    axes = [d.axis for d in segment.dofs if d.kind is DofKind.ROTATION]
    moves = [d.axis for d in segment.dofs if d.kind is DofKind.TRANSLATION]
    if len(set(axes)) != len(axes) or len(set(moves)) != len(moves):
        raise ValueError(
            f"segment {segment.name!r}: an OpenSim CustomJoint takes each axis once "
            f"(rotations {''.join(axes)}, translations {''.join(moves)})"
        )


def _custom_joint(
    joint_set,
    name: str,
    segment: Segment,
    dofs: tuple[DegreeOfFreedom, ...],
    clamp: Mapping[str, tuple[float, float]],
):
    """A CustomJoint moving ``segment`` by ``dofs`` (all rotations, or all translations: OpenSim
    lists a CustomJoint's rotations before its translations, humoc the other way round); the
    coordinates in ``clamp`` ranged by and clamped to its bounds."""
    joint = _child(joint_set, "CustomJoint", name=name)
    _joint_frames(joint, segment)
    coordinates = _child(joint, "coordinates")
    for dof in dofs:
        coordinate = _child(coordinates, "Coordinate", name=dof.name)
        bounds = tuple(clamp.get(dof.name, dof.position_bounds))
        _child(coordinate, "default_value", _fmt(_default_value(bounds)))
        _child(coordinate, "default_speed_value", "0")
        _child(coordinate, "range", _vector(bounds))
        _child(coordinate, "clamped", "true" if dof.name in clamp else "false")
        _child(coordinate, "locked", "false")
    _spatial_transform(joint, dofs)


def _translation_frame(segment: Segment) -> Segment:
    """The massless body carrying a segment's translations when it also rotates."""
    return Segment(
        name=f"{segment.name}{TRANSLATION_SUFFIX}",
        parent=segment.parent,
        joint_position=segment.joint_position,
        dofs=tuple(d for d in segment.dofs if d.kind is DofKind.TRANSLATION),
        mass_kg=0.0,
        com=(0.0, 0.0, 0.0),
        inertia=(0.0, 0.0, 0.0),
    )


def _split(segment: Segment) -> tuple[Segment, ...]:
    """``segment`` as OpenSim bodies: itself, preceded by its translation frame when it has
    both translations and rotations (the rotating body then hangs from that frame)."""
    translations = [d for d in segment.dofs if d.kind is DofKind.TRANSLATION]
    rotations = tuple(d for d in segment.dofs if d.kind is DofKind.ROTATION)
    if not translations or not rotations:
        return (segment,)
    frame = _translation_frame(segment)
    rotating = Segment(
        segment.name,
        frame.name,
        (0.0, 0.0, 0.0),
        rotations,
        segment.mass_kg,
        segment.com,
        segment.inertia,
    )
    return frame, rotating


def _joint(joint_set: ElementTree.Element, segment: Segment, clamp) -> None:
    if not segment.dofs:
        _joint_frames(_child(joint_set, "WeldJoint", name=joint_name(segment)), segment)
    elif segment.name.endswith(TRANSLATION_SUFFIX):
        _custom_joint(
            joint_set, f"{joint_name(segment)}{TRANSLATION_SUFFIX}", segment, segment.dofs, clamp
        )
    else:
        _custom_joint(joint_set, joint_name(segment), segment, segment.dofs, clamp)


def inertia_ellipsoid_radii(segment: Segment) -> tuple[float, float, float]:
    """Semi-axes [m] of the uniform solid ellipsoid with the segment's mass and principal
    moments (``I_x = m (b^2 + c^2) / 5`` and cyclic), at least 1 cm each."""
    ixx, iyy, izz = segment.inertia
    scale = 5.0 / (2.0 * segment.mass_kg)
    squares = (iyy + izz - ixx, ixx + izz - iyy, ixx + iyy - izz)
    return tuple(max(0.01, (scale * max(v, 0.0)) ** 0.5) for v in squares)


def _shape(body: ElementTree.Element, segment: Segment) -> None:
    """The display shape: the segment's inertia ellipsoid at its centre of mass (geometry only;
    the dynamics use the mass, centre of mass and inertia)."""
    frame = _child(_child(body, "components"), "PhysicalOffsetFrame", name=f"{segment.name}_com")
    geometry = _child(frame, "attached_geometry")
    ellipsoid = _child(geometry, "Ellipsoid", name=f"{segment.name}_shape")
    _child(ellipsoid, "radii", _vector(inertia_ellipsoid_radii(segment)))
    _child(_child(ellipsoid, "Appearance"), "opacity", "0.6")
    _child(frame, "socket_parent", "..")
    _child(frame, "translation", _vector(segment.com))
    _child(frame, "orientation", "0 0 0")


def _check_orderable(tree: SegmentTree) -> None:
    """The tree's DoF order must be the order OpenSim lists the coordinates in: joint by joint
    in segment order, translations before rotations within a joint."""
    ordered = [
        d.name
        for s in tree.segments
        for kind in (DofKind.TRANSLATION, DofKind.ROTATION)
        for d in s.dofs
        if d.kind is kind
    ]
    if tuple(ordered) != tree.dof_names:
        raise ValueError("a segment lists a rotation before a translation")


def osim_text(
    tree: SegmentTree,
    name: str = "humoc",
    clamp: Mapping[str, tuple[float, float]] | None = None,
) -> str:
    """The ``.osim`` XML of ``tree`` (format in the module doc). ``clamp``: bounds [rad or m]
    by DoF name for coordinates to be ranged by them and clamped (an inverse-kinematics
    model: OpenSim's IK then keeps them within the bounds, as humoc's IK does), their default
    value 0 moved into them.

    Raises:
        ValueError: a joint with an axis used twice for rotations or for translations, or more
            than three rotations (no single CustomJoint holds it); a ``clamp`` name that is no
            DoF of the tree, or bounds with the lower above the upper.
    """
    _check_orderable(tree)
    clamp = dict(clamp or {})
    unknown = sorted(set(clamp) - set(tree.dof_names))
    if unknown:
        raise ValueError(f"clamp names no DoF of the tree: {', '.join(unknown)}")
    for dof, (low, high) in clamp.items():
        if not low <= high:
            raise ValueError(f"clamp bounds of {dof}: lower {low} above upper {high}")
    document = ElementTree.Element("OpenSimDocument", Version=DOCUMENT_VERSION)
    model = _child(document, "Model", name=name)
    _child(model, "gravity", _vector(tree.gravity))
    _child(model, "length_units", "meters")
    _child(model, "force_units", "N")
    _child(model, "Ground", name=GROUND)
    for segment in tree.segments:
        _check_axes(segment)
    split = [body for segment in tree.segments for body in _split(segment)]
    bodies = _child(_child(model, "BodySet", name="bodyset"), "objects")
    for segment in split:
        body = _child(bodies, "Body", name=segment.name)
        if segment.mass_kg > 0:
            _shape(body, segment)
        _child(body, "mass", _fmt(segment.mass_kg))
        _child(body, "mass_center", _vector(segment.com))
        _child(body, "inertia", _vector((*segment.inertia, 0.0, 0.0, 0.0)))
    joints = _child(_child(model, "JointSet", name="jointset"), "objects")
    for segment in split:
        _joint(joints, segment, clamp)
    markers = _child(_child(model, "MarkerSet", name="markerset"), "objects")
    for point in (*tree.markers, *tree.contact_points):
        marker = _child(markers, "Marker", name=point.name)
        _child(marker, "socket_parent_frame", _body_path(point.segment))
        _child(marker, "location", _vector(point.position))
        _child(marker, "fixed", "true")
    ElementTree.indent(document, space="\t")
    body_text = ElementTree.tostring(document, encoding="unicode")
    return '<?xml version="1.0" encoding="UTF-8" ?>\n' + body_text + "\n"


def write_osim(
    tree: SegmentTree,
    path: str | Path,
    name: str = "humoc",
    clamp: Mapping[str, tuple[float, float]] | None = None,
) -> Path:
    """Write ``tree`` as an OpenSim model to ``path`` (parent folders are created);
    ``clamp`` as in :func:`osim_text`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(osim_text(tree, _model_name(name), clamp), encoding="utf-8")
    return path


def _model_name(name: str) -> str:
    """A model name OpenSim accepts (no spaces or slashes)."""
    cleaned = "".join(c if c.isalnum() or c in "-_." else "_" for c in name).strip("_")
    return cleaned or "humoc"

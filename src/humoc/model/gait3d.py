"""The 3D whole-body gait model (thesis §2.3, §5.1, Appendix B) and its prosthetic variant.

Sixteen segments in a tree rooted at the pelvis: pelvis, mid trunk, upper trunk, head, and on
each side thigh, shank, foot, upper arm, forearm, hand. The 34 DoFs are those of Appendix B in
its order: pelvis (3 translations, then tilt rotY, roll rotX, yaw rotZ), hips (3), knees (1),
ankles (3), middle trunk (3, at the lumbo-sacral joint), shoulders (3), elbows (1), head (3, at
the cervicale). The xiphoid and the wrists are rigid in this DoF set. Rotations use the Cardan
sequence y-x-z of eq. (2.32).

At q = 0 the model stands upright with the arms hanging, and every segment frame is parallel
to the pelvis frame (x anterior, y left, z up). With this choice the signs of Table B.1 hold on
both sides: positive rotY moves a hanging segment backwards (hip extension, knee flexion,
elbow extension), positive rotX moves it to the left (right-hip adduction, left-hip abduction).
The thesis's segment frames have z' along each segment toward its distal joint; ours differ
from those by a fixed rotation per segment, which changes no DoF value.

Each foot is a rigid triangle of the contact points Heel, Hallux and Meta5 (Fig. 2.4): the heel
lies under the ankle at the foot height, the hallux at the foot length ahead of it, Meta5 at
``meta5_position`` of the foot length and half the forefoot width to the lateral side.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping

from humoc.anthropometry import SegmentParameters, SegmentTable, Subject, segment_table
from humoc.errors import InputError
from humoc.model.human import BodyProportions, HumanModel, ModelKind
from humoc.model.plug_in_gait import plug_in_gait_markers
from humoc.model.tree import (
    Axis,
    ContactPoint,
    DegreeOfFreedom,
    DofKind,
    Marker,
    Segment,
    SegmentTree,
    Side,
)
from humoc.options import choice

#: The sides in declaration (and DoF) order.
SIDES = (Side.RIGHT, Side.LEFT)
_SIDE_SIGN = {Side.RIGHT: -1.0, Side.LEFT: 1.0}  # y of the left side is positive

#: Table B.1 position bounds, in Appendix B's order: (joint, dof, min, max, description).
TABLE_B1: tuple[tuple[str, str, float, float, str], ...] = (
    ("pelvis", "transX", -2.0, 2.0, "Pelvis translation in forward direction [m]"),
    ("pelvis", "transY", -0.2, 0.2, "Pelvis translation in lateral direction [m]"),
    ("pelvis", "transZ", 0.7, 1.0, "Pelvis translation in vertical direction [m]"),
    ("pelvis", "rotY", -0.3, 0.2, "Pelvis tilt [rad]"),
    ("pelvis", "rotX", -0.3, 0.3, "Pelvis roll [rad]"),
    ("pelvis", "rotZ", -0.5, 0.5, "Pelvis yaw [rad]"),
    ("hip_right", "rotY", -0.8, 0.6, "Right hip flexion/extension [rad]"),
    ("hip_right", "rotX", -0.7, 0.4, "Right hip abduction/adduction [rad]"),
    ("hip_right", "rotZ", -0.6, 0.3, "Right hip outer/inner rotation [rad]"),
    ("hip_left", "rotY", -0.8, 0.6, "Left hip flexion/extension [rad]"),
    ("hip_left", "rotX", -0.4, 0.7, "Left hip adduction/abduction [rad]"),
    ("hip_left", "rotZ", -0.3, 0.6, "Left hip inner/outer rotation [rad]"),
    ("knee_right", "rotY", 0.03, 1.2, "Right knee extension/flexion [rad]"),
    ("knee_left", "rotY", 0.03, 1.2, "Left knee extension/flexion [rad]"),
    ("ankle_right", "rotY", -0.4, 0.4, "Right ankle dorsal/plantar flexion [rad]"),
    ("ankle_right", "rotX", -0.3, 0.3, "Right ankle valgus/varus [rad]"),
    ("ankle_right", "rotZ", -0.3, 0.3, "Right ankle outer/inner rotation [rad]"),
    ("ankle_left", "rotY", -0.4, 0.4, "Left ankle dorsal/plantar flexion [rad]"),
    ("ankle_left", "rotX", -0.3, 0.3, "Left ankle varus/valgus [rad]"),
    ("ankle_left", "rotZ", -0.3, 0.3, "Left ankle inner/outer rotation [rad]"),
    ("middle_trunk", "rotY", -0.3, 0.15, "Middle trunk tilt [rad]"),
    ("middle_trunk", "rotX", -0.25, 0.25, "Middle trunk roll [rad]"),
    ("middle_trunk", "rotZ", -0.7, 0.7, "Middle trunk yaw [rad]"),
    ("shoulder_right", "rotY", -0.5, 0.8, "Right shoulder flexion/extension [rad]"),
    ("shoulder_right", "rotX", -0.7, -0.1, "Right shoulder abduction/adduction [rad]"),
    ("shoulder_right", "rotZ", -0.1, 0.8, "Right shoulder horizontal ext./flex. [rad]"),
    ("shoulder_left", "rotY", -0.5, 0.8, "Left shoulder flexion/extension [rad]"),
    ("shoulder_left", "rotX", 0.1, 0.7, "Left shoulder adduction/abduction [rad]"),
    ("shoulder_left", "rotZ", -0.8, 0.1, "Left shoulder horizontal flex./ext. [rad]"),
    ("elbow_right", "rotY", -1.2, -0.2, "Right elbow flexion/extension [rad]"),
    ("elbow_left", "rotY", -1.2, -0.2, "Left elbow flexion/extension [rad]"),
    ("head", "rotY", -0.8, 0.8, "Head tilt [rad]"),
    ("head", "rotX", -0.8, 0.8, "Head roll [rad]"),
    ("head", "rotZ", -0.8, 0.8, "Head yaw [rad]"),
)

#: Table B.2: every velocity bound is +-10 m/s or rad/s.
VELOCITY_LIMIT = 10.0
#: Table B.3: every actuated rotational DoF is bounded by +-50 N m; the pelvis is unactuated.
THESIS_TORQUE_LIMIT_NM = 50.0

#: Joints made rigid in the prosthetic variant of §5.1 (the arms were not recorded).
PROSTHETIC_RIGID_JOINTS: tuple[str, ...] = ("head", "shoulder", "elbow")

#: Joint name -> the segment it moves.
_JOINT_SEGMENT = {
    "pelvis": "pelvis",
    "middle_trunk": "mid_trunk",
    "head": "head",
    **{f"hip_{s}": f"thigh_{s}" for s in SIDES},
    **{f"knee_{s}": f"shank_{s}" for s in SIDES},
    **{f"ankle_{s}": f"foot_{s}" for s in SIDES},
    **{f"shoulder_{s}": f"upper_arm_{s}" for s in SIDES},
    **{f"elbow_{s}": f"forearm_{s}" for s in SIDES},
}


def _joint_kind(joint: str) -> str:
    """``"shoulder_right"`` -> ``"shoulder"``."""
    for side in SIDES:
        if joint.endswith("_" + side):
            return joint[: -len(side) - 1]
    return joint


def _dofs_by_segment(
    torque_limit_nm: float, rigid_joints: frozenset[str]
) -> dict[str, tuple[DegreeOfFreedom, ...]]:
    grouped: dict[str, list[DegreeOfFreedom]] = {}
    for joint, dof, low, high, description in TABLE_B1:
        if _joint_kind(joint) in rigid_joints or joint in rigid_joints:
            continue
        translation = dof.startswith("trans")
        actuated = joint != "pelvis"
        grouped.setdefault(_JOINT_SEGMENT[joint], []).append(
            DegreeOfFreedom(
                name=f"{joint}_{dof}",
                kind=DofKind.TRANSLATION if translation else DofKind.ROTATION,
                axis=Axis(dof[-1].lower()),
                position_bounds=(low, high),
                velocity_bounds=(-VELOCITY_LIMIT, VELOCITY_LIMIT),
                torque_bounds=(-torque_limit_nm, torque_limit_nm) if actuated else None,
                description=description,
            )
        )
    return {segment: tuple(dofs) for segment, dofs in grouped.items()}


def _along_z(params: SegmentParameters, direction: float, factor: float = 1.0):
    """Mass, COM and inertia of a segment lying along +-z from its frame origin."""
    mass = params.mass_kg * factor
    inertia = tuple(i * factor for i in params.inertia_kgm2)
    return mass, (0.0, 0.0, direction * params.com_m), inertia


def _foot_body(params: SegmentParameters, foot_height: float, factor: float = 1.0):
    """Mass, COM and inertia of a foot lying along +x with the sole ``foot_height`` below.

    The longitudinal radius belongs to the foot's long axis x'; the sagittal and transversal
    radii go to y' and z' (a cyclic relabelling of the z'-along-segment convention).
    """
    sag, trans, long_ = params.inertia_kgm2
    mass = params.mass_kg * factor
    return (
        mass,
        (params.com_m, 0.0, -0.5 * foot_height),
        (
            long_ * factor,
            sag * factor,
            trans * factor,
        ),
    )


def foot_contact_points(
    side: Side, segment: str, length: float, foot_height: float, proportions: BodyProportions
) -> tuple[ContactPoint, ...]:
    """Heel, Hallux and Meta5 of one foot in its segment frame (origin at the ankle) [m]."""
    lateral = _SIDE_SIGN[side]  # +y is lateral for the left foot, medial for the right
    half_width = 0.5 * proportions.foot_width_ratio * length
    return (
        ContactPoint(f"heel_{side}", segment, (0.0, 0.0, -foot_height)),
        ContactPoint(
            f"hallux_{side}", segment, (length, -lateral * 0.25 * half_width, -foot_height)
        ),
        ContactPoint(
            f"meta5_{side}",
            segment,
            (proportions.meta5_position * length, lateral * half_width, -foot_height),
        ),
    )


def _build_tree(
    table: SegmentTable,
    proportions: BodyProportions,
    dofs: Mapping[str, tuple[DegreeOfFreedom, ...]],
    side_overrides: Mapping[tuple[str, str], SegmentParameters],
) -> SegmentTree:
    height = table.subject.height_m
    _, hjc_half, _ = proportions.hip_joint_centre_from_mid_asis(height)
    shoulder_half = 0.5 * proportions.shoulder_width * height
    foot_height = table.foot_height_m

    def params(name: str, side: Side | None = None) -> SegmentParameters:
        if side is not None and (side, name) in side_overrides:
            return side_overrides[(side, name)]
        return table[name]

    def seg(name, parent, joint, body):
        mass, com, inertia = body
        return Segment(name, parent, joint, dofs.get(name, ()), mass, com, inertia)

    pelvis, mid, upper, head = (params(n) for n in ("pelvis", "mid_trunk", "upper_trunk", "head"))
    segments = [seg("pelvis", None, (0.0, 0.0, 0.0), _along_z(pelvis, +1))]
    for side in SIDES:
        sign = _SIDE_SIGN[side]
        segments.append(
            seg(
                f"thigh_{side}",
                "pelvis",
                (0.0, sign * hjc_half, 0.0),
                _along_z(params("thigh", side), -1),
            )
        )

    def below(name: str, parent: str, side: Side, body) -> Segment:
        """A segment hanging from the distal end of its parent ``parent`` on ``side``."""
        return seg(
            f"{name}_{side}", f"{parent}_{side}", (0.0, 0.0, -params(parent, side).length_m), body
        )

    # Declaration order is DoF order: Appendix B lists all thighs, then shanks, then feet.
    segments += [below("shank", "thigh", s, _along_z(params("shank", s), -1)) for s in SIDES]
    segments += [
        below("foot", "shank", s, _foot_body(params("foot", s), foot_height)) for s in SIDES
    ]
    segments.append(seg("mid_trunk", "pelvis", (0.0, 0.0, pelvis.length_m), _along_z(mid, +1)))
    segments.append(seg("upper_trunk", "mid_trunk", (0.0, 0.0, mid.length_m), _along_z(upper, +1)))
    shoulder_z = proportions.shoulder_height * upper.length_m
    segments += [
        seg(
            f"upper_arm_{s}",
            "upper_trunk",
            (0.0, _SIDE_SIGN[s] * shoulder_half, shoulder_z),
            _along_z(params("upper_arm", s), -1),
        )
        for s in SIDES
    ]
    segments += [
        below("forearm", "upper_arm", s, _along_z(params("forearm", s), -1)) for s in SIDES
    ]
    segments.append(seg("head", "upper_trunk", (0.0, 0.0, upper.length_m), _along_z(head, +1)))
    segments += [below("hand", "forearm", s, _along_z(params("hand", s), -1)) for s in SIDES]

    contacts: list[ContactPoint] = []
    for side in SIDES:
        contacts.extend(
            foot_contact_points(
                side, f"foot_{side}", params("foot", side).length_m, foot_height, proportions
            )
        )
    landmarks = [
        Marker("hip_joint_centre_right", "pelvis", (0.0, -hjc_half, 0.0)),
        Marker("hip_joint_centre_left", "pelvis", (0.0, hjc_half, 0.0)),
        Marker("lumbo_sacral", "mid_trunk", (0.0, 0.0, 0.0)),
        Marker("xiphoid", "upper_trunk", (0.0, 0.0, 0.0)),
        Marker("cervicale", "head", (0.0, 0.0, 0.0)),
        Marker("vertex", "head", (0.0, 0.0, head.length_m)),
    ]
    markers = tuple(landmarks) + plug_in_gait_markers(table, proportions, side_overrides)
    return SegmentTree(segments=tuple(segments), markers=markers, contact_points=tuple(contacts))


def build_gait_model(
    subject: Subject,
    *,
    table: SegmentTable | None = None,
    proportions: BodyProportions | None = None,
    torque_limit_nm: float = THESIS_TORQUE_LIMIT_NM,
    side_segments: Mapping[tuple[str, str], SegmentParameters] | None = None,
) -> HumanModel:
    """The 34-DoF whole-body gait model of §5.1 for ``subject``.

    Args:
        subject: sex, height [m], mass [kg], age group.
        table: segment parameters; default :func:`humoc.anthropometry.segment_table`.
        proportions: geometry the thesis does not tabulate; default :class:`BodyProportions`.
        torque_limit_nm: symmetric joint-torque bound of Table B.3 [N m]; the thesis's 50 N m
            can be infeasible for heavy subjects.
        side_segments: parameters of one side's bilateral segment, keyed ``(side, name)``
            (e.g. ``("left", "thigh")``), for a subject measured asymmetric; the table's
            entry stands for the other side.
    """
    table = table or segment_table(subject)
    proportions = proportions or BodyProportions()
    _check_positive("torque_limit_nm", torque_limit_nm)
    side_segments = dict(side_segments or {})
    for side, name in side_segments:
        if side not in SIDES or name not in table.segments:
            raise InputError(
                "side_segments",
                f"unknown side or segment {(side, name)!r}",
                "e.g. ('left', 'thigh')",
            )
    dofs = _dofs_by_segment(torque_limit_nm, frozenset())
    tree = _build_tree(table, proportions, dofs, side_segments)
    return HumanModel(ModelKind.GAIT3D, subject, table, tree, proportions)


def _prosthesis_arguments(
    side: Side | str, prosthetic_shank, rigid_joints: Iterable[str]
) -> tuple[Side, SegmentParameters, frozenset[str]]:
    """The checked side, shank parameters and rigid joints of a prosthetic variant."""
    side = choice(Side, side, "side")
    if not isinstance(prosthetic_shank, SegmentParameters):
        prosthetic_shank = SegmentParameters.from_mapping(prosthetic_shank, "prosthetic shank")
    return side, prosthetic_shank, _checked_rigid_joints(rigid_joints)


def _checked_rigid_joints(rigid_joints: Iterable[str]) -> frozenset[str]:
    rigid = frozenset(rigid_joints)
    known = {_joint_kind(j) for j in _JOINT_SEGMENT} | set(_JOINT_SEGMENT)
    unknown = sorted(rigid - known)
    if unknown or "pelvis" in rigid:
        raise InputError(
            "rigid_joints",
            f"cannot make {', '.join(unknown) or 'pelvis'} rigid",
            f"use joint kinds among {', '.join(sorted(known - {'pelvis'}))}",
        )
    return rigid


def _frozen_segments(rigid: frozenset[str]) -> set[str]:
    return {
        segment
        for joint, segment in _JOINT_SEGMENT.items()
        if joint in rigid or _joint_kind(joint) in rigid
    }


def joints_without_observed_dofs(model: HumanModel, locked_dofs: Iterable[str]) -> tuple[str, ...]:
    """The joints of ``model`` (not the pelvis) all of whose DoFs are in ``locked_dofs``, the
    DoFs an inverse kinematics held because no marker sees them (``locked_dofs`` of
    :class:`humoc.mocap.InverseKinematicsResult`): the joints to make rigid."""
    locked = set(locked_dofs)
    by_segment = {s.name: s for s in model.tree.segments}
    out = []
    for joint, segment in _JOINT_SEGMENT.items():
        dofs = by_segment[segment].dofs if segment in by_segment else ()
        if joint != "pelvis" and dofs and all(d.name in locked for d in dofs):
            out.append(joint)
    return tuple(out)


def with_rigid_joints(model: HumanModel, rigid_joints: Iterable[str]) -> HumanModel:
    """``model`` (a 34-DoF gait model or a variant of it) with the DoFs of ``rigid_joints``
    removed: those joints frozen at q = 0, everything else unchanged. ``rigid_joints``: joint
    kinds (``head``, ``shoulder``, ``elbow``, ...) or joint names (``elbow_left``); not the
    pelvis. For a recording without arm and head markers (thesis §5.1: arms and head rigid)."""
    rigid = _checked_rigid_joints(rigid_joints)
    frozen = _frozen_segments(rigid)
    segments = tuple(
        dataclasses.replace(s, dofs=()) if s.name in frozen else s for s in model.tree.segments
    )
    tree = dataclasses.replace(model.tree, segments=segments)
    notes = (f"rigid joints: {', '.join(sorted(rigid))}",)
    return dataclasses.replace(model, tree=tree, notes=model.notes + notes)


def build_prosthetic_model(
    subject: Subject,
    prosthetic_shank: SegmentParameters,
    *,
    side: Side | str = Side.LEFT,
    rigid_joints: Iterable[str] = PROSTHETIC_RIGID_JOINTS,
    table: SegmentTable | None = None,
    proportions: BodyProportions | None = None,
    torque_limit_nm: float = THESIS_TORQUE_LIMIT_NM,
) -> HumanModel:
    """The prosthetic-gait variant of §5.1: one shank replaced by measured parameters.

    Table 5.3 gives one rigid body per prosthesis, 0.41 m long: we read it as the shank
    (knee to ankle, with the knee mechanism), and keep the foot's regression parameters for
    the carbon foot and shoe so the contact triangle is unchanged. The head, shoulder and elbow
    joints are rigid (arms fixed to the upper trunk): 34 - 3 - 6 - 2 = 23 DoFs. The thesis
    states 25 DoFs for this model; 25 is the count with the neck and shoulders rigid but the
    elbows free (pass ``rigid_joints=("head", "shoulder")``). See docs/models.md.

    Args:
        prosthetic_shank: measured shank parameters, e.g. ``PROSTHETIC_SHANKS["transfem-gen1"]``.
        side: the prosthetic side, a :class:`Side` or its value: ``"left"`` (the thesis's
            amputated side) or ``"right"``.
        rigid_joints: joint kinds (``head``, ``shoulder``, ``elbow``, ``hip``, ...) or joint names
            (``elbow_left``) to make rigid.
    """
    side, prosthetic_shank, rigid = _prosthesis_arguments(side, prosthetic_shank, rigid_joints)
    _check_positive("torque_limit_nm", torque_limit_nm)
    table = table or segment_table(subject)
    proportions = proportions or BodyProportions()
    dofs = _dofs_by_segment(torque_limit_nm, rigid)
    tree = _build_tree(table, proportions, dofs, {(side, "shank"): prosthetic_shank})
    notes = (
        f"{side} shank replaced by measured parameters "
        f"(mass {prosthetic_shank.mass_kg} kg, length {prosthetic_shank.length_m} m)",
        f"rigid joints: {', '.join(sorted(rigid))}",
    )
    return HumanModel(ModelKind.PROSTHETIC3D, subject, table, tree, proportions, notes)


def _check_positive(field: str, value: float) -> None:
    if not value > 0:
        raise InputError(field, f"must be positive, got {value!r}")


def prosthetic_variant(
    model: HumanModel,
    prosthetic_shank: SegmentParameters,
    *,
    side: Side | str = Side.LEFT,
    rigid_joints: Iterable[str] = PROSTHETIC_RIGID_JOINTS,
) -> HumanModel:
    """The §5.1 prosthetic variant of an already built (e.g. scaled) 34-DoF gait model.

    As :func:`build_prosthetic_model`, but from ``model``'s own tree: the DoFs of
    ``rigid_joints`` are removed (those joints frozen at q = 0) and the ``side`` shank takes the
    mass, COM distance from the knee and inertia of ``prosthetic_shank`` (Table 5.3). The joint
    positions, markers and contact points stay those of ``model``: the knee-ankle distance is
    the subject's (the prosthesis is fitted to the leg's length), not the table's 0.41 m.
    """
    side, prosthetic_shank, rigid = _prosthesis_arguments(side, prosthetic_shank, rigid_joints)
    shank = f"shank_{side}"
    mass, com, inertia = _along_z(prosthetic_shank, -1)
    segments = tuple(
        dataclasses.replace(s, mass_kg=mass, com=com, inertia=inertia) if s.name == shank else s
        for s in model.tree.segments
    )
    replaced = dataclasses.replace(
        model,
        kind=ModelKind.PROSTHETIC3D,
        tree=dataclasses.replace(model.tree, segments=segments),
        notes=model.notes
        + (
            f"{side} shank inertia replaced by measured parameters "
            f"(mass {prosthetic_shank.mass_kg} kg, COM {prosthetic_shank.com_m} m below the knee)",
        ),
    )
    return with_rigid_joints(replaced, rigid)

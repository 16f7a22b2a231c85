"""The planar 8-DoF sit-to-stand model of thesis §6.1 (Fig. 6.1).

Left and right limbs are merged into one segment each with twice the mass and inertia; the
feet are the root, fixed to the ground, so every DoF is a rotation about y (sagittal plane,
x anterior, z up). From the feet up: ankle, knee, hip, lumbo-sacral joint, xiphoid, cervicale,
shoulder and elbow, the eight actuated joints of §6.1. The hands are rigid on the forearms.

At q = 0 the model stands upright with the arms hanging (the end pose of the transfer phase,
§6.2.1); each segment frame is parallel to the ground frame. The shank and thigh are walked
from the ankle upward, so their frames sit at their distal anatomical joint and their COMs at
``length - d_com`` from it. Positive angles tilt the segment above a joint forwards for the
leg and trunk chain (ankle dorsiflexion, knee extension backwards = negative), and move a
hanging arm backwards.

Named points: ``chair_contact`` under the pelvis (the ischial support, constrained along x and
z), and the support-force application points of §6.4: ``support_mid_trunk`` (mid-trunk origin),
``support_knee`` (the knee joint centre) and ``support_forearm`` (0.2 m from the elbow towards
the wrist).
"""

from __future__ import annotations

from humoc.anthropometry import SegmentTable, Subject, segment_table
from humoc.errors import InputError
from humoc.model.human import BodyProportions, HumanModel, ModelKind
from humoc.model.tree import (
    Axis,
    ContactPoint,
    DegreeOfFreedom,
    DofKind,
    Marker,
    Segment,
    SegmentTree,
)

#: Distance of the forearm support point from the elbow (§6.4.1) [m].
FOREARM_SUPPORT_DISTANCE_M = 0.2

#: (joint, segment it moves, position bounds [rad], torque bound [N m], description).
#: The thesis gives no bounds for this model; these admit sitting (knee about -1.9 rad, hip
#: about +1.6 rad) and upright standing, and torques well above those of Fig. 6.7.
STS_JOINTS: tuple[tuple[str, str, tuple[float, float], float, str], ...] = (
    ("ankle", "shank", (-0.6, 0.8), 250.0, "ankle dorsal(+)/plantar(-) flexion"),
    ("knee", "thigh", (-2.4, 0.05), 400.0, "knee extension(+)/flexion(-)"),
    ("hip", "pelvis", (-0.1, 2.4), 400.0, "hip flexion(+)/extension(-)"),
    ("lumbo_sacral", "mid_trunk", (-0.8, 0.8), 250.0, "lumbo-sacral flexion(+)/extension(-)"),
    ("xiphoid", "upper_trunk", (-0.6, 0.6), 200.0, "xiphoid flexion(+)/extension(-)"),
    ("cervicale", "head", (-0.8, 0.8), 50.0, "cervicale flexion(+)/extension(-)"),
    ("shoulder", "upper_arm", (-3.0, 1.0), 100.0, "shoulder flexion(-)/extension(+)"),
    ("elbow", "forearm", (-2.6, 0.0), 100.0, "elbow flexion(-)"),
)
VELOCITY_LIMIT = 10.0


def build_sts_model(
    subject: Subject,
    *,
    table: SegmentTable | None = None,
    proportions: BodyProportions | None = None,
) -> HumanModel:
    """The planar 8-DoF sit-to-stand model of §6.1 for ``subject`` (usually elderly)."""
    table = table or segment_table(subject)
    proportions = proportions or BodyProportions()
    p = {name: table[name] for name in table.segments}
    if p["forearm"].length_m <= FOREARM_SUPPORT_DISTANCE_M:
        raise InputError(
            "forearm", f"{p['forearm'].length_m:.3f} m is shorter than the 0.2 m support distance"
        )
    dofs = {
        segment: (
            DegreeOfFreedom(
                name=f"{joint}_rotY",
                kind=DofKind.ROTATION,
                axis=Axis.Y,
                position_bounds=bounds,
                velocity_bounds=(-VELOCITY_LIMIT, VELOCITY_LIMIT),
                torque_bounds=(-torque, torque),
                description=description,
            ),
        )
        for joint, segment, bounds, torque, description in STS_JOINTS
    }

    def body(name, *, up: bool, reversed_: bool = False, factor: float = 1.0):
        params = p[name]
        com = params.length_m - params.com_m if reversed_ else params.com_m
        return (
            params.mass_kg * factor,
            (0.0, 0.0, com if up else -com),
            tuple(i * factor for i in params.inertia_kgm2),
        )

    def seg(name, parent, joint, mass_com_inertia):
        mass, com, inertia = mass_com_inertia
        return Segment(name, parent, joint, dofs.get(name, ()), mass, com, inertia)

    foot = p["foot"]
    foot_height = table.foot_height_m
    sag, trans, long_ = foot.inertia_kgm2
    feet = Segment(
        "feet",
        None,
        (0.0, 0.0, foot_height),
        (),
        2 * foot.mass_kg,
        (foot.com_m, 0.0, -0.5 * foot_height),
        (2 * long_, 2 * sag, 2 * trans),
    )
    segments = (
        feet,
        seg("shank", "feet", (0.0, 0.0, 0.0), body("shank", up=True, reversed_=True, factor=2)),
        seg(
            "thigh",
            "shank",
            (0.0, 0.0, p["shank"].length_m),
            body("thigh", up=True, reversed_=True, factor=2),
        ),
        seg("pelvis", "thigh", (0.0, 0.0, p["thigh"].length_m), body("pelvis", up=True)),
        seg("mid_trunk", "pelvis", (0.0, 0.0, p["pelvis"].length_m), body("mid_trunk", up=True)),
        seg(
            "upper_trunk",
            "mid_trunk",
            (0.0, 0.0, p["mid_trunk"].length_m),
            body("upper_trunk", up=True),
        ),
        seg("head", "upper_trunk", (0.0, 0.0, p["upper_trunk"].length_m), body("head", up=True)),
        seg(
            "upper_arm",
            "upper_trunk",
            (0.0, 0.0, proportions.shoulder_height * p["upper_trunk"].length_m),
            body("upper_arm", up=False, factor=2),
        ),
        seg(
            "forearm",
            "upper_arm",
            (0.0, 0.0, -p["upper_arm"].length_m),
            body("forearm", up=False, factor=2),
        ),
        seg(
            "hand", "forearm", (0.0, 0.0, -p["forearm"].length_m), body("hand", up=False, factor=2)
        ),
    )
    height = subject.height_m
    chair = (
        -proportions.chair_contact_behind_hip * height,
        0.0,
        -proportions.chair_contact_below_hip * height,
    )
    markers = (
        Marker("heel", "feet", (0.0, 0.0, -foot_height), "landmark"),
        Marker("toe", "feet", (foot.length_m, 0.0, -foot_height), "landmark"),
        Marker("ankle", "feet", (0.0, 0.0, 0.0), "landmark"),
        Marker("hip", "pelvis", (0.0, 0.0, 0.0), "landmark"),
        Marker("shoulder", "upper_arm", (0.0, 0.0, 0.0), "landmark"),
        Marker("elbow", "forearm", (0.0, 0.0, 0.0), "landmark"),
        Marker("wrist", "hand", (0.0, 0.0, 0.0), "landmark"),
        Marker("vertex", "head", (0.0, 0.0, p["head"].length_m), "landmark"),
        Marker("support_mid_trunk", "mid_trunk", (0.0, 0.0, 0.0), "support"),
        Marker("support_knee", "thigh", (0.0, 0.0, 0.0), "support"),
        Marker("support_forearm", "forearm", (0.0, 0.0, -FOREARM_SUPPORT_DISTANCE_M), "support"),
    )
    contacts = (ContactPoint("chair_contact", "pelvis", chair, (Axis.X, Axis.Z)),)
    tree = SegmentTree(segments=segments, markers=markers, contact_points=contacts)
    notes = ("left and right limbs merged: leg and arm segments carry twice the mass and inertia",)
    return HumanModel(ModelKind.STS2D, subject, table, tree, proportions, notes)

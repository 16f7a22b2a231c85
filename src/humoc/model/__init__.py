"""Multibody human models: immutable segment trees, their builders and the bioMod writer."""

from humoc.model.biomod import biomod_text, write_biomod
from humoc.model.gait3d import (
    PROSTHETIC_RIGID_JOINTS,
    TABLE_B1,
    build_gait_model,
    build_prosthetic_model,
    joints_without_observed_dofs,
    prosthetic_variant,
    with_rigid_joints,
)
from humoc.model.human import BodyProportions, HumanModel, ModelKind
from humoc.model.plug_in_gait import PLUG_IN_GAIT_FULL_BODY
from humoc.model.sts2d import build_sts_model
from humoc.model.tree import (
    STANDARD_GRAVITY_M_S2,
    Axis,
    ContactPoint,
    DegreeOfFreedom,
    DofKind,
    Marker,
    Segment,
    SegmentTree,
    Side,
)

__all__ = [
    "PLUG_IN_GAIT_FULL_BODY",
    "PROSTHETIC_RIGID_JOINTS",
    "STANDARD_GRAVITY_M_S2",
    "TABLE_B1",
    "Axis",
    "BodyProportions",
    "ContactPoint",
    "DegreeOfFreedom",
    "DofKind",
    "HumanModel",
    "Marker",
    "ModelKind",
    "Segment",
    "SegmentTree",
    "Side",
    "biomod_text",
    "build_gait_model",
    "build_prosthetic_model",
    "joints_without_observed_dofs",
    "prosthetic_variant",
    "with_rigid_joints",
    "build_sts_model",
    "write_biomod",
]

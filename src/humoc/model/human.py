"""The human model handed to the other layers: subject, segment table and segment tree together."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from humoc.anthropometry import SegmentTable, Subject
from humoc.model.tree import SegmentTree


class ModelKind(StrEnum):
    GAIT3D = "gait3d"
    PROSTHETIC3D = "prosthetic3d"
    STS2D = "sts2d"


@dataclass(frozen=True)
class BodyProportions:
    """Geometry the thesis does not tabulate, as fractions of body height unless stated.

    Attributes:
        pelvis_width: inter-ASIS distance / body height. The hip joint centres follow from it
            by Harrington et al. (2007): lateral 0.33 PW + 7.3 mm, posterior 0.24 PD + 9.9 mm,
            inferior 0.30 PW + 10.9 mm from the mid-ASIS point.
        pelvis_depth_ratio: mid-ASIS to mid-PSIS distance / pelvis width.
        shoulder_width: distance between the shoulder joint centres / body height.
        shoulder_height: height of the shoulder joint centres above the xiphoid / upper-trunk
            length.
        foot_width_ratio: forefoot width / foot length.
        meta5_position: distance of the fifth metatarsal head from the heel / foot length.
        chair_contact_below_hip: ischial contact point below the hip joint centre / body height.
        chair_contact_behind_hip: the same point behind the hip joint centre / body height.
    """

    pelvis_width: float = 0.14
    pelvis_depth_ratio: float = 0.65
    shoulder_width: float = 0.20
    shoulder_height: float = 0.80
    foot_width_ratio: float = 0.38
    meta5_position: float = 0.65
    chair_contact_below_hip: float = 0.045
    chair_contact_behind_hip: float = 0.015

    def pelvis_width_m(self, height_m: float) -> float:
        return self.pelvis_width * height_m

    def pelvis_depth_m(self, height_m: float) -> float:
        return self.pelvis_depth_ratio * self.pelvis_width_m(height_m)

    def hip_joint_centre_from_mid_asis(self, height_m: float) -> tuple[float, float, float]:
        """(anterior, lateral half-distance, superior) of the right/left HJC from mid-ASIS [m]."""
        width = self.pelvis_width_m(height_m)
        depth = self.pelvis_depth_m(height_m)
        return (-0.24 * depth - 0.0099, 0.33 * width + 0.0073, -0.30 * width - 0.0109)


@dataclass(frozen=True)
class HumanModel:
    """An immutable human model: who it is (subject, segment table) and its multibody tree.

    Evaluation (kinematics, dynamics) lives in :mod:`humoc.dynamics`, which builds its own
    functions from a model and keeps no state in it.
    """

    kind: ModelKind
    subject: Subject
    segment_table: SegmentTable
    tree: SegmentTree
    proportions: BodyProportions
    notes: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        who = self.subject.name or f"{self.subject.sex}-{self.subject.height_m:g}m"
        return f"{self.kind}-{who}"

    @property
    def nq(self) -> int:
        return self.tree.nq

    @property
    def dof_names(self) -> tuple[str, ...]:
        return self.tree.dof_names

    def to_dict(self) -> dict:
        """A JSON-ready description: DoFs with bounds, contact points, markers, masses."""
        return {
            "kind": str(self.kind),
            "name": self.name,
            "subject": self.subject.to_dict(),
            "n_dof": self.nq,
            "dof_names": list(self.dof_names),
            "dofs": [d.to_dict() for d in self.tree.dofs],
            "contact_points": [c.to_dict() for c in self.tree.contact_points],
            "markers": [
                {
                    "name": m.name,
                    "segment": m.segment,
                    "position_m": list(m.position),
                    "group": m.group,
                }
                for m in self.tree.markers
            ],
            "segments": [
                {
                    "name": s.name,
                    "parent": s.parent,
                    "mass_kg": s.mass_kg,
                    "com_m": list(s.com),
                    "inertia_kgm2": list(s.inertia),
                }
                for s in self.tree.segments
            ],
            "total_mass_kg": self.tree.total_mass_kg,
            "notes": list(self.notes),
        }

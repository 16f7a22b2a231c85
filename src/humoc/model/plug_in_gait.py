"""Virtual markers of the Vicon Plug-in-Gait full-body set on the 3D gait model.

Positions are placed from anthropometry only (segment lengths, body height and the
:class:`BodyProportions`); a subject's static trial refines them later. Offsets across a
segment (skin depth, epicondyle width) are typical adult values in metres scaled by body
height / 1.75 m. Left markers have positive y. Segment frames are those of ``gait3d.py``
(origin at the proximal joint, x anterior, y left, z up at q = 0).
"""

from __future__ import annotations

from collections.abc import Mapping

from humoc.anthropometry import SegmentParameters, SegmentTable
from humoc.model.human import BodyProportions
from humoc.model.tree import Marker, Side

#: Marker names of the full-body set, in Plug-in-Gait's usual order.
PLUG_IN_GAIT_FULL_BODY: tuple[str, ...] = (
    "LFHD",
    "RFHD",
    "LBHD",
    "RBHD",
    "C7",
    "T10",
    "CLAV",
    "STRN",
    "RBAK",
    "LSHO",
    "LUPA",
    "LELB",
    "LFRM",
    "LWRA",
    "LWRB",
    "LFIN",
    "RSHO",
    "RUPA",
    "RELB",
    "RFRM",
    "RWRA",
    "RWRB",
    "RFIN",
    "LASI",
    "RASI",
    "LPSI",
    "RPSI",
    "LTHI",
    "LKNE",
    "LTIB",
    "LANK",
    "LHEE",
    "LTOE",
    "RTHI",
    "RKNE",
    "RTIB",
    "RANK",
    "RHEE",
    "RTOE",
)

_REFERENCE_HEIGHT_M = 1.75


def plug_in_gait_markers(
    table: SegmentTable,
    proportions: BodyProportions,
    side_overrides: Mapping[tuple[str, str], SegmentParameters] | None = None,
) -> tuple[Marker, ...]:
    """Every Plug-in-Gait full-body marker on its segment, placed from anthropometry."""
    side_overrides = side_overrides or {}
    height = table.subject.height_m
    k = height / _REFERENCE_HEIGHT_M

    def length(name: str, side: Side | None = None) -> float:
        if side is not None and (side, name) in side_overrides:
            return side_overrides[(side, name)].length_m
        return table[name].length_m

    hjc_x, _, hjc_z = proportions.hip_joint_centre_from_mid_asis(height)
    # Mid-ASIS seen from the hip-joint midpoint (pelvis frame origin).
    asis_x, asis_z = -hjc_x, -hjc_z
    half_pelvis_width = 0.5 * proportions.pelvis_width_m(height)
    depth = proportions.pelvis_depth_m(height)
    upper = length("upper_trunk")
    mid = length("mid_trunk")
    head = length("head")
    shoulder_z = proportions.shoulder_height * upper

    markers = [
        Marker("C7", "upper_trunk", (-0.02 * k, 0.0, upper), "plug-in-gait"),
        Marker("T10", "mid_trunk", (-0.10 * k, 0.0, 0.75 * mid), "plug-in-gait"),
        Marker("CLAV", "upper_trunk", (0.06 * k, 0.0, 0.85 * upper), "plug-in-gait"),
        Marker("STRN", "upper_trunk", (0.10 * k, 0.0, 0.15 * upper), "plug-in-gait"),
        Marker("RBAK", "upper_trunk", (-0.10 * k, -0.08 * k, 0.55 * upper), "plug-in-gait"),
    ]
    for side, prefix, sign in ((Side.LEFT, "L", 1.0), (Side.RIGHT, "R", -1.0)):
        thigh = length("thigh", side)
        shank = length("shank", side)
        foot = length("foot", side)
        foot_height = table.foot_height_m
        upper_arm = length("upper_arm", side)
        forearm = length("forearm", side)
        hand = length("hand", side)
        shoulder_y = 0.5 * proportions.shoulder_width * height
        markers += [
            Marker(
                f"{prefix}FHD", "head", (0.09 * k, sign * 0.05 * k, 0.55 * head), "plug-in-gait"
            ),
            Marker(
                f"{prefix}BHD", "head", (-0.09 * k, sign * 0.05 * k, 0.50 * head), "plug-in-gait"
            ),
            Marker(
                f"{prefix}SHO",
                "upper_trunk",
                (0.0, sign * (shoulder_y + 0.01 * k), shoulder_z + 0.04 * k),
                "plug-in-gait",
            ),
            Marker(
                f"{prefix}UPA",
                f"upper_arm_{side}",
                (-0.01 * k, sign * 0.05 * k, -0.5 * upper_arm),
                "plug-in-gait",
            ),
            Marker(
                f"{prefix}ELB",
                f"upper_arm_{side}",
                (-0.01 * k, sign * 0.035 * k, -upper_arm),
                "plug-in-gait",
            ),
            Marker(
                f"{prefix}FRM",
                f"forearm_{side}",
                (0.0, sign * 0.035 * k, -0.5 * forearm),
                "plug-in-gait",
            ),
            Marker(f"{prefix}WRA", f"forearm_{side}", (0.025 * k, 0.0, -forearm), "plug-in-gait"),
            Marker(f"{prefix}WRB", f"forearm_{side}", (-0.025 * k, 0.0, -forearm), "plug-in-gait"),
            Marker(f"{prefix}FIN", f"hand_{side}", (0.01 * k, 0.0, -hand), "plug-in-gait"),
            Marker(
                f"{prefix}ASI", "pelvis", (asis_x, sign * half_pelvis_width, asis_z), "plug-in-gait"
            ),
            Marker(
                f"{prefix}PSI",
                "pelvis",
                (asis_x - depth, sign * 0.045 * k, asis_z + 0.01 * k),
                "plug-in-gait",
            ),
            Marker(
                f"{prefix}THI",
                f"thigh_{side}",
                (0.0, sign * 0.08 * k, -0.6 * thigh),
                "plug-in-gait",
            ),
            Marker(f"{prefix}KNE", f"thigh_{side}", (0.0, sign * 0.05 * k, -thigh), "plug-in-gait"),
            Marker(
                f"{prefix}TIB",
                f"shank_{side}",
                (0.0, sign * 0.05 * k, -0.6 * shank),
                "plug-in-gait",
            ),
            Marker(
                f"{prefix}ANK", f"shank_{side}", (0.0, sign * 0.035 * k, -shank), "plug-in-gait"
            ),
            Marker(
                f"{prefix}HEE", f"foot_{side}", (-0.02 * k, 0.0, -0.6 * foot_height), "plug-in-gait"
            ),
            Marker(
                f"{prefix}TOE",
                f"foot_{side}",
                (0.75 * foot, 0.0, -0.3 * foot_height),
                "plug-in-gait",
            ),
        ]
    return tuple(markers)

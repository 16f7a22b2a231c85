"""de Leva (1996) adjusted segment inertia parameters, as used by the thesis (Table 2.2, A.1–A.3).

This module is data only. Each entry holds the values de Leva publishes for the segment
definition the thesis uses (Table 2.2): the segment length of de Leva's reference subject in
metres, the mass as a fraction of body mass, the longitudinal COM position as a fraction of
the segment length measured from *de Leva's origin* of that segment, and the three radii of
gyration about the COM as fractions of the segment length (sagittal, transversal,
longitudinal, i.e. the thesis's x', y', z').

Source: P. de Leva, "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
J. Biomech. 29(9):1223-1230, 1996, Table 4 (segment definitions chosen to match thesis
Table 2.2: head VERT-CERV, upper trunk CERV-XYPH, mid trunk XYPH-OMPH, pelvis OMPH-MIDH,
hand WJC-MET3, shank KJC-LMAL, foot HEEL-TTIP).

The foot height is not a de Leva quantity. The thesis's foot heights (Table A.1: 75.7 mm
female, 38.6 mm male) are exactly what remains of the reference body height after the
longitudinal segments that stack up in standing posture (head, upper trunk, mid trunk,
pelvis, thigh, shank); we store them in that form, which makes the stacked lengths sum to
the body height for every subject.
"""

from __future__ import annotations

from dataclasses import dataclass

from humoc.anthropometry.subject import Sex

#: Segment keys in the order the thesis tabulates them.
SEGMENT_NAMES: tuple[str, ...] = (
    "head",
    "upper_trunk",
    "mid_trunk",
    "pelvis",
    "upper_arm",
    "forearm",
    "hand",
    "thigh",
    "shank",
    "foot",
)

#: Segments stacked along the body height in standing posture (eq. 2.35); the foot
#: contributes its height, not its length.
HEIGHT_SEGMENTS: tuple[str, ...] = (
    "head",
    "upper_trunk",
    "mid_trunk",
    "pelvis",
    "thigh",
    "shank",
    "foot",
)

#: Segments present twice in the body (left and right).
BILATERAL_SEGMENTS: frozenset[str] = frozenset(
    {"upper_arm", "forearm", "hand", "thigh", "shank", "foot"}
)


@dataclass(frozen=True)
class DeLevaSegment:
    """One row of de Leva's Table 4 for one sex.

    Attributes:
        length_m: segment length of de Leva's reference subject [m].
        mass_fraction: segment mass / body mass [-].
        com_fraction_from_origin: COM distance from de Leva's origin point / segment length [-].
        origin: de Leva's origin landmark (the point the COM fraction is measured from).
        other_end: de Leva's other landmark.
        radii_fractions: radii of gyration about the COM / segment length, in the order
            (sagittal, transversal, longitudinal) [-].
    """

    length_m: float
    mass_fraction: float
    com_fraction_from_origin: float
    origin: str
    other_end: str
    radii_fractions: tuple[float, float, float]


@dataclass(frozen=True)
class DeLevaReference:
    """de Leva's reference subject of one sex and its segment rows."""

    body_height_m: float
    body_mass_kg: float
    foot_height_m: float
    segments: dict[str, DeLevaSegment]


def _row(length_mm, mass_pct, com_pct, origin, other, sag_pct, trans_pct, long_pct):
    return DeLevaSegment(
        length_m=length_mm / 1000.0,
        mass_fraction=mass_pct / 100.0,
        com_fraction_from_origin=com_pct / 100.0,
        origin=origin,
        other_end=other,
        radii_fractions=(sag_pct / 100.0, trans_pct / 100.0, long_pct / 100.0),
    )


DE_LEVA: dict[Sex, DeLevaReference] = {
    Sex.FEMALE: DeLevaReference(
        body_height_m=1.735,
        body_mass_kg=61.9,
        foot_height_m=0.0757,
        segments={
            "head": _row(243.7, 6.68, 48.41, "VERT", "CERV", 27.1, 29.5, 26.1),
            "upper_trunk": _row(228.0, 15.45, 50.50, "CERV", "XYPH", 46.6, 31.4, 44.9),
            "mid_trunk": _row(205.3, 14.65, 45.12, "XYPH", "OMPH", 43.3, 35.4, 41.5),
            "pelvis": _row(181.5, 12.47, 49.20, "OMPH", "MIDH", 43.3, 40.2, 44.4),
            "upper_arm": _row(275.1, 2.55, 57.54, "SJC", "EJC", 27.8, 26.0, 14.8),
            "forearm": _row(264.3, 1.38, 45.59, "EJC", "WJC", 26.1, 25.7, 9.4),
            "hand": _row(78.0, 0.56, 74.74, "WJC", "MET3", 53.1, 45.4, 33.5),
            "thigh": _row(368.5, 14.78, 36.12, "HJC", "KJC", 36.9, 36.4, 16.2),
            "shank": _row(432.3, 4.81, 44.16, "KJC", "LMAL", 27.1, 26.7, 9.3),
            "foot": _row(228.3, 1.29, 40.14, "HEEL", "TTIP", 29.9, 27.9, 13.9),
        },
    ),
    Sex.MALE: DeLevaReference(
        body_height_m=1.741,
        body_mass_kg=73.0,
        foot_height_m=0.0386,
        segments={
            "head": _row(242.9, 6.94, 50.02, "VERT", "CERV", 30.3, 31.5, 26.1),
            "upper_trunk": _row(242.1, 15.96, 50.66, "CERV", "XYPH", 50.5, 32.0, 46.5),
            "mid_trunk": _row(215.5, 16.33, 45.02, "XYPH", "OMPH", 48.2, 38.3, 46.8),
            "pelvis": _row(145.7, 11.17, 61.15, "OMPH", "MIDH", 61.5, 55.1, 58.7),
            "upper_arm": _row(281.7, 2.71, 57.72, "SJC", "EJC", 28.5, 26.9, 15.8),
            "forearm": _row(268.9, 1.62, 45.74, "EJC", "WJC", 27.6, 26.5, 12.1),
            "hand": _row(86.2, 0.61, 79.00, "WJC", "MET3", 62.8, 51.3, 40.1),
            "thigh": _row(422.2, 14.16, 40.95, "HJC", "KJC", 32.9, 32.9, 14.9),
            "shank": _row(434.0, 4.33, 44.59, "KJC", "LMAL", 25.5, 24.9, 10.3),
            "foot": _row(258.1, 1.37, 44.15, "HEEL", "TTIP", 25.7, 24.5, 12.4),
        },
    ),
}


def _sex_averaged(first: DeLevaReference, second: DeLevaReference) -> DeLevaReference:
    """humoc's table for a subject of unspecified sex: every fraction (segment length and foot
    height per body height, mass, COM and radii fractions) the mean of the two tables', on
    the mean reference height and mass. The mass fractions still sum to the same total."""
    height = 0.5 * (first.body_height_m + second.body_height_m)

    def per_height(value_a: float, value_b: float) -> float:
        return 0.5 * (value_a / first.body_height_m + value_b / second.body_height_m) * height

    segments = {}
    for name, a in first.segments.items():
        b = second.segments[name]
        segments[name] = DeLevaSegment(
            length_m=per_height(a.length_m, b.length_m),
            mass_fraction=0.5 * (a.mass_fraction + b.mass_fraction),
            com_fraction_from_origin=0.5
            * (a.com_fraction_from_origin + b.com_fraction_from_origin),
            origin=a.origin,
            other_end=a.other_end,
            radii_fractions=tuple(
                0.5 * (x + y) for x, y in zip(a.radii_fractions, b.radii_fractions, strict=True)
            ),
        )
    return DeLevaReference(
        body_height_m=height,
        body_mass_kg=0.5 * (first.body_mass_kg + second.body_mass_kg),
        foot_height_m=per_height(first.foot_height_m, second.foot_height_m),
        segments=segments,
    )


DE_LEVA[Sex.UNSPECIFIED] = _sex_averaged(DE_LEVA[Sex.FEMALE], DE_LEVA[Sex.MALE])

"""Segment parameters from body height and mass: de Leva (adults), the elderly regression.

The equations are those of thesis §2.4.2, applied to de Leva's data (`de_leva.py`):

* (2.33) relative de Leva length  ``lambda_dL = l_dL / l_tot_dL``
* (2.34) adjusted relative length ``lambda_hat = alpha * lambda_dL``
* (2.35) reconstructed adult height ``l_adult = l_tot / sum(lambda_hat over the stacked segments)``
* (2.36) adjusted relative mass   ``mu_hat = alpha * beta * mu_dL``
* (2.37) reconstructed adult mass ``m_adult = m_tot / (sum of mu_hat, bilateral segments twice)``
* (2.38), (2.39) ``l_s = lambda_hat * l_adult``, ``m_s = mu_hat * m_adult``
* (2.42), (2.43) COM from the proximal joint ``d_com = delta_tilde * l_s``
* (2.46), (2.47) radii ``r = rho_dL * l_s`` and principal moments ``theta = m_s * r**2``

For young adults every alpha and beta is 1 and the same equations return de Leva's values for
the given height and mass (Tables A.1-A.3). All quantities are SI (m, kg, kg m^2).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from enum import StrEnum
from types import MappingProxyType

from humoc.anthropometry.de_leva import (
    BILATERAL_SEGMENTS,
    DE_LEVA,
    HEIGHT_SEGMENTS,
    SEGMENT_NAMES,
)
from humoc.anthropometry.subject import AgeGroup, Sex, Subject
from humoc.errors import InputError

#: Body parts sharing one length-shortening coefficient (thesis §2.4, Table 2.1).
UPPER_BODY = frozenset({"head", "upper_trunk", "mid_trunk", "pelvis"})
LOWER_BODY = frozenset({"thigh", "shank", "foot"})
ARM = frozenset({"upper_arm", "forearm", "hand"})


@dataclass(frozen=True)
class AgeingCoefficients:
    """Length-shortening coefficients alpha and mass-distribution coefficients beta (Table 2.1).

    ``alpha_upper`` applies to head, upper trunk, mid trunk and pelvis; ``alpha_lower`` to
    thigh, shank and foot (length and height); ``alpha_arm`` to upper arm, forearm and hand.
    ``beta`` maps every segment key to its mass coefficient.
    """

    alpha_upper: float
    alpha_lower: float
    alpha_arm: float
    beta: Mapping[str, float]

    def alpha(self, segment: str) -> float:
        if segment in UPPER_BODY:
            return self.alpha_upper
        if segment in LOWER_BODY:
            return self.alpha_lower
        return self.alpha_arm


def _beta(values: tuple[float, ...]) -> Mapping[str, float]:
    return MappingProxyType(dict(zip(SEGMENT_NAMES, values, strict=True)))


#: Table 2.1, columns Female and Male; beta in the order of SEGMENT_NAMES.
ELDERLY_COEFFICIENTS: dict[Sex, AgeingCoefficients] = {
    Sex.FEMALE: AgeingCoefficients(
        alpha_upper=0.9488,
        alpha_lower=0.9923,
        alpha_arm=1.0,
        beta=_beta(
            (1.1063, 1.0081, 1.1297, 1.1297, 1.2717, 0.8134, 0.8909, 0.8629, 0.9043, 1.2207)
        ),
    ),
    Sex.MALE: AgeingCoefficients(
        alpha_upper=0.9614,
        alpha_lower=0.9793,
        alpha_arm=1.0,
        beta=_beta(
            (0.9996, 0.9079, 1.3463, 1.3463, 1.1872, 1.0861, 1.0713, 0.6692, 0.9868, 1.0278)
        ),
    ),
}

#: Young adults: de Leva's proportions unchanged.
ADULT_COEFFICIENTS = AgeingCoefficients(1.0, 1.0, 1.0, _beta((1.0,) * len(SEGMENT_NAMES)))


class ComConvention(StrEnum):
    """How de Leva's COM fractions are referred to the proximal joint of the pelvis-rooted tree.

    ``THESIS``: eq. (2.42) ``delta = 1 - delta_dL`` for head, upper trunk, mid trunk, upper arm,
    forearm and hand, and for the pelvis, whose frame origin is the hip midpoint (Table 2.2,
    §2.4.1) while de Leva measures from the omphalion. This matches the COM columns of Tables
    A.1 and 2.4 (see docs/thesis-reproduction.md for where Table 2.4 departs from the equations).

    ``DE_LEVA_ORIGIN``: flip only where de Leva's origin is the distal end in the tree (head,
    upper and mid trunk, pelvis). de Leva measures the arm segments from their proximal joint
    (SJC, EJC, WJC), so this places the arm COMs where de Leva does.
    """

    THESIS = "thesis"
    DE_LEVA_ORIGIN = "de_leva_origin"


_FLIPPED_COM = {
    ComConvention.THESIS: frozenset(UPPER_BODY | ARM),
    ComConvention.DE_LEVA_ORIGIN: frozenset(UPPER_BODY),
}


@dataclass(frozen=True)
class SegmentParameters:
    """Inertial and geometric parameters of one body segment (SI units).

    Attributes:
        length_m: longitudinal length from the proximal to the distal endpoint [m].
        mass_kg: segment mass [kg].
        com_m: longitudinal COM distance from the proximal joint (segment frame origin) [m].
        radii_of_gyration_m: radii about the COM, parallel to the segment axes x' (sagittal),
            y' (transversal), z' (longitudinal) [m].
    """

    length_m: float
    mass_kg: float
    com_m: float
    radii_of_gyration_m: tuple[float, float, float]

    REQUIRED_FIELDS = ("length_m", "mass_kg", "com_m", "radii_of_gyration_m")

    def __post_init__(self):
        radii = tuple(float(r) for r in self.radii_of_gyration_m)
        object.__setattr__(self, "radii_of_gyration_m", radii)
        for name in ("length_m", "mass_kg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(name, f"must be positive, got {value!r}")
        if len(radii) != 3 or any(not (math.isfinite(r) and r > 0) for r in radii):
            raise InputError("radii_of_gyration_m", f"needs three positive radii, got {radii!r}")
        if not (math.isfinite(self.com_m) and 0 <= self.com_m <= self.length_m):
            raise InputError(
                "com_m", f"{self.com_m!r} m lies outside the segment (0..{self.length_m} m)"
            )

    @property
    def inertia_kgm2(self) -> tuple[float, float, float]:
        """Principal moments of inertia about the COM, eq. (2.46) [kg m^2]."""
        return tuple(self.mass_kg * r * r for r in self.radii_of_gyration_m)

    @classmethod
    def from_mapping(cls, values: Mapping, source: str = "segment override") -> SegmentParameters:
        """Build from a mapping with the keys of :attr:`REQUIRED_FIELDS` (SI units).

        Raises:
            InputError: naming the first missing or malformed field.
        """
        missing = [name for name in cls.REQUIRED_FIELDS if name not in values]
        if missing:
            raise InputError(
                missing[0],
                f"missing from {source}",
                f"an override needs all of {', '.join(cls.REQUIRED_FIELDS)}",
            )
        try:
            return cls(
                length_m=float(values["length_m"]),
                mass_kg=float(values["mass_kg"]),
                com_m=float(values["com_m"]),
                radii_of_gyration_m=tuple(values["radii_of_gyration_m"]),
            )
        except (TypeError, ValueError) as error:
            if isinstance(error, InputError):
                raise InputError(error.field, error.problem, error.fix, source) from None
            raise InputError("override", f"malformed values in {source}: {error}") from None

    def to_dict(self) -> dict:
        return {
            "length_m": self.length_m,
            "mass_kg": self.mass_kg,
            "com_m": self.com_m,
            "radii_of_gyration_m": list(self.radii_of_gyration_m),
            "inertia_kgm2": list(self.inertia_kgm2),
        }


@dataclass(frozen=True)
class SegmentTable:
    """The segment parameters of one subject, keyed by segment name (see ``SEGMENT_NAMES``).

    Bilateral segments (arm, leg) are listed once and stand for each side.

    Attributes:
        subject: the subject the table was computed for.
        adult_height_m, adult_mass_kg: reconstructed young-adult height and mass, eqs. (2.35)
            and (2.37); equal to the measured values (up to de Leva's rounding) for adults.
        foot_height_m: ankle height above the sole (the foot's extent along z').
        segments: read-only mapping from segment name to :class:`SegmentParameters`.
        overridden: names of segments replaced by measured parameters.
    """

    subject: Subject
    adult_height_m: float
    adult_mass_kg: float
    foot_height_m: float
    segments: Mapping[str, SegmentParameters]
    coefficients: AgeingCoefficients
    com_convention: ComConvention
    overridden: frozenset[str] = field(default_factory=frozenset)

    def __getitem__(self, name: str) -> SegmentParameters:
        return self.segments[name]

    @property
    def total_mass_kg(self) -> float:
        """Sum of all segment masses, bilateral segments counted twice [kg]."""
        return sum(
            params.mass_kg * (2 if name in BILATERAL_SEGMENTS else 1)
            for name, params in self.segments.items()
        )

    @property
    def standing_height_m(self) -> float:
        """Height of the stacked segments in upright standing [m]."""
        return sum(
            self.foot_height_m if name == "foot" else self.segments[name].length_m
            for name in HEIGHT_SEGMENTS
        )

    def with_overrides(self, overrides: Mapping[str, SegmentParameters | Mapping]) -> SegmentTable:
        """A copy with some segments replaced by measured parameters (e.g. Table 5.3).

        Raises:
            InputError: for an unknown segment name or an incomplete override.
        """
        segments = dict(self.segments)
        for name, params in overrides.items():
            if name not in segments:
                raise InputError(
                    "segment", f"unknown segment {name!r}", f"use one of {', '.join(SEGMENT_NAMES)}"
                )
            if not isinstance(params, SegmentParameters):
                params = SegmentParameters.from_mapping(params, source=f"override of {name}")
            segments[name] = params
        return replace(
            self,
            segments=MappingProxyType(segments),
            overridden=self.overridden | frozenset(overrides),
        )

    def to_dict(self) -> dict:
        return {
            "subject": self.subject.to_dict(),
            "adult_height_m": self.adult_height_m,
            "adult_mass_kg": self.adult_mass_kg,
            "foot_height_m": self.foot_height_m,
            "total_mass_kg": self.total_mass_kg,
            "com_convention": str(self.com_convention),
            "overridden_segments": sorted(self.overridden),
            "segments": {name: params.to_dict() for name, params in self.segments.items()},
        }


def coefficients_for(subject: Subject) -> AgeingCoefficients:
    """Table 2.1 coefficients for an elderly subject, ones for an adult.

    Raises:
        InputError: an elderly subject of unspecified sex.
    """
    if subject.age_group is AgeGroup.ELDERLY:
        if subject.sex not in ELDERLY_COEFFICIENTS:
            raise InputError(
                "sex",
                "the elderly regression (Table 2.1) has female and male coefficients only",
                "give the subject's sex (female or male)",
            )
        return ELDERLY_COEFFICIENTS[subject.sex]
    return ADULT_COEFFICIENTS


def segment_table(
    subject: Subject,
    *,
    coefficients: AgeingCoefficients | None = None,
    com_convention: ComConvention = ComConvention.THESIS,
    overrides: Mapping[str, SegmentParameters | Mapping] | None = None,
) -> SegmentTable:
    """Compute every segment's parameters for ``subject`` by eqs. (2.33)-(2.49).

    Args:
        subject: sex, measured height [m], mass [kg] and age group.
        coefficients: alpha/beta to use; default Table 2.1 for elderly subjects, ones for adults.
        com_convention: see :class:`ComConvention`; default reproduces the thesis.
        overrides: segments to replace by measured parameters, e.g. a prosthetic shank.

    Returns:
        The subject's :class:`SegmentTable`.
    """
    coefficients = coefficients or coefficients_for(subject)
    reference = DE_LEVA[subject.sex]
    relative_length = {
        name: row.length_m / reference.body_height_m for name, row in reference.segments.items()
    }  # (2.33)
    adjusted_length = {
        name: coefficients.alpha(name) * value for name, value in relative_length.items()
    }  # (2.34)
    adjusted_foot_height = (
        coefficients.alpha_lower * reference.foot_height_m / reference.body_height_m
    )
    stacked = sum(
        adjusted_foot_height if name == "foot" else adjusted_length[name]
        for name in HEIGHT_SEGMENTS
    )
    adult_height = subject.height_m / stacked  # (2.35)

    adjusted_mass = {
        name: coefficients.alpha(name) * coefficients.beta[name] * row.mass_fraction
        for name, row in reference.segments.items()
    }  # (2.36)
    mass_sum = sum(
        value * (2 if name in BILATERAL_SEGMENTS else 1) for name, value in adjusted_mass.items()
    )
    adult_mass = subject.mass_kg / mass_sum  # (2.37)

    flipped = _FLIPPED_COM[com_convention]
    segments = {}
    for name in SEGMENT_NAMES:
        row = reference.segments[name]
        length = adjusted_length[name] * adult_height  # (2.38)
        mass = adjusted_mass[name] * adult_mass  # (2.39)
        com_fraction = row.com_fraction_from_origin
        if name in flipped:
            com_fraction = 1.0 - com_fraction  # (2.42)
        segments[name] = SegmentParameters(
            length_m=length,
            mass_kg=mass,
            com_m=com_fraction * length,  # (2.43)
            radii_of_gyration_m=tuple(rho * length for rho in row.radii_fractions),  # (2.47)
        )
    table = SegmentTable(
        subject=subject,
        adult_height_m=adult_height,
        adult_mass_kg=adult_mass,
        foot_height_m=adjusted_foot_height * adult_height,
        segments=MappingProxyType(segments),
        coefficients=coefficients,
        com_convention=com_convention,
    )
    if overrides:
        table = table.with_overrides(overrides)
    return table

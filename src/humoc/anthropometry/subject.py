"""The subject whose body is modelled: sex, height, mass and age group, validated on creation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from humoc.errors import InputError


class Sex(StrEnum):
    """Which of de Leva's tables scales the segments. ``UNSPECIFIED``: the subject's sex is not
    known; the segments then follow the mean of the female and male tables
    (:data:`humoc.anthropometry.de_leva.DE_LEVA`), and the elderly regression, which has
    coefficients for each sex only, refuses it."""

    FEMALE = "female"
    MALE = "male"
    UNSPECIFIED = "unspecified"


class AgeGroup(StrEnum):
    """``ADULT`` uses de Leva's young-adult proportions; ``ELDERLY`` the thesis's regression
    (eqs. 2.33-2.49) with the coefficients of Table 2.1."""

    ADULT = "adult"
    ELDERLY = "elderly"


#: Plausible ranges; values outside them are almost always a unit mistake (cm for m, g for kg).
HEIGHT_RANGE_M = (0.5, 2.5)
MASS_RANGE_KG = (10.0, 300.0)


def parse_sex(value: str | Sex, field: str = "sex") -> Sex:
    if isinstance(value, Sex):
        return value
    text = str(value).strip().lower()
    aliases = {
        "f": Sex.FEMALE,
        "female": Sex.FEMALE,
        "m": Sex.MALE,
        "male": Sex.MALE,
        "unspecified": Sex.UNSPECIFIED,
        "unknown": Sex.UNSPECIFIED,
    }
    if text not in aliases:
        raise InputError(field, f"unknown sex {value!r}", "use 'female', 'male' or 'unspecified'")
    return aliases[text]


def parse_age_group(value: str | AgeGroup, field: str = "age_group") -> AgeGroup:
    if isinstance(value, AgeGroup):
        return value
    text = str(value).strip().lower()
    try:
        return AgeGroup(text)
    except ValueError:
        raise InputError(
            field, f"unknown age group {value!r}", "use 'adult' or 'elderly'"
        ) from None


def _check_range(field: str, value: float, bounds: tuple[float, float], unit: str, hint: str):
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(field, f"{value!r} is not a number", f"give it in {unit}") from None
    if not math.isfinite(number) or number <= 0.0:
        raise InputError(field, f"must be a positive finite number, got {value!r}", f"in {unit}")
    low, high = bounds
    if not low <= number <= high:
        raise InputError(
            field,
            f"{number:g} {unit} is implausible (expected {low:g}-{high:g} {unit})",
            hint,
        )
    return number


@dataclass(frozen=True)
class Subject:
    """A person described by sex, measured body height [m], body mass [kg] and age group.

    Raises:
        InputError: if the sex or age group is unknown, or height or mass is not a positive
            number within a plausible human range.
    """

    sex: Sex
    height_m: float
    mass_kg: float
    age_group: AgeGroup = AgeGroup.ADULT
    name: str = ""

    def __post_init__(self):
        object.__setattr__(self, "sex", parse_sex(self.sex))
        object.__setattr__(self, "age_group", parse_age_group(self.age_group))
        object.__setattr__(
            self,
            "height_m",
            _check_range("height", self.height_m, HEIGHT_RANGE_M, "m", "height is in metres"),
        )
        object.__setattr__(
            self,
            "mass_kg",
            _check_range("mass", self.mass_kg, MASS_RANGE_KG, "kg", "mass is in kilograms"),
        )

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "sex": str(self.sex),
            "height_m": self.height_m,
            "mass_kg": self.mass_kg,
            "age_group": str(self.age_group),
        }

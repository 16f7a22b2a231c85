"""Named subjects from the thesis, and the measured prosthetic segments of Table 5.3.

Preset names are ``<age group>-<sex>-<which>``:

* ``adult-{female,male}-average``: de Leva's reference young adults (Table A.1).
* ``elderly-{female,male}-average``: the clinical-study averages of Table 2.3.
* ``elderly-{female,male}-p{20,50,80}``: the body-height percentiles of Table 6.3.
* ``adult-male-unimpaired``, ``adult-female-unimpaired``, ``adult-female-prosthetic``: the
  gait subjects of §5.3.1 and §5.3.2.
"""

from __future__ import annotations

from types import MappingProxyType

from humoc.anthropometry.regression import SegmentParameters
from humoc.anthropometry.subject import AgeGroup, Sex, Subject
from humoc.errors import InputError


def _subject(name, sex, height_m, mass_kg, age_group):
    return Subject(sex=sex, height_m=height_m, mass_kg=mass_kg, age_group=age_group, name=name)


_F, _M = Sex.FEMALE, Sex.MALE
_A, _E = AgeGroup.ADULT, AgeGroup.ELDERLY

PRESETS: MappingProxyType = MappingProxyType(
    {
        s.name: s
        for s in (
            _subject("adult-female-average", _F, 1.735, 61.9, _A),
            _subject("adult-male-average", _M, 1.741, 73.0, _A),
            _subject("elderly-female-average", _F, 1.586, 65.26, _E),
            _subject("elderly-male-average", _M, 1.7059, 74.97, _E),
            _subject("elderly-female-p20", _F, 1.530, 53.0, _E),
            _subject("elderly-female-p50", _F, 1.585, 64.3, _E),
            _subject("elderly-female-p80", _F, 1.630, 75.3, _E),
            _subject("elderly-male-p20", _M, 1.640, 68.2, _E),
            _subject("elderly-male-p50", _M, 1.705, 75.3, _E),
            _subject("elderly-male-p80", _M, 1.756, 82.0, _E),
            _subject("adult-male-unimpaired", _M, 1.88, 89.0, _A),
            _subject("adult-female-unimpaired", _F, 1.68, 54.1, _A),
            _subject("adult-female-prosthetic", _F, 1.67, 51.9, _A),
        )
    }
)

#: The six assisted sit-to-stand subjects of Table 6.3, in the thesis's order.
PERCENTILE_SUBJECTS: tuple[str, ...] = (
    "elderly-female-p20",
    "elderly-female-p50",
    "elderly-female-p80",
    "elderly-male-p20",
    "elderly-male-p50",
    "elderly-male-p80",
)


def preset(name: str) -> Subject:
    """The named subject.

    Raises:
        InputError: for an unknown name, listing the known ones.
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise InputError(
            "subject", f"unknown preset {name!r}", f"use one of {', '.join(PRESETS)}"
        ) from None


#: Table 5.3: the prosthetic shank (knee to ankle) of the two transfemoral prostheses.
PROSTHETIC_SHANKS: MappingProxyType = MappingProxyType(
    {
        "transfem-gen1": SegmentParameters(
            length_m=0.410, mass_kg=1.36, com_m=0.115, radii_of_gyration_m=(0.018, 0.030, 0.013)
        ),
        "transfem-gen2": SegmentParameters(
            length_m=0.410, mass_kg=1.52, com_m=0.115, radii_of_gyration_m=(0.021, 0.034, 0.014)
        ),
    }
)

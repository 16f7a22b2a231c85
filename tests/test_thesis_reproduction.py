"""Every printed cell of the thesis's anthropometric tables, recomputed by humoc's equations.

The printed values are in ``thesis_tables.py``; humoc computes them from the subjects' height
and mass by eqs. (2.33)-(2.49) (``humoc.anthropometry.segment_table``). A cell passes when the
computed value lies within the tolerance of its quantity:

=====================  ==========================  ==============  ===============================
Table                  Quantity                    Printed to      Tolerance
=====================  ==========================  ==============  ===============================
A.1, 2.4               length, COM, radii          0.1 mm          0.1 mm
A.1, 2.4               mass                        0.1 kg          0.1 kg
2.4 (M, foot height)   COM, printed 19.08          0.01 mm         0.01 mm
A.2, 2.5 (foot hgt.)   relative values             0.1 %           0.1 % (percentage points)
A.3, 2.6               moments of inertia          0.0001 kg m^2   max(0.0001 kg m^2, 1 % of value)
2.3                    heights / masses            0.01 cm / kg    0.01 cm / 0.01 kg
=====================  ==========================  ==============  ===============================

Each tolerance is half a unit of the printed last digit plus as much again for the thesis having
computed from rounded intermediate values.

Where the equations disagree with the thesis the tolerance is not loosened: the cell is listed in
``KNOWN_DISCREPANCIES`` with the value the equations give, and the test asserts that the printed
value really lies outside the tolerance and that humoc still computes the documented value (to
``1e-3`` of the printed unit; ``1e-6`` kg m^2 for inertias). So every cell is either reproduced
or documented, and any change that moves a number fails a test. The remaining tests check the
likely cause of each discrepancy. ``docs/make_thesis_reproduction.py`` renders all of this into
``docs/thesis-reproduction.md``.

Relative values follow eqs. (2.40), (2.41), (2.44), (2.48): absolute value over the measured
height or mass. The foot-height row's COM column, which the thesis does not define, is half the
foot height (this matches all four printed cells).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

import pytest

from humoc.anthropometry import (
    BILATERAL_SEGMENTS,
    DE_LEVA,
    ELDERLY_COEFFICIENTS,
    ComConvention,
    SegmentTable,
    Sex,
    preset,
    segment_table,
)

from thesis_tables import (
    FOOT_HEIGHT,
    SEXES,
    TABLE_2_3,
    TABLE_2_4_CAPTION_ALPHAS,
    TABLE_2_4_ROWS,
    TABLE_2_5_ROWS,
    TABLE_2_6,
    TABLE_A1_ROWS,
    TABLE_A2_ROWS,
    TABLE_A3,
    inertia_cells,
    segment_cells,
)

ROOT = Path(__file__).resolve().parents[1]
DOC_SCRIPT = ROOT / "docs" / "make_thesis_reproduction.py"
DOC = ROOT / "docs" / "thesis-reproduction.md"

SEX = {"F": Sex.FEMALE, "M": Sex.MALE}
PRESET = {
    ("adult", "F"): "adult-female-average",
    ("adult", "M"): "adult-male-average",
    ("elderly", "F"): "elderly-female-average",
    ("elderly", "M"): "elderly-male-average",
}
RADIUS_AXIS = {"radius_x": 0, "radius_y": 1, "radius_z": 2}
INERTIA_AXIS = {"theta_x": 0, "theta_y": 1, "theta_z": 2}

#: (table, sex, segment, quantity); Table 2.3's cells use the segment ``"body"``.
CellKey = tuple[str, str, str, str]


@dataclass(frozen=True)
class ThesisTable:
    """One printed table: which subjects it describes, what kind of values, and its cells.

    ``kind`` is ``"absolute"`` (mm, kg), ``"relative"`` (%), ``"inertia"`` (kg m^2) or
    ``"body"`` (Table 2.3: cm, kg). ``cells`` maps sex -> segment -> quantity -> printed value.
    """

    name: str
    title: str
    age_group: str
    kind: str
    cells: dict[str, dict[str, dict[str, float]]]


TABLES: dict[str, ThesisTable] = {
    table.name: table
    for table in (
        ThesisTable(
            "A.1",
            "young adults, absolute values",
            "adult",
            "absolute",
            segment_cells(TABLE_A1_ROWS),
        ),
        ThesisTable(
            "A.2",
            "young adults, relative values",
            "adult",
            "relative",
            segment_cells(TABLE_A2_ROWS),
        ),
        ThesisTable(
            "A.3",
            "young adults, moments of inertia",
            "adult",
            "inertia",
            inertia_cells(TABLE_A3),
        ),
        ThesisTable(
            "2.3",
            "elderly subjects, measured and reconstructed adult height and mass",
            "elderly",
            "body",
            {
                sex: {"body": {key: value for key, value in row.items() if key != "subjects"}}
                for sex, row in TABLE_2_3.items()
            },
        ),
        ThesisTable(
            "2.4",
            "elderly subjects, absolute values",
            "elderly",
            "absolute",
            segment_cells(TABLE_2_4_ROWS),
        ),
        ThesisTable(
            "2.5",
            "elderly subjects, relative values (foot-height row only)",
            "elderly",
            "relative",
            segment_cells({FOOT_HEIGHT: TABLE_2_5_ROWS[FOOT_HEIGHT]}),
        ),
        ThesisTable(
            "2.6",
            "elderly subjects, moments of inertia",
            "elderly",
            "inertia",
            inertia_cells(TABLE_2_6),
        ),
    )
}

#: Cells printed with one more decimal than the rest of their column.
PRINTED_TO_HUNDREDTHS: frozenset[CellKey] = frozenset({("2.4", "M", FOOT_HEIGHT, "com")})


def printed_cells() -> list[tuple[CellKey, float]]:
    """Every printed cell, in table order."""
    return [
        ((table.name, sex, segment, quantity), value)
        for table in TABLES.values()
        for sex, segments in table.cells.items()
        for segment, quantities in segments.items()
        for quantity, value in quantities.items()
    ]


def unit(key: CellKey) -> str:
    table_name, _, _, quantity = key
    kind = TABLES[table_name].kind
    if kind == "inertia":
        return "kg m^2"
    if kind == "relative":
        return "%"
    if kind == "body":
        return "cm" if quantity.endswith("_cm") else "kg"
    return "kg" if quantity == "mass" else "mm"


def _rounds_to(value: float, printed: float, decimals: int) -> bool:
    """Whether ``value`` rounded to ``decimals`` is ``printed`` (half a unit, with float slack)."""
    return abs(value - printed) <= 0.5 * 10.0**-decimals + 1e-9


def printed_decimals(key: CellKey) -> int:
    """How many decimals the thesis prints the cell with."""
    kind = TABLES[key[0]].kind
    if kind == "inertia":
        return 4
    if kind == "body" or key in PRINTED_TO_HUNDREDTHS:
        return 2
    return 1


def tolerance(key: CellKey, printed: float) -> float:
    """The reproduction tolerance of a cell, in its printed unit (module docstring)."""
    last_digit = 10.0 ** -printed_decimals(key)
    if TABLES[key[0]].kind == "inertia":
        return max(last_digit, 0.01 * abs(printed))
    return last_digit


def rounds_to_printed(key: CellKey, printed: float) -> bool:
    """Whether humoc's value rounds to the printed one (stricter than the tolerance)."""
    return _rounds_to(computed_value(key), printed, printed_decimals(key))


def known_value_tolerance(key: CellKey) -> float:
    """How closely humoc must still give a documented discrepancy's value."""
    return 1e-6 if TABLES[key[0]].kind == "inertia" else 1e-3


@cache
def thesis_subject_table(age_group: str, sex: str) -> SegmentTable:
    """humoc's segment table for the thesis subject of a table (default settings)."""
    return segment_table(preset(PRESET[age_group, sex]))


def _absolute_si(table: SegmentTable, segment: str, quantity: str) -> float:
    if segment == FOOT_HEIGHT:
        return table.foot_height_m / 2 if quantity == "com" else table.foot_height_m
    params = table.segments[segment]
    if quantity == "mass":
        return params.mass_kg
    if quantity == "length":
        return params.length_m
    if quantity == "com":
        return params.com_m
    return params.radii_of_gyration_m[RADIUS_AXIS[quantity]]


def computed_value(key: CellKey) -> float:
    """What humoc's equations give for a printed cell, in the cell's printed unit."""
    table_name, sex, segment, quantity = key
    thesis_table = TABLES[table_name]
    table = thesis_subject_table(thesis_table.age_group, sex)
    subject = table.subject
    if thesis_table.kind == "body":
        return {
            "measured_height_cm": subject.height_m * 100,
            "measured_mass_kg": subject.mass_kg,
            "adult_height_cm": table.adult_height_m * 100,
            "adult_mass_kg": table.adult_mass_kg,
        }[quantity]
    if thesis_table.kind == "inertia":
        return table.segments[segment].inertia_kgm2[INERTIA_AXIS[quantity]]
    value = _absolute_si(table, segment, quantity)
    if thesis_table.kind == "relative":  # eqs. (2.40), (2.41), (2.44), (2.48)
        total = subject.mass_kg if quantity == "mass" else subject.height_m
        return 100 * value / total
    return value if quantity == "mass" else 1000 * value


# --- Documented discrepancies ------------------------------------------------------------------

#: Alternative de Leva (1996, Table 4) values the thesis could have used, for the cause tests.
DE_LEVA_HAND_TO_DACTYLION_MM = {"F": 170.1, "M": 187.9}  # WJC-DACT instead of WJC-MET3
DE_LEVA_SHANK_TO_ANKLE_JOINT_MM = {"F": 438.6, "M": 440.3}  # KJC-AJC instead of KJC-LMAL
#: The female upper-body alpha that reproduces Table 2.3 (1 - 0.0567 of the Table 2.4 caption).
FEMALE_ALPHA_UPPER_TABLE_2_3 = 0.9433
#: The female hand sagittal radius ratio that reproduces both Table A.1 and Table 2.4.
FEMALE_HAND_SAGITTAL_RATIO_PRINTED = 0.534


@dataclass(frozen=True)
class Discrepancy:
    """Printed cells that one cause explains, with the values humoc's equations give."""

    title: str
    cause: str
    values: dict[CellKey, float]


DISCREPANCIES: tuple[Discrepancy, ...] = (
    Discrepancy(
        "Table A.1: female forearm sagittal radius",
        "A typo in Table A.1. 70.0 mm is 26.5 % of the forearm length 264.3 mm, but de Leva's "
        "female forearm sagittal ratio is 26.1 % (68.98 mm). Table A.3's theta_x = 0.0041 kg m^2 "
        "(26.5 % would round to 0.0042) and Table 2.4's 65.0 mm (26.5 % would give 66.0 mm) "
        "both follow from 26.1 %.",
        {("A.1", "F", "forearm", "radius_x"): 68.9823},
    ),
    Discrepancy(
        "Tables A.1 and 2.4: female hand sagittal radius",
        "The thesis used a female hand sagittal ratio of about 53.4 % instead of de Leva's "
        "53.1 %. Table A.1's 41.7 mm needs 53.40-53.53 % of 78.0 mm and Table 2.4's 39.2 mm "
        "needs 53.30-53.44 % of 73.45 mm: 53.4 % gives both (41.65 and 39.22 mm), 53.5 % only "
        "the first (39.29 mm rounds to 39.3). The moments of inertia (0.0006, 0.0005 kg m^2) "
        "cannot tell the ratios apart.",
        {
            ("A.1", "F", "hand", "radius_x"): 41.418,
            ("2.4", "F", "hand", "radius_x"): 39.0008,
        },
    ),
    Discrepancy(
        "Table A.2: relative lengths of upper arm, forearm, hand and foot",
        "Not identified. These eight cells are not l_s / l_tot of Table A.1, while every other "
        "cell of Table A.2 is, the COM and radii of the same segments included. The female "
        "forearm, hand and foot values equal the male ones although de Leva's lengths differ "
        "(hand 78.0 vs 86.2 mm). No single body height reproduces the four female values; the "
        "four male values would all follow from a height of 1671.8-1673.8 mm instead of 1741 mm.",
        {
            ("A.2", "F", "upper_arm", "length"): 15.8559,
            ("A.2", "F", "forearm", "length"): 15.2334,
            ("A.2", "F", "hand", "length"): 4.4957,
            ("A.2", "F", "foot", "length"): 13.1585,
            ("A.2", "M", "upper_arm", "length"): 16.1804,
            ("A.2", "M", "forearm", "length"): 15.4451,
            ("A.2", "M", "hand", "length"): 4.9512,
            ("A.2", "M", "foot", "length"): 14.8248,
        },
    ),
    Discrepancy(
        "Table 2.3: female reconstructed adult height",
        "Table 2.3 used alpha_up = 0.9433 for the female instead of Table 2.1's 0.9488: eq. "
        "(2.35) with 0.9433 gives 163.83 cm, and the caption of Tables 2.4/2.5 lists "
        "0.0567 = 1 - 0.9433. Table 2.4's female lengths (head 217.7 mm etc.) follow from 0.9488 "
        "and 163.37 cm, so Tables 2.3 and 2.4 disagree with each other; humoc follows Table 2.1.",
        {("2.3", "F", "body", "adult_height_cm"): 163.3745},
    ),
    Discrepancy(
        "Table 2.3: reconstructed adult masses",
        "Not identified. Eq. (2.37) gives 66.83 kg (F) and 77.18 kg (M); none of the variants "
        "listed under 'Hypotheses for the adult masses' reproduces both printed values. The "
        "printed adult masses feed nothing: Table 2.4's segment masses do not use them.",
        {
            ("2.3", "F", "body", "adult_mass_kg"): 66.827,
            ("2.3", "M", "body", "adult_mass_kg"): 77.1764,
        },
    ),
    Discrepancy(
        "Table 2.4: segment masses",
        "Table 2.4's masses are beta_s * mu_s,dL * m_tot: Table 2.1's beta, de Leva's mass "
        "fraction and the measured elderly mass. Neither alpha_s (eq. 2.36) nor the "
        "reconstructed adult mass (eqs. 2.37, 2.39) enters; all 20 printed masses round from "
        "beta * mu * m_tot. The cells listed are those where eqs. (2.36)-(2.39) differ from the "
        "printed value by more than 0.1 kg.",
        {
            ("2.4", "F", "head", "mass"): 4.6857,
            ("2.4", "F", "upper_trunk", "mass"): 9.8755,
            ("2.4", "F", "mid_trunk", "mass"): 10.4937,
            ("2.4", "F", "pelvis", "mass"): 8.9322,
            ("2.4", "F", "thigh", "mass"): 8.4573,
            ("2.4", "M", "upper_trunk", "mass"): 10.7513,
            ("2.4", "M", "mid_trunk", "mass"): 16.3124,
            ("2.4", "M", "pelvis", "mass"): 11.1579,
        },
    ),
    Discrepancy(
        "Table 2.4: foot length, COM and radii",
        "Table 2.4's foot length is de Leva's relative foot length times the reconstructed adult "
        "height, without alpha_lo (214.98 and 260.56 mm); its COM and radii follow from that "
        "length. Eq. (2.34), which humoc follows, shortens the foot by alpha_lo. The foot "
        "height is shortened in Table 2.4 (70.7 and 38.2 mm need alpha_lo).",
        {
            ("2.4", "F", "foot", "length"): 213.3211,
            ("2.4", "F", "foot", "com"): 85.6271,
            ("2.4", "F", "foot", "radius_x"): 63.783,
            ("2.4", "F", "foot", "radius_y"): 59.5166,
            ("2.4", "F", "foot", "radius_z"): 29.6516,
            ("2.4", "M", "foot", "length"): 255.1634,
            ("2.4", "M", "foot", "com"): 112.6546,
            ("2.4", "M", "foot", "radius_x"): 65.577,
            ("2.4", "M", "foot", "radius_y"): 62.515,
            ("2.4", "M", "foot", "radius_z"): 31.6403,
        },
    ),
    Discrepancy(
        "Table 2.6: moments of inertia",
        "Table 2.6 follows from Table 2.4 as printed: masses beta * mu * m_tot and, for the "
        "foot, the length without alpha_lo. With these all 60 cells are reproduced within "
        "tolerance; the cells listed are those where eqs. (2.36)-(2.39), (2.46), (2.47) differ "
        "by more than the tolerance.",
        {
            ("2.6", "F", "head", "theta_x"): 0.0163134,
            ("2.6", "F", "head", "theta_y"): 0.0193308,
            ("2.6", "F", "head", "theta_z"): 0.0151317,
            ("2.6", "F", "upper_trunk", "theta_x"): 0.0889855,
            ("2.6", "F", "upper_trunk", "theta_y"): 0.0404024,
            ("2.6", "F", "upper_trunk", "theta_z"): 0.0826114,
            ("2.6", "F", "mid_trunk", "theta_x"): 0.0661912,
            ("2.6", "F", "mid_trunk", "theta_y"): 0.0442416,
            ("2.6", "F", "mid_trunk", "theta_z"): 0.0608024,
            ("2.6", "F", "pelvis", "theta_x"): 0.0440356,
            ("2.6", "F", "pelvis", "theta_y"): 0.037956,
            ("2.6", "F", "pelvis", "theta_z"): 0.0463014,
            ("2.6", "F", "upper_arm", "theta_x"): 0.0112387,
            ("2.6", "F", "upper_arm", "theta_y"): 0.0098305,
            ("2.6", "F", "thigh", "theta_x"): 0.1365253,
            ("2.6", "F", "thigh", "theta_y"): 0.1328505,
            ("2.6", "F", "thigh", "theta_z"): 0.0263142,
            ("2.6", "F", "shank", "theta_x"): 0.0345635,
            ("2.6", "F", "shank", "theta_y"): 0.0335507,
            ("2.6", "M", "head", "theta_y"): 0.0283849,
            ("2.6", "M", "head", "theta_z"): 0.0194871,
            ("2.6", "M", "upper_trunk", "theta_x"): 0.1513803,
            ("2.6", "M", "upper_trunk", "theta_y"): 0.0607836,
            ("2.6", "M", "upper_trunk", "theta_z"): 0.128349,
            ("2.6", "M", "mid_trunk", "theta_x"): 0.1657841,
            ("2.6", "M", "mid_trunk", "theta_y"): 0.1046758,
            ("2.6", "M", "mid_trunk", "theta_z"): 0.1562934,
            ("2.6", "M", "pelvis", "theta_x"): 0.0843899,
            ("2.6", "M", "pelvis", "theta_z"): 0.0768806,
            ("2.6", "M", "upper_arm", "theta_x"): 0.0163106,
            ("2.6", "M", "upper_arm", "theta_y"): 0.0145307,
            ("2.6", "M", "upper_arm", "theta_z"): 0.005013,
            ("2.6", "M", "forearm", "theta_x"): 0.0076225,
            ("2.6", "M", "forearm", "theta_y"): 0.007027,
            ("2.6", "M", "foot", "theta_x"): 0.0045765,
            ("2.6", "M", "foot", "theta_y"): 0.0041591,
        },
    ),
)

#: Every printed cell the equations do not reproduce, with the value they give (printed unit).
KNOWN_DISCREPANCIES: dict[CellKey, float] = {
    key: value for group in DISCREPANCIES for key, value in group.values.items()
}


def discrepancy_of(key: CellKey) -> Discrepancy | None:
    return next((group for group in DISCREPANCIES if key in group.values), None)


# --- Hypotheses for Table 2.3's adult masses ---------------------------------------------------


def _mass_sum(sex: str, factor: Callable[[str], float]) -> float:
    """sum over segments of factor(s) * mu_s,dL, bilateral segments twice."""
    return sum(
        factor(name) * row.mass_fraction * (2 if name in BILATERAL_SEGMENTS else 1)
        for name, row in DE_LEVA[SEX[sex]].segments.items()
    )


def adult_mass_hypotheses(sex: str) -> dict[str, float]:
    """Adult masses [kg] that variants of eq. (2.37) give for the Table 2.3 subject."""
    coefficients = ELDERLY_COEFFICIENTS[SEX[sex]]
    if sex == "F":
        table_2_3_alphas = replace(coefficients, alpha_upper=FEMALE_ALPHA_UPPER_TABLE_2_3)
    else:
        table_2_3_alphas = coefficients
    alpha, beta, alpha_2_3 = coefficients.alpha, coefficients.beta, table_2_3_alphas.alpha
    table = thesis_subject_table("elderly", sex)
    mass = table.subject.mass_kg
    return {
        "eq. (2.37): m / sum(alpha beta mu)": mass / _mass_sum(sex, lambda s: alpha(s) * beta[s]),
        "without alpha: m / sum(beta mu)": mass / _mass_sum(sex, lambda s: beta[s]),
        "without beta: m / sum(alpha mu)": mass / _mass_sum(sex, alpha),
        "alpha squared: m / sum(alpha^2 beta mu)": mass
        / _mass_sum(sex, lambda s: alpha(s) ** 2 * beta[s]),
        "female alpha_up 0.9433: m / sum(alpha beta mu)": mass
        / _mass_sum(sex, lambda s: alpha_2_3(s) * beta[s]),
        "female alpha_up 0.9433: m / sum(alpha^2 mu)": mass
        / _mass_sum(sex, lambda s: alpha_2_3(s) ** 2),
        "body-mass index kept: m (l_adult / l)^2": mass
        * (table.adult_height_m / table.subject.height_m) ** 2,
        "Table 2.4 masses over alpha: sum(beta mu m / alpha)": mass
        * _mass_sum(sex, lambda s: beta[s] / alpha(s)),
    }


# --- Every cell --------------------------------------------------------------------------------


CELLS = printed_cells()


@pytest.mark.parametrize(("key", "printed"), CELLS, ids=["-".join(key) for key, _ in CELLS])
def test_cell_is_reproduced_or_a_documented_discrepancy(key, printed):
    computed = computed_value(key)
    allowed = tolerance(key, printed)
    if key in KNOWN_DISCREPANCIES:
        assert abs(computed - printed) > allowed, f"{key} is reproduced now: drop it from the list"
        assert computed == pytest.approx(KNOWN_DISCREPANCIES[key], abs=known_value_tolerance(key))
    else:
        assert computed == pytest.approx(printed, abs=allowed + 1e-12)


def test_every_known_discrepancy_is_a_printed_cell():
    assert set(KNOWN_DISCREPANCIES) <= {key for key, _ in CELLS}
    assert sum(len(group.values) for group in DISCREPANCIES) == len(KNOWN_DISCREPANCIES)


def test_cell_count():
    # A.1, A.2, 2.4: 10 segments x 12 + foot height 4; A.3, 2.6: 60; 2.3: 8; 2.5: 4.
    assert len(CELLS) == 3 * 124 + 2 * 60 + 8 + 4


# --- Causes ------------------------------------------------------------------------------------


def test_female_adult_height_needs_alpha_upper_0_9433():
    subject = preset("elderly-female-average")
    coefficients = replace(
        ELDERLY_COEFFICIENTS[Sex.FEMALE], alpha_upper=FEMALE_ALPHA_UPPER_TABLE_2_3
    )
    height_cm = segment_table(subject, coefficients=coefficients).adult_height_m * 100
    assert height_cm == pytest.approx(TABLE_2_3["F"]["adult_height_cm"], abs=0.01)
    # ... but Table 2.4's female upper-body lengths need Table 2.1's 0.9488.
    with_0_9433 = segment_table(subject, coefficients=coefficients)
    for name in ("head", "upper_trunk", "mid_trunk", "pelvis"):
        printed = TABLE_2_4_ROWS[name][0]
        assert abs(with_0_9433.segments[name].length_m * 1000 - printed) > 0.1
        assert computed_value(("2.4", "F", name, "length")) == pytest.approx(printed, abs=0.1)


def test_caption_alphas_are_one_minus_alpha_with_sexes_crossed():
    caption = TABLE_2_4_CAPTION_ALPHAS
    female, male = ELDERLY_COEFFICIENTS[Sex.FEMALE], ELDERLY_COEFFICIENTS[Sex.MALE]
    assert 1 - caption["F"]["alpha_up"] == pytest.approx(male.alpha_upper, abs=1e-12)
    assert 1 - caption["F"]["alpha_lo"] == pytest.approx(male.alpha_lower, abs=1e-12)
    assert 1 - caption["M"]["alpha_up"] == pytest.approx(FEMALE_ALPHA_UPPER_TABLE_2_3, abs=1e-12)
    assert 1 - caption["M"]["alpha_lo"] == pytest.approx(female.alpha_lower, abs=1e-12)


def test_adult_mass_hypotheses_do_not_reproduce_table_2_3():
    for sex in SEXES:
        hypotheses = adult_mass_hypotheses(sex)
        first = next(iter(hypotheses.values()))
        assert first == pytest.approx(thesis_subject_table("elderly", sex).adult_mass_kg)
    for name in adult_mass_hypotheses("F"):
        reproduced = [
            abs(adult_mass_hypotheses(sex)[name] - TABLE_2_3[sex]["adult_mass_kg"]) <= 0.01
            for sex in SEXES
        ]
        assert not all(reproduced), f"{name} reproduces Table 2.3's adult masses"


def _table_2_4_mass(sex: str, segment: str) -> float:
    """beta_s * mu_s,dL * m_tot: the measured elderly mass distributed by Table 2.1's beta."""
    subject = thesis_subject_table("elderly", sex).subject
    row = DE_LEVA[SEX[sex]].segments[segment]
    return ELDERLY_COEFFICIENTS[SEX[sex]].beta[segment] * row.mass_fraction * subject.mass_kg


def _table_2_4_length_m(sex: str, segment: str) -> float:
    """Table 2.4's segment length: eq. (2.38), except that the foot is not shortened."""
    table = thesis_subject_table("elderly", sex)
    length = table.segments[segment].length_m
    if segment == "foot":
        length /= table.coefficients.alpha_lower
    return length


@pytest.mark.parametrize("sex", SEXES)
def test_table_2_4_masses_are_beta_mu_measured_mass(sex):
    for segment, values in segment_cells(TABLE_2_4_ROWS)[sex].items():
        if segment != FOOT_HEIGHT:
            assert _rounds_to(_table_2_4_mass(sex, segment), values["mass"], 1), segment


@pytest.mark.parametrize("sex", SEXES)
def test_table_2_4_foot_is_not_shortened_but_foot_height_is(sex):
    reference = DE_LEVA[SEX[sex]]
    table = thesis_subject_table("elderly", sex)
    foot = reference.segments["foot"]
    length = _table_2_4_length_m(sex, "foot")
    assert length == pytest.approx(foot.length_m / reference.body_height_m * table.adult_height_m)
    printed = segment_cells(TABLE_2_4_ROWS)[sex]["foot"]
    assert length * 1000 == pytest.approx(printed["length"], abs=0.1)
    assert foot.com_fraction_from_origin * length * 1000 == pytest.approx(printed["com"], abs=0.1)
    for quantity, axis in RADIUS_AXIS.items():
        radius_mm = foot.radii_fractions[axis] * length * 1000
        assert radius_mm == pytest.approx(printed[quantity], abs=0.1)
    unshortened_height_mm = table.foot_height_m / table.coefficients.alpha_lower * 1000
    printed_height = TABLE_2_4_ROWS[FOOT_HEIGHT][SEXES.index(sex)]
    assert abs(unshortened_height_mm - printed_height) > 0.1
    assert table.foot_height_m * 1000 == pytest.approx(printed_height, abs=0.1)


@pytest.mark.parametrize("sex", SEXES)
def test_table_2_6_follows_from_table_2_4_masses_and_unshortened_foot(sex):
    reference = DE_LEVA[SEX[sex]]
    for segment, printed in TABLE_2_6[sex].items():
        mass = _table_2_4_mass(sex, segment)
        length = _table_2_4_length_m(sex, segment)
        for axis, value in enumerate(printed):
            radius = reference.segments[segment].radii_fractions[axis] * length
            assert mass * radius**2 == pytest.approx(value, abs=max(1e-4, 0.01 * value))


def test_female_forearm_radius_in_table_a1_is_a_typo():
    forearm = DE_LEVA[Sex.FEMALE].segments["forearm"]
    printed = TABLE_A1_ROWS["forearm"][6]
    assert _rounds_to(100 * printed / (forearm.length_m * 1000), 26.5, 1)
    assert forearm.radii_fractions[0] == 0.261
    # Table A.3 and Table 2.4 use de Leva's 26.1 %, not the 26.5 % of Table A.1's 70.0 mm.
    mass = thesis_subject_table("adult", "F").segments["forearm"].mass_kg
    theta_x = TABLE_A3["F"]["forearm"][0]
    assert _rounds_to(mass * (0.261 * forearm.length_m) ** 2, theta_x, 4)
    assert not _rounds_to(mass * (printed / 1000) ** 2, theta_x, 4)
    elderly_length = thesis_subject_table("elderly", "F").segments["forearm"].length_m * 1000
    assert _rounds_to(0.261 * elderly_length, TABLE_2_4_ROWS["forearm"][6], 1)
    assert not _rounds_to(0.265 * elderly_length, TABLE_2_4_ROWS["forearm"][6], 1)


def test_female_hand_sagittal_radius_uses_about_53_4_percent():
    adult = thesis_subject_table("adult", "F").segments["hand"].length_m * 1000
    elderly = thesis_subject_table("elderly", "F").segments["hand"].length_m * 1000
    printed_adult, printed_elderly = TABLE_A1_ROWS["hand"][6], TABLE_2_4_ROWS["hand"][6]

    def reproduces_both(ratio):
        return _rounds_to(ratio * adult, printed_adult, 1) and _rounds_to(
            ratio * elderly, printed_elderly, 1
        )

    assert DE_LEVA[Sex.FEMALE].segments["hand"].radii_fractions[0] == 0.531
    assert reproduces_both(FEMALE_HAND_SAGITTAL_RATIO_PRINTED)
    assert not reproduces_both(0.531)
    assert not reproduces_both(0.535)


def _implied_height_mm(sex: str, segment: str) -> tuple[float, float]:
    """Body heights for which Table A.1's length over the height rounds to Table A.2's %."""
    column = SEXES.index(sex)
    length_mm, percent = TABLE_A1_ROWS[segment][column], TABLE_A2_ROWS[segment][column]
    return 100 * length_mm / (percent + 0.05), 100 * length_mm / (percent - 0.05)


def test_table_a2_arm_and_foot_lengths():
    limbs = ("upper_arm", "forearm", "hand", "foot")
    female = [_implied_height_mm("F", segment) for segment in limbs]
    male = [_implied_height_mm("M", segment) for segment in limbs]
    # No single height gives the four female values; one of 1671.8-1673.8 mm gives the male ones.
    assert max(low for low, _ in female) > min(high for _, high in female)
    low, high = max(low for low, _ in male), min(high for _, high in male)
    assert (round(low, 1), round(high, 1)) == (1671.8, 1673.8)
    for segment in ("forearm", "hand", "foot"):  # female printed as male, lengths differ
        assert TABLE_A2_ROWS[segment][0] == TABLE_A2_ROWS[segment][1]
        assert TABLE_A1_ROWS[segment][0] != TABLE_A1_ROWS[segment][1]


def test_table_a1_hand_masses_disagree_with_table_a3():
    # Within the tolerance, but de Leva's hand masses round to 0.3 / 0.4 kg, not 0.4 / 0.5 kg,
    # and Table A.3's hand inertias follow from de Leva's masses, not from the printed ones.
    for sex in SEXES:
        hand = thesis_subject_table("adult", sex).segments["hand"]
        printed_mass = segment_cells(TABLE_A1_ROWS)[sex]["hand"]["mass"]
        theta_x = TABLE_A3[sex]["hand"][0]
        assert not _rounds_to(hand.mass_kg, printed_mass, 1)
        assert _rounds_to(hand.inertia_kgm2[0], theta_x, 4)
        assert not _rounds_to(printed_mass * hand.radii_of_gyration_m[0] ** 2, theta_x, 4)


@pytest.mark.parametrize("sex", SEXES)
def test_pelvis_com_is_converted_although_eq_2_42_omits_it(sex):
    pelvis = DE_LEVA[SEX[sex]].segments["pelvis"]
    printed = segment_cells(TABLE_A1_ROWS)[sex]["pelvis"]
    from_omphalion = pelvis.com_fraction_from_origin * printed["length"]
    assert abs(from_omphalion - printed["com"]) > 1.0
    assert (1 - pelvis.com_fraction_from_origin) * printed["length"] == pytest.approx(
        printed["com"], abs=0.1
    )


@pytest.mark.parametrize("sex", SEXES)
def test_arm_com_is_measured_from_the_distal_joint(sex):
    printed = segment_cells(TABLE_A1_ROWS)[sex]
    subject = thesis_subject_table("adult", sex).subject
    de_leva_origin = segment_table(subject, com_convention=ComConvention.DE_LEVA_ORIGIN)
    for segment in ("upper_arm", "forearm", "hand"):
        row = DE_LEVA[SEX[sex]].segments[segment]
        assert row.origin in {"SJC", "EJC", "WJC"}
        assert abs(de_leva_origin.segments[segment].com_m * 1000 - printed[segment]["com"]) > 1.0
    for segment in ("head", "upper_trunk", "mid_trunk", "pelvis", "thigh", "shank", "foot"):
        assert (
            de_leva_origin.segments[segment] == thesis_subject_table("adult", sex).segments[segment]
        )


@pytest.mark.parametrize("sex", SEXES)
def test_segment_lengths_are_de_levas_met3_hand_and_malleolus_shank(sex):
    printed = segment_cells(TABLE_A1_ROWS)[sex]
    segments = DE_LEVA[SEX[sex]].segments
    assert segments["hand"].other_end == "MET3"
    assert printed["hand"]["length"] == pytest.approx(segments["hand"].length_m * 1000)
    assert abs(printed["hand"]["length"] - DE_LEVA_HAND_TO_DACTYLION_MM[sex]) > 80
    assert segments["shank"].other_end == "LMAL"
    assert printed["shank"]["length"] == pytest.approx(segments["shank"].length_m * 1000)
    assert abs(printed["shank"]["length"] - DE_LEVA_SHANK_TO_ANKLE_JOINT_MM[sex]) > 5
    # Table 2.2's "Lumbo-Sacrum" is de Leva's omphalion: the MPT and pelvis are XYPH-OMPH-MIDH.
    assert (segments["mid_trunk"].other_end, segments["pelvis"].origin) == ("OMPH", "OMPH")
    for segment in ("mid_trunk", "pelvis"):
        assert printed[segment]["length"] == pytest.approx(segments[segment].length_m * 1000)


@pytest.mark.parametrize("sex", SEXES)
def test_foot_height_is_the_rest_of_de_levas_body_height(sex):
    printed = segment_cells(TABLE_A1_ROWS)[sex]
    stacked = sum(
        printed[segment]["length"]
        for segment in ("head", "upper_trunk", "mid_trunk", "pelvis", "thigh", "shank")
    )
    height_mm = DE_LEVA[SEX[sex]].body_height_m * 1000
    assert height_mm - stacked == pytest.approx(printed[FOOT_HEIGHT]["length"], abs=1e-9)


def test_table_2_5_segment_rows_are_humocs_absolute_values_not_its_relative_ones():
    """Table 2.5 is headed relative values [%], but its segment rows are the absolute values
    (mm, kg) that humoc computes for Table 2.4 (within each cell's tolerance, or Table 2.4's
    documented discrepancy where humoc departs), never the relative values humoc computes
    for the same cells; only its foot-height row is relative (checked cell by cell above)."""
    compared = 0
    for sex, segments in segment_cells(TABLE_2_5_ROWS).items():
        for segment, quantities in segments.items():
            if segment == FOOT_HEIGHT:
                continue
            for quantity, printed in quantities.items():
                key = ("2.4", sex, segment, quantity)
                absolute = computed_value(key)
                reproduced = abs(absolute - printed) <= tolerance(key, printed)
                assert reproduced == (key not in KNOWN_DISCREPANCIES), key
                table = thesis_subject_table("elderly", sex)
                total = table.subject.mass_kg if quantity == "mass" else table.subject.height_m
                relative = 100 * _absolute_si(table, segment, quantity) / total
                assert abs(relative - printed) > tolerance(key, printed), key
                compared += 1
    assert compared == 2 * 10 * 6


# --- The generated document --------------------------------------------------------------------


def _doc_script():
    spec = importlib.util.spec_from_file_location("make_thesis_reproduction", DOC_SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_committed_document_is_up_to_date():
    expected = _doc_script().render()
    assert DOC.read_text(encoding="utf-8") == expected, (
        "regenerate: PYTHONPATH=src python docs/make_thesis_reproduction.py"
        " > docs/thesis-reproduction.md"
    )

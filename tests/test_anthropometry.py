"""Properties of the segment regression that hold for any subject (thesis §2.4.2)."""

from __future__ import annotations

import math

import pytest

from humoc.anthropometry import (
    DE_LEVA,
    PERCENTILE_SUBJECTS,
    PRESETS,
    PROSTHETIC_SHANKS,
    SEGMENT_NAMES,
    AgeGroup,
    ComConvention,
    SegmentParameters,
    Sex,
    Subject,
    preset,
    segment_table,
)
from humoc.errors import InputError

SUBJECTS = [
    Subject(sex, height, mass, group)
    for sex in Sex
    for group in AgeGroup
    for height, mass in ((1.50, 48.0), (1.72, 70.0), (1.95, 110.0))
    if (sex, group) != (Sex.UNSPECIFIED, AgeGroup.ELDERLY)
]


def test_unspecified_sex_takes_the_mean_of_de_levas_tables():
    """Every fraction of the unspecified table is the mean of the female and male ones: at the
    same height and mass, each segment's mass is the mean of the two sexes' (up to the
    renormalisation of (2.37), 1e-4), its length the mean of theirs, its COM and radii in
    between."""
    tables = {sex: segment_table(Subject(sex, 1.70, 65.0)) for sex in Sex}
    female, male, neutral = tables[Sex.FEMALE], tables[Sex.MALE], tables[Sex.UNSPECIFIED]
    for name in neutral.segments:
        f, m, u = female[name], male[name], neutral[name]
        assert u.mass_kg == pytest.approx(0.5 * (f.mass_kg + m.mass_kg), rel=1e-4)
        assert u.length_m == pytest.approx(0.5 * (f.length_m + m.length_m), rel=1e-12)
        low, high = sorted((f.com_m / f.length_m, m.com_m / m.length_m))
        assert low - 1e-12 <= u.com_m / u.length_m <= high + 1e-12
    assert neutral.total_mass_kg == pytest.approx(65.0, rel=1e-12)
    assert female["pelvis"].length_m != male["pelvis"].length_m  # the mean is not trivial


def test_the_elderly_regression_refuses_an_unspecified_sex():
    with pytest.raises(InputError, match="Table 2.1") as error:
        segment_table(Subject("unspecified", 1.65, 60.0, "elderly"))
    assert "female or male" in error.value.fix


@pytest.mark.parametrize("subject", SUBJECTS, ids=str)
def test_segment_masses_sum_to_body_mass(subject):
    table = segment_table(subject)
    assert table.total_mass_kg == pytest.approx(subject.mass_kg, rel=1e-12)


@pytest.mark.parametrize("subject", SUBJECTS, ids=str)
def test_stacked_segments_sum_to_body_height(subject):
    table = segment_table(subject)
    assert table.standing_height_m == pytest.approx(subject.height_m, rel=1e-12)


@pytest.mark.parametrize("subject", SUBJECTS, ids=str)
def test_inertia_is_mass_times_radius_squared(subject):
    for params in segment_table(subject).segments.values():
        for inertia, radius in zip(params.inertia_kgm2, params.radii_of_gyration_m, strict=True):
            assert inertia == pytest.approx(params.mass_kg * radius**2, rel=1e-12)


def test_lengths_scale_linearly_with_height_and_masses_with_mass():
    a = segment_table(Subject("male", 1.6, 60.0, "elderly"))
    b = segment_table(Subject("male", 1.8, 90.0, "elderly"))
    for name in SEGMENT_NAMES:
        assert b[name].length_m / a[name].length_m == pytest.approx(1.8 / 1.6)
        assert b[name].mass_kg / a[name].mass_kg == pytest.approx(1.5)
        # (2.49): theta = mu m l^2 rho^2
        assert b[name].inertia_kgm2[0] / a[name].inertia_kgm2[0] == pytest.approx(
            1.5 * (1.8 / 1.6) ** 2
        )


@pytest.mark.parametrize("sex", list(Sex))
def test_adult_reference_subject_returns_de_leva_values(sex):
    reference = DE_LEVA[sex]
    table = segment_table(Subject(sex, reference.body_height_m, reference.body_mass_kg))
    assert table.adult_height_m == pytest.approx(reference.body_height_m, rel=1e-12)
    for name, row in reference.segments.items():
        assert table[name].length_m == pytest.approx(row.length_m, rel=1e-12)
        # de Leva's masses sum to 99.99 % for women: (2.37) renormalises by that sum.
        assert table[name].mass_kg == pytest.approx(
            row.mass_fraction * reference.body_mass_kg, rel=2e-4
        )


def test_elderly_segments_are_shortened_by_alpha():
    adult = segment_table(Subject("female", 1.6, 60.0, "adult"))
    elderly = segment_table(Subject("female", 1.6, 60.0, "elderly"))
    # Same measured height: the elderly body has relatively longer arms (alpha_arm = 1 while
    # the stacked segments shrink), so its reconstructed adult height exceeds the measured one.
    assert elderly.adult_height_m > 1.6
    ratio_upper = elderly["head"].length_m / adult["head"].length_m
    ratio_lower = elderly["thigh"].length_m / adult["thigh"].length_m
    ratio_arm = elderly["forearm"].length_m / adult["forearm"].length_m
    assert ratio_upper / ratio_arm == pytest.approx(0.9488)
    assert ratio_lower / ratio_arm == pytest.approx(0.9923)


def test_com_conventions_differ_only_on_arm_segments():
    subject = preset("adult-male-average")
    thesis = segment_table(subject)
    origin = segment_table(subject, com_convention=ComConvention.DE_LEVA_ORIGIN)
    for name in SEGMENT_NAMES:
        if name in ("upper_arm", "forearm", "hand"):
            assert origin[name].com_m == pytest.approx(thesis[name].length_m - thesis[name].com_m)
        else:
            assert origin[name].com_m == thesis[name].com_m
    # de Leva: upper-arm COM 57.72 % of the length from the shoulder joint centre.
    assert origin["upper_arm"].com_m / origin["upper_arm"].length_m == pytest.approx(0.5772)


def test_override_replaces_one_segment_and_keeps_the_rest():
    base = segment_table(preset("adult-female-prosthetic"))
    shank = PROSTHETIC_SHANKS["transfem-gen2"]
    table = base.with_overrides({"shank": shank})
    assert table["shank"] is shank
    assert table["thigh"] == base["thigh"]
    assert table.overridden == {"shank"}
    assert table["shank"].inertia_kgm2[1] == pytest.approx(1.52 * 0.034**2)


def test_override_from_mapping_needs_every_field():
    base = segment_table(preset("adult-female-prosthetic"))
    with pytest.raises(InputError, match="com_m") as error:
        base.with_overrides(
            {"shank": {"length_m": 0.41, "mass_kg": 1.4, "radii_of_gyration_m": [0.02, 0.03, 0.01]}}
        )
    assert error.value.field == "com_m"
    with pytest.raises(InputError, match="unknown segment 'tibia'"):
        base.with_overrides({"tibia": PROSTHETIC_SHANKS["transfem-gen1"]})


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"sex": "x", "height_m": 1.7, "mass_kg": 70}, "sex"),
        ({"sex": "male", "height_m": 170, "mass_kg": 70}, "height"),
        ({"sex": "male", "height_m": -1.7, "mass_kg": 70}, "height"),
        ({"sex": "male", "height_m": float("nan"), "mass_kg": 70}, "height"),
        ({"sex": "male", "height_m": 1.7, "mass_kg": 0}, "mass"),
        ({"sex": "male", "height_m": 1.7, "mass_kg": 70000}, "mass"),
        ({"sex": "male", "height_m": 1.7, "mass_kg": "heavy"}, "mass"),
        ({"sex": "male", "height_m": 1.7, "mass_kg": 70, "age_group": "teen"}, "age_group"),
    ],
)
def test_bad_subject_input_names_the_field(kwargs, field):
    with pytest.raises(InputError) as error:
        Subject(**kwargs)
    assert error.value.field == field


def test_bad_segment_parameters_are_refused():
    with pytest.raises(InputError, match="com_m"):
        SegmentParameters(0.4, 1.0, 0.5, (0.01, 0.01, 0.01))
    with pytest.raises(InputError, match="radii"):
        SegmentParameters(0.4, 1.0, 0.2, (0.01, 0.01))


def test_presets_match_thesis_subjects():
    assert len(PERCENTILE_SUBJECTS) == 6
    p50 = preset("elderly-male-p50")
    assert (p50.height_m, p50.mass_kg, p50.age_group) == (1.705, 75.3, AgeGroup.ELDERLY)
    assert all(PRESETS[name].age_group is AgeGroup.ELDERLY for name in PERCENTILE_SUBJECTS)
    with pytest.raises(InputError, match="unknown preset"):
        preset("elderly-male-p99")


def test_percentile_subjects_grow_with_percentile():
    for sex in ("female", "male"):
        masses = [segment_table(preset(f"elderly-{sex}-p{p}")).adult_mass_kg for p in (20, 50, 80)]
        assert masses == sorted(masses)
        assert all(math.isfinite(m) for m in masses)

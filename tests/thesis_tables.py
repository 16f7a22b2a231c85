"""The thesis's printed anthropometric tables, typed in from the thesis text, as plain data.

Source: the thesis in ``../shared/reference`` (§2.4, Tables 2.3-2.6; Appendix A, Tables A.1-A.3).
Every number is exactly as printed, discrepancies included; nothing is corrected here. Which
printed cells the equations do not reproduce, and why, is kept in
``tests/test_thesis_reproduction.py`` (``KNOWN_DISCREPANCIES``) and ``docs/thesis-reproduction.md``.

Rows of the segment tables (A.1, A.2, 2.4, 2.5) list the twelve columns in the thesis's order:
length F, M; mass F, M; COM F, M; sagittal radius F, M; transversal radius F, M; longitudinal
radius F, M. ``None`` stands for the thesis's "-". The inertia tables (A.3, 2.6) give
(theta_x, theta_y, theta_z) per segment and sex.
"""

from __future__ import annotations

#: Segment keys of humoc (``humoc.anthropometry.SEGMENT_NAMES``) plus the foot-height row.
FOOT_HEIGHT = "foot_height"
SEXES = ("F", "M")

#: Quantities of the segment tables, in the thesis's column order.
SEGMENT_QUANTITIES = ("length", "mass", "com", "radius_x", "radius_y", "radius_z")
INERTIA_QUANTITIES = ("theta_x", "theta_y", "theta_z")

# fmt: off
#: Table A.1: young adults (F 173.5 cm, 61.9 kg; M 174.1 cm, 73.0 kg), absolute values.
#: Lengths, COM and radii in mm, masses in kg.
TABLE_A1_ROWS: dict[str, tuple[float | None, ...]] = {
    "head":        (243.7, 242.9, 4.1, 5.1, 125.7, 121.4, 66.0, 73.6, 71.9, 76.5, 63.6, 63.4),
    "upper_trunk": (228.0, 242.1, 9.6, 11.7, 112.9, 119.5, 106.3, 122.3, 71.5, 77.5, 102.4, 112.6),
    "mid_trunk":   (205.3, 215.5, 9.1, 11.9, 112.7, 118.5, 88.9, 103.9, 72.7, 82.5, 85.2, 100.8),
    "pelvis":      (181.5, 145.7, 7.7, 8.2, 92.2, 56.6, 78.6, 89.6, 73.0, 80.3, 80.6, 85.5),
    "upper_arm":   (275.1, 281.7, 1.6, 2.0, 116.8, 119.1, 76.5, 80.3, 71.5, 75.8, 40.7, 44.5),
    "forearm":     (264.3, 268.9, 0.9, 1.2, 143.8, 145.9, 70.0, 74.2, 67.9, 71.3, 24.8, 32.5),
    "hand":        (78.0, 86.2, 0.4, 0.5, 19.7, 18.1, 41.7, 54.1, 35.4, 44.2, 26.1, 34.6),
    "thigh":       (368.5, 422.2, 9.2, 10.3, 133.1, 172.9, 136.0, 138.9, 134.1, 138.9, 59.7, 62.9),
    "shank":       (432.3, 434.0, 3.0, 3.2, 190.9, 193.5, 117.2, 110.7, 115.4, 108.1, 40.2, 44.7),
    "foot":        (228.3, 258.1, 0.8, 1.0, 91.6, 114.0, 68.3, 66.3, 63.7, 63.2, 31.7, 32.0),
    FOOT_HEIGHT:   (75.7, 38.6, None, None, 37.9, 19.3, None, None, None, None, None, None),
}

#: Table A.2: young adults, relative values in % of body height (mass: % of body mass).
TABLE_A2_ROWS: dict[str, tuple[float | None, ...]] = {
    "head":        (14.1, 14.0, 6.7, 6.9, 7.3, 7.0, 3.8, 4.2, 4.1, 4.4, 3.7, 3.6),
    "upper_trunk": (13.1, 13.9, 15.5, 16.0, 6.5, 6.9, 6.1, 7.0, 4.1, 4.5, 5.9, 6.5),
    "mid_trunk":   (11.8, 12.4, 14.7, 16.3, 6.5, 6.8, 5.1, 6.0, 4.2, 4.7, 4.9, 5.8),
    "pelvis":      (10.5, 8.4, 12.5, 11.2, 5.3, 3.3, 4.5, 5.2, 4.2, 4.6, 4.6, 4.9),
    "upper_arm":   (16.9, 16.8, 2.6, 2.7, 6.7, 6.8, 4.4, 4.6, 4.1, 4.4, 2.4, 2.6),
    "forearm":     (16.1, 16.1, 1.4, 1.6, 8.3, 8.4, 4.0, 4.3, 3.9, 4.1, 1.4, 1.9),
    "hand":        (5.2, 5.2, 0.6, 0.6, 1.1, 1.0, 2.4, 3.1, 2.0, 2.5, 1.5, 2.0),
    "thigh":       (21.2, 24.3, 14.8, 14.2, 7.7, 9.9, 7.8, 8.0, 7.7, 8.0, 3.4, 3.6),
    "shank":       (24.9, 24.9, 4.8, 4.3, 11.0, 11.1, 6.8, 6.4, 6.7, 6.2, 2.3, 2.6),
    "foot":        (15.4, 15.4, 1.3, 1.4, 5.3, 6.6, 3.9, 3.8, 3.7, 3.6, 1.8, 1.8),
    FOOT_HEIGHT:   (4.4, 2.2, None, None, 2.2, 1.1, None, None, None, None, None, None),
}

#: Table A.3: young adults, principal moments of inertia about the COM [kg m^2].
TABLE_A3: dict[str, dict[str, tuple[float, float, float]]] = {
    "F": {
        "head":        (0.0180, 0.0214, 0.0167),
        "upper_trunk": (0.1080, 0.0490, 0.1002),
        "mid_trunk":   (0.0717, 0.0479, 0.0658),
        "pelvis":      (0.0477, 0.0411, 0.0501),
        "upper_arm":   (0.0092, 0.0081, 0.0026),
        "forearm":     (0.0041, 0.0039, 0.0005),
        "hand":        (0.0006, 0.0004, 0.0002),
        "thigh":       (0.1692, 0.1646, 0.0326),
        "shank":       (0.0409, 0.0397, 0.0048),
        "foot":        (0.0037, 0.0032, 0.0008),
    },
    "M": {
        "head":        (0.0274, 0.0297, 0.0204),
        "upper_trunk": (0.1742, 0.0699, 0.1477),
        "mid_trunk":   (0.1286, 0.0812, 0.1213),
        "pelvis":      (0.0655, 0.0526, 0.0596),
        "upper_arm":   (0.0128, 0.0114, 0.0039),
        "forearm":     (0.0065, 0.0060, 0.0013),
        "hand":        (0.0013, 0.0009, 0.0005),
        "thigh":       (0.1994, 0.1994, 0.0409),
        "shank":       (0.0387, 0.0369, 0.0063),
        "foot":        (0.0044, 0.0040, 0.0010),
    },
}

#: Table 2.3: measured elderly height [cm] and mass [kg] of the clinical study, and the
#: "calculated adult" height [cm] and mass [kg] reconstructed by eqs. (2.35) and (2.37).
TABLE_2_3: dict[str, dict[str, float]] = {
    "F": {"subjects": 116, "measured_height_cm": 158.60, "measured_mass_kg": 65.26,
          "adult_height_cm": 163.83, "adult_mass_kg": 69.49},
    "M": {"subjects": 31, "measured_height_cm": 170.59, "measured_mass_kg": 74.97,
          "adult_height_cm": 175.76, "adult_mass_kg": 77.51},
}

#: Table 2.4: average elderly subjects (F 158.6 cm, 65.26 kg; M 170.59 cm, 74.97 kg), absolute
#: values. Lengths, COM and radii in mm, masses in kg. (The male foot-height COM, 19.08, is
#: printed with two decimals.)
TABLE_2_4_ROWS: dict[str, tuple[float | None, ...]] = {
    "head":        (217.7, 235.8, 4.8, 5.2, 112.3, 117.8, 59.0, 71.4, 64.2, 74.3, 56.8, 61.5),
    "upper_trunk": (203.7, 235.0, 10.2, 10.9, 100.8, 115.9, 94.9, 118.7, 64.0, 75.2, 91.5, 109.3),
    "mid_trunk":   (183.4, 209.2, 10.8, 16.5, 100.7, 115.0, 79.4, 100.8, 64.9, 80.1, 76.1, 97.9),
    "pelvis":      (162.2, 141.4, 9.2, 11.3, 82.4, 54.9, 70.2, 87.0, 65.2, 77.9, 72.0, 83.0),
    "upper_arm":   (259.1, 284.4, 2.1, 2.4, 110.0, 120.2, 72.0, 81.1, 67.4, 76.5, 38.3, 44.9),
    "forearm":     (248.9, 271.5, 0.7, 1.3, 135.4, 147.3, 65.0, 74.9, 64.0, 71.9, 23.4, 32.9),
    "hand":        (73.5, 87.0, 0.3, 0.5, 18.6, 18.3, 39.2, 54.7, 33.4, 44.6, 24.6, 34.9),
    "thigh":       (344.3, 417.4, 8.3, 7.1, 124.4, 170.9, 127.1, 137.3, 125.3, 137.3, 55.8, 62.2),
    "shank":       (403.9, 429.1, 2.8, 3.2, 178.4, 191.3, 109.5, 109.4, 107.9, 106.8, 37.6, 44.2),
    "foot":        (215.0, 260.6, 1.0, 1.1, 86.3, 115.0, 64.3, 67.0, 60.0, 63.8, 29.9, 32.3),
    FOOT_HEIGHT:   (70.7, 38.2, None, None, 35.4, 19.08, None, None, None, None, None, None),
}

#: Table 2.5 as printed: headed "relative values [%]", but every segment row repeats Table 2.4's
#: absolute numbers; only the foot-height row holds relative values (% of measured height).
TABLE_2_5_ROWS: dict[str, tuple[float | None, ...]] = {
    "head":        (217.7, 235.8, 4.8, 5.2, 112.3, 117.8, 59.0, 71.4, 64.2, 74.3, 56.8, 61.5),
    "upper_trunk": (203.7, 235.0, 10.2, 10.9, 100.8, 115.9, 94.9, 118.7, 64.0, 75.2, 91.5, 109.3),
    "mid_trunk":   (183.4, 209.2, 10.8, 16.5, 100.7, 115.0, 79.4, 100.8, 64.9, 80.1, 76.1, 97.9),
    "pelvis":      (162.2, 141.4, 9.2, 11.3, 82.4, 54.9, 70.2, 87.0, 65.2, 77.9, 72.0, 83.0),
    "upper_arm":   (259.1, 284.4, 2.1, 2.4, 110.0, 120.2, 72.0, 81.1, 67.4, 76.5, 38.3, 44.9),
    "forearm":     (248.9, 271.5, 0.7, 1.3, 135.4, 147.3, 65.0, 74.9, 64.0, 71.9, 23.4, 32.9),
    "hand":        (73.5, 87.0, 0.3, 0.5, 18.6, 18.3, 39.2, 54.7, 33.4, 44.6, 24.6, 34.9),
    "thigh":       (344.3, 417.4, 8.3, 7.1, 124.4, 170.9, 127.1, 137.3, 125.3, 137.3, 55.8, 62.2),
    "shank":       (403.9, 429.1, 2.8, 3.2, 178.4, 191.3, 109.5, 109.4, 107.9, 106.8, 37.6, 44.2),
    "foot":        (215.0, 260.6, 1.0, 1.1, 86.3, 115.0, 64.3, 67.0, 60.0, 63.8, 29.9, 32.3),
    FOOT_HEIGHT:   (4.5, 2.2, None, None, 2.2, 1.1, None, None, None, None, None, None),
}

#: Table 2.6: average elderly subjects, principal moments of inertia about the COM [kg m^2].
TABLE_2_6: dict[str, dict[str, tuple[float, float, float]]] = {
    "F": {
        "head":        (0.0168, 0.0199, 0.0156),
        "upper_trunk": (0.0916, 0.0416, 0.0850),
        "mid_trunk":   (0.0681, 0.0455, 0.0626),
        "pelvis":      (0.0453, 0.0391, 0.0477),
        "upper_arm":   (0.0110, 0.0096, 0.0031),
        "forearm":     (0.0031, 0.0030, 0.0004),
        "hand":        (0.0005, 0.0004, 0.0002),
        "thigh":       (0.1344, 0.1307, 0.0259),
        "shank":       (0.0340, 0.0330, 0.0040),
        "foot":        (0.0042, 0.0037, 0.0009),
    },
    "M": {
        "head":        (0.0265, 0.0287, 0.0197),
        "upper_trunk": (0.1530, 0.0614, 0.1297),
        "mid_trunk":   (0.1675, 0.1058, 0.1579),
        "pelvis":      (0.0853, 0.0684, 0.0777),
        "upper_arm":   (0.0158, 0.0141, 0.0049),
        "forearm":     (0.0074, 0.0068, 0.0014),
        "hand":        (0.0015, 0.0010, 0.0006),
        "thigh":       (0.1340, 0.1340, 0.0275),
        "shank":       (0.0383, 0.0366, 0.0063),
        "foot":        (0.0047, 0.0043, 0.0011),
    },
}
# fmt: on

#: The caption of Tables 2.4 and 2.5, as printed: "alpha" values given per sex.
TABLE_2_4_CAPTION_ALPHAS: dict[str, dict[str, float]] = {
    "F": {"alpha_up": 0.0386, "alpha_lo": 0.0207},
    "M": {"alpha_up": 0.0567, "alpha_lo": 0.0077},
}


def segment_cells(
    rows: dict[str, tuple[float | None, ...]],
) -> dict[str, dict[str, dict[str, float]]]:
    """Unpack twelve-column rows into ``{sex: {segment: {quantity: value}}}``, skipping "-"."""
    cells: dict[str, dict[str, dict[str, float]]] = {sex: {} for sex in SEXES}
    for segment, row in rows.items():
        for index, value in enumerate(row):
            if value is None:
                continue
            quantity = SEGMENT_QUANTITIES[index // 2]
            cells[SEXES[index % 2]].setdefault(segment, {})[quantity] = value
    return cells


def inertia_cells(
    table: dict[str, dict[str, tuple[float, float, float]]],
) -> dict[str, dict[str, dict[str, float]]]:
    """Unpack (theta_x, theta_y, theta_z) rows into ``{sex: {segment: {quantity: value}}}``."""
    return {
        sex: {
            segment: dict(zip(INERTIA_QUANTITIES, values, strict=True))
            for segment, values in segments.items()
        }
        for sex, segments in table.items()
    }

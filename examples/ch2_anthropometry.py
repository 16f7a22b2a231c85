"""Thesis §2.4 and Table 6.3: segment parameters of the six elderly percentile subjects.

Computes the elderly regression (eqs. 2.33-2.49, Table 2.1) for the 20th, 50th and 80th
percentile women and men and prints their segment lengths and masses beside de Leva's young
adult of the same height and mass, the comparison that motivates the regression.

    python examples/ch2_anthropometry.py [--smoke]
"""

from __future__ import annotations

import sys

from humoc.anthropometry import PERCENTILE_SUBJECTS, AgeGroup, Subject, preset, segment_table

SEGMENTS = ("head", "upper_trunk", "mid_trunk", "pelvis", "upper_arm", "forearm", "thigh", "shank")


def main(smoke: bool = False) -> None:
    names = PERCENTILE_SUBJECTS[:2] if smoke else PERCENTILE_SUBJECTS
    print(
        f"{'subject':<20}{'segment':<13}{'length m':>9}{'adult m':>9}{'mass kg':>9}{'adult kg':>9}"
    )
    for name in names:
        elderly = preset(name)
        adult = Subject(elderly.sex, elderly.height_m, elderly.mass_kg, AgeGroup.ADULT, "adult")
        old, young = segment_table(elderly), segment_table(adult)
        for segment in SEGMENTS:
            a, b = old[segment], young[segment]
            print(
                f"{name:<20}{segment:<13}{a.length_m:9.4f}{b.length_m:9.4f}"
                f"{a.mass_kg:9.3f}{b.mass_kg:9.3f}"
            )


if __name__ == "__main__":
    main("--smoke" in sys.argv)

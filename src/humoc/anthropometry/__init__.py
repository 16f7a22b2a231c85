"""Body-segment parameters from height and mass (thesis §1.4, §2.4, Appendix A).

Pure functions and data; nothing here depends on another humoc layer.
"""

from humoc.anthropometry.de_leva import BILATERAL_SEGMENTS, DE_LEVA, SEGMENT_NAMES
from humoc.anthropometry.presets import (
    PERCENTILE_SUBJECTS,
    PRESETS,
    PROSTHETIC_SHANKS,
    preset,
)
from humoc.anthropometry.regression import (
    ADULT_COEFFICIENTS,
    ELDERLY_COEFFICIENTS,
    AgeingCoefficients,
    ComConvention,
    SegmentParameters,
    SegmentTable,
    segment_table,
)
from humoc.anthropometry.subject import AgeGroup, Sex, Subject

__all__ = [
    "ADULT_COEFFICIENTS",
    "BILATERAL_SEGMENTS",
    "DE_LEVA",
    "ELDERLY_COEFFICIENTS",
    "PERCENTILE_SUBJECTS",
    "PRESETS",
    "PROSTHETIC_SHANKS",
    "SEGMENT_NAMES",
    "AgeGroup",
    "AgeingCoefficients",
    "ComConvention",
    "SegmentParameters",
    "SegmentTable",
    "Sex",
    "Subject",
    "preset",
    "segment_table",
]

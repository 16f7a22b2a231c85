"""humoc: human motion optimal control.

The names users import; everything else is reachable through the layer packages
(``humoc.anthropometry``, ``humoc.model``, ``humoc.dynamics``, ``humoc.ocp``).
"""

from humoc.anthropometry import AgeGroup, SegmentParameters, Sex, Subject, preset, segment_table
from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.model import (
    HumanModel,
    build_gait_model,
    build_prosthetic_model,
    build_sts_model,
    write_biomod,
)
from humoc.ocp import OptimalControlProblem, Phase, Solution

__all__ = [
    "AgeGroup",
    "HumanModel",
    "InputError",
    "ModelFunctions",
    "OptimalControlProblem",
    "Phase",
    "SegmentParameters",
    "Sex",
    "Solution",
    "Subject",
    "build_gait_model",
    "build_prosthetic_model",
    "build_sts_model",
    "preset",
    "segment_table",
    "write_biomod",
]

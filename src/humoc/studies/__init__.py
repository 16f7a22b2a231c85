"""Studies built on the optimal-control engine: gait reconstruction (thesis Chapter 5),
sit-to-stand synthesis (Chapter 6) and device design (Chapter 7).

Each study has ``problem`` (the whole :class:`~humoc.ocp.OptimalControlProblem`, nothing is
added at solve time) and ``solve(solver=..., progress=..., parallel_threads=...,
codegen=...)``, and returns a :class:`StudyResult` (``solve_summary``, ``summary()``,
``to_dict()``); the result folders' files are written by the ``*_files`` modules.
"""

from humoc.studies.device_design import DesignResult, DeviceDesign, NurseDesign, RollatorDesign
from humoc.studies.gait_reconstruction import (
    GaitReconstruction,
    ReconstructionResult,
    ReconstructionSettings,
)
from humoc.studies.result import SolveSummary, StudyResult
from humoc.studies.sit_to_stand import SitToStand, SitToStandResult, SitToStandSettings

__all__ = [
    "DesignResult",
    "DeviceDesign",
    "GaitReconstruction",
    "NurseDesign",
    "ReconstructionResult",
    "ReconstructionSettings",
    "RollatorDesign",
    "SitToStand",
    "SitToStandResult",
    "SitToStandSettings",
    "SolveSummary",
    "StudyResult",
]

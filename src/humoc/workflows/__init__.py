"""Workflow steps: one function per user-level task, taking its inputs (paths or domain
objects) and a settings dataclass and writing a result folder with its ``results.json``.

The command line, ``humoc batch`` and ``humoc demo`` are thin shells over these functions
(:data:`WORKFLOWS`); a script or a test calls them directly. docs/architecture.md places this
layer between the studies and the batch runner.
"""

from humoc.workflows.analysis import AnalysisSettings, analysis_folder, load_motion
from humoc.workflows.design import DesignSettings, design_folder
from humoc.workflows.ik import IKSettings, ik_folder
from humoc.workflows.models import (
    AnthropometrySettings,
    ModelSettings,
    anthropometry_folder,
    build_model,
    model_folder,
)
from humoc.workflows.output import Reporter, json_ready, prepare_output_folder, write_results
from humoc.workflows.reconstruction import (
    ReconstructionStepSettings,
    reconstruct_trial,
    reconstruction_folder,
)
from humoc.workflows.registry import WORKFLOWS, Workflow
from humoc.workflows.sit_to_stand import SitToStandStepSettings, sit_to_stand_folder
from humoc.workflows.synthetic import SyntheticSettings, synthetic_folder

__all__ = [
    "WORKFLOWS",
    "AnalysisSettings",
    "AnthropometrySettings",
    "DesignSettings",
    "IKSettings",
    "ModelSettings",
    "ReconstructionStepSettings",
    "Reporter",
    "SitToStandStepSettings",
    "SyntheticSettings",
    "Workflow",
    "analysis_folder",
    "anthropometry_folder",
    "build_model",
    "design_folder",
    "ik_folder",
    "json_ready",
    "load_motion",
    "model_folder",
    "prepare_output_folder",
    "reconstruct_trial",
    "reconstruction_folder",
    "sit_to_stand_folder",
    "synthetic_folder",
    "write_results",
]

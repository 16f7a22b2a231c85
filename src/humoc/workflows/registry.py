"""The registry of workflow steps: one entry per user-level task, shared by the command line
(a subcommand per step), ``humoc batch`` (its per-trial steps) and ``humoc demo``.

A step's function takes its inputs (paths or domain objects), the output folder, an instance
of its settings type and a :class:`humoc.workflows.output.Reporter`; it writes the folder with
its ``results.json`` and returns the results. The name is the one its ``results.json`` records
as ``command`` and the subcommand that runs it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from humoc.workflows import (
    analysis,
    design,
    ik,
    models,
    preparation,
    reconstruction,
    sit_to_stand,
    synthetic,
)


@dataclass(frozen=True)
class Workflow:
    """One step: its ``name``, the function that runs it, the type of its settings, and a
    one-line ``summary`` (the subcommand's help)."""

    name: str
    run: Callable[..., object]
    settings: type
    summary: str


WORKFLOWS: dict[str, Workflow] = {
    step.name: step
    for step in (
        Workflow(
            models.ANTHROPOMETRY,
            models.anthropometry_folder,
            models.AnthropometrySettings,
            "segment table of a subject (thesis section 2.4)",
        ),
        Workflow(
            models.MODEL, models.model_folder, models.ModelSettings, "write a human model as bioMod"
        ),
        Workflow(
            synthetic.NAME,
            synthetic.synthetic_folder,
            synthetic.SyntheticSettings,
            "generate a synthetic walking trial (C3D) of the 3D gait model",
        ),
        Workflow(
            ik.NAME,
            ik.ik_folder,
            ik.IKSettings,
            "scale the gait model and fit joint angles to markers (inverse kinematics)",
        ),
        Workflow(
            analysis.NAME,
            analysis.analysis_folder,
            analysis.AnalysisSettings,
            "stability and gait analysis of a recorded motion (thesis ch. 4, sec. 5.3)",
        ),
        Workflow(
            reconstruction.NAME,
            reconstruction.reconstruct_trial,
            reconstruction.ReconstructionStepSettings,
            "dynamic reconstruction of a recorded stride (thesis ch. 5)",
        ),
        Workflow(
            sit_to_stand.NAME,
            sit_to_stand.sit_to_stand_folder,
            sit_to_stand.SitToStandStepSettings,
            "optimal sit-to-stand (thesis ch. 6)",
        ),
        Workflow(
            design.NAME,
            design.design_folder,
            design.DesignSettings,
            "optimal design of sit-to-stand assistance devices (thesis ch. 7)",
        ),
        Workflow(
            preparation.NAME,
            preparation.preparation_folder,
            preparation.PreparationSettings,
            "compile the reconstruction's node derivatives once, for every subject",
        ),
    )
}

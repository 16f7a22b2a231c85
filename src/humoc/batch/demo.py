"""The demo: the main job on built-in subjects, from models to an HTML report.

Builds the elderly 50th-percentile male sit-to-stand model and the 3D gait model of the
average young adult male (segment tables, bioMod files); generates a synthetic walking trial
(``out/synthetic``), runs inverse kinematics (``out/ik``), the stability analysis
(``out/analyze``) and the dynamic reconstruction of a stride (``out/reconstruct``) on it, the
sit-to-stand of the three mobility levels (``out/sts``), and writes ``out/report.html``. Each
step is the function of :data:`humoc.workflows.WORKFLOWS` of its name, called directly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from humoc.anthropometry import preset
from humoc.model import build_gait_model, build_sts_model
from humoc.report.page import write_report
from humoc.workflows import (
    WORKFLOWS,
    AnalysisSettings,
    IKSettings,
    ReconstructionStepSettings,
    SitToStandStepSettings,
    SyntheticSettings,
    load_motion,
)
from humoc.workflows.models import format_segment_table, write_model
from humoc.workflows.output import Reporter, prepare_output_folder, write_results
from humoc.workflows.sit_to_stand import ALL_LEVELS

NAME = "demo"
REPORT_FILE = "report.html"
#: The status of a step in ``results.json``'s ``steps``: the exit status of its command.
STEP_OK, STEP_FAILED = 0, 1
#: Steps the later ones need: the demo stops after one of them fails.
NEEDED_STEPS = ("synthetic", "ik")


@dataclass(frozen=True)
class DemoSettings:
    """What the demo runs.

    Attributes:
        models_only: build and write the two models only (a second or two), no steps and no
            report.
    """

    models_only: bool = False


def _steps(out: Path) -> list[tuple[str, Callable[[Path, Reporter], dict]]]:
    """(step name, run(folder, reporter) -> results) in order; each writes its own folder."""
    walk, static = out / "synthetic" / "walk.c3d", out / "synthetic" / "static.c3d"
    ik_folder = out / "ik"

    def analyse(folder: Path, reporter: Reporter) -> dict:
        motion = load_motion(ik_folder)
        return WORKFLOWS["analyze"].run(motion, folder, AnalysisSettings(), reporter)

    return [
        ("synthetic", lambda f, r: WORKFLOWS["synthetic"].run(f, SyntheticSettings(), r)),
        (
            "ik",
            lambda f, r: WORKFLOWS["ik"].run(
                walk, f, IKSettings(sex="male"), static=static, reporter=r
            ),
        ),
        ("analyze", analyse),
        (
            "reconstruct",
            lambda f, r: WORKFLOWS["reconstruct"].run(
                walk, f, ReconstructionStepSettings(), ik_path=ik_folder, reporter=r
            ),
        ),
        (
            "sts",
            lambda f, r: WORKFLOWS["sts"].run(f, SitToStandStepSettings(level=ALL_LEVELS), r),
        ),
    ]


def run_steps(out: Path, reporter: Reporter) -> dict[str, int]:
    """Synthetic walk -> ik -> analyze and reconstruct, sit-to-stand levels into
    ``out/<step>``; the status of each step (:data:`STEP_OK`, or :data:`STEP_FAILED` for a
    solve that did not converge). Bad input and unexpected errors propagate."""
    statuses = {}
    for name, run in _steps(out):
        folder = prepare_output_folder(out / name, force=True)
        reporter.result(f"\n== {name}: {folder} ==")
        results = run(folder, reporter)
        statuses[name] = STEP_OK if results.get("converged", True) else STEP_FAILED
        if statuses[name] != STEP_OK:
            reporter.error(f"{name}: did not converge: its results.json says converged=false")
            if name in NEEDED_STEPS:
                break
    return statuses


def demo_folder(
    out: Path, settings: DemoSettings | None = None, reporter: Reporter | None = None
) -> dict:
    """Run the demo into ``out`` (created when missing; humoc's files in it are replaced):
    the models, then unless ``models_only`` the steps and the report. Returns the results of
    ``out/results.json`` (``models``, ``steps``: the status of each step) and, unless
    ``models_only``, ``report``: the page's path."""
    settings = settings or DemoSettings()
    reporter = reporter or Reporter(echo=False)
    out.mkdir(parents=True, exist_ok=True)
    models = [
        build_sts_model(preset("elderly-male-p50")),
        build_gait_model(preset("adult-male-average")),
    ]
    entries = []
    for model in models:
        reporter.result(f"\n== {model.kind}: {model.nq} DoFs ==")
        reporter.result(format_segment_table(model.segment_table))
        entries.append(write_model(model, out, reporter))
    steps = {} if settings.models_only else run_steps(out, reporter)
    results = {"models": entries, "steps": steps}
    path = write_results(out, NAME, results)
    reporter.progress(f"wrote {path}")
    if not settings.models_only:
        report_path = write_report([out], out / REPORT_FILE)
        reporter.result(f"\nreport: {report_path.resolve()}")
        return {**results, "report": report_path}
    return results

"""Benchmark: whole-stride reconstruction of the Plug-in-Gait walk (thesis ch. 5).

The 34-DoF model scaled from the static trial (47.5 kg, 1.505 m) is fitted to the inverse
kinematics of the stride from the left toe off at 2.653 s to the next at 3.659 s, with the
twelve stages of Fig. 5.2 (eight phases, four impacts; by default with the hallux push-off and
hinged forefeet, or as the thesis draws them) or the reduced flat-foot sequence (four phases,
two impacts). The IK itself (about 5 s) is run once before the cases and is not timed;
``wall_s`` covers building the problem, the transcription, the solver set-up, the solve and
the validation against the plates.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/gait_reconstruction.py [case ...]
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from harness import report, run_cases

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap" / "gait_fullbody"
MOTION = DATA / "btk_PiG_Motion-FlatFoot-Full.c3d"
STATIC = DATA / "btk_PiG_Calibration-FlatFoot-Full.c3d"
IK_FOLDER = Path(tempfile.gettempdir()) / "humoc_benchmark_pig_ik"

COLUMNS = [
    "case",
    "status",
    "iterations",
    "wall_s",
    "solve_s",
    "setup_s",
    "peak_rss_mb",
    "joint_rms_deg",
    "max_defect",
    "right_vertical_r",
    "right_vertical_rmse_bw",
    "left_vertical_r",
    "left_vertical_rmse_bw",
]


def prepare_ik() -> None:
    from humoc.mocap import fill_gaps, inverse_kinematics, load_trial, low_pass, scale_model
    from humoc.mocap.ik_files import write_ik_folder

    if (IK_FOLDER / "ik.mot").is_file():
        return
    scaling = scale_model(load_trial(STATIC), mass_kg=47.5, height_m=1.505, sex="female")
    trial = load_trial(MOTION)
    result = inverse_kinematics(scaling.model, low_pass(fill_gaps(trial.markers)))
    write_ik_folder(IK_FOLDER, result, scaling.model)


def _run(threads: int = 1, codegen: bool = False, max_iterations: int = 500, **settings) -> dict:
    """One reconstruction with ``ReconstructionSettings(**settings)`` (defaults otherwise)."""
    from humoc.mocap import load_ik_result, load_trial
    from humoc.ocp import Ipopt
    from humoc.studies.gait_reconstruction import (
        GaitReconstruction,
        ReconstructionSettings,
        grf_validation,
    )

    ik = load_ik_result(IK_FOLDER)
    trial = load_trial(MOTION)
    study = GaitReconstruction.from_trial(trial, ik, ReconstructionSettings(**settings))
    result = study.solve(
        Ipopt(max_iterations=max_iterations), parallel_threads=threads, codegen=codegen
    )
    validation = grf_validation(result, trial.force_plates)
    row = {
        "status": result.solution.status,
        "iterations": result.solution.iterations,
        "solve_s": result.solution.timings_s["solve"],
        "setup_s": result.solution.timings_s["setup"],
        "joint_rms_deg": result.joint_rms_deg(),
        "max_defect": result.solution.max_constraint_violation,
        "phase_durations_s": result.phase_durations_s,
    }
    for foot in ("right", "left"):
        row[f"{foot}_vertical_r"] = validation["vertical_r"].get(foot, float("nan"))
        row[f"{foot}_vertical_rmse_bw"] = validation["vertical_rmse_bw"].get(foot, float("nan"))
    return row


THESIS = {"sequence": "thesis", "forefoot_contact": "sole"}


def default_12_stages():
    """The default settings: Fig. 5.2's stages with the hallux push-off, hinged forefeet."""
    return _run()


def thesis_12_stages():
    """Fig. 5.2 as drawn, the forefoot on its sole points."""
    return _run(**THESIS)


def prepare_codegen_cache() -> None:
    """Fill the code-generation cache (``$HUMOC_CACHE``) before the cached cases: into an
    empty cache this compiles about 100 libraries (2.5-3 minutes on two cores); untimed."""
    _run(max_iterations=0, codegen=True)


def default_12_stages_codegen_cached():
    """Node derivatives compiled to C, loaded from the cache."""
    return _run(codegen=True)


def default_12_stages_codegen_cached_2_threads():
    return _run(threads=2, codegen=True)


def default_12_stages_2_threads():
    return _run(threads=2)


def flat_6_stages():
    return _run(sequence="flat")


def flat_6_stages_2_threads():
    return _run(threads=2, sequence="flat")


CASES = [
    "default_12_stages",
    "thesis_12_stages",
    "default_12_stages_2_threads",
    "default_12_stages_codegen_cached",
    "default_12_stages_codegen_cached_2_threads",
    "flat_6_stages",
    "flat_6_stages_2_threads",
]

if __name__ == "__main__":
    prepare_ik()
    chosen = sys.argv[1:] or CASES
    if any("codegen" in case for case in chosen):
        prepare_codegen_cache()
    rows = run_cases("gait_reconstruction", chosen, timeout_s=900)
    report("gait_reconstruction", rows, COLUMNS)

"""Thesis Chapter 5 (§5.2.2, Fig. 5.2): dynamic reconstruction of a recorded stride of the
Plug-in-Gait walk in ../shared/data/mocap/gait_fullbody/, as a 12-stage optimal control problem
of the 34-DoF model fitted to inverse kinematics, then compared with the force plates.

    python examples/ch5_gait_reconstruction.py [--smoke]

The full run takes about half a minute on two cores. ``--smoke`` builds the same problem and stops
IPOPT after two iterations (a check that the pipeline runs, not a reconstruction).
"""

from __future__ import annotations

import sys
from pathlib import Path

from humoc.mocap import fill_gaps, inverse_kinematics, load_trial, low_pass, scale_model
from humoc.ocp import Ipopt
from humoc.studies.gait_reconstruction import (
    GaitReconstruction,
    ReconstructionSettings,
    grf_validation,
    reconstruction_events,
)

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "mocap" / "gait_fullbody"


def main(smoke: bool = False) -> None:
    walk, static = (DATA / f"btk_PiG_{k}-FlatFoot-Full.c3d" for k in ("Motion", "Calibration"))
    if not walk.is_file():
        sys.exit(f"the recording is not at {walk}: put ../shared beside the repository")
    trial = load_trial(walk)
    scaling = scale_model(
        load_trial(static), mass_kg=trial.mass_kg, height_m=trial.height_m, sex="female"
    )
    ik = inverse_kinematics(scaling.model, low_pass(fill_gaps(trial.markers)))
    settings = ReconstructionSettings()
    study = GaitReconstruction(
        scaling.model,
        ik.time_s,
        ik.q,
        reconstruction_events(trial),
        settings,
        plates=trial.force_plates,
        source=str(walk),
    )
    impacts = sum(1 for stage in study.stages if stage.spec.impact)
    print(
        f"{len(study.stages)} phases and {impacts} impacts (the 12 stages of Fig. 5.2) from "
        f"{study.start_s:.3f} s:"
    )
    for stage in study.stages:
        print(f"  {stage.name}" + ("  (after an impact)" if stage.spec.impact else ""))
    result = study.solve(Ipopt(max_iterations=2) if smoke else None)
    summary = result.summary()
    print(
        f"{summary['solver_status']} after {summary['iterations']} iterations; joint RMS "
        f"{summary['joint_rms_deg']:.2f} deg against inverse kinematics"
    )
    if smoke:
        return
    validation = grf_validation(result, trial.force_plates)
    for foot, r in validation.get("vertical_r", {}).items():
        rmse = 100 * validation["vertical_rmse_bw"][foot]
        print(f"  {foot} foot, vertical force against the plate: r {r:.3f}, RMSE {rmse:.1f}% BW")


if __name__ == "__main__":
    main("--smoke" in sys.argv)

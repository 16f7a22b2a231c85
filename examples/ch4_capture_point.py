"""Thesis Chapter 4 and §5.3: capture point, orbital energy and gait parameters of a recorded
walk (the Plug-in-Gait trial in ../shared/data/mocap/gait_fullbody/), from inverse kinematics
of a model scaled to the subject's static trial.

    python examples/ch4_capture_point.py [--smoke]

``--smoke`` runs the inverse kinematics on the first 120 frames only.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from humoc.mocap import fill_gaps, inverse_kinematics, load_trial, low_pass, scale_model
from humoc.stability import analysis

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "mocap" / "gait_fullbody"


def main(smoke: bool = False) -> None:
    walk, static = (DATA / f"btk_PiG_{k}-FlatFoot-Full.c3d" for k in ("Motion", "Calibration"))
    if not walk.is_file():
        sys.exit(f"the recording is not at {walk}: put ../shared beside the repository")
    trial = load_trial(walk)  # markers, plates, events, 47.5 kg and 1.505 m from the file
    scaling = scale_model(
        load_trial(static), mass_kg=trial.mass_kg, height_m=trial.height_m, sex="female"
    )
    markers = low_pass(fill_gaps(trial.markers))
    frames = slice(0, 120) if smoke else None
    ik = inverse_kinematics(scaling.model, markers, frames=frames)
    print(f"inverse kinematics: {ik.q.shape[0]} frames, marker RMS {100 * ik.rms_m.mean():.2f} cm")
    if smoke:
        return
    motion = analysis.motion_from_model(
        scaling.model, ik.q, ik.time_s, trial.events, trial.force_plates, str(walk)
    )
    result = analysis.analyze_motion(motion)
    print(f"gait velocity {result.gait.gait_velocity_m_s:.3f} m/s (Table 5.5)")
    for side, values in result.gait.per_side.items():
        print(
            f"  {side}: step length {100 * values['step_length_m']:.1f} cm, front foot "
            f"outreach {100 * values['front_foot_outreach_m']:.1f} cm"
        )
    print("residual orbital energy around each heel strike (Table 5.6), sagittal part:")
    for strike in result.heel_strikes:
        print(
            f"  {strike.side} at {strike.heel_strike_s:.2f} s: before "
            f"{strike.energy_before[0]:+.3f}, after {strike.energy_after[0]:+.3f} m^2/s^2"
        )
    margin = result.margin_of_stability_m
    print(f"smallest margin of stability {np.nanmin(margin):.3f} m (eq. 4.23)")


if __name__ == "__main__":
    main("--smoke" in sys.argv)

"""Benchmark: stability and gait analysis of recorded walks (humoc.stability).

Cases: the analysis of a trial (markers, file COM, plates, events) and of a model motion
(centroidal functions built from the 34-DoF model, COM, contact points and angular momentum
for every frame, then the analysis). Times of the steps are reported apart; the recordings are
those of ``../shared/data/mocap``.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/stability_analysis.py [case ...]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from humoc.anthropometry import Sex, Subject
from humoc.mocap import load_trial
from humoc.model import build_gait_model
from humoc.stability.analysis import analyze_motion, motion_from_model, motion_from_trial

from harness import report, run_cases

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap"
PIG = DATA / "gait_fullbody/btk_PiG_Motion-FlatFoot-Full.c3d"
RCH = DATA / "gait_multistride/c3dparser_RCH.08.c3d"
COLUMNS = [
    "case",
    "status",
    "iterations",
    "wall_s",
    "load_s",
    "prepare_s",
    "analyze_s",
    "frames",
    "peak_rss_mb",
]


def _trial(path: Path) -> dict:
    started = time.perf_counter()
    trial = load_trial(path)
    loaded = time.perf_counter()
    motion = motion_from_trial(trial)
    prepared = time.perf_counter()
    analysis = analyze_motion(motion)
    done = time.perf_counter()
    velocity = analysis.gait.gait_velocity_m_s
    return {
        "status": f"{len(analysis.heel_strikes)} heel strikes, {velocity:.3f} m/s",
        "iterations": 1,
        "load_s": loaded - started,
        "prepare_s": prepared - loaded,
        "analyze_s": done - prepared,
        "frames": trial.markers.n_frames,
    }


def pig_trial() -> dict:
    return _trial(PIG)


def rch_trial() -> dict:
    return _trial(RCH)


def pig_model_motion() -> dict:
    """A model motion on the PiG trial's clock: the pelvis follows the pelvis markers, every
    joint swings sinusoidally (no IK, so that only the analysis is timed)."""
    started = time.perf_counter()
    trial = load_trial(PIG)
    model = build_gait_model(Subject(Sex.FEMALE, 1.505, 47.5))
    time_s = trial.markers.time_s
    pelvis = np.mean([trial.markers[m] for m in ("LASI", "RASI", "LPSI", "RPSI")], axis=0)
    pelvis = np.where(np.isfinite(pelvis), pelvis, np.nanmean(pelvis, axis=0))
    q = np.zeros((time_s.size, model.nq))
    q[:, :3] = pelvis - [0.0, 0.0, 0.1]
    phase = 2 * np.pi * time_s / 1.02
    q[:, 6:] = 0.2 * np.sin(phase[:, None] + np.arange(model.nq - 6)[None, :])
    low = np.array([d.position_bounds[0] for d in model.tree.dofs])
    high = np.array([d.position_bounds[1] for d in model.tree.dofs])
    q[:, 6:] = np.clip(q[:, 6:], low[6:], high[6:])
    loaded = time.perf_counter()
    motion = motion_from_model(model, q, time_s, trial.events, trial.force_plates)
    prepared = time.perf_counter()
    analysis = analyze_motion(motion)
    done = time.perf_counter()
    return {
        "status": f"{len(analysis.heel_strikes)} heel strikes, ZMP "
        f"{'yes' if analysis.zero_moment_point_m is not None else 'no'}",
        "iterations": 1,
        "load_s": loaded - started,
        "prepare_s": prepared - loaded,
        "analyze_s": done - prepared,
        "frames": time_s.size,
    }


if __name__ == "__main__":
    cases = sys.argv[1:] or ["pig_trial", "rch_trial", "pig_model_motion"]
    report("stability_analysis", run_cases("stability_analysis", cases, timeout_s=300.0), COLUMNS)

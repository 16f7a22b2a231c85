"""Benchmark: inverse kinematics frames per second, 34-DoF gait model, one core.

A synthetic walk (every DoF moving smoothly, the pelvis at 1.2 m/s) seen through the 39
Plug-in-Gait markers plus 2 mm Gaussian noise, 1000 frames at 100 Hz; and the real
Plug-in-Gait walk (315 frames, 35 markers) after scaling. ``frames_per_second`` counts the
frame loop after a warm-up run (model functions built, first frame solved); building and
compiling are reported apart (``setup_s``); the best of 3 (real walk: 5) runs counts.

Cases: humoc's bounded Levenberg-Marquardt with the SX virtual machine, the same with the
normal equations compiled to C, each in plain least squares and with the robust handling of
``humoc ik`` (``_robust``: the Cauchy loss reweighted frame by frame, and the outlier check;
``synthetic_displaced_robust``: one marker 35 cm off over the whole trial, so the check drops
it and solves the trial a second time: its frames/s count both passes), and two baselines
on the same frames: SciPy's ``least_squares`` (trust-region reflective, bounds,
finite-difference Jacobian, warm-started from the previous frame), and the same
Levenberg-Marquardt loop with CasADi MX functions (biorbd's expression graph, not expanded to
SX).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/ik_speed.py [case ...]
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402

from humoc.anthropometry import Subject  # noqa: E402
from humoc.dynamics import ModelFunctions  # noqa: E402
from humoc.mocap import MarkerTrajectories, fill_gaps, load_trial, low_pass  # noqa: E402
from humoc.mocap.ik_robust import DEFAULT_ROBUST  # noqa: E402
from humoc.mocap.inverse_kinematics import (  # noqa: E402
    InverseKinematics,
    MarkerKinematics,
    ik_position_bounds,
    window,
)
from humoc.mocap.scaling import scale_model  # noqa: E402
from humoc.model import PLUG_IN_GAIT_FULL_BODY, build_gait_model  # noqa: E402

from harness import report, run_cases  # noqa: E402

N_FRAMES = 1000
BASELINE_FRAMES = 100
DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap" / "gait_fullbody"
COLUMNS = [
    "case",
    "status",
    "frames",
    "frames_per_second",
    "iterations",
    "setup_s",
    "marker_rms_mm",
    "angle_rms_deg",
    "dropped",
    "wall_s",
    "peak_rss_mb",
]


def synthetic():
    model = build_gait_model(Subject("female", 1.505, 47.5))
    kinematics = MarkerKinematics(model, PLUG_IN_GAIT_FULL_BODY)
    bounds = ik_position_bounds(model)
    time_s = np.arange(N_FRAMES) / 100.0
    low, high = bounds[:, 0].copy(), bounds[:, 1].copy()
    low[:6], high[:6] = (-0.2, -0.1, 0.8, -0.2, -0.15, -0.3), (0.2, 0.1, 0.9, 0.1, 0.15, 0.3)
    phases = np.linspace(0.0, 2.0 * np.pi, model.nq, endpoint=False)
    q = 0.5 * (low + high) + 0.35 * (high - low) * np.sin(
        2.0 * np.pi * 0.9 * time_s[:, None] + phases
    )
    q[:, 0] = 1.2 * time_s - 1.0
    positions = np.stack([kinematics.positions(frame) for frame in q])
    positions += np.random.default_rng(0).normal(0.0, 0.002, positions.shape)
    markers = MarkerTrajectories(PLUG_IN_GAIT_FULL_BODY, positions, 100.0, 0.0)
    return model, markers, q


def _timed(solver, markers, truth=None, repeats=3, robust=None):
    """Best of ``repeats`` runs (the machine is shared: the best is the least disturbed)."""
    solver.solve(window(markers, slice(0, 20)), robust=robust)  # warm-up
    loop = np.inf
    for _ in range(repeats):
        started = time.perf_counter()
        result = solver.solve(markers, robust=robust)
        loop = min(loop, time.perf_counter() - started)
    row = {
        "status": "ok",
        "frames": result.n_frames,
        "frames_per_second": result.n_frames / loop,
        "iterations": float(result.iterations.mean()),
        "marker_rms_mm": 1000 * float(np.nanmean(result.rms_m)),
    }
    if truth is not None:
        error = np.degrees(result.q[:, 3:] - truth[: result.n_frames, 3:])
        row["angle_rms_deg"] = float(np.sqrt(np.mean(error**2)))
    if result.robust is not None:
        row["dropped"] = ",".join(result.robust.dropped) or "-"
    return row


def _solver(model, labels, compile=False):
    started = time.perf_counter()
    solver = InverseKinematics(model, labels, compile=compile)
    return solver, time.perf_counter() - started


def synthetic_robust():
    model, markers, truth = synthetic()
    solver, setup = _solver(model, markers.labels)
    return {**_timed(solver, markers, truth, robust=DEFAULT_ROBUST), "setup_s": setup}


def synthetic_robust_compiled():
    model, markers, truth = synthetic()
    solver, setup = _solver(model, markers.labels, compile=True)
    if not solver.kinematics.compiled:
        return {"status": "no C compiler", "iterations": -1}
    return {**_timed(solver, markers, truth, robust=DEFAULT_ROBUST), "setup_s": setup}


def synthetic_displaced_robust():
    """One marker (RTIB) 35 cm off in every frame: dropped, the trial solved again."""
    model, markers, truth = synthetic()
    positions = markers.positions_m.copy()
    positions[:, markers.labels.index("RTIB")] += (0.2, 0.2, -0.2)
    markers = MarkerTrajectories(markers.labels, positions, markers.rate_hz, 0.0)
    solver, setup = _solver(model, markers.labels)
    return {**_timed(solver, markers, truth, robust=DEFAULT_ROBUST), "setup_s": setup}


def pig_walk_robust():
    model, markers = _plug_in_gait()
    solver, setup = _solver(model, markers.labels)
    return {**_timed(solver, markers, repeats=5, robust=DEFAULT_ROBUST), "setup_s": setup}


def synthetic_sx():
    model, markers, truth = synthetic()
    started = time.perf_counter()
    solver = InverseKinematics(model, markers.labels)
    setup = time.perf_counter() - started
    return {**_timed(solver, markers, truth), "setup_s": setup}


def synthetic_compiled():
    model, markers, truth = synthetic()
    started = time.perf_counter()
    solver = InverseKinematics(model, markers.labels, compile=True)
    setup = time.perf_counter() - started
    if not solver.kinematics.compiled:
        return {"status": "no C compiler", "iterations": -1}
    return {**_timed(solver, markers, truth), "setup_s": setup}


def _plug_in_gait():
    static = load_trial(DATA / "btk_PiG_Calibration-FlatFoot-Full.c3d")
    model = scale_model(static, sex="female").model
    trial = load_trial(DATA / "btk_PiG_Motion-FlatFoot-Full.c3d")
    return model, low_pass(fill_gaps(trial.markers))


def pig_walk_sx():
    model, markers = _plug_in_gait()
    started = time.perf_counter()
    solver = InverseKinematics(model, markers.labels)
    setup = time.perf_counter() - started
    return {**_timed(solver, markers, repeats=5), "setup_s": setup}


def pig_walk_compiled():
    model, markers = _plug_in_gait()
    started = time.perf_counter()
    solver = InverseKinematics(model, markers.labels, compile=True)
    setup = time.perf_counter() - started
    if not solver.kinematics.compiled:
        return {"status": "no C compiler", "iterations": -1}
    return {**_timed(solver, markers, repeats=5), "setup_s": setup}


def baseline_scipy_finite_differences():
    """SciPy least_squares per frame (TRF, bounds, 2-point Jacobian), warm-started."""
    from scipy.optimize import least_squares

    model, markers, truth = synthetic()
    started = time.perf_counter()
    kinematics = MarkerKinematics(model, markers.labels)
    bounds = ik_position_bounds(model)
    setup = time.perf_counter() - started
    lo = np.where(np.isfinite(bounds[:, 0]), bounds[:, 0], -np.inf)
    hi = np.where(np.isfinite(bounds[:, 1]), bounds[:, 1], np.inf)
    positions = markers.positions_m[:BASELINE_FRAMES]
    q = np.clip(truth[0], lo, hi)  # a generous start: the true first pose
    solutions, evaluations = [], []
    started = time.perf_counter()
    for frame in positions:
        target = frame.ravel()

        def residual(x, target=target):
            return kinematics.positions(x).ravel() - target

        fit = least_squares(residual, q, bounds=(lo, hi), method="trf", jac="2-point")
        q = fit.x
        solutions.append(q)
        evaluations.append(fit.nfev)
    loop = time.perf_counter() - started
    solutions = np.array(solutions)
    error = np.degrees(solutions[:, 3:] - truth[:BASELINE_FRAMES, 3:])
    fitted = np.stack([kinematics.positions(x) for x in solutions])
    rms = np.sqrt(np.mean(np.sum((fitted - positions) ** 2, axis=2), axis=1))
    return {
        "status": "ok",
        "frames": BASELINE_FRAMES,
        "frames_per_second": BASELINE_FRAMES / loop,
        "iterations": float(np.mean(evaluations)),  # function evaluations (each 1 + 34 for J)
        "setup_s": setup,
        "marker_rms_mm": 1000 * float(rms.mean()),
        "angle_rms_deg": float(np.sqrt(np.mean(error**2))),
    }


def baseline_casadi_mx():
    """humoc's Levenberg-Marquardt loop, markers and Jacobian from CasADi MX (not expanded)."""
    model, markers, truth = synthetic()
    started = time.perf_counter()
    solver = InverseKinematics(model, markers.labels)
    functions = ModelFunctions(model)
    q = ca.MX.sym("q", model.nq)
    indices = [functions.point_index(n) for n in solver.marker_names]
    points = ca.horzcat(*[m.to_mx() for m in functions.biorbd_model.markers(q)])
    stacked = ca.vec(points[:, indices])
    mx = ca.Function("mx", [q], [stacked, ca.densify(ca.jacobian(stacked, q).T)])
    kinematics = solver.kinematics
    buffer, call = mx.buffer()
    buffer.set_arg(0, memoryview(kinematics._q))
    buffer.set_res(0, memoryview(kinematics._p))
    buffer.set_res(1, memoryview(kinematics._jacobian))
    kinematics._call = call
    kinematics._mx_buffer = buffer
    setup = time.perf_counter() - started
    short = window(markers, slice(0, BASELINE_FRAMES))
    return {**_timed(solver, short, truth), "setup_s": setup}


CASES = [
    "synthetic_sx",
    "synthetic_robust",
    "synthetic_displaced_robust",
    "synthetic_compiled",
    "synthetic_robust_compiled",
    "pig_walk_sx",
    "pig_walk_robust",
    "pig_walk_compiled",
    "baseline_scipy_finite_differences",
    "baseline_casadi_mx",
]

if __name__ == "__main__":
    chosen = sys.argv[1:] or CASES
    rows = run_cases("ik_speed", chosen, timeout_s=600)
    report("ik_speed", rows, COLUMNS)

"""Benchmark: reading the shared recordings and preparing them for inverse kinematics.

Each case reads one recording with ``load_trial`` and then fills gaps (0.1 s), low-passes
(6 Hz) and detects gait events, as ``humoc ik`` will; the times of the steps are reported
apart. The recordings are those of ``../shared/data/mocap`` (see its MANIFEST).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/mocap_io.py [case ...]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from humoc.mocap import detect_gait_events, fill_gaps, load_trial, low_pass

from harness import report, run_cases

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap"
RECORDINGS = {
    "pig_walk_c3d": ("gait_fullbody/btk_PiG_Motion-FlatFoot-Full.c3d", None),
    "rch_walk_c3d": ("gait_multistride/c3dparser_RCH.08.c3d", None),
    "rajagopal_walk_trc_mot": (
        "gait_trc_mot/osm_rajagopal_motion_capture_walk.trc",
        "gait_trc_mot/osm_rajagopal_grf_walk.mot",
    ),
    "sit_to_stand_trc_mot": (
        "sit_to_stand/nimble_Subject4_STS1.trc",
        "sit_to_stand/nimble_Subject4_STS1_grf.mot",
    ),
}
COLUMNS = [
    "case",
    "status",
    "iterations",
    "wall_s",
    "load_s",
    "fill_s",
    "filter_s",
    "events_s",
    "frames",
    "markers",
    "peak_rss_mb",
]


def _run(name: str) -> dict:
    markers_file, forces_file = RECORDINGS[name]
    started = time.perf_counter()
    trial = load_trial(DATA / markers_file, forces=DATA / forces_file if forces_file else None)
    loaded = time.perf_counter()
    filled = fill_gaps(trial.markers)
    filled_at = time.perf_counter()
    low_pass(filled)
    filtered = time.perf_counter()
    events = detect_gait_events(trial)
    done = time.perf_counter()
    return {
        "status": f"{len(events)} events",
        "iterations": 1,
        "load_s": loaded - started,
        "fill_s": filled_at - loaded,
        "filter_s": filtered - filled_at,
        "events_s": done - filtered,
        "frames": trial.markers.n_frames,
        "markers": len(trial.markers.labels),
    }


def pig_walk_c3d() -> dict:
    return _run("pig_walk_c3d")


def rch_walk_c3d() -> dict:
    return _run("rch_walk_c3d")


def rajagopal_walk_trc_mot() -> dict:
    return _run("rajagopal_walk_trc_mot")


def sit_to_stand_trc_mot() -> dict:
    return _run("sit_to_stand_trc_mot")


if __name__ == "__main__":
    cases = sys.argv[1:] or list(RECORDINGS)
    report("mocap_io", run_cases("mocap_io", cases, timeout_s=120.0), COLUMNS)

"""The report's reconstruction section, from the files humoc reconstruct writes."""

from __future__ import annotations

import json

from humoc.report.sections import ResultFolder, reconstruct_sections


def test_reconstruction_section_shows_solver_and_force_validation(tmp_path):
    results = {
        "command": "reconstruct",
        "converged": True,
        "solver_status": "Solve_Succeeded",
        "iterations": 33,
        "joint_rms_deg": 1.41,
        "max_defect": 1e-8,
        "phase_durations_s": {"B_flat": 0.1, "B_forefoot": 0.2},
        "grf_validation": {"available": True},
    }
    (tmp_path / "results.json").write_text(json.dumps(results))
    (tmp_path / "grf_validation.csv").write_text("foot,axis,r,rmse_bw\nright,z,0.801,0.282\n")
    (anchor, title, body) = reconstruct_sections(ResultFolder(tmp_path, results))[0]
    assert "Dynamic reconstruction" in title
    assert "Solve_Succeeded" in body and "1.41" in body
    assert "0.801" in body and "B_forefoot" in body
    assert "ground_forces.png not found" in body  # missing figures are named, not fatal


def test_reconstruction_section_says_why_validation_is_missing(tmp_path):
    results = {
        "command": "reconstruct",
        "grf_validation": {"available": False, "reason": "the trial has no force plates"},
    }
    body = reconstruct_sections(ResultFolder(tmp_path, results))[0][2]
    assert "the trial has no force plates" in body


def test_reconstruction_section_shows_the_interval_drift(tmp_path):
    results = {
        "command": "reconstruct",
        "interval_errors": {
            "max_joint_angle_rad": 0.3093,
            "max_translation_m": 0.000298,
            "max_contact_point_m": 0.0188,
        },
    }
    body = reconstruct_sections(ResultFolder(tmp_path, results))[0][2]
    assert "interval drift, joint angle [rad]" in body and "0.3093" in body
    assert "interval drift, contact point [m]" in body and "0.0188" in body

"""The examples run (reduced with --smoke) and print what they promise."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "mocap"


def run(name: str) -> str:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), "--smoke"],
        capture_output=True,
        text=True,
        encoding="utf-8",
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_every_example_names_the_thesis_section_it_reproduces():
    scripts = sorted(EXAMPLES.glob("ch*.py"))
    assert len(scripts) >= 5
    for path in scripts:
        docstring = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
        assert (
            docstring.lower().startswith("thesis") and "§" in docstring or "Chapter" in (docstring)
        ), f"{path.name}: {docstring[:80]!r}"


def test_anthropometry_example():
    out = run("ch2_anthropometry.py")
    assert "elderly-female-p20" in out and "thigh" in out


@pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/data/mocap is not beside the repository")
def test_capture_point_example():
    out = run("ch4_capture_point.py")
    assert "inverse kinematics: 120 frames" in out


def test_sit_to_stand_example():
    out = run("ch6_sit_to_stand.py")
    assert "unimpaired" in out and "NOT CONVERGED" not in out


@pytest.mark.skipif(not SHARED.is_dir(), reason="../shared/data/mocap is not beside the repository")
def test_gait_reconstruction_example():
    out = run("ch5_gait_reconstruction.py")
    assert "8 phases and 4 impacts" in out and "iterations" in out


def test_device_design_example():
    out = run("ch7_device_design.py")
    assert "converged True" in out
    ratio = float(out.rsplit("initial design:", 1)[1])
    assert ratio < 1.0  # the optimised design needs less squared torque

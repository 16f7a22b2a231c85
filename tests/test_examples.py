"""The examples run (reduced with --smoke) and print what they promise: the numbers they print
are checked against humoc's own functions or against the bounds of the thesis's results."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

from humoc.anthropometry import AgeGroup, Subject, preset, segment_table

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "mocap"
needs_data = pytest.mark.skipif(
    not SHARED.is_dir(), reason="../shared/data/mocap is not beside the repository"
)

#: The first line of an example's docstring: "Thesis" and the section(s) it reproduces.
SECTION = re.compile(r"^Thesis (?:§(?P<section>\d+)\.\d|Chapter (?P<chapter>\d+)\b)")


def run(name: str, smoke: bool = True) -> str:
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *(["--smoke"] if smoke else [])],
        capture_output=True,
        text=True,
        encoding="utf-8",
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_every_example_names_the_thesis_section_it_reproduces():
    """Each ``chN_*.py`` docstring opens with "Thesis §N.x" or "Thesis Chapter N", N the
    chapter of its file name."""
    scripts = sorted(EXAMPLES.glob("ch*.py"))
    assert len(scripts) >= 5
    for path in scripts:
        docstring = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
        match = SECTION.match(docstring)
        assert match, f"{path.name}: {docstring[:80]!r}"
        chapter = match.group("section") or match.group("chapter")
        assert path.name.startswith(f"ch{chapter}_"), f"{path.name} cites chapter {chapter}"


def test_anthropometry_example_prints_humocs_segment_table():
    out = run("ch2_anthropometry.py")
    rows = [line.split() for line in out.splitlines()[1:]]
    assert {row[0] for row in rows} == {"elderly-female-p20", "elderly-female-p50"}
    assert len(rows) == 2 * 8
    for name, segment, length, adult_length, mass, adult_mass in rows:
        elderly = preset(name)
        adult = Subject(elderly.sex, elderly.height_m, elderly.mass_kg, AgeGroup.ADULT, "adult")
        old, young = segment_table(elderly)[segment], segment_table(adult)[segment]
        assert float(length) == pytest.approx(old.length_m, abs=5e-5)
        assert float(adult_length) == pytest.approx(young.length_m, abs=5e-5)
        assert float(mass) == pytest.approx(old.mass_kg, abs=5e-4)
        assert float(adult_mass) == pytest.approx(young.mass_kg, abs=5e-4)
    # the comparison that motivates the regression: the elderly proportions differ
    assert max(abs(float(row[2]) - float(row[3])) for row in rows) > 0.005


@needs_data
def test_capture_point_example():
    out = run("ch4_capture_point.py")
    match = re.search(r"inverse kinematics: (\d+) frames, marker RMS ([\d.]+) cm", out)
    assert match, out
    assert int(match.group(1)) == 120
    assert 0.0 < float(match.group(2)) < 2.5  # the whole walk's IK: under 2.5 cm (tests)


def test_sit_to_stand_example():
    out = run("ch6_sit_to_stand.py")
    lines = out.splitlines()
    row = next(line for line in lines if line.startswith("unimpaired"))
    assert "NOT CONVERGED" not in out
    preparation, transfer = (float(v) for v in row.split()[1:3])
    assert preparation > 0.1 and transfer > 0.1
    error = float(re.search(r"largest interval error ([\d.e+-]+) rad", out).group(1))
    assert error < 1e-2  # the re-simulated intervals stay within 10 mrad (sit-to-stand tests)


GAIT_LINE = re.compile(
    r"(?P<status>\w+) after (?P<iterations>\d+) iterations; joint RMS (?P<rms>[\d.]+) deg"
)


@needs_data
def test_gait_reconstruction_example_takes_its_two_iterations():
    """--smoke stops IPOPT after two iterations: the solve must get there (a NaN in the
    problem or a failed restoration stops it earlier with another status)."""
    out = run("ch5_gait_reconstruction.py")
    assert "8 phases and 4 impacts" in out
    match = GAIT_LINE.search(out)
    assert match, out
    assert match.group("status") == "Maximum_Iterations_Exceeded"
    assert int(match.group("iterations")) == 2


@pytest.mark.slow
@needs_data
def test_gait_reconstruction_example_converges_near_the_plates():
    """The full example: converged, within 2 deg of the IK, vertical force r >= 0.9 and RMSE
    <= 10 % body weight per foot (the reconstruction's targets, test_gait_reconstruction)."""
    out = run("ch5_gait_reconstruction.py", smoke=False)
    match = GAIT_LINE.search(out)
    assert match, out
    assert match.group("status") == "Solve_Succeeded"
    assert float(match.group("rms")) <= 2.0
    feet = re.findall(
        r"(right|left) foot, vertical force against the plate: r ([\d.]+), RMSE ([\d.]+)% BW", out
    )
    assert {foot for foot, _, _ in feet} == {"right", "left"}
    for _, r, rmse in feet:
        assert float(r) >= 0.9 and float(rmse) <= 10.0


@pytest.mark.slow
def test_device_design_example():
    out = run("ch7_device_design.py")
    assert "2 scenarios: converged True" in out
    error = float(re.search(r"largest tracking error ([\d.e+-]+) m", out).group(1))
    assert error < 1e-6
    ratio = float(out.rsplit("initial design:", 1)[1])
    assert 0.0 < ratio < 1.0  # the optimised design needs less squared torque

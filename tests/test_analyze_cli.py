"""``humoc analyze``: tables in the thesis's layouts, figures, results.json, bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from humoc.cli.main import EXIT_BAD_INPUT, EXIT_OK, main

PIG = Path(__file__).parents[2] / "shared/data/mocap/gait_fullbody/btk_PiG_Motion-FlatFoot-Full.c3d"


@pytest.mark.skipif(not PIG.is_file(), reason=f"recording not found: {PIG}")
def test_analyze_writes_tables_figures_and_results(tmp_path, capsys):
    out = tmp_path / "analysis"
    assert main(["analyze", str(PIG), "--out", str(out), "--quiet"]) == EXIT_OK
    with (out / "gait_parameters.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert rows[0]["gait_parameter"] == "Gait velocity"
    assert float(rows[0]["value"]) == pytest.approx(1.15, abs=0.03)
    lengths = {r["side"]: float(r["value"]) for r in rows if r["gait_parameter"] == "Step length"}
    assert set(lengths) == {"Left", "Right"} and all(50 < v < 70 for v in lengths.values())  # cm
    with (out / "orbital_energy.csv").open() as handle:
        energy = list(csv.DictReader(handle))
    assert len(energy) == 3 * 6
    for before, after, loss in zip(energy[::3], energy[1::3], energy[2::3], strict=True):
        assert float(loss["x"]) == pytest.approx(float(after["x"]) - float(before["x"]), abs=2e-3)
    with (out / "com_comparison.csv").open() as handle:
        deviation = {(r["direction"], r["deviation"]): r for r in csv.DictReader(handle)}
    assert float(deviation[("z", "min")]["value_cm"]) <= float(deviation[("z", "ave")]["value_cm"])
    for stem in ("footprints_capture_point", "orbital_energy", "com_velocity"):
        assert (out / f"{stem}.png").stat().st_size > 10_000
        assert (out / f"{stem}.svg").read_text().lstrip().startswith("<?xml")
    results = json.loads((out / "results.json").read_text())
    assert results["command"] == "analyze"
    assert results["input"]["force_plates"] == {"FP1": "right", "FP2": "left"}
    assert results["gait_parameters"]["gait_velocity_m_s"] == pytest.approx(1.15, abs=0.03)
    assert len(results["heel_strikes"]) == 6 and len(results["steps"]) == 6
    assert "zero_moment_point" in results["unavailable"]
    assert set(results["files"]) <= {p.name for p in out.iterdir()}
    # a second run into the same folder is refused without --force
    assert main(["analyze", str(PIG), "--out", str(out), "--quiet"]) == EXIT_BAD_INPUT
    assert "--force" in capsys.readouterr().err


def test_analyze_rejects_missing_files_and_folders(tmp_path, capsys):
    code = main(["analyze", str(tmp_path / "none.c3d"), "--out", str(tmp_path / "o")])
    assert code == EXIT_BAD_INPUT
    assert "not found" in capsys.readouterr().err
    assert main(["analyze", str(tmp_path), "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    assert "MOTION" in capsys.readouterr().err

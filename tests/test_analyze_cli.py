"""``humoc analyze``: tables in the thesis's layouts, figures, results.json, bad input."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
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
        assert (out / f"{stem}.svg").read_text(encoding="ascii").lstrip().startswith("<?xml")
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
    # a folder must be an IK output folder
    assert main(["analyze", str(tmp_path), "--out", str(tmp_path / "o")]) == EXIT_BAD_INPUT
    assert "humoc ik" in capsys.readouterr().err


STATIC = PIG.with_name("btk_PiG_Calibration-FlatFoot-Full.c3d")


@pytest.fixture(scope="module")
def ik_analysis(tmp_path_factory):
    if not (PIG.is_file() and STATIC.is_file()):
        pytest.skip(f"recordings not found: {PIG.parent}")
    folder = tmp_path_factory.mktemp("ik")
    ik, out = folder / "ik", folder / "analysis"
    assert (
        main(
            [
                "ik",
                str(PIG),
                "--static",
                str(STATIC),
                "--sex",
                "female",
                "--out",
                str(ik),
                "--quiet",
            ]
        )
        == EXIT_OK
    )
    assert main(["analyze", str(ik), "--out", str(out), "--quiet"]) == EXIT_OK
    return out


def test_analyze_of_an_ik_folder_compares_the_model_com_with_the_file(ik_analysis):
    results = json.loads((ik_analysis / "results.json").read_text())
    assert results["unavailable"] == {}  # the model gives the ZMP too
    assert results["gait_parameters"]["gait_velocity_m_s"] == pytest.approx(1.16, abs=0.03)
    # the model COM (eq. 4.1 over the scaled model) against Vicon's CentreOfMass
    reference = results["model_com_vs_file_com"]
    assert reference["minus"] == "file CentreOfMass" and reference["n_samples"] > 250
    assert reference["rms_3d_m"] < 0.05
    # Table 5.4: the weighted-sum COM lies a few cm below the pelvis COM and follows it
    # closely (thesis: -4.1 +- 0.2 cm and -2.3 +- 0.3 cm for the unimpaired subjects)
    pelvis = results["com_comparison"]
    assert -0.05 < pelvis["mean_m"][2] < -0.015 and pelvis["std_m"][2] < 0.005
    assert abs(pelvis["mean_m"][0]) < 0.02 and abs(pelvis["mean_m"][1]) < 0.02
    # ZMP from the model's centroidal momentum against the plates' CoP (both feet on plates)
    with (ik_analysis / "time_series.csv").open() as handle:
        rows = [r for r in csv.DictReader(handle) if r["centre_of_pressure_m_x"]]
    distance = [
        np.hypot(
            float(r["zero_moment_point_m_x"]) - float(r["centre_of_pressure_m_x"]),
            float(r["zero_moment_point_m_y"]) - float(r["centre_of_pressure_m_y"]),
        )
        for r in rows
    ]
    assert len(distance) > 50 and np.median(distance) < 0.04
    # the foot placement estimator with the model's inertia and angular momentum lies ahead
    # of the gCOM, a little short of the capture point (a rigid leg loses energy at contact)
    for hs in results["heel_strikes"]:
        gcom = np.array(hs["gcom_m"][:2])
        to_fpe = np.linalg.norm(np.array(hs["foot_placement_estimator_m"][:2]) - gcom)
        to_icp = np.linalg.norm(np.array(hs["capture_point_before_m"][:2]) - gcom)
        assert 0.7 * to_icp < to_fpe < to_icp

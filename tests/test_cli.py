"""The ``humoc`` command line: outputs, results.json, refusal to overwrite, exit codes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from humoc.anthropometry import SEGMENT_NAMES, preset, segment_table
from humoc.cli.main import EXIT_BAD_INPUT, EXIT_OK, main
from humoc.dynamics import load_biorbd_model


def run(capsys, *argv):
    code = main(list(argv))
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_anthropometry_json_schema_and_values(capsys):
    code, out, _ = run(
        capsys,
        "anthropometry",
        "--sex",
        "male",
        "--height",
        "1.705",
        "--mass",
        "75.3",
        "--age-group",
        "elderly",
        "--json",
    )
    assert code == EXIT_OK
    data = json.loads(out)
    assert set(data) >= {"subject", "adult_height_m", "adult_mass_kg", "segments"}
    assert list(data["segments"]) == list(SEGMENT_NAMES)
    expected = segment_table(preset("elderly-male-p50"))
    assert data["adult_height_m"] == pytest.approx(expected.adult_height_m)
    assert data["adult_mass_kg"] == pytest.approx(expected.adult_mass_kg)
    thigh = data["segments"]["thigh"]
    assert set(thigh) == {"length_m", "mass_kg", "com_m", "radii_of_gyration_m", "inertia_kgm2"}
    assert thigh["length_m"] == pytest.approx(expected["thigh"].length_m)
    assert thigh["inertia_kgm2"][0] == pytest.approx(
        thigh["mass_kg"] * thigh["radii_of_gyration_m"][0] ** 2
    )


def test_anthropometry_text_table_shows_adult_height_for_elderly(capsys):
    code, out, _ = run(capsys, "anthropometry", "--subject", "elderly-female-average")
    assert code == EXIT_OK
    assert "reconstructed adult height 1.6337 m (eq. 2.35)" in out
    assert all(name in out for name in SEGMENT_NAMES)


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--sex", "x", "--height", "1.7", "--mass", "70"], "--sex"),
        (["--sex", "male", "--height", "170", "--mass", "70"], "height"),
        (["--sex", "male", "--height", "1.7", "--mass", "-3"], "mass"),
        (["--sex", "male", "--height", "1.7"], "--mass"),
        (["--sex", "male", "--height", "1.7", "--mass", "70", "--age-group", "old"], "--age-group"),
    ],
)
def test_bad_input_exits_2_naming_the_field(capsys, argv, field):
    code, out, err = run(capsys, "anthropometry", *argv)
    assert code == EXIT_BAD_INPUT
    assert err.startswith(f"humoc: error: {field}")
    assert out == ""


def test_model_command_writes_a_loadable_biomod_and_results(capsys, tmp_path):
    out_dir = tmp_path / "gait"
    code, out, _ = run(
        capsys,
        "model",
        "--kind",
        "gait3d",
        "--sex",
        "female",
        "--height",
        "1.68",
        "--mass",
        "54.1",
        "--out",
        str(out_dir),
    )
    assert code == EXIT_OK
    results = json.loads((out_dir / "results.json").read_text())
    model = results["model"]
    assert results["command"] == "model"
    assert model["n_dof"] == 34 and len(model["dof_names"]) == 34
    assert model["dofs"][0]["name"] == "pelvis_transX"
    assert model["dofs"][0]["torque_bounds"] is None
    assert model["dofs"][12]["position_bounds"] == [0.03, 1.2]  # right knee, Table B.1
    assert {c["name"] for c in model["contact_points"]} >= {"heel_left", "hallux_right"}
    assert load_biorbd_model(out_dir / model["biomod"]).nbQ() == 34
    assert "wrote" in out


@pytest.mark.parametrize(("kind", "n_dof"), [("prosthetic3d", 23), ("sts2d", 8)])
def test_model_kinds(capsys, tmp_path, kind, n_dof):
    code, _, _ = run(
        capsys,
        "model",
        "--kind",
        kind,
        "--subject",
        "elderly-female-p50",
        "--out",
        str(tmp_path / kind),
        "--quiet",
    )
    assert code == EXIT_OK
    results = json.loads((tmp_path / kind / "results.json").read_text())
    assert results["model"]["n_dof"] == n_dof


def test_existing_output_is_not_overwritten_without_force(capsys, tmp_path):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    precious = out_dir / "results.json"
    precious.write_text("the user's own file")
    argv = ["model", "--kind", "sts2d", "--subject", "elderly-male-p50", "--out", str(out_dir)]
    code, _, err = run(capsys, *argv)
    assert code == EXIT_BAD_INPUT
    assert "--out" in err and "--force" in err
    assert precious.read_text() == "the user's own file"
    other = out_dir / "notes.txt"
    other.write_text("keep me")
    code, _, _ = run(capsys, *argv, "--force")
    assert code == EXIT_OK
    assert json.loads(precious.read_text())["command"] == "model"
    assert other.read_text() == "keep me"


def test_out_must_not_be_a_file(capsys, tmp_path):
    target = tmp_path / "file.txt"
    target.write_text("x")
    code, _, err = run(capsys, "demo", "--out", str(target))
    assert code == EXIT_BAD_INPUT and "is a file" in err


def test_quiet_silences_progress_but_not_errors(capsys, tmp_path):
    code, out, _ = run(capsys, "demo", "--out", str(tmp_path / "d"), "--quiet", "--models-only")
    assert code == EXIT_OK
    assert "wrote" not in out
    assert "== sts2d: 8 DoFs ==" in out  # results are still printed
    results = json.loads((tmp_path / "d" / "results.json").read_text())
    assert [m["kind"] for m in results["models"]] == ["sts2d", "gait3d"]
    assert results["models"][0]["subject"]["name"] == "elderly-male-p50"
    code, _, err = run(capsys, "demo", "--out", str(tmp_path / "d"), "--quiet", "--models-only")
    assert code == EXIT_BAD_INPUT and err


def test_console_script_is_installed():
    script = Path(sys.executable).parent / "humoc"
    assert script.exists(), "install the package (make test does) to get the humoc command"
    completed = subprocess.run(
        [str(script), "--help"], capture_output=True, text=True, check=True, encoding="utf-8"
    )
    assert "anthropometry" in completed.stdout and "examples:" in completed.stdout


def test_prepare_flags_pick_the_bodies_and_sides(capsys, monkeypatch):
    """``humoc prepare --body`` and ``--side`` reach the preparation's settings (the step
    itself, which compiles, is replaced)."""
    import dataclasses

    from humoc.mocap import Side
    from humoc.studies.preparation import PREPARED_BODIES
    from humoc.workflows import WORKFLOWS

    seen = []

    def fake(out, settings, reporter):
        seen.append(settings)
        return {"strides": [], "seconds": 0.0, "compiled": 0, "cache_folder": "cache"}

    monkeypatch.setitem(WORKFLOWS, "prepare", dataclasses.replace(WORKFLOWS["prepare"], run=fake))
    assert run(capsys, "prepare", "--body", "lower", "--side", "left")[0] == EXIT_OK
    assert run(capsys, "prepare")[0] == EXIT_OK
    assert (seen[0].bodies, seen[0].sides) == (("lower",), (Side.LEFT,))
    assert seen[1].bodies == tuple(PREPARED_BODIES) == ("full", "trunk", "lower")
    assert seen[1].sides == (Side.LEFT, Side.RIGHT)
    with pytest.raises(SystemExit) as refused:  # argparse's choices
        main(["prepare", "--body", "arms"])
    assert refused.value.code == 2 and "--body" in capsys.readouterr().err

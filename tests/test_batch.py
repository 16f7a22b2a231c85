"""``humoc batch``: cohort discovery, the per-trial pipeline, failures, re-runs, the table."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from humoc.batch import Step, StepResultError, TrialSpec, discover_cohort, run_trial
from humoc.batch.pipeline import OUTCOME_FILE, read_outcome, trial_rows
from humoc.cli.main import EXIT_BAD_INPUT, main
from humoc.errors import InputError

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap"
PIG = DATA / "gait_fullbody" / "btk_PiG_Motion-FlatFoot-Full.c3d"
PIG_STATIC = DATA / "gait_fullbody" / "btk_PiG_Calibration-FlatFoot-Full.c3d"
RAJAGOPAL = DATA / "gait_trc_mot"
#: The reconstruction (about a minute per trial) is tested on one synthetic trial below.
FAST_STEPS = ("--steps", "ik,analysis")


def _touch(path: Path, text: str = "") -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_discovery_follows_the_documented_layout(tmp_path):
    root = tmp_path / "cohort"
    _touch(root / "walk01.c3d")
    _touch(root / "S01" / "walk1.c3d")
    _touch(root / "S01" / "Static.c3d")
    _touch(root / "S02" / "session" / "gait.trc")
    _touch(root / "S02" / "session" / "gait_grf.mot")
    _touch(root / "S02" / "session" / "other.mot")
    _touch(root / "S03" / "walk.c3d")
    _touch(root / "S03" / "static1.c3d")
    _touch(root / "S03" / "calibration2.c3d")
    _touch(root / ".hidden" / "walk.c3d")
    _touch(root / "out" / "S01" / "walk1" / "ik" / "x.c3d")  # the batch's output folder
    cohort = {
        "defaults": {"sex": "male"},
        "subjects": {"S01": {"mass_kg": 60, "height_m": 1.7}},
        "trials": {
            "S01/walk1": {"frames": "10:200", "height_m": 1.72},
            "walk01.c3d": {"subject": "S01", "sex": "female"},
            "S04/missing": {"mass_kg": 70},
        },
    }
    _touch(root / "cohort.json", json.dumps(cohort))
    specs = {s.trial_id: s for s in discover_cohort(root, exclude=root / "out")}
    assert sorted(specs) == ["S01/walk1", "S02/session/gait", "S03/walk", "S04/missing", "walk01"]
    walk1 = specs["S01/walk1"]
    assert walk1.static == root.resolve() / "S01" / "Static.c3d"
    assert (walk1.mass_kg, walk1.height_m, walk1.sex) == (60.0, 1.72, "male")
    assert walk1.frame_window == slice(10, 200)
    # a trial in the top folder: named subject, the subject's mass, its own sex, no static
    top = specs["walk01"]
    assert (top.subject, top.mass_kg, top.sex, top.static) == ("S01", 60.0, "female", None)
    gait = specs["S02/session/gait"]
    assert gait.subject == "S02" and gait.forces.name == "gait_grf.mot"
    assert (
        specs["S03/walk"].problem and "(calibration2.c3d, static1.c3d)" in specs["S03/walk"].problem
    )
    assert specs["S04/missing"].path == root.resolve() / "S04" / "missing.c3d"

    # the CSV form, and malformed cohort files
    (root / "cohort.json").unlink()
    _touch(root / "cohort.csv", "trial,mass_kg,static\nS03/walk.c3d,55,S03/static1.c3d\n")
    walk = {s.trial_id: s for s in discover_cohort(root)}["S03/walk"]
    assert walk.mass_kg == 55.0 and walk.static.name == "static1.c3d" and walk.problem is None
    _touch(root / "cohort.csv", "trial,weight\nS03/walk,55\n")
    with pytest.raises(InputError, match="weight: unknown setting"):
        discover_cohort(root)
    _touch(root / "cohort.csv", "trial,mass_kg\nS03/walk,-1\n")
    with pytest.raises(InputError, match="positive"):
        discover_cohort(root)
    empty = tmp_path / "empty"
    empty.mkdir()
    _touch(empty / "static.c3d")
    with pytest.raises(InputError, match="no trials"):
        discover_cohort(empty)


def _spec(tmp_path) -> TrialSpec:
    return TrialSpec("S01/t", "S01", tmp_path / "t.c3d")


def test_a_failing_step_is_recorded_and_the_steps_before_it_are_kept(tmp_path):
    def fit(context):
        (context.step_folder("fit") / "results.json").write_text("{}")
        return {"rms": 0.01}

    def boom(context):
        raise RuntimeError("solver diverged\nsecond line")

    def bad(context):
        raise InputError("mass", "must be positive", "give --mass", "t.c3d")

    measures = {"trial": {"rms_m": 0.01}, "left": {"length_m": 0.5}}
    steps = (Step("fit", fit, lambda r: measures), Step("boom", boom, lambda r: {}))
    outcome = run_trial(_spec(tmp_path), tmp_path / "out", steps)
    folder = tmp_path / "out" / "S01" / "t"
    assert outcome["status"] == "failed" and outcome["failed_step"] == "boom"
    assert outcome["error"] == "RuntimeError: solver diverged"
    assert outcome["error_kind"] == "unexpected"
    assert read_outcome(folder) == json.loads(json.dumps(outcome))
    assert "Traceback" in (folder / "log.txt").read_text()
    left, right = trial_rows(_spec(tmp_path), outcome)
    assert (left["side"], left["rms_m"], left["length_m"]) == ("left", 0.01, 0.5)
    assert right["rms_m"] == 0.01 and "length_m" not in right
    assert (folder / "fit" / "results.json").is_file()

    # a rerun keeps the finished step and runs the failed one again
    outcome = run_trial(_spec(tmp_path), tmp_path / "out", steps)
    assert outcome["steps"]["fit"]["reused"] and outcome["failed_step"] == "boom"
    assert outcome["measures"]["fit"] == measures and (folder / "fit" / "results.json").is_file()

    fit_after_bad = Step("fit", fit, lambda r: measures, needs=("bad",))
    steps = (Step("bad", bad, dict), fit_after_bad, steps[1])
    outcome = run_trial(_spec(tmp_path), tmp_path / "out", steps)
    assert outcome["error"] == "t.c3d: mass: must be positive (give --mass)"
    assert outcome["error_kind"] == "input"
    assert not (folder / "fit").exists()  # a step whose needs run again leaves no stale folder
    assert outcome["measures"] == {} and outcome["steps"] == {}

    # a solve that did not converge fails its trial but keeps its measures
    def unconverged(context):
        raise StepResultError("did not converge (Maximum_Iterations_Exceeded)", {"rms": 0.2})

    steps = (Step("fit", fit, lambda r: measures), Step("solve", unconverged, dict))
    outcome = run_trial(_spec(tmp_path), tmp_path / "out", steps, redo=True)
    assert (outcome["status"], outcome["failed_step"]) == ("failed", "solve")
    assert outcome["error_kind"] == "solver" and outcome["measures"]["solve"] == {"rms": 0.2}
    assert not outcome["steps"]["fit"]["reused"]  # redo runs the finished steps again

    # an outcome cut while written does not count as one
    (folder / OUTCOME_FILE).write_text('{"status": "o')
    assert read_outcome(folder) is None


@pytest.fixture(scope="module")
def cohort(tmp_path_factory):
    if not (PIG.is_file() and PIG_STATIC.is_file() and RAJAGOPAL.is_dir()):
        pytest.skip(f"recordings not found: {DATA}")
    root = tmp_path_factory.mktemp("cohort")
    (root / "S01").mkdir()
    (root / "S01" / "walk.c3d").symlink_to(PIG)
    (root / "S01" / "static.c3d").symlink_to(PIG_STATIC)
    (root / "S02").mkdir()
    (root / "S02" / "walk.trc").symlink_to(RAJAGOPAL / "osm_rajagopal_motion_capture_walk.trc")
    (root / "S02" / "walk_grf.mot").symlink_to(RAJAGOPAL / "osm_rajagopal_grf_walk.mot")
    (root / "S02" / "static_walk.trc").symlink_to(RAJAGOPAL / "osm_rajagopal_static_walk_1.trc")
    (root / "S03").mkdir()
    (root / "S03" / "walk.c3d").symlink_to(PIG)  # no static trial: the model from the file's data
    (root / "S04").mkdir()
    (root / "S04" / "walk.c3d").write_bytes(PIG.read_bytes()[:400_000])  # a cut copy
    settings = {
        "defaults": {"sex": "female"},  # no file here stores it
        "subjects": {"S02": {"mass_kg": 75.0, "height_m": 1.80}},  # the files store none
        "trials": {"S03/walk": {"frames": "0:200"}},
    }
    (root / "cohort.json").write_text(json.dumps(settings))
    return root


@pytest.fixture(scope="module")
def first_run(cohort, tmp_path_factory):
    out = tmp_path_factory.mktemp("batch") / "out"
    log = out.parent / "batch.log"
    argv = ["batch", str(cohort), "--out", str(out), "--workers", "2", "--log", str(log)]
    code = main([*argv, *FAST_STEPS])
    return out, log, code


def test_a_cohort_with_a_broken_trial_finishes_the_others(first_run):
    out, log, code = first_run
    assert code == EXIT_BAD_INPUT
    results = json.loads((out / "results.json").read_text())
    assert results["status"] == "failed" and results["n_ok"] == 3 and results["n_failed"] == 1
    assert results["failures"][0]["trial"] == "S04/walk"
    assert "truncated" in results["failures"][0]["error"]
    assert results["workers"] == 2 and results["skipped"] == []
    assert results["steps"] == ["ik", "analysis"]
    for trial in ("S01/walk", "S02/walk", "S03/walk"):
        assert read_outcome(out / trial)["status"] == "ok"
        assert (out / trial / "ik" / "ik.mot").is_file()
        assert (out / trial / "analysis" / "results.json").is_file()
    assert not (out / "S04" / "walk" / "ik" / "results.json").exists()
    text = log.read_text()
    assert "[4/4] done 3, failed 1, skipped 0" in text and "FAILED S04/walk" in text
    last = text.strip().splitlines()[-1].split(" ", 2)  # UTC time, kind, message
    assert last[0].endswith("+00:00") and last[1] == "error"
    assert last[2].startswith("1 of 4 trials failed (first: S04/walk")

    table = pq.read_table(out / "cohort.parquet")
    assert table.num_rows == 8
    with (out / "cohort.csv").open() as handle:
        text_rows = list(csv.DictReader(handle))
    assert list(text_rows[0]) == table.column_names
    for text_row, row in zip(text_rows, table.to_pylist(), strict=True):
        for name, value in row.items():
            if isinstance(value, float):
                assert float(text_row[name]) == pytest.approx(value, rel=1e-5, abs=1e-12)
            else:
                assert text_row[name] == ("" if value is None else str(value))
    rows = {(r["trial"], r["side"]): r for r in table.to_pylist()}
    broken = rows[("S04/walk", "left")]
    assert broken["status"] == "failed" and broken["failed_step"] == "ik"
    assert "truncated" in broken["error"] and broken["gait_velocity_m_s"] is None
    for trial in ("S01/walk", "S02/walk", "S03/walk"):
        analysis = json.loads((out / trial / "analysis" / "results.json").read_text())
        ik = json.loads((out / trial / "ik" / "results.json").read_text())
        for side in ("left", "right"):
            row = rows[(trial, side)]
            assert row["status"] == "ok" and row["error"] is None
            assert row["gait_velocity_m_s"] == analysis["gait_parameters"]["gait_velocity_m_s"]
            assert row["step_length_m"] == analysis["gait_parameters"][side]["step_length_m"]
            assert row["ik_marker_rms_m"] == ik["marker_rms_m"]
            assert row["ik_marker_rms_m"] < (0.025 if row["ik_scaled_from_static"] else 0.08)
            assert 1.0 < row["gait_velocity_m_s"] < 1.4  # normal walking
            assert 0.45 < row["step_length_m"] < 0.8 and 0.05 < row["step_width_m"] < 0.2
            assert row["stance_fraction"] + row["swing_fraction"] == pytest.approx(1.0)
            assert 0.55 < row["stance_fraction"] < 0.7  # thesis Table 5.5: about 0.6
            # Table 5.6: the loss is after minus before, heel strike by heel strike
            for axis in "xy":
                before = row[f"residual_orbital_energy_before_{axis}_m2_s2"]
                after = row[f"residual_orbital_energy_after_{axis}_m2_s2"]
                loss = row[f"residual_orbital_energy_loss_{axis}_m2_s2"]
                assert loss == pytest.approx(after - before, abs=1e-9)
            strikes = [h for h in analysis["heel_strikes"] if h["side"] == side]
            assert row["n_heel_strikes"] == len(strikes) >= 1
    s01, s03 = rows[("S01/walk", "left")], rows[("S03/walk", "left")]
    assert s01["gait_velocity_m_s"] == pytest.approx(1.16, abs=0.03)  # the MANIFEST's speed
    assert s01["ik_scaled_from_static"] and not s03["ik_scaled_from_static"]
    # without a static trial the model is scaled on a frame of the walk itself, whose marker
    # offsets fit that walk more closely than the static trial's
    assert s03["ik_marker_rms_m"] < s01["ik_marker_rms_m"]
    assert s03["ik_frames"] == 200 and s01["ik_frames"] == 315
    assert s03["model_mass_kg"] == pytest.approx(47.5)  # the C3D's PROCESSING:Bodymass
    assert rows[("S02/walk", "left")]["model_mass_kg"] == pytest.approx(75.0)


def test_a_rerun_skips_the_finished_trials(first_run, cohort, capsys):
    out, _, _ = first_run
    finished = {t: (out / t / OUTCOME_FILE).stat().st_mtime_ns for t in ("S01/walk", "S02/walk")}
    # an interrupted trial: step files but no outcome; it is redone from scratch
    (out / "S04" / "walk" / OUTCOME_FILE).unlink()
    (out / "S04" / "walk" / "ik" / "results.json").write_text("{}")
    code = main(["batch", str(cohort), "--out", str(out), "--workers", "1", *FAST_STEPS])
    captured = capsys.readouterr()
    assert code == EXIT_BAD_INPUT
    assert "skipped 3 finished trials" in captured.out
    assert "[4/4] done 0, failed 1, skipped 3" in captured.out
    error = captured.err.strip()
    assert error.count("\n") == 0 and "1 of 4 trials failed" in error and "truncated" in error
    results = json.loads((out / "results.json").read_text())
    assert results["skipped"] == ["S01/walk", "S02/walk", "S03/walk"]
    assert results["ran"] == ["S04/walk"] and results["n_ok"] == 3
    assert {t: (out / t / OUTCOME_FILE).stat().st_mtime_ns for t in finished} == finished
    assert not (out / "S04" / "walk" / "ik" / "results.json").exists()
    assert read_outcome(out / "S04" / "walk")["status"] == "failed"
    rows = pq.read_table(out / "cohort.parquet").to_pylist()
    assert [r["status"] for r in rows].count("ok") == 6
    assert all(math.isfinite(r["gait_velocity_m_s"]) for r in rows if r["status"] == "ok")


def test_the_output_folder_must_be_new_or_the_same_cohorts(cohort, first_run, tmp_path, capsys):
    out, _, _ = first_run
    other = tmp_path / "other"
    other.mkdir()
    (other / "walk.c3d").symlink_to(PIG)
    assert main(["batch", str(other), "--out", str(out)]) == EXIT_BAD_INPUT
    assert f"holds the batch of {cohort}" in capsys.readouterr().err
    taken = tmp_path / "taken"
    _touch(taken / "notes.txt")
    assert main(["batch", str(cohort), "--out", str(taken)]) == EXIT_BAD_INPUT
    assert "no batch folder" in capsys.readouterr().err
    assert main(["batch", str(cohort), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    assert not (tmp_path / "o").exists()


def test_log_files_of_other_commands_and_unwritable_ones(tmp_path, capsys):
    log = tmp_path / "logs" / "humoc.log"
    argv = ["anthropometry", "--subject", "elderly-male-p50", "--log", str(log)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    logged = [line.split(" ", 2) for line in log.read_text().splitlines()]
    assert {kind for _, kind, _ in logged} == {"result"}
    assert [message for _, _, message in logged] == printed.strip().splitlines()
    (tmp_path / "file").write_text("")
    with pytest.raises(SystemExit) as stop:
        main([*argv[:3], "--log", str(tmp_path / "file" / "humoc.log")])
    assert stop.value.code == EXIT_BAD_INPUT
    assert "--log: cannot write" in capsys.readouterr().err

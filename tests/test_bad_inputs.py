"""Every command on the bad-input corpus (tests/data/make_bad_inputs.py): one line, exit 2.

Each defect is refused with one line on stderr that names the file and the problem, exit
status 2, no traceback, and no ``results.json`` in the output folder; the corpus's two good
controls (the same synthetic walk without a defect) succeed, so a refusal is the defect's.
"""

from __future__ import annotations

import importlib.util
import json
import logging
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from distributed import LocalCluster

from humoc.cli.main import EXIT_BAD_INPUT, EXIT_OK, main

_GENERATOR = Path(__file__).parent / "data" / "make_bad_inputs.py"
_spec = importlib.util.spec_from_file_location("make_bad_inputs", _GENERATOR)
make_bad_inputs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(make_bad_inputs)

#: case -> (what humoc ik says, what humoc analyze says); None: the command succeeds.
EXPECTED = {
    "good.c3d": (None, None),
    "good.trc": (None, None),
    "truncated.c3d": ("file: truncated", "file: truncated"),
    "nan_gaps.c3d": ("only 0 pelvis marker(s) found", "no frame gives the centre of mass"),
    "zeros.c3d": ("only 0 pelvis marker(s) found", "no frame gives the centre of mass"),
    "duplicate.c3d": ("'LASI' (point 24) and 'LASI' (point 39)", "'LASI' (point 24) and"),
    "duplicate.trc": ("'LASI' (point 24) and 'LASI' (point 39)", "'LASI' (point 24) and"),
    # the analysis needs no mass: impulses per unit mass, and it says so
    "no_mass.c3d": ("no force plate weighs the subject (give --mass KG)", None),
    "wrong_units.trc": ("TRC Units: the markers span 0.00", "TRC Units: the markers span 0.00"),
    "wrong_scale.c3d": ("the values look like mm", "the values look like mm"),
    "unreadable.trc": ("first line is not 'PathFileType", "first line is not 'PathFileType"),
    "short.trc": ("TRC header: 4 line(s)", "TRC header: 4 line(s)"),
    "ragged.trc": ("20 values where the header's", "20 values where the header's"),
    "empty": ("unknown suffix ''", "ik.mot not found (give a folder written by humoc ik)"),
}


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    files = make_bad_inputs.make_bad_inputs(tmp_path_factory.mktemp("bad"))
    assert set(files) == set(EXPECTED)
    return files


def _check_refusal(code, captured, expected: str, name: str, out: Path) -> None:
    assert code == EXIT_BAD_INPUT, captured.err
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("humoc: error: ") and name in lines[0] and expected in lines[0]
    assert "Traceback" not in captured.out + captured.err
    assert not (out / "results.json").exists()


@pytest.mark.parametrize("command", ["ik", "analyze"])
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_defect_is_one_line_and_exit_two(corpus, name, command, tmp_path, capsys):
    out = tmp_path / "out"
    argv = [command, str(corpus[name]), "--out", str(out), "--quiet"]
    if command == "ik":
        argv += ["--sex", "female"]  # no file here stores it
    if command == "ik" and name.endswith(".trc"):
        argv += ["--mass", "60", "--height", "1.7"]  # TRC files store no subject
    code = main(argv)
    captured = capsys.readouterr()
    expected = EXPECTED[name][command == "analyze"]
    if expected is None:
        assert code == EXIT_OK, captured.err
        assert captured.err == ""
        results = json.loads((out / "results.json").read_text())
        if command == "ik":  # the synthetic walk is the model's own: a near-exact fit
            assert results["marker_mean_residual_m"] < 0.01
        else:
            assert results["gait_parameters"]["gait_velocity_m_s"] == pytest.approx(1.2, 0.02)
            assert (
                results["unavailable"]["centre_of_pressure"] == "no force plates in the recording"
            )
        return
    _check_refusal(code, captured, expected, Path(name).name, out)
    assert not out.exists()  # bad input leaves no folder behind


def test_sts_refuses_impossible_settings(tmp_path, capsys):
    for argv, expected in (
        (["--seat-height", "-0.2"], "seat height"),
        (["--intervals", "0", "5"], "must be a positive integer"),
        (["--sex", "male", "--height", "1.7", "--mass", "-3"], "mass: must be a positive"),
        (["--sex", "male", "--height", "17", "--mass", "70"], "17 m is implausible"),
    ):
        out = tmp_path / "sts"
        code = main(["sts", *argv, "--out", str(out), "--quiet"])
        _check_refusal(code, capsys.readouterr(), expected, "", out)


@pytest.mark.slow
def test_batch_records_each_defect_and_refuses_an_empty_cohort(corpus, tmp_path, capsys):
    empty_out = tmp_path / "empty_out"
    code = main(["batch", str(corpus["empty"]), "--out", str(empty_out)])
    _check_refusal(code, capsys.readouterr(), "no trials", "", empty_out)
    assert not empty_out.exists()

    cohort = tmp_path / "cohort"
    cohort.mkdir()
    copies = {}  # good.c3d and good.trc would share the id "good"
    for name, path in corpus.items():
        if path.is_file():
            copies[name] = cohort / f"{path.stem}_{path.suffix[1:]}{path.suffix}"
            shutil.copy(path, copies[name])
    trc = {"mass_kg": 60.0, "height_m": 1.7}
    settings = {
        "defaults": {"sex": "female"},  # no file here stores it
        "trials": {copies[n].name: trc for n in copies if n.endswith(".trc")},
    }
    (cohort / "cohort.json").write_text(json.dumps(settings))
    out = tmp_path / "out"
    # through a running scheduler this time (test_batch.py starts its own local cluster)
    with LocalCluster(
        n_workers=2, threads_per_worker=1, dashboard_address=None, silence_logs=logging.ERROR
    ) as cluster:
        address = cluster.scheduler_address
        argv = ["batch", str(cohort), "--out", str(out), "--scheduler", address]
        code = main([*argv, "--steps", "ik,analysis"])  # the controls hold no stride
    captured = capsys.readouterr()
    _check_refusal(code, captured, "11 of 13 trials failed", "", tmp_path / "none")
    results = json.loads((out / "results.json").read_text())
    assert results["status"] == "failed" and results["n_ok"] == 2
    assert results["scheduler"] == address and results["workers"] == 0
    errors = {f["trial"]: f for f in results["failures"]}
    for name, (from_ik, _) in EXPECTED.items():
        if name == "empty":
            continue
        trial = copies[name].stem
        if from_ik is None:
            assert trial not in errors
            continue
        assert errors[trial]["kind"] == "input" and errors[trial]["step"] == "ik"
        assert from_ik in errors[trial]["error"] and copies[name].name in errors[trial]["error"]
        assert not (out / trial / "ik" / "results.json").exists()
    rows = pq.read_table(out / "cohort.parquet").to_pylist()
    assert len(rows) == 26
    assert all(r["gait_velocity_m_s"] is None for r in rows if r["status"] == "failed")
    good = [r for r in rows if r["trial"] in ("good_c3d", "good_trc")]
    assert len(good) == 4
    assert all(r["gait_velocity_m_s"] == pytest.approx(1.2, 0.02) for r in good)

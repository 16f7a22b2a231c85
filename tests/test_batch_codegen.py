"""``humoc batch --codegen``: the reconstruction step solves with compiled node derivatives,
and a cohort's later subjects ask for no library the first did not (so only the first trial
of a cohort compiles, none after ``humoc prepare``).

Nothing is compiled here: each solve is stopped where it would compile, and the libraries it
asks for are compared by name (structure key), per trial of a two-subject synthetic cohort
whose subjects differ in mass and height.
"""

from __future__ import annotations

import json

import pytest

from humoc.batch import PIPELINE, discover_cohort, reconstruction_step, run_trial
from humoc.batch.folder import BatchSettings
from humoc.batch.pipeline import with_codegen
from humoc.batch.runner import _reconstruction_summary
from humoc.cli.main import build_parser
from humoc.mocap.synthetic import noisy_markers, synthetic_walk, write_static_c3d, write_walk_c3d
from humoc.ocp import codegen, solvers
from humoc.studies.gait_reconstruction import ReconstructionSettings

REDUCED = ReconstructionSettings(node_spacing_s=0.04)


class _StoppedBeforeCompilingError(Exception):
    pass


def test_codegen_replaces_only_the_default_reconstruction_step():
    from humoc.ocp.codegen import CACHED

    cached = with_codegen(PIPELINE, CACHED)
    assert cached == PIPELINE  # the default step uses a full cache by itself
    for setting in (True, False):
        changed = with_codegen(PIPELINE, setting)
        assert [s.name for s in changed] == [s.name for s in PIPELINE]
        assert changed[:2] == PIPELINE[:2]
        assert changed[2].run.keywords["codegen"] is setting
    assert reconstruction_step().run is PIPELINE[2].run
    args = build_parser().parse_args(["batch", "cohort", "--out", "out", "--codegen"])
    assert args.codegen is True
    assert BatchSettings(codegen=True).codegen is True
    assert BatchSettings().codegen == CACHED


def test_the_trial_line_prints_the_reconstruction_time():
    measures = {
        "reconstruction_wall_s": 12.34,
        "reconstruction_iterations": 35,
        "reconstruction_compiled_libraries": 0,
    }
    outcome = {"measures": {"reconstruction": {"trial": measures}}}
    assert _reconstruction_summary(outcome) == "; reconstruction 12.3 s, 35 iterations"
    measures["reconstruction_compiled_libraries"] = 104
    assert _reconstruction_summary(outcome).endswith(", 104 libraries compiled")
    assert _reconstruction_summary({"measures": {"ik": {}}}) == ""


@pytest.mark.slow
def test_a_cohorts_second_subject_needs_no_other_library(tmp_path, monkeypatch):
    walk = synthetic_walk()
    cohort = tmp_path / "cohort"
    subjects = {
        "S01": {"mass_kg": 75.0, "height_m": 1.75},
        "S02": {"mass_kg": 58.0, "height_m": 1.6},
    }
    (cohort).mkdir()
    (cohort / "cohort.json").write_text(
        json.dumps({"defaults": {"sex": "male"}, "subjects": subjects})
    )
    for subject in subjects:
        write_walk_c3d(walk, cohort / subject / "walk.c3d", noisy_markers(walk))
        write_static_c3d(walk.model, cohort / subject / "static.c3d")
    asked: dict[str, set[str]] = {}
    current = []

    def capture(requests, *args, **kwargs):
        asked[current[-1]] = {codegen.library_path(f, kind).name for f, kind, _ in requests}
        raise _StoppedBeforeCompilingError

    monkeypatch.setattr(solvers, "compile_derivatives", capture)
    steps = (PIPELINE[0], reconstruction_step(REDUCED, codegen=True))
    specs = discover_cohort(cohort)
    assert [s.subject for s in specs] == ["S01", "S02"]
    for spec in specs:
        current.append(spec.subject)
        outcome = run_trial(spec, tmp_path / "out", steps)
        assert outcome["failed_step"] == "reconstruction"  # stopped where it would compile
        assert "StoppedBeforeCompiling" in outcome["error"]
    assert len(asked["S01"]) > 50
    assert asked["S02"] == asked["S01"]

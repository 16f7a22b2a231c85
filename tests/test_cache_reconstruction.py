"""The Plug-in-Gait stride's compiled derivatives serve another subject, and `humoc prepare`'s
template strides cover every library a recorded stride asks for (so nothing compiles).

Nothing is compiled: each solve is stopped where it would compile, and the libraries it asks
for are compared by name (structure key).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from humoc.mocap import (
    fill_gaps,
    inverse_kinematics,
    load_ik_result,
    load_trial,
    low_pass,
    scale_model,
)
from humoc.ocp import codegen, solvers
from humoc.studies.gait_reconstruction import GaitReconstruction, reconstruction_events
from humoc.studies.preparation import template_strides
from humoc.workflows.ik import ik_folder
from humoc.workflows.reconstruction import observed_model_and_q

DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap" / "gait_fullbody"
MOTION = DATA / "btk_PiG_Motion-FlatFoot-Full.c3d"
STATIC = DATA / "btk_PiG_Calibration-FlatFoot-Full.c3d"

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not DATA.is_dir(), reason=f"recordings not found at {DATA}"),
]


class _StoppedBeforeCompilingError(Exception):
    pass


def _libraries(study, monkeypatch) -> set[str]:
    """The library names ``study.solve(codegen=True)`` would compile or load."""
    asked = []

    def capture(requests, *args, **kwargs):
        asked.extend(requests)
        raise _StoppedBeforeCompilingError

    monkeypatch.setattr(solvers, "compile_derivatives", capture)
    with pytest.raises(_StoppedBeforeCompilingError):
        study.solve(codegen=True)
    return {codegen.library_path(f, kind).name for f, kind, _ in asked}


@pytest.fixture(scope="module")
def recorded():
    static = load_trial(STATIC)
    trial = load_trial(MOTION)
    first = scale_model(static, mass_kg=47.5, height_m=1.505, sex="female").model
    second = scale_model(static, mass_kg=61.3, height_m=1.62, sex="male").model
    ik = inverse_kinematics(first, low_pass(fill_gaps(trial.markers)))
    return trial, first, second, ik


def test_another_subject_needs_no_other_library(recorded, monkeypatch):
    trial, first, second, ik = recorded
    events = reconstruction_events(trial)
    ours, theirs = (
        _libraries(
            GaitReconstruction(model, ik.time_s, ik.q, events, plates=trial.force_plates),
            monkeypatch,
        )
        for model in (first, second)
    )
    assert len(ours) > 50
    assert theirs == ours


@pytest.fixture(scope="module")
def template_libraries():
    """The libraries of `humoc prepare`'s template strides (every body, either foot first)."""
    names: set[str] = set()
    with pytest.MonkeyPatch.context() as monkeypatch:
        for _, study in template_strides():
            names |= _libraries(study, monkeypatch)
    return names


def test_the_prepared_template_covers_a_recorded_stride(recorded, template_libraries, monkeypatch):
    """After `humoc prepare` the recorded stride compiles nothing: its fitting terms too,
    though its reference has trend slopes of exactly 0 (the inverse kinematics resting on a
    bound at both ends of the window), which once changed their structure."""
    trial, first, _, ik = recorded
    events = reconstruction_events(trial)
    study = GaitReconstruction(first, ik.time_s, ik.q, events, plates=trial.force_plates)
    assert (study.reference.slope == 0.0).any()
    recorded_libraries = _libraries(study, monkeypatch)
    assert len(recorded_libraries) > 50
    assert recorded_libraries <= template_libraries


def test_the_prepared_template_covers_a_new_subject(recorded, template_libraries, monkeypatch):
    """A new subject after `humoc prepare`: another body (61.3 kg, 1.62 m, male) with its own
    inverse kinematics of the walk, so its own reference and fitted contact points."""
    trial, _, second, _ = recorded
    ik = inverse_kinematics(second, low_pass(fill_gaps(trial.markers)))
    study = GaitReconstruction(
        second, ik.time_s, ik.q, reconstruction_events(trial), plates=trial.force_plates
    )
    assert _libraries(study, monkeypatch) <= template_libraries


def test_the_prepared_template_covers_a_lower_body_recording(
    template_libraries, monkeypatch, tmp_path
):
    """A recording whose markers see neither the head nor the arms (RCH.08, trunk markers:
    those joints rigid, 23 DoFs), through the IK of `humoc reconstruct`, asks for no library
    the template strides lack."""
    folder = DATA.parent / "gait_multistride"
    trial_path = folder / "c3dparser_RCH.08.c3d"
    ik_folder(trial_path, tmp_path, static=folder / "c3dparser_RCH.01_static.c3d")
    ik = load_ik_result(tmp_path)
    observed, q, rigid = observed_model_and_q(ik.model, ik.result.q, ik.result.locked_dofs)
    assert observed.nq == 23 and "head" in rigid
    trial = load_trial(trial_path)
    study = GaitReconstruction.from_trial(trial, ik, model=observed, ik_q=q)
    libraries = _libraries(study, monkeypatch)
    assert len(libraries) > 50
    assert sorted(libraries - template_libraries) == []

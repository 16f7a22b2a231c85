"""The Plug-in-Gait stride's compiled derivatives serve another subject, and `humoc prepare`'s
template strides cover every library a recorded stride asks for (so nothing compiles).

Nothing is compiled: each solve is stopped where it would compile, and the libraries it asks
for are compared by name (structure key).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from humoc.mocap import (
    EventKind,
    Side,
    fill_gaps,
    inverse_kinematics,
    load_trial,
    low_pass,
    scale_model,
)
from humoc.mocap.synthetic import synthetic_walk
from humoc.ocp import codegen, solvers
from humoc.studies.gait_reconstruction import GaitReconstruction, reconstruction_events
from humoc.studies.preparation import _template_q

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
    """The libraries of `humoc prepare`'s template strides (left and right foot first)."""
    walk = synthetic_walk()
    q = _template_q(walk.time_s, walk.q)
    names: set[str] = set()
    with pytest.MonkeyPatch.context() as monkeypatch:
        for side in (Side.LEFT, Side.RIGHT):
            start = min(
                e.time_s for e in walk.events if e.kind is EventKind.TOE_OFF and e.side is side
            )
            study = GaitReconstruction(
                walk.model, walk.time_s, q, walk.events, start_s=start, plates=walk.plates
            )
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

"""The Plug-in-Gait stride's compiled derivatives serve another subject, and `humoc prepare`'s
template strides cover a recorded stride's.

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


def test_the_prepared_template_covers_a_recorded_stride_but_its_fitting_terms(
    recorded, monkeypatch
):
    """Starting with the same foot (the left), the template asks for every library of the
    recorded stride except the fitting terms, whose structure the recorded reference changes
    (trend slopes exactly zero where the inverse kinematics rests on a bound at both ends)."""
    trial, first, _, ik = recorded
    events = reconstruction_events(trial)
    recorded_libraries = _libraries(
        GaitReconstruction(first, ik.time_s, ik.q, events, plates=trial.force_plates),
        monkeypatch,
    )
    walk = synthetic_walk()
    start = min(
        e.time_s for e in walk.events if e.kind is EventKind.TOE_OFF and e.side is Side.LEFT
    )
    template = _libraries(
        GaitReconstruction(
            walk.model,
            walk.time_s,
            _template_q(walk.time_s, walk.q),
            walk.events,
            start_s=start,
            plates=walk.plates,
        ),
        monkeypatch,
    )
    missing = recorded_libraries - template
    assert len(missing) <= 0.1 * len(recorded_libraries)
    assert all(name.startswith("objective_fit_") for name in missing)

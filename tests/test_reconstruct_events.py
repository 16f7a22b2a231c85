"""``humoc reconstruct --events``: which events time the phase switches."""

from __future__ import annotations

from pathlib import Path

import pytest

from humoc.cli.main import main
from humoc.errors import InputError
from humoc.mocap import load_trial
from humoc.studies.gait_reconstruction import EVENT_TOLERANCE_S, stride_events
from humoc.workflows.reconstruction import (
    EventTiming,
    ReconstructionStepSettings,
    timing_events,
)

PIG = (
    Path(__file__).resolve().parents[2]
    / "shared"
    / "data"
    / "mocap"
    / "gait_fullbody"
    / "btk_PiG_Motion-FlatFoot-Full.c3d"
)


@pytest.mark.skipif(not PIG.is_file(), reason=f"recording not found: {PIG}")
def test_kinematic_timing_uses_no_plate_or_file_event():
    trial = load_trial(PIG)
    plates = timing_events(trial, EventTiming.PLATES)
    kinematic = timing_events(trial, EventTiming.KINEMATICS)
    assert {"force_plate", "file"} <= {e.source for e in plates}
    assert {e.source for e in kinematic} == {"kinematics"}
    # the same stride is found from the plate-timed run's first toe off, each switch then
    # free within the kinematic tolerance (50 ms) instead of the plates' 5 ms
    stride = stride_events(kinematic, 2.650)
    assert stride["toe_off_A"].time_s == pytest.approx(2.650, abs=0.01)
    assert all(e.source == "kinematics" for e in stride.values())
    assert EVENT_TOLERANCE_S["kinematics"] > 5 * EVENT_TOLERANCE_S["force_plate"]


def test_unknown_event_timing_is_refused(tmp_path, capsys):
    assert ReconstructionStepSettings(event_timing="kinematics").event_timing is (
        EventTiming.KINEMATICS
    )
    with pytest.raises(InputError, match="plate") as error:
        ReconstructionStepSettings(event_timing="plate")
    assert error.value.field == "--events"
    with pytest.raises(SystemExit) as stop:
        main(["reconstruct", str(PIG), "--events", "plate", "--out", str(tmp_path / "o")])
    assert stop.value.code == 2
    assert "--events" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()

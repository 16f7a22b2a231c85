"""The workflow steps called directly, as a script would: settings refuse bad values, the
steps reproduce the synthetic walk they are given, and the command line is a thin shell that
writes the same results as the step it calls."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from humoc.anthropometry import preset
from humoc.cli.main import EXIT_OK, build_parser, main
from humoc.dynamics import load_biorbd_model
from humoc.errors import InputError
from humoc.mocap import read_storage
from humoc.mocap.inverse_kinematics import JointRange
from humoc.model import Side
from humoc.studies.device_design import Device
from humoc.studies.sit_to_stand import MobilityLevel
from humoc.workflows import (
    WORKFLOWS,
    AnalysisSettings,
    IKSettings,
    ModelSettings,
    ReconstructionStepSettings,
    SyntheticSettings,
    analysis_folder,
    ik_folder,
    load_motion,
    model_folder,
    synthetic_folder,
)
from humoc.workflows.design import DesignSettings
from humoc.workflows.ik import IKBody
from humoc.workflows.preparation import PreparationSettings
from humoc.workflows.sit_to_stand import SitToStandStepSettings

SPEED_M_S = 1.2


@pytest.mark.parametrize(
    ("make", "flag"),
    [
        (lambda: IKSettings(joint_range="elastic"), "--range"),
        (lambda: IKSettings(body="upper"), "--body"),
        (lambda: IKSettings(cutoff_hz=-1.0), "--cutoff"),
        (lambda: AnalysisSettings(mass_kg=0.0), "--mass"),
        (lambda: AnalysisSettings(omega0_1_s=-3.0), "--omega0"),
        (lambda: AnalysisSettings(post_impact="later"), "--post-impact"),
        (lambda: SyntheticSettings(speed_m_s=2.5), "--speed"),
        (lambda: SyntheticSettings(duration_s=10.0), "--duration"),
        (lambda: ReconstructionStepSettings(strides=0), "--strides"),
        (lambda: ReconstructionStepSettings(prosthesis="wooden-leg"), "--prosthesis"),
        (lambda: ReconstructionStepSettings(prosthesis_side="middle"), "--prosthesis-side"),
        (lambda: SitToStandStepSettings(level="sprinting"), "--level"),
        (lambda: DesignSettings(device="crane"), "device"),
        (lambda: ModelSettings(kind="octopus"), "--kind"),
    ],
)
def test_settings_refuse_bad_values_naming_the_option(make, flag):
    with pytest.raises(InputError) as error:
        make()
    assert str(error.value).startswith(flag)


@pytest.mark.parametrize(
    ("make", "flag", "allowed"),
    [
        (lambda: IKSettings(joint_range="elastic"), "--range", JointRange),
        (lambda: IKSettings(body="upper"), "--body", IKBody),
        (lambda: ReconstructionStepSettings(prosthesis_side="middle"), "--prosthesis-side", Side),
        (lambda: SitToStandStepSettings(level="sprinting"), "--level", [*MobilityLevel, "all"]),
        (lambda: DesignSettings(device="crane"), "device", Device),
        (lambda: PreparationSettings(sides=("left", "up")), "--side", Side),
        (lambda: PreparationSettings(bodies=("arms",)), "--body", ["full", "trunk", "lower"]),
    ],
)
def test_an_unknown_option_value_names_the_values_allowed(make, flag, allowed):
    with pytest.raises(InputError) as error:
        make()
    assert error.value.field == flag
    for value in allowed:
        assert repr(str(value)) in error.value.fix


@pytest.mark.parametrize(
    ("settings", "name", "member"),
    [
        (IKSettings(joint_range="anatomical"), "joint_range", JointRange.ANATOMICAL),
        (IKSettings(body="lower"), "body", IKBody.LOWER),
        (ReconstructionStepSettings(prosthesis_side="right"), "prosthesis_side", Side.RIGHT),
        (SitToStandStepSettings(level="high-dynamic"), "level", MobilityLevel.HIGH_DYNAMIC),
        (DesignSettings(device="rollator"), "device", Device.ROLLATOR),
    ],
)
def test_an_option_given_as_its_string_becomes_the_member(settings, name, member):
    """The string a user (or an older script) gives is the member, and writes as before."""
    value = getattr(settings, name)
    assert value is member
    assert value == str(member) and json.dumps({name: value}) == json.dumps({name: str(member)})


def test_all_levels_stays_the_word_all():
    assert SitToStandStepSettings(level="all").level == "all"


def test_every_registered_step_is_a_command_with_default_settings():
    commands = build_parser()._subparsers._group_actions[0].choices
    for name, step in WORKFLOWS.items():
        assert step.name == name and name in commands
        assert dataclasses.is_dataclass(step.settings)
        step.settings()  # every option has a default


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    """A 1.5 s synthetic walk, its inverse kinematics and its analysis, step by step."""
    root = tmp_path_factory.mktemp("workflows")
    settings = SyntheticSettings(preset("adult-male-average"), SPEED_M_S, duration_s=1.5)
    synthetic = synthetic_folder(root / "synthetic", settings)
    trial = root / "synthetic" / "walk.c3d"
    ik = ik_folder(
        trial, root / "ik", IKSettings(sex="male"), static=root / "synthetic" / "static.c3d"
    )
    analysis = analysis_folder(load_motion(root / "ik"), root / "analysis", AnalysisSettings())
    return {"root": root, "synthetic": synthetic, "ik": ik, "analysis": analysis}


def test_the_steps_recover_the_synthetic_walk(walk):
    """The IK of the synthetic walk fits its markers to their 1 mm noise and its joint angles
    to the ones that made them; the analysis finds the walking speed it was made with."""
    root = walk["root"]
    assert walk["ik"]["marker_rms_m"] < 2e-3
    truth = read_storage(root / "synthetic" / "walk_truth.mot")
    fitted = read_storage(root / "ik" / "ik.mot")
    rotations = [name for name in truth.columns if name in fitted.columns and "_rot" in name]
    assert len(rotations) > 20
    errors = [
        np.sqrt(np.nanmean((fitted.columns[name] - truth.columns[name]) ** 2)) for name in rotations
    ]
    assert float(np.median(errors)) < 2.0  # degrees
    velocity = walk["analysis"]["gait_parameters"]["gait_velocity_m_s"]
    assert velocity == pytest.approx(walk["synthetic"]["speed_m_s"], rel=0.03)
    for folder, name in (("synthetic", "synthetic"), ("ik", "ik"), ("analysis", "analyze")):
        written = json.loads((root / folder / "results.json").read_text())
        assert written["command"] == WORKFLOWS[name].name


def test_the_command_line_writes_what_its_step_writes(walk, tmp_path):
    """``humoc analyze`` of the IK folder gives the step's results, key for key."""
    out = tmp_path / "analyze"
    assert main(["analyze", str(walk["root"] / "ik"), "--out", str(out), "--quiet"]) == EXIT_OK
    written = json.loads((out / "results.json").read_text())
    by_step = json.loads((walk["root"] / "analysis" / "results.json").read_text())
    for payload in (written, by_step):
        payload.pop("created_utc")
    assert written == by_step


def test_the_model_step_writes_a_biomod_of_its_kind(tmp_path):
    results = model_folder(
        preset("adult-male-average"), tmp_path / "model", ModelSettings(kind="prosthetic3d")
    )
    entry = results["model"]
    assert (tmp_path / "model" / entry["biomod"]).is_file()
    assert entry["biomod"] == "prosthetic3d.bioMod"
    biorbd_model = load_biorbd_model(tmp_path / "model" / entry["biomod"])
    assert biorbd_model.nbQ() == entry["n_dof"] == len(entry["dof_names"])


def test_reconstruct_and_batch_derivative_flags():
    """Neither flag: compiled node derivatives where the cache holds them all ("cached");
    ``--codegen``: compile; ``--no-codegen``: never; both at once are refused."""
    from humoc.cli.common import codegen_setting
    from humoc.ocp.codegen import CACHED

    parser = build_parser()
    for command in (["reconstruct", "walk.c3d"], ["batch", "cohort"]):
        base = [*command, "--out", "out"]
        assert codegen_setting(parser.parse_args(base)) == CACHED
        assert codegen_setting(parser.parse_args([*base, "--codegen"])) is True
        assert codegen_setting(parser.parse_args([*base, "--no-codegen"])) is False
        with pytest.raises(SystemExit):
            parser.parse_args([*base, "--codegen", "--no-codegen"])

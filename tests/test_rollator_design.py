"""Rollator-type device design (thesis §7.3-7.4) on two synthetic handle scenarios, and the
moderately impaired sit-to-stand level that provides its requirements."""

from __future__ import annotations

import numpy as np
import pytest

from device_requirements import synthetic_requirements
from humoc.anthropometry import preset
from humoc.model import build_sts_model
from humoc.model.devices import ACTUATOR_FORCE_MAX_N, ACTUATOR_HOUSING_M, TABLE_7_3_INITIAL
from humoc.ocp import Ipopt
from humoc.studies import sit_to_stand_files as files
from humoc.studies.device_design import (
    LEVER_ARM_MIN_M,
    RollatorDesign,
    rollator_angles,
    scenario_from_requirements,
)
from humoc.studies.sit_to_stand import (
    HandleAssistance,
    MobilityLevel,
    SitToStand,
    SitToStandSettings,
)


@pytest.fixture(scope="module")
def scenarios():
    return [
        scenario_from_requirements(synthetic_requirements(scale, handle=True), name)
        for name, scale in (("small", 0.95), ("tall", 1.05))
    ]


@pytest.fixture(scope="module")
def optimised(scenarios):
    return RollatorDesign(scenarios).solve()


def test_handle_follows_the_hands_with_actuator_bounds(optimised, scenarios):
    assert optimised.converged
    print(f"largest tracking deviation {optimised.max_tracking_error_m:.2e} m")
    assert optimised.max_tracking_error_m < 1e-6
    p = optimised.parameters
    for scenario in scenarios:
        motion = optimised.actuator_motion(scenario)
        strokes = p[12:14, None]
        lengths = motion["length_m"]
        assert np.all(lengths >= strokes + ACTUATOR_HOUSING_M - 1e-7)
        assert np.all(lengths <= 2 * strokes + ACTUATOR_HOUSING_M + 1e-7)
        per_side = np.abs(motion["force_n"]) / 2
        print(f"{scenario.name}: largest actuator force per side {per_side.max():.1f} N")
        assert per_side.max() <= ACTUATOR_FORCE_MAX_N * (1 + 1e-6)
        assert np.all(np.abs(motion["lever_arm_m"]) >= LEVER_ARM_MIN_M - 1e-8)
        # the actuator velocity is the rate of change of its length
        time = optimised.time_s(scenario)
        first = scenario.phase_slice(0)
        rate = np.gradient(lengths[:, first], time[first], axis=1)
        assert np.allclose(rate[:, 2:-2], motion["velocity_m_s"][:, first][:, 2:-2], atol=2e-2)
        # the handle stays horizontal: Joint 3 undoes Joints 1 and 2
        angles = optimised.design.device.joint_angles(optimised.stacked(scenario, "q"))
        assert np.allclose(angles["joint1"] + angles["joint2"] + angles["joint3"], 0.0)


def test_table_7_3_prototype_cannot_reach_and_the_optimum_can(optimised, scenarios):
    design = RollatorDesign(scenarios)
    assert np.allclose(design.initial_design, TABLE_7_3_INITIAL)
    assert design.reach_deficit_m() > 0.05  # §7.3.1: the prototype is too short
    optimum = RollatorDesign(scenarios, optimised.parameters, fixed_design=True)
    assert optimum.reach_deficit_m() == 0.0
    q = rollator_angles(optimised.parameters, scenarios[0])
    difference = np.angle(np.exp(1j * (q - optimised.stacked(scenarios[0], "q"))))
    assert np.abs(difference).max() < 1e-6


def test_moderately_impaired_level_grasps_a_handle_with_stretched_arms():
    study = SitToStand(build_sts_model(preset("elderly-female-p50")), "moderately-impaired")
    assert study.level is MobilityLevel.MODERATELY_IMPAIRED
    assert isinstance(study.assistance, HandleAssistance)
    names = set(study.problem.constraints)
    for phase in ("preparation", "transfer"):
        assert {f"{phase}/stretched_arm", f"{phase}/handle_pushes"} <= names
        assert study.problem.phase(phase).external_axes == (("wrist", "x"), ("wrist", "z"))
    low, high = study.assistance.force_bounds(study.body_weight_n)
    assert low[1] == 0 and high[1] == pytest.approx(0.3 * study.body_weight_n)


def test_moderately_impaired_case_files_hold_the_handle_requirements(tmp_path):
    """Files of a (briefly solved) handle-assisted rising: the requirements name the wrist."""
    study = SitToStand(
        build_sts_model(preset("elderly-male-p50")),
        "moderately-impaired",
        settings=SitToStandSettings(intervals=(6, 8)),
    )
    result = study.solve(Ipopt(max_iterations=3))
    files.write_case(result, tmp_path)
    data = files.read_requirements(tmp_path / "requirements.json")
    assert data["level"] == "moderately-impaired"
    assert list(data["support_points"]) == ["wrist"]
    scenario = scenario_from_requirements(data, "x")
    assert scenario.positions_m["wrist"].shape == (2, 7 + 9)

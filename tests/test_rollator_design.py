"""Rollator-type device design (thesis §7.3-7.4) on two synthetic handle scenarios: tracking,
actuator bounds, transmission angles and tipping at every node, the reach-restored prototype
(Table 7.3) as the initial design, the effort ratio, order invariance, the CLI; and the
moderately impaired sit-to-stand level that provides its requirements."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from device_requirements import synthetic_requirements
from humoc.anthropometry import preset
from humoc.cli.main import EXIT_OK, main
from humoc.model import build_sts_model
from humoc.model.devices import ACTUATOR_FORCE_MAX_N, ACTUATOR_HOUSING_M, TABLE_7_3_INITIAL
from humoc.ocp import Ipopt
from humoc.studies import sit_to_stand_files as files
from humoc.studies.device_design import (
    LEVER_ARM_MIN_M,
    REACH_MARGIN_M,
    TRANSMISSION_ANGLE_MIN_RAD,
    RollatorDesign,
    reach_deficit_m,
    reach_restored_design,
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


@pytest.fixture(scope="module")
def initial(scenarios):
    return RollatorDesign.fixed_initial(scenarios).solve()


@pytest.mark.slow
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


@pytest.mark.slow
def test_no_dead_centre_and_no_tipping(optimised):
    checks = optimised.rollator_checks()
    print(checks)
    # the constraint holds on r^2 - sin^2 |B|^2 to 1e-8 m^2: to 5e-5 on the ratio
    assert min(checks["min_transmission_ratio"]) >= math.sin(TRANSMISSION_ANGLE_MIN_RAD) - 5e-5
    assert min(checks["min_length_margin_m"]) >= -1e-7
    assert max(checks["max_actuator_force_per_side_n"]) <= ACTUATOR_FORCE_MAX_N * (1 + 1e-6)
    # both wheel pairs stay loaded: with the base of 20 kg by more than 30 N
    assert min(checks["min_wheel_load_n"]) > 30.0
    # the optimum is not held by the box: strokes and segments inside their bounds
    low, high = optimised.design.parameter_bounds()
    p = optimised.parameters
    inside = (p[[2, 3, 12]] > low[[2, 3, 12]] + 1e-3) & (p[[2, 3, 12]] < high[[2, 3, 12]] - 1e-3)
    assert np.all(inside)


@pytest.mark.slow
def test_tipping_constraint_binds_for_a_light_base(scenarios, monkeypatch):
    """Without the base's weight the handle's forward push would lift the rear wheels of a
    design whose front wheels are close: the constraint is in the problem and holds."""
    import humoc.model.devices as devices

    monkeypatch.setattr(devices, "FRONT_WHEEL_DX_M", 0.12)
    monkeypatch.setattr(devices, "BASE_KG", 2.0)
    design = RollatorDesign(scenarios)
    assert {f"{ph.name}/no_tipping" for ph in design.problem.phases} <= set(
        design.problem.constraints
    )
    result = design.solve()
    assert result.converged
    loads = result.rollator_checks()["min_wheel_load_n"]
    print(f"smallest wheel loads {loads} N")
    assert min(loads) == pytest.approx(0.0, abs=1e-4)  # active


@pytest.mark.slow
def test_table_7_3_prototype_cannot_reach_and_the_optimum_can(optimised, scenarios):
    design = RollatorDesign(scenarios)
    assert np.allclose(design.prototype, TABLE_7_3_INITIAL)
    assert design.reach_deficit_m() > 0.05  # §7.3.1: the prototype is too short
    assert reach_deficit_m(scenarios, optimised.parameters) == 0.0
    # the restored prototype: Joint 1 and the segments moved, attachments and strokes kept
    restored = reach_restored_design(scenarios, TABLE_7_3_INITIAL)
    assert np.allclose(RollatorDesign.fixed_initial(scenarios).initial_design, restored)
    assert reach_deficit_m(scenarios, restored) == 0.0
    assert np.array_equal(restored[4:], np.asarray(TABLE_7_3_INITIAL)[4:])
    # nearest: pushed back onto the margin of its reach limits, not beyond
    assert reach_deficit_m(scenarios, restored, margin_m=REACH_MARGIN_M + 1e-4) > 0
    # the solver's start moves the attachments and strokes until every actuator length lies
    # within its stroke along the restored motion (the prototype's do not)
    start = design.initial_design
    assert np.array_equal(start[:4], restored[:4])
    device = design.device
    for p, inside in ((start, True), (restored, False)):
        q = np.hstack([rollator_angles(p, s) for s in scenarios])
        lengths = np.column_stack([np.asarray(device.actuator_lengths(c, p)).ravel() for c in q.T])
        low = lengths - p[12:14, None] - ACTUATOR_HOUSING_M
        high = 2 * p[12:14, None] + ACTUATOR_HOUSING_M - lengths
        assert (min(low.min(), high.min()) >= -1e-8) == inside
    q = rollator_angles(optimised.parameters, scenarios[0])
    difference = np.angle(np.exp(1j * (q - optimised.stacked(scenarios[0], "q"))))
    assert np.abs(difference).max() < 1e-6


@pytest.mark.slow
def test_optimised_needs_less_effort_than_the_restored_prototype(optimised, initial):
    assert initial.converged
    assert initial.max_tracking_error_m < 1e-6
    # the prototype's actuators cannot drive the restored motion: they pass dead centre
    violated = initial.rollator_checks()
    print(violated)
    assert min(violated["min_transmission_ratio"]) < 0
    assert max(violated["max_actuator_force_per_side_n"]) > ACTUATOR_FORCE_MAX_N
    effort = optimised.design_effort / initial.design_effort
    torque = optimised.squared_torque_integral / initial.squared_torque_integral
    print(f"effort (7.5a) ratio {effort:.3f}, squared torque ratio {torque:.3f}")
    assert effort < 0.25  # measured 0.209
    assert torque < 0.29  # measured 0.244


@pytest.mark.slow
def test_scenario_order_does_not_change_the_design(optimised, scenarios):
    reversed_order = RollatorDesign(scenarios[::-1]).solve()
    assert reversed_order.converged
    difference = np.abs(reversed_order.parameters - optimised.parameters).max()
    print(f"largest parameter difference {difference:.1e} m")
    assert difference < 1e-5


@pytest.mark.slow
def test_cli_writes_rollator_table_checks_and_figures(tmp_path, capsys):
    folder = tmp_path / "requirements"
    folder.mkdir()
    for name, scale in (("small", 0.95), ("tall", 1.05)):
        (folder / f"{name}.json").write_text(json.dumps(synthetic_requirements(scale, handle=True)))
    out = tmp_path / "out"
    code = main(["design", "rollator", "--requirements", str(folder), "--out", str(out)])
    assert code == EXIT_OK
    results = json.loads((out / "results.json").read_text())
    assert results["converged"] and results["max_tracking_error_m"] < 1e-6
    assert 0.15 < results["effort_ratio"] < 0.25  # measured 0.209
    assert results["initial_reach_deficit_m"] > 0.05
    assert results["prototype_parameters"]["l1"] == pytest.approx(0.30)
    assert max(results["checks"]["max_actuator_force_per_side_n"]) <= 550 * (1 + 1e-6)
    assert min(results["initial_checks"]["min_transmission_ratio"]) < 0
    header = (out / "parameters.csv").read_text().splitlines()[0].split(",")
    assert header[3:] == ["initial", "restored", "optimised", "thesis_optimised"]
    for name in ("joints", "design", "actuators"):
        assert (out / f"{name}.png").stat().st_size > 1000
    assert "effort (7.5a)" in capsys.readouterr().out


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

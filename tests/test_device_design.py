"""Nurse-type device design (thesis §7.1-7.2) on two synthetic scenarios: tracking at every
node, forces as reactions, the optimised design against the initial one, order independence,
requirements checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from device_requirements import synthetic_requirements
from humoc.cli.main import EXIT_BAD_INPUT, EXIT_OK, main
from humoc.errors import InputError
from humoc.studies.device_design import (
    KNEE_PAD_HALF_HEIGHT_M,
    NurseDesign,
    nurse_angles,
    scenario_from_requirements,
)
from humoc.studies.sit_to_stand_files import read_requirements


@pytest.fixture(scope="module")
def scenarios(tmp_path_factory):
    folder = tmp_path_factory.mktemp("requirements")
    out = []
    for name, scale in (("small", 0.93), ("tall", 1.06)):
        path = folder / f"{name}.json"
        path.write_text(json.dumps(synthetic_requirements(scale)))
        out.append(scenario_from_requirements(read_requirements(path), name, str(path)))
    return out


@pytest.fixture(scope="module")
def optimised(scenarios):
    return NurseDesign(scenarios).solve()


@pytest.fixture(scope="module")
def initial(scenarios):
    return NurseDesign(scenarios, fixed_design=True).solve()


@pytest.mark.slow
def test_tracking_holds_at_every_node(optimised, initial, scenarios):
    assert optimised.converged and initial.converged
    errors = optimised.tracking_errors_m()
    assert set(errors) == {s.name for s in scenarios}
    print(f"largest tracking deviation {optimised.max_tracking_error_m:.2e} m")
    assert optimised.max_tracking_error_m < 1e-6
    assert initial.max_tracking_error_m < 1e-6
    # the knee pad stays within its height of the knee, lever 5 horizontal by construction
    device, p = optimised.design.device, optimised.parameters
    for scenario in scenarios:
        q = optimised.stacked(scenario, "q")
        for k in range(q.shape[1]):
            pad = np.asarray(device.marker_positions(q[:, k], p))[2, 2]
            knee = scenario.positions_m["support_knee"][1, k]
            assert abs(pad - knee) <= KNEE_PAD_HALF_HEIGHT_M + 1e-6


@pytest.mark.slow
def test_forces_are_the_reactions_and_rest_at_the_ends(optimised, scenarios):
    for scenario in scenarios:
        applied = optimised.stacked(scenario, "external_forces")
        expected = -np.vstack(
            [scenario.forces_n[p] for p in ("support_forearm", "support_mid_trunk", "support_knee")]
        )
        assert np.allclose(applied, expected, atol=1e-6)
        qdot = optimised.stacked(scenario, "qdot")
        assert np.abs(qdot[:, [0, -1]]).max() < 1e-8


@pytest.mark.slow
def test_optimised_design_needs_less_squared_torque(optimised, initial):
    assert np.allclose(initial.parameters, initial.design.initial_design)
    ratio = optimised.squared_torque_integral / initial.squared_torque_integral
    print(f"squared torque optimised / initial = {ratio:.3f}")
    assert ratio < 0.25  # measured 0.194
    # the objective is the torque integral: recompute it by the trapezoidal rule
    total = 0.0
    for scenario in optimised.design.scenarios:
        for phase in optimised.phases(scenario):
            total += np.trapezoid(np.sum(np.asarray(phase.tau) ** 2, axis=0), phase.time)
    assert total == pytest.approx(optimised.squared_torque_integral, rel=1e-9)


@pytest.mark.slow
def test_scenario_order_does_not_change_the_design(optimised, scenarios):
    swapped = NurseDesign(list(reversed(scenarios))).solve()
    assert swapped.converged
    assert np.allclose(swapped.parameters, optimised.parameters, atol=1e-5)
    assert swapped.squared_torque_integral == pytest.approx(
        optimised.squared_torque_integral, rel=1e-6
    )


def test_initial_angles_reach_the_supports(scenarios):
    design = NurseDesign(scenarios, fixed_design=True)
    p, device = design.initial_design, design.device
    for scenario in scenarios:
        q = nurse_angles(p, scenario)
        for k in (0, q.shape[1] // 2, q.shape[1] - 1):
            points = np.asarray(device.marker_positions(q[:, k], p))
            assert np.allclose(points[[0, 2], 0], scenario.positions_m["support_forearm"][:, k])
            assert np.allclose(points[[0, 2], 1], scenario.positions_m["support_mid_trunk"][:, k])
            assert points[0, 2] == pytest.approx(scenario.positions_m["support_knee"][0, k])


def test_requirements_with_other_phases_are_refused(tmp_path):
    data = synthetic_requirements()
    data["phases"][0]["name"] = "rise"
    with pytest.raises(InputError, match="phases"):
        scenario_from_requirements(data, "x", "x.json")
    with pytest.raises(InputError, match="names repeat"):
        scenario = scenario_from_requirements(synthetic_requirements(), "same")
        NurseDesign([scenario, scenario])


@pytest.mark.slow
def test_cli_writes_table_motions_and_figures(tmp_path, capsys):
    folder = tmp_path / "requirements"
    folder.mkdir()
    for name, scale in (("small", 0.95), ("tall", 1.05)):
        (folder / f"{name}.json").write_text(json.dumps(synthetic_requirements(scale)))
    # a file of another level is ignored
    other = synthetic_requirements(handle=True)
    (folder / "handle.json").write_text(json.dumps(other))
    out = tmp_path / "nurse"
    code = main(["design", "nurse", "--requirements", str(folder), "--out", str(out), "--quiet"])
    assert code == EXIT_OK
    results = json.loads((out / "results.json").read_text())
    assert results["converged"] is True
    assert results["optimised"]["scenarios"] == ["small", "tall"]
    assert results["max_tracking_error_m"] < 1e-6
    assert 0.12 < results["squared_torque_ratio"] < 0.25  # measured 0.185
    rows = (out / "parameters.csv").read_text().splitlines()
    assert rows[0].startswith("symbol,description,unit,initial,optimised")
    assert len(rows) == 1 + 12
    header = (out / "motion_small.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["time_s", "phase", "AS1_deg"] and "MTS3_deg" in header
    table = np.genfromtxt(out / "motion_small.csv", delimiter=",", names=True, dtype=None)
    assert len(table) == 11 + 16
    for name in ("design.png", "joints.svg"):
        assert (out / name).is_file()


def test_cli_refuses_a_folder_without_requirements(tmp_path, capsys):
    code = main(["design", "nurse", "--requirements", str(tmp_path), "--out", str(tmp_path / "o")])
    assert code == EXIT_BAD_INPUT
    assert "requirements" in capsys.readouterr().err

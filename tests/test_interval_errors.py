"""Interval errors (humoc.ocp.interval_errors) on models whose motion is known exactly."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from humoc.errors import InputError
from humoc.ocp import (
    Contact,
    ControlInterpolation,
    Ipopt,
    Lagrange,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    PhaseSolution,
    guess,
)
from humoc.ocp.interval_errors import errors_summary, interval_errors, problem_interval_errors

from ocp_models import pendulum, point_mass_1d, point_mass_2d

GRAVITY = 9.81


def _solution(name, time, q, qdot, tau, contact=None, axes=()):
    nodes = time.size
    contact = np.zeros((0, nodes)) if contact is None else contact
    return PhaseSolution(
        name,
        float(time[-1] - time[0]),
        time,
        np.atleast_2d(q),
        np.atleast_2d(qdot),
        np.zeros_like(np.atleast_2d(q)),
        np.atleast_2d(tau),
        contact,
        np.zeros((0, nodes)),
        contact_axes=axes,
    )


def test_exactly_integrated_double_integrator_has_no_interval_error():
    """m x'' = a + b t from nodes of its exact (cubic) motion: RK4 integrates a cubic
    exactly, so every interval lands on its next node to rounding."""
    mass, a, b = 2.0, 1.0, 3.0
    t = np.linspace(0.0, 1.0, 6)
    x = 0.1 + 0.5 * t + a * t**2 / (2 * mass) + b * t**3 / (6 * mass)
    v = 0.5 + a * t / mass + b * t**2 / (2 * mass)
    phase = Phase("slide", point_mass_1d(mass), 5, 1.0)
    errors = interval_errors(phase, _solution("slide", t, x, v, a + b * t), substeps=1)
    assert np.max(np.abs(errors.q)) < 1e-14 and np.max(np.abs(errors.qdot)) < 1e-14
    assert errors.max_translation_m() < 1e-14 and errors.max_joint_angle_rad() == 0.0


def test_piecewise_constant_controls_are_held_over_each_interval():
    """The same nodes, controls held at the interval's first value: the drift is the
    difference between the linear and the held force: b h^3 / (6 m) in x and b h^2 / (2 m) in
    its velocity per interval."""
    mass, a, b, h = 2.0, 1.0, 3.0, 0.2
    t = np.arange(6) * h
    x = a * t**2 / (2 * mass) + b * t**3 / (6 * mass)
    v = a * t / mass + b * t**2 / (2 * mass)
    phase = Phase(
        "slide", point_mass_1d(mass), 5, 1.0, controls=ControlInterpolation.PIECEWISE_CONSTANT
    )
    errors = interval_errors(phase, _solution("slide", t, x, v, (a + b * t)[:-1]), substeps=1)
    assert np.allclose(errors.q, -b * h**3 / (6 * mass), rtol=1e-10)
    assert np.allclose(errors.qdot, -b * h**2 / (2 * mass), rtol=1e-10)


@pytest.mark.parametrize(
    ("support_n", "drift_m"), [(3.0 * GRAVITY, 0.0), (0.0, -0.5 * GRAVITY * 0.1**2)]
)
def test_contact_drift_is_the_free_fall_the_contact_force_does_not_stop(support_n, drift_m):
    """A 3 kg mass resting on its contact point at every node: held by m g it stays; without
    the force it falls 1/2 g h^2 in each 0.1 s interval, the contact point with it."""
    t = np.linspace(0.0, 0.5, 6)
    rest = np.zeros((2, 6))
    forces = np.vstack([np.zeros(6), np.full(6, support_n)])
    axes = (("foot", "x"), ("foot", "z"))
    phase = Phase("stand", point_mass_2d(3.0), 5, 0.5, contacts=(Contact("foot", "xz"),))
    solution = _solution("stand", t, rest, rest, np.zeros((0, 6)), forces, axes)
    errors = interval_errors(phase, solution)
    assert np.allclose(errors.contact[1], drift_m, atol=1e-12)
    assert np.allclose(errors.contact[0], 0.0, atol=1e-12)
    assert errors.max_contact_m() == pytest.approx(abs(drift_m), abs=1e-12)
    assert np.allclose(errors.qdot[1], -GRAVITY * 0.1 if drift_m else 0.0, atol=1e-10)


def test_free_pendulum_matches_an_independent_integrator():
    """Nodes of a swinging pendulum from DOP853 (tolerance 1e-12): the RK4 re-integration
    reaches them within its truncation error; shifting one node by 0.01 rad shows there."""
    t = np.linspace(0.0, 1.0, 11)
    inertia = 1.0 + 1e-6  # the rod's point mass at 1 m and its own tiny inertia [kg m^2]

    def rhs(_, y):
        return [y[1], -GRAVITY * math.sin(y[0]) / inertia]

    exact = solve_ivp(rhs, (0, 1), [1.0, 0.0], t_eval=t, method="DOP853", rtol=1e-12, atol=1e-12)
    q, qdot = exact.y
    phase = Phase("swing", pendulum(), 10, 1.0)
    errors = interval_errors(phase, _solution("swing", t, q, qdot, np.zeros(11)))
    assert errors.max_joint_angle_rad() < 1e-9
    shifted = q.copy()
    shifted[4] += 0.01
    errors = interval_errors(phase, _solution("swing", t, shifted, qdot, np.zeros(11)))
    per_interval = errors.joint_angle_rad_per_interval()
    assert per_interval[3] == pytest.approx(0.01, abs=1e-9)  # misses the shifted node
    assert per_interval[4] > 1e-3  # and starts from it into a different swing
    assert np.all(np.delete(per_interval, [3, 4]) < 1e-9)
    summary = errors_summary({"swing": errors})
    assert summary["max_joint_angle_rad"] == pytest.approx(per_interval.max())
    assert summary["phases"]["swing"]["intervals"] == 10


def test_a_solution_of_another_phase_is_refused():
    phase = Phase("swing", pendulum(), 10, 1.0)
    t = np.linspace(0.0, 1.0, 6)
    with pytest.raises(InputError, match="does not match"):
        interval_errors(phase, _solution("swing", t, np.zeros(6), np.zeros(6), np.zeros(6)))


def _swing_up(intervals: int, formulation: str = "implicit"):
    problem = OptimalControlProblem()
    problem.add_phase(Phase("swing", pendulum(torque_limit=30.0), intervals, 2.0))
    problem.add_objective("effort", Lagrange(lambda n: ca.sumsqr(n.tau)))
    problem.add_constraint(
        "start", NodeConstraint(lambda n: ca.vertcat(n.q, n.qdot), "swing", "start")
    )
    problem.add_constraint(
        "upright", NodeConstraint(lambda n: ca.vertcat(n.q - np.pi, n.qdot), "swing", "end")
    )
    problem.set_initial_guess("swing", "q", guess.linear([0.0], [np.pi]))
    solution = problem.solve(Ipopt(), formulation=formulation)
    assert solution.success
    return problem_interval_errors(problem, solution)["swing"].max_joint_angle_rad()


def test_solved_swing_up_drifts_less_on_finer_grids_and_with_midpoint_dynamics():
    """The node-only formulation takes the acceleration linear between the nodes, off the
    true one by O(h^2); integrated twice over the interval h, the drift is O(h^4): halving
    the interval divides it by about sixteen (15.6 measured; more than 8, so not of third
    order). Dynamics at the midpoints too leave far less."""
    coarse, fine = _swing_up(10), _swing_up(20)
    assert 8.0 < coarse / fine < 24.0
    assert _swing_up(10, "implicit_simpson") < 0.1 * coarse

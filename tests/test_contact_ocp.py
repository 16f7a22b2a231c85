"""Contact dynamics in the optimal-control engine: finite differences and a stepping biped."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from humoc.errors import InputError
from humoc.ocp import (
    Contact,
    Impact,
    Ipopt,
    Lagrange,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    guess,
)

from ocp_models import planar_biped

RNG = np.random.default_rng(7)
STEP = 0.5


@pytest.fixture(scope="module")
def biped():
    return planar_biped()


def test_bias_acceleration_matches_finite_differences(biped):
    """d/dt (J(q) qdot) at constant qdot equals dJ/dt qdot, the bias of the axis rows."""
    rows = biped.axis_rows((("foot_left", "x"), ("foot_left", "z"), ("foot_right", "z")))
    q = np.array([0.1, 0.9, 0.3, -0.2, -0.05, 0.02])
    qdot = RNG.normal(size=6)
    _, _, bias = (np.asarray(v) for v in rows(q, qdot))
    step = 1e-6
    plus = np.asarray(rows(q + step * qdot, qdot)[1]) @ qdot
    minus = np.asarray(rows(q - step * qdot, qdot)[1]) @ qdot
    assert np.allclose(bias.ravel(), (plus - minus) / (2 * step), atol=1e-7)


def test_inverse_dynamics_jacobian_matches_finite_differences(biped):
    q_sym, v_sym, a_sym = (ca.SX.sym(s, 6) for s in ("q", "v", "a"))
    z = ca.vertcat(q_sym, v_sym, a_sym)
    jacobian = ca.Function("J", [z], [ca.jacobian(biped.inverse_dynamics(q_sym, v_sym, a_sym), z)])
    point = RNG.normal(size=18) * 0.3
    point[1] = 0.9
    analytic = np.asarray(jacobian(point))
    step = 1e-6
    numeric = np.column_stack(
        [
            (
                np.asarray(biped.inverse_dynamics(*np.split(point + step * e, 3))).ravel()
                - np.asarray(biped.inverse_dynamics(*np.split(point - step * e, 3))).ravel()
            )
            / (2 * step)
            for e in np.eye(18)
        ]
    )
    assert np.allclose(analytic, numeric, atol=1e-5)


def foot(node, side):
    return node.point_position(f"foot_{side}")


def stepping_problem(biped):
    """Single stance on the left foot, the right foot swings 0.5 m forward and strikes
    (impact, e = 0), then double stance brings the body to rest over the new step."""
    left, right = Contact("foot_left", "xz"), Contact("foot_right", "xz")
    problem = OptimalControlProblem()
    problem.add_phase(Phase("single", biped, intervals=20, duration=0.5, contacts=(left,)))
    problem.add_phase(
        Phase("double", biped, intervals=10, duration=0.3, contacts=(left, right)),
        transition=Impact(0.0),
    )
    problem.add_objective("effort", Lagrange(lambda n: ca.sumsqr(n.tau)), weight=1e-3)
    constraints = {
        "left_on_ground": (lambda n: foot(n, "left")[[0, 2]], "single", "start", 0, 0),
        "right_behind": (
            lambda n: foot(n, "right")[[0, 2]] - ca.DM([-STEP / 2, 0]),
            "single",
            "start",
            0,
            0,
        ),
        "start_at_rest": (lambda n: n.qdot, "single", "start", 0, 0),
        "clearance": (lambda n: foot(n, "right")[2], "single", "interior", 0.02, np.inf),
        "strike": (
            lambda n: foot(n, "right")[[0, 2]] - ca.DM([STEP / 2, 0]),
            "single",
            "end",
            0,
            0,
        ),
        "end_at_rest": (lambda n: n.qdot, "double", "end", 0, 0),
        "hip_over_new_step": (lambda n: n.q[0] - STEP / 4, "double", "end", 0, 0),
    }
    for name, (function, phase, nodes, lower, upper) in constraints.items():
        problem.add_constraint(name, NodeConstraint(function, phase, nodes, lower, upper))
    a, b = np.arcsin(0.125), np.arcsin(0.25)
    middle = [0.0, 0.97, 0.0, -b, 0.0, -0.03]
    problem.set_initial_guess("single", "q", guess.linear([-0.125, np.cos(a), -a, a, 0, 0], middle))
    problem.set_initial_guess("double", "q", guess.linear(middle, [0.125, np.cos(a), a, -a, 0, 0]))
    problem.set_initial_guess("single", "contact_forces", guess.constant([0.0, 275.0]))
    problem.set_initial_guess("double", "contact_forces", guess.constant([0.0, 137.0, 0.0, 137.0]))
    return problem


@pytest.fixture(scope="module")
def stepping(biped):
    return stepping_problem(biped).solve(Ipopt())


def test_biped_step_solves_with_unilateral_contact_forces(stepping):
    assert stepping.success and stepping.max_constraint_violation < 1e-7
    for phase in stepping.phases:
        normal = [i for i, (_, axis) in enumerate(phase.contact_axes) if axis == "z"]
        assert np.all(phase.contact_forces[normal] >= -1e-6)
    impulse = stepping.impulses["single->double"]
    assert impulse[3] > 1.0  # the right foot's normal impulse at heel strike
    assert impulse[1] >= -1e-6


def test_biped_contacts_hold_and_impact_stops_the_striking_foot(biped, stepping):
    single, double = stepping.phase("single"), stepping.phase("double")
    for phase, sides in ((single, ("left",)), (double, ("left", "right"))):
        for k in range(phase.q.shape[1]):
            for side in sides:
                rows = biped.axis_rows(((f"foot_{side}", "x"), (f"foot_{side}", "z")))
                position, jacobian, _ = (
                    np.asarray(v) for v in rows(phase.q[:, k], phase.qdot[:, k])
                )
                # acceleration-level contact constraints: O(h^2) velocity drift between nodes
                assert np.allclose(jacobian @ phase.qdot[:, k], 0, atol=2e-3)
    left = biped.point_position(single.q[:, 0], "foot_left")
    assert np.allclose(biped.point_position(double.q[:, -1], "foot_left"), left, atol=5e-3)
    swing = [biped.point_position(single.q[:, k], "foot_right")[2] for k in range(1, 20)]
    assert min(swing) >= 0.02 - 1e-7


def test_biped_obeys_newtons_law_for_the_whole_body(biped, stepping):
    """Sum of contact forces = total mass x (COM acceleration - gravity) at every node."""
    q, v, a = (ca.SX.sym(s, 6) for s in ("q", "v", "a"))
    com = biped.centre_of_mass(q)
    com_jacobian = ca.jacobian(com, q)
    acceleration = ca.mtimes(com_jacobian, a) + ca.mtimes(
        ca.jacobian(ca.mtimes(com_jacobian, v), q), v
    )
    com_acceleration = ca.Function("a_com", [q, v, a], [acceleration])
    mass = biped.tree.total_mass_kg
    for phase in stepping.phases:
        for k in range(phase.q.shape[1]):
            force = np.zeros(3)
            for (_point, axis), value in zip(
                phase.contact_axes, phase.contact_forces[:, k], strict=True
            ):
                force["xyz".index(axis)] += value
            expected = mass * (
                np.asarray(
                    com_acceleration(phase.q[:, k], phase.qdot[:, k], phase.qddot[:, k])
                ).ravel()
                - np.array([0, 0, -9.81])
            )
            assert np.allclose(force[[0, 2]], expected[[0, 2]], atol=1e-5)


def test_a_constraint_that_depends_on_nothing_is_refused(biped):
    problem = OptimalControlProblem()
    problem.add_phase(
        Phase("stand", biped, intervals=5, duration=0.5, contacts=(Contact("foot_left", "xz"),))
    )
    problem.add_constraint("lateral", NodeConstraint(lambda n: foot(n, "left"), "stand", "start"))
    with pytest.raises(InputError, match="row 1 .* depends on no decision variable"):
        problem.transcribe()

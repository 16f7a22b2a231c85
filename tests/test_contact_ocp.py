"""Contact dynamics in the optimal-control engine: finite differences and a stepping biped."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from humoc.errors import InputError
from humoc.ocp import (
    Contact,
    FreeDuration,
    Impact,
    Ipopt,
    Lagrange,
    Mayer,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    contact_start,
    guess,
)
from humoc.ocp.hessian import constraint_jacobian, lagrangian_hessian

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


def test_biped_step_with_midpoint_dynamics_keeps_its_contacts(biped):
    """The stepping biped with the Simpson formulation: unilateral forces at nodes and
    midpoints, and the stance foot still on the ground at every node."""
    problem = stepping_problem(biped)
    # With both feet held the body has two DoFs left, and the fourth-order scheme keeps the
    # feet at rest so closely that "all velocities zero" would repeat the contacts: state
    # rest through the hip velocities only (see docs/ocp.md).
    problem.constraints["end_at_rest"] = NodeConstraint(lambda n: n.qdot[:2], "double", "end")
    solution = problem.solve(Ipopt(), formulation="implicit_simpson")
    assert solution.success and solution.max_constraint_violation < 1e-7
    single = solution.phase("single")
    heights = [float(biped.point_position(q, "foot_left")[2]) for q in single.q.T]
    assert np.max(np.abs(heights)) < 1e-3
    normal = [i for i, (_, axis) in enumerate(single.contact_axes) if axis == "z"]
    assert np.all(single.contact_forces[normal] >= -1e-6)
    assert np.max(np.abs(solution.phase("double").qdot[:, -1])) < 1e-6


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


def test_derived_initial_guess_satisfies_the_inverse_dynamics(biped):
    """From positions alone: velocities by differences, forces and torques by inverse
    dynamics, so the dynamics constraints hold at the guess wherever no bound clips it."""
    problem = stepping_problem(biped)
    problem.guesses.pop(("single", "contact_forces"))
    problem.derive_initial_guess("single")
    transcription = problem.transcribe()
    nlp = transcription.nlp
    residual = ca.Function("g", [nlp["x"]], [transcription.constraint_blocks[0].expression])
    block = transcription.constraint_blocks[0]
    assert block.name == "single/dynamics"
    values = np.asarray(residual(nlp["x0"])).reshape(-1, 21, order="F")
    assert np.max(np.abs(values[:6])) < 1e-9  # the equations of motion
    qdot = transcription.block("single/qdot").initial
    q = transcription.block("single/q").initial
    assert np.allclose(qdot[:, 1:-1], (q[:, 2:] - q[:, :-2]) / (2 * 0.5 / 20))
    bare = stepping_problem(biped)
    bare.guesses.clear()
    with pytest.raises(InputError, match="no position guess"):
        bare.derive_initial_guess("single")


@pytest.mark.parametrize("formulation", ["implicit", "implicit_simpson"])
def test_structured_derivatives_equal_casadis_generic_ones(biped, formulation):
    """The node-by-node Hessian of the Lagrangian and constraint Jacobian (with free
    durations, impacts, contacts, midpoints and user terms) against CasADi's whole-NLP
    derivatives."""
    problem = stepping_problem(biped)
    problem.phases[0] = Phase(
        "single",
        biped,
        intervals=6,
        duration=FreeDuration(0.5, 0.3, 0.8),
        contacts=problem.phases[0].contacts,
    )
    problem.phases[1] = Phase(
        "double",
        biped,
        intervals=3,
        duration=FreeDuration(0.3, 0.1, 0.5),
        contacts=problem.phases[1].contacts,
    )
    problem.add_objective("late", Mayer(lambda n: n.t * ca.sumsqr(n.qdot), "double"), 0.3)
    problem.add_objective("speed", Lagrange(lambda n: n.t * ca.sumsqr(n.qdot)), 0.2)
    transcription = problem.transcribe(formulation)
    nlp = transcription.nlp
    x, g = nlp["x"], nlp["g"]
    lam_f, lam_g = ca.MX.sym("lf"), ca.MX.sym("lg", g.numel())
    generic_h, _ = ca.hessian(lam_f * nlp["f"] + ca.dot(lam_g, g), x)
    generic = ca.Function("h", [x, lam_f, lam_g], [ca.triu(generic_h), ca.jacobian(g, x)])
    structured_h = lagrangian_hessian(transcription)
    structured_j = constraint_jacobian(transcription)
    point = nlp["x0"] + 0.1 * RNG.normal(size=nlp["x0"].size)
    multipliers = RNG.normal(size=g.numel())
    expected_h, expected_j = (np.asarray(ca.densify(m)) for m in generic(point, 0.7, multipliers))
    got_h = np.asarray(ca.densify(structured_h(point, [], 0.7, multipliers)))
    got_j = np.asarray(ca.densify(structured_j(point, [])[1]))
    assert np.allclose(got_j, expected_j, rtol=1e-10, atol=1e-9)
    assert np.allclose(got_h, expected_h, rtol=1e-9, atol=1e-8)


def test_contact_start_states_the_invariants_of_a_new_contact(biped):
    """The stepping problem with the stance foot's start stated by contact_start instead of
    a pose at rest: the foot starts on the ground and at rest, the body need not."""
    problem = stepping_problem(biped)
    for name in ("left_on_ground", "start_at_rest"):
        problem.constraints.pop(name)
    problem.add_constraint("stance_foot_starts", contact_start(problem.phase("single")))
    solution = problem.solve(Ipopt())
    assert solution.success
    single = solution.phase("single")
    rows = biped.axis_rows((("foot_left", "x"), ("foot_left", "z")))
    position, jacobian, _ = (np.asarray(v) for v in rows(single.q[:, 0], single.qdot[:, 0]))
    assert position[1, 0] == pytest.approx(0.0, abs=1e-8)
    assert np.allclose(jacobian @ single.qdot[:, 0], 0.0, atol=1e-8)


def test_dynamics_and_impact_parts_sum_to_their_node_functions(biped):
    """The implicit dynamics and the impact map are split into parts (inverse dynamics or
    momentum, actuation, one part per contact point) whose node derivatives are built once:
    the parts sum to the node function, and both phases share one inverse-dynamics part."""
    transcription = stepping_problem(biped).transcribe()
    terms = {b.name: b.term for b in transcription.constraint_blocks if b.term is not None}
    dynamics = [terms["single/dynamics"], terms["double/dynamics"]]
    impact = terms["single->double/impact"]
    assert dynamics[0].parts[0].function is dynamics[1].parts[0].function
    for term in (*dynamics, impact):
        assert term.parts
        inputs = [RNG.normal(size=term.function.size1_in(i)) for i in range(term.function.n_in())]
        expected = np.asarray(term.function(*inputs)).ravel()
        total = np.zeros_like(expected)
        for part in term.parts:
            values = [inputs[i][list(rows)] for i, rows in part.inputs]
            total[list(part.outputs)] += np.asarray(part.function(*values)).ravel()
        assert np.allclose(total, expected, rtol=1e-12, atol=1e-10)

"""humoc's own recursive dynamics with the body's numbers as an input, checked against biorbd.

Random subjects perturb every number of a built model (segment offsets, masses, centres of mass,
inertias, point positions, gravity), rounded to 6 decimals so that the bioMod biorbd reads holds
them exactly; one parametric function per structure must reproduce biorbd on each of them.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from humoc.dynamics import ModelFunctions
from humoc.dynamics.parametric import (
    ParameterLayout,
    ParametricModelFunctions,
    parameter_vector,
    structure_text,
)

TOLERANCE = 1e-10


def _perturbed(rng, values, spread=0.2):
    return tuple(
        round(float(v) * rng.uniform(1 - spread, 1 + spread) + rng.normal(scale=0.01), 6)
        for v in values
    )


def random_subject(tree, seed: int):
    """``tree`` with every number changed at random (same structure)."""
    rng = np.random.default_rng(seed)
    segments = tuple(
        dataclasses.replace(
            s,
            joint_position=_perturbed(rng, s.joint_position),
            mass_kg=round(s.mass_kg * rng.uniform(0.7, 1.3), 6),
            com=_perturbed(rng, s.com),
            inertia=tuple(abs(v) for v in _perturbed(rng, s.inertia)),
        )
        for s in tree.segments
    )
    markers = tuple(
        dataclasses.replace(m, position=_perturbed(rng, m.position)) for m in tree.markers
    )
    contacts = tuple(
        dataclasses.replace(c, position=_perturbed(rng, c.position)) for c in tree.contact_points
    )
    gravity = (
        round(rng.normal(scale=0.3), 6),
        round(rng.normal(scale=0.3), 6),
        round(-9.81 * rng.uniform(0.9, 1.1), 6),
    )
    return dataclasses.replace(
        tree, segments=segments, markers=markers, contact_points=contacts, gravity=gravity
    )


def _close(a, b, tolerance=TOLERANCE):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    scale = 1.0 + np.abs(b).max()
    assert np.abs(a - b).max() <= tolerance * scale, np.abs(a - b).max()


@pytest.fixture(scope="module")
def parametric(all_models):
    return {kind: ParametricModelFunctions(model) for kind, model in all_models.items()}


@pytest.mark.parametrize("kind", ["gait3d", "prosthetic3d", "sts2d"])
def test_one_function_reproduces_biorbd_on_random_subjects(kind, all_models, parametric):
    functions = parametric[kind]
    for seed in range(2):
        tree = random_subject(all_models[kind].tree, seed)
        assert structure_text(tree) == functions.structure
        reference = ModelFunctions(tree)
        theta = parameter_vector(tree)
        rng = np.random.default_rng(10 + seed)
        for _ in range(2):
            q, qdot, qddot = rng.normal(size=(3, functions.nq))
            _close(
                functions.inverse_dynamics(q, qdot, qddot, theta),
                reference.inverse_dynamics(q, qdot, qddot),
            )
            _close(functions.mass_matrix(q, theta), reference.mass_matrix(q))
            _close(functions.marker_positions(q, theta), reference.marker_positions(q))
            _close(functions.centre_of_mass(q, theta), reference.centre_of_mass(q))
            _close(functions.segment_frames(q, theta), reference.segment_frames(q))
            axes = [(c.name, a) for c in tree.contact_points[:3] for a in ("x", "z")]
            ours = functions.axis_rows(axes)(q, qdot, theta)
            theirs = reference.axis_rows(axes)(q, qdot)
            for mine, biorbd in zip(ours, theirs, strict=True):
                _close(mine, biorbd)
        assert functions.point_names == reference.point_names


def test_forward_dynamics_inverts_inverse_dynamics(all_models, parametric):
    functions = parametric["sts2d"]
    tree = random_subject(all_models["sts2d"].tree, 3)
    reference = ModelFunctions(tree)
    theta = parameter_vector(tree)
    rng = np.random.default_rng(4)
    q, qdot, tau = rng.normal(size=(3, functions.nq))
    qddot = functions.forward_dynamics(q, qdot, tau, theta)
    _close(qddot, reference.forward_dynamics(q, qdot, tau), 1e-9)
    _close(functions.inverse_dynamics(q, qdot, qddot, theta), tau[:, None])


def test_derivatives_match_central_differences(all_models, parametric):
    """d(ID)/d(theta) and d(ID)/dq of the symbolic graph against central differences (the
    O(h^2) error bounds the tolerance)."""
    functions = parametric["gait3d"]
    theta = parameter_vector(random_subject(all_models["gait3d"].tree, 5))
    rng = np.random.default_rng(6)
    q, qdot, qddot = rng.normal(size=(3, functions.nq))
    q_sym = ca.SX.sym("q", functions.nq)
    theta_sym = ca.SX.sym("theta", functions.n_parameters)
    tau = functions.inverse_dynamics(q_sym, qdot, qddot, theta_sym)
    derivative = ca.Function(
        "d", [q_sym, theta_sym], [ca.jacobian(tau, ca.vertcat(q_sym, theta_sym))]
    )
    exact = np.asarray(derivative(q, theta))
    direction = rng.normal(size=functions.nq + functions.n_parameters)
    step = 1e-5

    def at(shift):
        return np.asarray(
            functions.inverse_dynamics(
                q + shift[: functions.nq], qdot, qddot, theta + shift[functions.nq :]
            )
        ).ravel()

    central = (at(step * direction) - at(-step * direction)) / (2 * step)
    assert np.abs(exact @ direction - central).max() <= 1e-6 * (1 + np.abs(central).max())
    # a segment's mass enters linearly: ID(theta + dm e_m) - ID(theta) = dm dID/dm exactly
    k = functions.nq + functions.layout.segment_offset("thigh_right") + 3
    shift = np.zeros_like(direction)
    shift[k] = 0.5
    assert np.abs(exact[:, k]).max() > 1.0
    _close(at(shift) - at(0 * shift), 0.5 * exact[:, k], 1e-12)


def test_two_subjects_share_the_structure(all_models):
    male = all_models["gait3d"].tree
    other = random_subject(male, 9)
    assert structure_text(male) == structure_text(other)
    assert (
        ParametricModelFunctions(male).structure_key
        == ParametricModelFunctions(other).structure_key
    )
    assert not np.allclose(parameter_vector(male), parameter_vector(other))
    assert structure_text(all_models["sts2d"].tree) != structure_text(male)


def test_layout_names_every_entry_and_refuses_another_structure(all_models):
    tree = all_models["gait3d"].tree
    layout = ParameterLayout.of(tree)
    names = layout.names
    assert len(names) == layout.size == parameter_vector(tree).size
    assert len(set(names)) == len(names)
    theta = parameter_vector(tree)
    assert theta[names.index("thigh_right/mass")] == tree.segment("thigh_right").mass_kg
    assert theta[names.index("gravity_z")] == tree.gravity[2]
    with pytest.raises(ValueError, match="differ"):
        layout.vector(all_models["sts2d"].tree)


def test_a_body_number_identified_from_a_motion():
    """The same functions make a body number an unknown: a pendulum's centre-of-mass
    distance recovered from its unforced swing (the period depends on nothing else)."""
    from scipy.integrate import solve_ivp

    from humoc.model import Axis, DegreeOfFreedom, DofKind, Marker, Segment, SegmentTree
    from humoc.ocp import LeastSquares, OptimalControlProblem, Phase, SharedParameter, guess

    true_length, swing_s, intervals = 0.8, 1.5, 60
    rod = Segment(
        "rod",
        None,
        (0.0, 0.0, 0.0),
        (DegreeOfFreedom("angle", DofKind.ROTATION, Axis.Y, (-3, 3), (-20, 20), None),),
        2.0,
        (0.0, 0.0, -1.1),  # the template's guess; the solve finds the true one
        (0.0, 0.0, 0.0),
    )
    tree = SegmentTree((rod,), markers=(Marker("tip", "rod", (0.0, 0.0, -1.0)),))
    functions = ParametricModelFunctions(tree)
    theta = parameter_vector(tree)
    com_z = functions.layout.names.index("rod/com_z")
    lower, upper = theta.copy(), theta.copy()
    lower[com_z], upper[com_z] = -2.0, -0.3

    def pendulum(_, state):  # a point mass at distance L: angle'' = -(g / L) sin(angle)
        return [state[1], -9.81 / true_length * np.sin(state[0])]

    times = np.linspace(0.0, swing_s, intervals + 1)
    measured = solve_ivp(pendulum, (0, swing_s), [0.6, 0.0], t_eval=times, rtol=1e-12).y[0]

    def track(node):
        index = ca.floor(node.t / swing_s * intervals + 0.5)
        basis = ca.vertcat(*[ca.if_else(index == k, 1.0, 0.0) for k in range(intervals + 1)])
        return node.q - ca.dot(ca.DM(measured), basis)

    problem = OptimalControlProblem()
    problem.add_parameter(SharedParameter("body", theta.size, theta, lower, upper))
    problem.add_phase(Phase("swing", functions, intervals, swing_s, model_parameter="body"))
    problem.add_objective("track", LeastSquares(track, "swing"))
    problem.set_initial_guess("swing", "q", guess.linear([0.6], [float(measured[-1])]))
    solution = problem.solve()
    assert solution.success
    found = -solution.parameters["body"][com_z]
    assert found == pytest.approx(true_length, rel=2e-3)

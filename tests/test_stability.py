"""Stability measures of thesis Chapter 4: analytic cases, Newton-Euler consistency, numpy vs
CasADi, finite differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from humoc.dynamics import ModelFunctions
from humoc.stability import (
    GRAVITY,
    CentroidalFunctions,
    capture_point,
    centre_of_pressure,
    centroidal_moment_pivot,
    centroidal_moment_pivot_from_zmp,
    com_trajectory,
    contains,
    convex_hull,
    eigenfrequency,
    foot_placement_estimator,
    instantaneous_orbital_energy,
    largest_stable_impulse,
    lipm_trajectory,
    margin_of_stability,
    orbital_energy,
    segment_com_trajectories,
    weighted_centre_of_mass,
    zero_moment_point,
)
from humoc.stability.analysis import analyze_motion, motion_from_model
from humoc.stability.ground_points import moment_about_origin

RNG = np.random.default_rng(4)
HEIGHT = 0.9
OMEGA = np.sqrt(GRAVITY / HEIGHT)


# --- LIPM, capture point and orbital energy (§4.3.4) ------------------------------------------


def test_lipm_started_with_the_cop_on_the_capture_point_comes_to_rest_above_it():
    com, velocity = np.array([0.1, -0.05, HEIGHT]), np.array([0.45, 0.2, 0.0])
    pivot = capture_point(com, velocity, OMEGA)
    t = np.linspace(0.0, 6.0, 601)
    positions, velocities = lipm_trajectory(com, velocity, pivot, OMEGA, t)
    # (4.18) holds along the trajectory: second differences = omega^2 (r - r_cop)
    dt = t[1] - t[0]
    acceleration = (positions[2:, :2] - 2 * positions[1:-1, :2] + positions[:-2, :2]) / dt**2
    np.testing.assert_allclose(
        acceleration, OMEGA**2 * (positions[1:-1, :2] - pivot[:2]), atol=2e-3
    )
    np.testing.assert_allclose(positions[-1, :2], pivot[:2], atol=1e-8)
    np.testing.assert_allclose(velocities[-1, :2], 0.0, atol=1e-7)
    # the capture point stays put while the COM approaches it
    along = capture_point(positions, velocities, OMEGA)
    np.testing.assert_allclose(along[:, :2], np.broadcast_to(pivot[:2], (t.size, 2)), atol=1e-9)
    distance = np.linalg.norm(positions[:, :2] - pivot[:2], axis=1)
    assert np.all(np.diff(distance[t < 3.0]) < 0)


@pytest.mark.parametrize("speed_factor", [1.3, 1.0, 0.7])
def test_orbital_energy_is_constant_and_its_sign_gives_the_three_cases(speed_factor):
    start = np.array([-0.2, 0.0, HEIGHT])
    pivot = np.zeros(3)
    velocity = np.array(
        [speed_factor * 0.2 * OMEGA, 0.0, 0.0]
    )  # 1.0: exactly the stable eigenvector
    t = np.linspace(0.0, 3.0, 3001)
    positions, velocities = lipm_trajectory(start, velocity, pivot, OMEGA, t)
    energy = orbital_energy(positions, velocities, pivot, OMEGA)[:, 0]
    np.testing.assert_allclose(energy, energy[0], atol=1e-10 * max(1.0, abs(energy[0])))
    x, v = positions[:, 0], velocities[:, 0]
    if speed_factor > 1:  # E > 0: passes over the pivot and accelerates away
        assert energy[0] > 0 and x[-1] > 0.5 and np.all(v > 0)
    elif speed_factor < 1:  # E < 0: turns back before the pivot
        assert energy[0] < 0 and x.max() < 0 and v[-1] < 0
    else:  # E = 0: comes to rest above the pivot
        assert abs(energy[0]) < 1e-12 and x.max() < 0 and abs(x[-1]) < 1e-3 and v[-1] > 0


def test_instantaneous_orbital_energy_uses_the_current_com_height():
    com, velocity = np.array([0.3, 0.1, 0.8]), np.array([1.2, -0.1, 0.05])
    base = np.array([0.0, 0.05, 0.02])
    e = instantaneous_orbital_energy(com, velocity, base)
    omega = np.sqrt(GRAVITY / (0.8 - 0.02))
    expected = 0.5 * velocity[:2] ** 2 - 0.5 * omega**2 * (com[:2] - base[:2]) ** 2
    np.testing.assert_allclose(e, expected, rtol=1e-14)
    # a fixed omega0 (4.25) gives eq. (4.26) directly
    fixed = eigenfrequency(HEIGHT)
    np.testing.assert_allclose(
        orbital_energy(com, velocity, base, fixed)[0],
        0.5 * 1.2**2 - 0.5 * fixed**2 * 0.3**2,
        rtol=1e-14,
    )


def test_margin_of_stability_and_largest_impulse_put_the_xcom_on_the_border():
    feet = np.array([[-0.1, -0.15], [0.15, -0.15], [0.2, 0.15], [-0.1, 0.15], [0.0, 0.0]])
    hull = convex_hull(feet)
    assert len(hull) == 4 and contains(hull, [0.0, 0.0]) and not contains(hull, [0.3, 0.0])
    com, velocity = np.array([0.0, 0.0, HEIGHT]), np.array([0.2, 0.0, 0.0])
    xcom = capture_point(com, velocity, OMEGA)
    b = margin_of_stability(xcom, velocity, hull)
    # the right edge joins (0.15, -0.15) and (0.2, 0.15): at y = 0 it lies at x = 0.175
    assert b == pytest.approx(0.175 - xcom[0], rel=1e-12)
    dv = largest_stable_impulse(b, OMEGA)
    on_border = capture_point(com, velocity + np.array([dv, 0.0, 0.0]), OMEGA)
    assert on_border[0] == pytest.approx(0.175, abs=1e-12)
    assert largest_stable_impulse(b, OMEGA, 47.5) == pytest.approx(47.5 * dv)
    outside = margin_of_stability(np.array([0.3, 0.0, 0.0]), velocity, hull)
    assert outside == pytest.approx(-(0.3 - 0.175) * 0.3 / np.hypot(0.3, 0.05), rel=1e-9)


def test_foot_placement_estimator_reduces_to_the_capture_point_for_slow_point_masses():
    com = np.array([0.0, 0.0, HEIGHT])
    slow = np.array([0.05, 0.0, 0.0])
    fpe = foot_placement_estimator(com, slow)
    assert fpe[0] == pytest.approx(0.05 / OMEGA, rel=2e-3)
    # at walking speed it satisfies the energy condition and lies ahead of the COM
    fast = np.array([1.1, 0.4, 0.0])
    fpe = foot_placement_estimator(com, fast)
    d = np.linalg.norm(fpe[:2])
    length = np.hypot(d, HEIGHT)
    momentum = HEIGHT * np.linalg.norm(fast[:2])
    assert momentum**2 / (2 * length**2) == pytest.approx(GRAVITY * (length - HEIGHT), rel=1e-9)
    np.testing.assert_allclose(fpe[:2] / d, fast[:2] / np.linalg.norm(fast[:2]), rtol=1e-12)
    # to first order d = v / sqrt(omega0^2 + v^2 / h^2): short of the capture point
    speed = np.linalg.norm(fast[:2])
    assert d < speed / OMEGA
    assert d == pytest.approx(speed / np.sqrt(OMEGA**2 + speed**2 / HEIGHT**2), rel=0.03)
    assert np.isnan(foot_placement_estimator([0.0, 0.0, -0.1], fast)).all()
    # a body with inertia keeps less energy for the same momentum: a shorter step; forward
    # angular momentum about the COM asks for a longer one
    with_inertia = foot_placement_estimator(com, fast, centroidal_inertia_kgm2=12.0, mass_kg=70.0)
    pitching = foot_placement_estimator(
        com, fast, centroidal_inertia_kgm2=12.0, angular_momentum_nms=5.0, mass_kg=70.0
    )
    assert np.linalg.norm(with_inertia[:2]) < d
    assert np.linalg.norm(pitching[:2]) > np.linalg.norm(with_inertia[:2])


# --- ZMP, CoP and CMP of a multibody motion (§4.3.2-4.3.3) ----------------------------------


@pytest.fixture(scope="module")
def centroidal(gait_model):
    return CentroidalFunctions(ModelFunctions(gait_model))


def _random_state(model, rng):
    low = np.array([d.position_bounds[0] for d in model.tree.dofs])
    high = np.array([d.position_bounds[1] for d in model.tree.dofs])
    q = low + (high - low) * rng.random(model.nq)
    return q, 0.8 * rng.normal(size=model.nq), 0.8 * rng.normal(size=model.nq)


def test_zmp_of_the_inertial_forces_equals_the_cop_of_the_contact_wrench(gait_model, centroidal):
    functions = centroidal.functions
    for _ in range(4):
        q, qdot, qddot = _random_state(gait_model, RNG)
        tau = np.asarray(functions.inverse_dynamics(q, qdot, qddot)).ravel()
        force, moment = (np.asarray(v).ravel() for v in centroidal.root_wrench(q, tau[:6]))
        com = np.asarray(centroidal.com(q)).ravel()
        acceleration = np.asarray(centroidal.com_acceleration(q, qdot, qddot)).ravel()
        rate = np.asarray(centroidal.angular_momentum_rate(q, qdot, qddot)).ravel()
        # Newton: the contact force is m (a_com - g)
        np.testing.assert_allclose(
            force, centroidal.mass_kg * (acceleration + [0, 0, GRAVITY]), rtol=1e-9
        )
        assert force[2] > 0
        zmp = zero_moment_point(com, acceleration, rate, centroidal.mass_kg)
        cop = centre_of_pressure(force, moment)
        np.testing.assert_allclose(zmp, cop, atol=1e-9)
        # CMP from the force direction (4.12) and from the ZMP and the moment about the COM (4.13)
        moment_about_com = moment - np.cross(com, force)
        np.testing.assert_allclose(moment_about_com, rate, atol=1e-8)
        np.testing.assert_allclose(
            centroidal_moment_pivot(com, force),
            centroidal_moment_pivot_from_zmp(zmp, moment_about_com, force[2]),
            atol=1e-9,
        )


def test_angular_momentum_rate_matches_finite_differences_along_a_motion(gait_model, centroidal):
    q0, qdot, qddot = _random_state(gait_model, RNG)
    h = 1e-5

    def momentum(t):
        q = q0 + qdot * t + 0.5 * qddot * t**2
        return np.asarray(centroidal.angular_momentum(q, qdot + qddot * t)).ravel()

    numeric = (momentum(h) - momentum(-h)) / (2 * h)
    exact = np.asarray(centroidal.angular_momentum_rate(q0, qdot, qddot)).ravel()
    np.testing.assert_allclose(numeric, exact, atol=1e-6 * max(1.0, np.abs(exact).max()))


def test_centroidal_inertia_at_q0_is_the_parallel_axis_sum(gait_model, centroidal):
    q = np.zeros(gait_model.nq)
    q[2] = 0.95
    segments = segment_com_trajectories(gait_model, q[None, :])
    com = np.asarray(centroidal.com(q)).ravel()
    expected = np.zeros((3, 3))
    for segment in gait_model.tree.segments:  # at q = 0 every frame is parallel to the ground
        if segment.mass_kg == 0:
            continue
        d = segments[segment.name][0] - com
        expected += np.diag(segment.inertia) + segment.mass_kg * (
            d @ d * np.eye(3) - np.outer(d, d)
        )
    inertia = np.asarray(centroidal.centroidal_inertia(q))
    np.testing.assert_allclose(inertia, expected, rtol=1e-10, atol=1e-10)
    # a standing adult: about 11-14 kg m^2 about the lateral axis (body length ~1.75 m)
    assert 8.0 < inertia[1, 1] < 18.0 and inertia[2, 2] < 0.2 * inertia[1, 1]


def test_uniform_translation_has_its_zmp_under_the_com(gait_model):
    time = np.linspace(0.0, 1.0, 101)
    q = np.zeros((time.size, gait_model.nq))
    q[:, 0] = 1.2 * time
    q[:, 2] = 0.95
    motion = motion_from_model(gait_model, q, time, cutoff_hz=None)
    trajectory = com_trajectory(ModelFunctions(gait_model), q, time)
    np.testing.assert_allclose(trajectory.position_m, motion.com_m, atol=1e-12)
    np.testing.assert_allclose(trajectory.velocity_m_s, motion.com_velocity_m_s, atol=1e-9)
    analysis = analyze_motion(motion)
    np.testing.assert_allclose(analysis.zero_moment_point_m[:, :2], motion.com_m[:, :2], atol=1e-9)
    np.testing.assert_allclose(analysis.com_velocity_m_s[:, 0], 1.2, rtol=1e-9)
    omega = np.sqrt(GRAVITY / motion.com_m[:, 2])
    np.testing.assert_allclose(analysis.capture_point_m[:, 0], motion.com_m[:, 0] + 1.2 / omega)
    assert "gait_parameters" in analysis.unavailable  # no events given
    np.testing.assert_allclose(motion.pelvis_com_m[:, 2], 0.95 + gait_model.tree.segments[0].com[2])


def test_weighted_segment_coms_give_the_model_com(gait_model):
    q = np.stack([_random_state(gait_model, RNG)[0] for _ in range(3)])
    segments = segment_com_trajectories(gait_model, q)
    masses = {s.name: s.mass_kg for s in gait_model.tree.segments}
    com = weighted_centre_of_mass([masses[n] for n in segments], list(segments.values()))
    model_com = np.stack(
        [np.asarray(ModelFunctions(gait_model).centre_of_mass(x)).ravel() for x in q]
    )
    np.testing.assert_allclose(com, model_com, atol=1e-12)
    assert set(segments) == {s.name for s in gait_model.tree.segments if s.mass_kg > 0}


# --- one formula, two evaluators; derivatives -----------------------------------------------


def _symbolic(function, *arrays):
    """Evaluate ``function`` on SX symbols, then on the numbers: a column per output."""
    symbols = [ca.SX.sym(f"a{i}", 3) for i in range(len(arrays))]
    expression = function(*symbols)
    f = ca.Function("f", symbols, [expression])
    return np.asarray(f(*[a.reshape(3, 1) for a in arrays])).ravel()


def test_numpy_and_casadi_evaluations_agree():
    com, velocity, pivot = RNG.normal(size=3), RNG.normal(size=3), RNG.normal(size=3)
    com[2] = 0.9
    pivot[2] = 0.01
    acceleration, rate, force = RNG.normal(size=3), RNG.normal(size=3), RNG.normal(size=3)
    force[2] = 700.0
    cases = [
        (lambda r, v: capture_point(r, v, eigenfrequency(r[2])), (com, velocity)),
        (lambda r, v, p: orbital_energy(r, v, p, OMEGA), (com, velocity, pivot)),
        (lambda r, v, p: instantaneous_orbital_energy(r, v, p), (com, velocity, pivot)),
        (lambda r, a, h: zero_moment_point(r, a, h, 70.0), (com, acceleration, rate)),
        (lambda r, f: centroidal_moment_pivot(r, f), (com, force)),
        (lambda f, m: centre_of_pressure(f, m), (force, moment_about_origin(force, pivot))),
    ]
    for function, arrays in cases:
        numeric = np.asarray(function(*arrays), dtype=float).ravel()
        np.testing.assert_allclose(_symbolic(function, *arrays), numeric, rtol=1e-13, atol=1e-14)
    # trajectories (n, 3) in numpy give the per-sample values
    many = np.stack([com, com + 0.1])
    np.testing.assert_allclose(
        capture_point(many, np.stack([velocity] * 2), OMEGA)[1],
        capture_point(many[1], velocity, OMEGA),
    )


def test_capture_point_jacobian_matches_central_differences():
    state = ca.SX.sym("x", 6)  # COM position and velocity
    point = capture_point(state[:3], state[3:], eigenfrequency(state[2]))
    jacobian = ca.Function("J", [state], [ca.jacobian(point, state)])
    x0 = np.array([0.2, -0.1, 0.88, 1.15, 0.12, -0.03])
    exact = np.asarray(jacobian(x0))
    h = 1e-6
    numeric = np.zeros((3, 6))
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        plus = capture_point(x0[:3] + e[:3], x0[3:] + e[3:], eigenfrequency(x0[2] + e[2]))
        minus = capture_point(x0[:3] - e[:3], x0[3:] - e[3:], eigenfrequency(x0[2] - e[2]))
        numeric[:, k] = (plus - minus) / (2 * h)
    np.testing.assert_allclose(numeric, exact, atol=1e-8)  # central differences: O(h^2) ~ 1e-12
    # d(icp_x)/d(z) = v_x / (2 sqrt(g z)) is the one non-trivial entry
    assert exact[0, 2] == pytest.approx(1.15 / (2 * np.sqrt(GRAVITY * 0.88)), rel=1e-12)

"""Planar device models (thesis §7.1.1, §7.3.1): dynamics against a finite-difference
Lagrangian and energy conservation, Jacobians against finite differences, static torques by
hand, lever arms of the linear actuators, the rollator's wheel loads (tipping) by hand and
against the vertical momentum."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from humoc.model import STANDARD_GRAVITY_M_S2 as GRAVITY
from humoc.model.devices import (
    BASE_COM_DX_M,
    BASE_KG,
    FRONT_WHEEL_DX_M,
    LEVER_DENSITY_KG_M,
    MOTOR_KG,
    PAD_KG,
    REAR_WHEEL_DX_M,
    TABLE_7_3_INITIAL,
    NurseDevice,
    RollatorDevice,
    per_side,
)
from humoc.ocp.phase import bind_parameters

NURSE = NurseDevice()
ROLLATOR = RollatorDevice()
CASES = [
    (NURSE, NURSE.nominal_parameters, np.array([2.1, -1.0, 2.4, -1.2, -2.0])),
    (ROLLATOR, np.asarray(TABLE_7_3_INITIAL), np.array([0.6, 0.8])),
]


def _lagrangian(device, q, qdot, p):
    kinetic = 0.5 * qdot @ np.asarray(device.mass_matrix(q, p)) @ qdot
    height = np.asarray(device.centre_of_mass(q, p)).ravel()[2]
    return kinetic - device.total_mass_kg(p) * GRAVITY * height


@pytest.mark.parametrize("device, p, q0", CASES)
def test_inverse_dynamics_matches_finite_difference_lagrange(device, p, q0):
    rng = np.random.default_rng(3)
    qd0, qdd0 = rng.normal(size=device.nq), rng.normal(size=device.nq)

    def state(t):
        return q0 + qd0 * t + 0.5 * qdd0 * t**2, qd0 + qdd0 * t

    def momentum(t, h=1e-6):
        q, qd = state(t)
        return np.array(
            [
                (_lagrangian(device, q, qd + h * e, p) - _lagrangian(device, q, qd - h * e, p))
                / (2 * h)
                for e in np.eye(device.nq)
            ]
        )

    dt, h = 1e-4, 1e-6
    d_momentum = (momentum(dt) - momentum(-dt)) / (2 * dt)
    d_position = np.array(
        [
            (_lagrangian(device, q0 + h * e, qd0, p) - _lagrangian(device, q0 - h * e, qd0, p))
            / (2 * h)
            for e in np.eye(device.nq)
        ]
    )
    expected = d_momentum - d_position
    tau = np.asarray(device.inverse_dynamics(q0, qd0, qdd0, p)).ravel()
    assert np.allclose(tau, expected, rtol=1e-5, atol=1e-4 * max(1.0, np.abs(expected).max()))


@pytest.mark.parametrize("device, p, q0", CASES)
def test_passive_linkage_conserves_energy(device, p, q0):
    def rhs(_, x):
        q, qd = x[: device.nq], x[device.nq :]
        qdd = np.asarray(device.forward_dynamics(q, qd, np.zeros(device.nq), p)).ravel()
        return np.r_[qd, qdd]

    x0 = np.r_[q0, np.zeros(device.nq)]
    run = solve_ivp(rhs, (0.0, 0.8), x0, rtol=1e-10, atol=1e-12)
    n = device.nq
    energy = [float(device.energy(x[:n], x[n:], p)) for x in run.y.T]
    swing = np.ptp(run.y[:n], axis=1).max()
    assert swing > 0.3  # the linkage really swings
    assert np.ptp(energy) < 1e-6 * max(1.0, abs(energy[0]))


@pytest.mark.parametrize("device, p, q0", CASES)
def test_point_jacobians_and_bias_match_finite_differences(device, p, q0):
    axes = tuple((name, a) for name in device.point_names[:3] for a in "xz")
    rows = device.axis_rows(axes)
    qd = np.linspace(0.5, -0.7, device.nq)
    position, jacobian, bias = (np.asarray(v) for v in rows(q0, qd, p))
    h = 1e-6
    numeric = np.column_stack(
        [
            (
                np.asarray(rows(q0 + h * e, qd, p)[0]) - np.asarray(rows(q0 - h * e, qd, p)[0])
            ).ravel()
            / (2 * h)
            for e in np.eye(device.nq)
        ]
    )
    assert np.allclose(jacobian, numeric, atol=1e-7)
    # bias = d(J qd)/dt along q(t) = q0 + qd t
    velocity = [np.asarray(rows(q0 + s * h * qd, qd, p)[1]) @ qd for s in (1.0, -1.0)]
    assert np.allclose(bias.ravel(), (velocity[0] - velocity[1]) / (2 * h), atol=1e-6)
    markers = np.asarray(device.marker_positions(q0, p))
    assert np.allclose(markers[1], 0.0)  # planar: y = 0


def test_nurse_static_torques_by_hand():
    """Arm levers horizontal, knee lever horizontal: the torques hold the weights (merged
    left and right: double masses)."""
    p = NURSE.nominal_parameters
    l1, l2, l6 = p[0], p[1], p[5]
    q = np.array([0.0, 0.0, 1.0, -0.5, 0.0])
    tau = np.asarray(NURSE.inverse_dynamics(q, np.zeros(5), np.zeros(5), p)).ravel()
    rho, pad = LEVER_DENSITY_KG_M, PAD_KG["forearm"]
    as2 = 2 * GRAVITY * (rho * l2 * l2 / 2 + pad * l2)
    as1 = (
        2
        * GRAVITY
        * (rho * l1 * l1 / 2 + MOTOR_KG * l1 + rho * l2 * (l1 + l2 / 2) + pad * (l1 + l2))
    )
    ks1 = 2 * GRAVITY * (rho * l6 * l6 / 2 + PAD_KG["knee"] * l6)
    assert tau[1] == pytest.approx(as2, rel=1e-12)
    assert tau[0] == pytest.approx(as1, rel=1e-12)
    assert tau[4] == pytest.approx(ks1, rel=1e-12)
    assert per_side(tau)[4] == pytest.approx(ks1 / 2)
    # lever 5 stays horizontal (7.1) whatever MTS1 and MTS2 do
    for q2, q3 in ((0.3, 0.4), (2.0, -1.5)):
        points = np.asarray(NURSE.marker_positions(np.array([0, 0, q2, q3, 0.0]), p))
        mts3, trunk = points[:, NURSE.point_index("MTS3")], points[:, 1]
        assert trunk[2] == pytest.approx(mts3[2], abs=1e-14)
        assert mts3[0] - trunk[0] == pytest.approx(p[4])


def test_rollator_lever_arms_and_actuator_lengths():
    p = np.asarray(TABLE_7_3_INITIAL)
    q = np.array([0.7, 0.5])
    lengths = np.asarray(ROLLATOR.actuator_lengths(q, p)).ravel()
    points = np.asarray(ROLLATOR.marker_positions(q, p))
    i = ROLLATOR.point_index
    assert lengths[0] == pytest.approx(np.linalg.norm(points[:, i("B")] - points[:, i("A")]))
    # B in the Joint-1 frame: its distance from Joint 1 is |B|
    assert np.linalg.norm(points[:, i("B")] - points[:, i("joint1")]) == pytest.approx(
        np.hypot(p[6], p[7])
    )
    h = 1e-6
    arms = np.asarray(ROLLATOR.lever_arms(q, p)).ravel()
    for j in range(2):
        e = np.eye(2)[j] * h
        numeric = (
            np.asarray(ROLLATOR.actuator_lengths(q + e, p)).ravel()[j]
            - np.asarray(ROLLATOR.actuator_lengths(q - e, p)).ravel()[j]
        ) / (2 * h)
        assert arms[j] == pytest.approx(numeric, abs=1e-8)
    # actuator 2 spans Joint 2 only: joint 1 does not change its length
    e = np.array([h, 0.0])
    assert np.asarray(ROLLATOR.actuator_lengths(q + e, p)).ravel()[1] == pytest.approx(
        lengths[1], abs=1e-12
    )


def test_lever_arm_is_at_most_the_crank_radius():
    """A lever arm is the crank radius times the sine of the transmission angle."""
    rng = np.random.default_rng(5)
    p = np.asarray(TABLE_7_3_INITIAL)
    radii = np.asarray(ROLLATOR.crank_radii(p)).ravel()
    assert np.allclose(radii, [np.hypot(p[6], p[7]), np.hypot(p[10], p[11])])
    arms = np.array(
        [np.asarray(ROLLATOR.lever_arms(q, p)).ravel() for q in rng.uniform(-3, 3, (200, 2))]
    )
    assert np.all(np.abs(arms) <= radii + 1e-12)
    assert np.all(np.abs(arms).max(axis=0) > 0.99 * radii)  # reached where they are normal


def _wheel_loads(q, qdot, qddot, force, p):
    return np.asarray(ROLLATOR.wheel_loads(q, qdot, qddot, force, p)).ravel()


def test_rollator_wheel_loads_by_hand():
    p = np.asarray(TABLE_7_3_INITIAL)
    q, zero = np.array([0.9, -1.3]), np.zeros(2)
    rear, front = p[0] + REAR_WHEEL_DX_M, p[0] + FRONT_WHEEL_DX_M
    mass = BASE_KG + ROLLATOR.total_mass_kg(p)
    linkage = np.asarray(ROLLATOR.centre_of_mass(q, p)).ravel()
    com_x = (BASE_KG * (p[0] + BASE_COM_DX_M) + ROLLATOR.total_mass_kg(p) * linkage[0]) / mass
    loads = _wheel_loads(q, zero, zero, zero, p)
    assert loads.sum() == pytest.approx(mass * GRAVITY)
    assert loads[1] == pytest.approx(mass * GRAVITY * (com_x - rear) / (front - rear))
    # a handle force (x, z) adds -F_z in all and its moment about the rear wheels
    handle = np.asarray(ROLLATOR.marker_positions(q, p))[:, 0]
    force = np.array([60.0, -150.0])
    extra = _wheel_loads(q, zero, zero, force, p) - loads
    assert extra.sum() == pytest.approx(-force[1])
    moment = (handle[0] - rear) * force[1] - handle[2] * force[0]
    assert extra[1] == pytest.approx(-moment / (front - rear))
    # a forward push high enough lifts the rear wheels: the device tips over the front ones
    tipping = loads[0] * (front - rear) / handle[2]
    assert _wheel_loads(q, zero, zero, np.array([1.05 * tipping, 0]), p)[0] < 0
    assert _wheel_loads(q, zero, zero, np.array([0.95 * tipping, 0]), p)[0] > 0


def test_rollator_wheel_loads_carry_the_moving_levers():
    """In motion the wheels carry the weight plus the rate of vertical momentum."""
    p = np.asarray(TABLE_7_3_INITIAL)
    q0, v, a = np.array([0.9, -1.3]), np.array([2.0, -3.0]), np.array([15.0, 10.0])
    h, m = 1e-4, ROLLATOR.total_mass_kg(p)

    def com_z(t):
        return np.asarray(ROLLATOR.centre_of_mass(q0 + v * t + 0.5 * a * t**2, p)).ravel()[2]

    accel = (com_z(h) - 2 * com_z(0) + com_z(-h)) / h**2
    loads = _wheel_loads(q0, v, a, np.zeros(2), p)
    assert loads.sum() == pytest.approx((BASE_KG + m) * GRAVITY + m * accel, rel=1e-6)
    assert abs(m * accel) > 1.0  # the levers' inertia is visible in the loads


def test_bound_model_matches_parametric_model():
    p = NURSE.nominal_parameters
    bound = bind_parameters(NURSE, p)
    q = np.array([2.0, -1.0, 2.5, -1.0, -2.0])
    knee = np.asarray(bound.point_position(q, "support_knee")).ravel()
    assert np.allclose(knee, np.asarray(NURSE.marker_positions(q, p))[:, 2])
    assert NURSE.tree.total_mass_kg == pytest.approx(NURSE.total_mass_kg(p))
    assert [d.name for d in NURSE.tree.dofs] == list(NURSE.dof_names)

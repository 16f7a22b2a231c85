"""Inverted-pendulum measures (thesis §4.3.4-4.3.5): capture point, orbital energy, LIPM, FPE.

Every formula here but the foot placement estimator evaluates numpy arrays and CasADi symbols
alike (see :mod:`humoc.stability._arith` for the layouts), so an optimal-control problem can use
the capture point or the orbital energy in objectives and constraints. Units are SI: positions
[m], velocities [m/s], eigenfrequencies [1/s], orbital energies per unit mass [m^2/s^2].
The ground is the plane z = 0 and gravity points along -z.
"""

from __future__ import annotations

import math

import numpy as np

from humoc.model import STANDARD_GRAVITY_M_S2
from humoc.stability._arith import component, stack, zero_like

#: Gravitational acceleration [m/s^2]: the models' default (where no model gives its own).
GRAVITY = STANDARD_GRAVITY_M_S2


def eigenfrequency(com_height, gravity: float = GRAVITY):
    """Angular eigenfrequency of the (linear) inverted pendulum, eq. (4.25) [1/s].

    ``omega0 = sqrt(g / r_com,z,0)`` with the COM height ``com_height`` [m] above the pivot:
    a fixed height (the LIPM) or the current one (Definition 7).
    """
    return (gravity / com_height) ** 0.5


def capture_point(com_position, com_velocity, omega0):
    """Instantaneous capture point = extrapolated COM on the ground, eqs. (4.22) and (4.28) [m].

    ``r_xcom = r_com + v_com / omega0`` (4.22), projected on the ground (z = 0). Eq. (4.28)
    writes the same point relative to the pendulum's pivot; both give the point where the CoP
    must be placed for the LIPM to come to rest above it.

    Args:
        com_position: COM position(s) [m].
        com_velocity: COM velocity(ies) [m/s]; only the horizontal components are used.
        omega0: eigenfrequency (4.25) [1/s], a number, one per sample, or a symbol.
    """
    x = component(com_position, 0) + component(com_velocity, 0) / omega0
    y = component(com_position, 1) + component(com_velocity, 1) / omega0
    return stack([x, y, zero_like(x)], com_position)


def ground_projection(com_position):
    """The ground projection of the COM, gCOM (§4.3.1) [m]: (x, y, 0)."""
    x = component(com_position, 0)
    return stack([x, component(com_position, 1), zero_like(x)], com_position)


def orbital_energy(com_position, com_velocity, pivot, omega0):
    """Orbital energy of the LIPM per unit mass, eq. (4.26) [m^2/s^2], x and y components.

    ``E_lip,i = 1/2 v_com,i^2 - 1/2 (r_com,i - r_cop,i)^2 omega0^2`` for i = x, y. Constant along
    a LIPM trajectory with a fixed pivot; > 0 the COM passes over the pivot, < 0 it turns back
    before it, = 0 it comes to rest above it (§4.3.4).

    Args:
        com_position, com_velocity: COM state [m], [m/s].
        pivot: the pendulum's base, the CoP r_cop [m].
        omega0: eigenfrequency (4.25) [1/s].

    Returns:
        ``(E_x, E_y)`` stacked on the last axis (numpy) or a (2, 1) column (CasADi).
    """
    energies = []
    for axis in (0, 1):
        velocity = component(com_velocity, axis)
        offset = component(com_position, axis) - component(pivot, axis)
        energies.append(0.5 * velocity**2 - 0.5 * offset**2 * omega0**2)
    return stack(energies, com_position)


def instantaneous_orbital_energy(com_position, com_velocity, pivot, gravity: float = GRAVITY):
    """Instantaneous orbital energy E_inst (Definition 7) [m^2/s^2], x and y components.

    Eq. (4.26) with omega0 from the current COM height above the pivot (4.25) and the
    horizontal velocity only (the velocity vector is taken as horizontal).
    """
    height = component(com_position, 2) - component(pivot, 2)
    return orbital_energy(com_position, com_velocity, pivot, eigenfrequency(height, gravity))


def lipm_trajectory(com_position, com_velocity, pivot, omega0, time):
    """The LIPM motion from an initial COM state about a fixed CoP, eq. (4.19).

    ``r(t) - r_cop = (r_0 - r_cop) cosh(omega0 t) + v_0 / omega0 sinh(omega0 t)`` for the
    horizontal components; the height stays at its initial value.

    Args:
        com_position, com_velocity: initial COM state (3,) [m], [m/s].
        pivot: CoP (3,) [m]; omega0 [1/s]; time: (n,) times from the start [s].

    Returns:
        ``(positions, velocities)``, each (n, 3) (numpy only).
    """
    r0, v0, p = (np.asarray(a, dtype=float) for a in (com_position, com_velocity, pivot))
    t = np.asarray(time, dtype=float)[:, None]
    c, s = np.cosh(omega0 * t), np.sinh(omega0 * t)
    positions = np.repeat(r0[None, :], t.shape[0], axis=0)
    velocities = np.zeros_like(positions)
    positions[:, :2] = p[:2] + (r0[:2] - p[:2]) * c + v0[:2] / omega0 * s
    velocities[:, :2] = (r0[:2] - p[:2]) * omega0 * s + v0[:2] * c
    return positions, velocities


def largest_stable_impulse(margin_of_stability, omega0, mass_kg: float = 1.0):
    """The largest impulse that keeps stability, ``m dv`` with ``dv = omega0 b`` (§4.3.4) [N s].

    ``margin_of_stability`` is b of eq. (4.23) [m]; with the default unit mass the result is the
    allowed velocity change dv [m/s].
    """
    return mass_kg * omega0 * margin_of_stability


def foot_placement_estimator(
    com_position,
    com_velocity,
    gravity: float = GRAVITY,
    centroidal_inertia_kgm2: float = 0.0,
    angular_momentum_nms: float = 0.0,
    mass_kg: float = 1.0,
):
    """The 3D foot placement estimator, eq. (4.32) [m] (numpy, one state).

    ``r_fpe = r_gcom + r_com,z tan(phi) u``: the foot point, ahead of the gCOM along the
    horizontal direction u of the COM velocity, on which a rigid leg of angle phi (from the
    vertical) would bring the body to rest upright. phi solves the planar condition of the
    foot placement estimator (Wight et al. 2008; 3D in the plane of u, Millard et al. 2012,
    the thesis's [99]): angular momentum about the foot point is conserved at contact,
    ``H = m (h v_u + d v_z) + H_c``, with d = h tan(phi); then the pendulum of length
    L = h / cos(phi) reaches the vertical with zero speed,
    ``H^2 / (2 (I + m L^2)) + m g h = m g L``. With the default point mass (I = H_c = 0)
    and small angles this gives d = v_u / omega0, the capture point.

    Args:
        com_position, com_velocity: COM state (3,) [m], [m/s]; height h = r_com,z above ground.
        centroidal_inertia_kgm2: whole-body inertia about the COM and the axis z x u [kg m^2].
        angular_momentum_nms: whole-body angular momentum about the COM on z x u [N m s].
        mass_kg: body mass [kg] (only the ratios with inertia and momentum matter).

    Returns:
        the FPE (3,) on the ground, or NaNs where the state allows none (COM not above the
        ground, or no horizontal velocity: then the FPE is the gCOM itself, returned as such).
    """
    r = np.asarray(com_position, dtype=float)
    v = np.asarray(com_velocity, dtype=float)
    height = r[2]
    speed = math.hypot(v[0], v[1])
    gcom = np.array([r[0], r[1], 0.0])
    if not (np.isfinite(r).all() and np.isfinite(v).all()) or height <= 0:
        return np.full(3, np.nan)
    if speed == 0.0 and angular_momentum_nms == 0.0:
        return gcom
    u = np.array([v[0], v[1], 0.0]) / speed if speed > 0 else np.array([1.0, 0.0, 0.0])

    def residual(phi: float) -> float:
        distance = height * math.tan(phi)
        length = height / math.cos(phi)
        momentum = mass_kg * (height * speed + distance * v[2]) + angular_momentum_nms
        inertia = centroidal_inertia_kgm2 + mass_kg * length**2
        return momentum**2 / (2 * inertia) + mass_kg * gravity * (height - length)

    low, high = 0.0, 0.5 * math.pi - 1e-9
    if residual(low) <= 0.0:
        return gcom
    for _ in range(200):  # bisection: residual(0) > 0 and residual -> -inf as phi -> pi/2
        mid = 0.5 * (low + high)
        if residual(mid) > 0:
            low = mid
        else:
            high = mid
    return gcom + height * math.tan(0.5 * (low + high)) * u

"""Ground reference points (thesis §4.1, §4.3.1-4.3.3): CoP, ZMP and CMP.

The formulas evaluate numpy arrays and CasADi symbols alike (layouts in
:mod:`humoc.stability._arith`). The ground is the plane z = 0 with normal n = +z, gravity is
``-g`` along z, moments are about the ground-frame origin unless stated. Units: [m], [N],
[N m], [kg], [m/s^2].
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from humoc.stability._arith import (
    as_casadi,
    component,
    is_symbolic,
    stack,
    zero_like,
)
from humoc.stability.pendulum import GRAVITY


def cross(a, b):
    """Cross product of points/vectors in either layout."""
    if is_symbolic(a, b):
        return ca.cross(as_casadi(a), as_casadi(b))
    return np.cross(np.asarray(a, dtype=float), np.asarray(b, dtype=float))


def moment_about_origin(force, point, free_moment=None):
    """The moment about the origin of a force applied at ``point`` plus a free moment [N m]."""
    moment = cross(point, force)
    return moment if free_moment is None else moment + free_moment


def centre_of_pressure(force, moment, normal=(0.0, 0.0, 1.0)):
    """Centre of pressure of a contact wrench on the ground, eq. (4.2) [m].

    ``r_cop = (n x tau_c) / (f_c . n)`` for the contact force ``f_c`` [N] and its moment
    ``tau_c`` about the origin [N m] (a point of the contact plane through the origin with
    normal ``n``). Undefined (division by zero, NaN in numpy) without a normal force.
    """
    n = normal
    if not is_symbolic(force, moment):
        n = np.asarray(normal, dtype=float)
        f = np.asarray(force, dtype=float)
        normal_force = f @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.cross(n, moment) / normal_force[..., None]
    n = as_casadi(normal)
    return cross(n, moment) / ca.dot(as_casadi(force), n)


def zero_moment_point(
    com_position, com_acceleration, angular_momentum_rate, mass_kg, gravity: float = GRAVITY
):
    """Zero moment point on level ground, eqs. (4.9)-(4.10) [m].

    The point of the ground where the horizontal components of the inertia-gravitational
    moment (4.9a) vanish:
    ``x_zmp = x - (z a_x m + dH_y) / (m (a_z + g))``,
    ``y_zmp = y - (z a_y m - dH_x) / (m (a_z + g))``, with the COM position (x, y, z) [m],
    its acceleration a [m/s^2] and the rate of the angular momentum about the COM dH [N m].
    """
    x, y, z = (component(com_position, i) for i in range(3))
    ax, ay, az = (component(com_acceleration, i) for i in range(3))
    dhx, dhy = component(angular_momentum_rate, 0), component(angular_momentum_rate, 1)
    vertical = mass_kg * (az + gravity)
    zmp_x = x - (z * ax * mass_kg + dhy) / vertical
    zmp_y = y - (z * ay * mass_kg - dhx) / vertical
    return stack([zmp_x, zmp_y, zero_like(zmp_x)], com_position)


def centroidal_moment_pivot(com_position, ground_reaction_force):
    """Centroidal moment pivot, eq. (4.12) [m].

    ``r_cmp,x = r_com,x - f_x / f_z r_com,z`` and the same for y: the ground point of the line
    through the COM parallel to the total ground reaction force [N].
    """
    x, y, z = (component(com_position, i) for i in range(3))
    fx, fy, fz = (component(ground_reaction_force, i) for i in range(3))
    cmp_x = x - fx / fz * z
    cmp_y = y - fy / fz * z
    return stack([cmp_x, cmp_y, zero_like(cmp_x)], com_position)


def centroidal_moment_pivot_from_zmp(zero_moment_point_position, moment_about_com, vertical_force):
    """Centroidal moment pivot from the ZMP, eq. (4.13) [m].

    ``r_cmp,x = r_zmp,x + tau_com,y / f_z``, ``r_cmp,y = r_zmp,y - tau_com,x / f_z`` with the
    moment of the ground reaction about the COM ``tau_com`` [N m] and its vertical force [N].
    """
    zx = component(zero_moment_point_position, 0)
    zy = component(zero_moment_point_position, 1)
    cmp_x = zx + component(moment_about_com, 1) / vertical_force
    cmp_y = zy - component(moment_about_com, 0) / vertical_force
    return stack([cmp_x, cmp_y, zero_like(cmp_x)], zero_moment_point_position)

"""The ground force the inverse kinematics' motion implies, as a reconstruction term.

Whatever the feet do, the ground carries the whole body: the sum of all contact forces is
``m (a_com + g e_z)``. The IK's centre of mass gives ``a_com`` with no force data, and over
single support it follows the plates closely (docs/reconstruction.md, "Single-support
peaks"), while the force-rate regularisation of the reconstruction smooths the peaks away.
:func:`com_force_residual` charges the reconstruction's total contact force for leaving the
IK's implied force (``ReconstructionSettings.com_force_weight``); the plates stay out of the
objective.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.studies.gait_reconstruction.reference import Reference, ReferenceTrend

_AXES = {"x": 0, "y": 1, "z": 2}


def centre_of_mass_reference(
    functions: ModelFunctions, time_s, q, start_s: float, end_s: float, terms: int
) -> Reference:
    """The whole-body centre of mass along the IK frames ``q`` (n, nq) at ``time_s`` [s], as
    a :class:`Reference` on [start_s, end_s] with ``terms`` cosines around the Hermite trend
    (whose second derivative does not ring at the window's ends); positions in m, its
    ``acceleration`` in m/s^2."""
    q = np.asarray(q, dtype=float)
    com = np.asarray(functions.centre_of_mass.map(q.shape[0])(q.T)).T
    return Reference.fit(time_s, com, start_s, end_s, terms, ReferenceTrend.HERMITE)


def com_force_residual(
    n, reference: Reference, mass_kg: float, gravity_m_s2: float, start_s: float
) -> ca.SX:
    """``(F - m (a_com(t) + g e_z)) / (m g)`` at one node (3,): ``F`` the sum of the node's
    contact forces per ground axis [N], ``a_com`` the ``reference``'s second derivative at the
    node's absolute time ``n.t + start_s`` (``start_s``: the problem's time 0 on the
    reference's clock) [m/s^2]. In body weights."""
    rows = np.zeros((3, len(n.contact_axes)))
    for column, (_, axis) in enumerate(n.contact_axes):
        rows[_AXES[axis], column] = 1.0
    total = ca.mtimes(ca.DM(rows), n.contact_forces)
    implied = mass_kg * (reference.acceleration(n.t + start_s) + np.array([0, 0, gravity_m_s2]))
    return (total - implied) / (mass_kg * gravity_m_s2)

"""The IK-implied ground force term (``com_force.py``): the centre-of-mass reference's
acceleration against an analytic motion, and on a small problem that the total contact
force follows m (a_com + g) where the term is on and the standing weight where it is off."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from humoc.errors import InputError
from humoc.ocp import (
    Contact,
    Ipopt,
    Lagrange,
    LeastSquares,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    guess,
)
from humoc.studies.gait_reconstruction import ReconstructionSettings
from humoc.studies.gait_reconstruction.com_force import (
    centre_of_mass_reference,
    com_force_residual,
)

from ocp_models import planar_biped

DURATION = 0.3
INTERVALS = 12
AMPLITUDE_M = 0.01
OMEGA = 2 * np.pi / 0.6  # half a period over the phase: the hip from its highest to lowest


def _hip_motion(biped, time_s):
    """Posture with both feet 0.25 m apart on the floor; the hip at z0 + A cos(w t), the legs
    extending so that the feet stay where they are (q per frame, (n, nq))."""
    names = biped.dof_names
    z = 1.0 + AMPLITUDE_M * (np.cos(OMEGA * time_s) - 1.0)
    q = np.zeros((time_s.size, len(names)))
    for k, height in enumerate(z):
        length = np.hypot(height, 0.125)
        angle = np.arcsin(0.125 / length)
        posture = dict.fromkeys(names, 0.0)
        posture.update(
            {
                "z": height,
                "hip_left": angle,
                "hip_right": -angle,
                "extension_left": 1.0 - length,
                "extension_right": 1.0 - length,
            }
        )
        q[k] = [posture[n] for n in names]
    return q


def test_centre_of_mass_reference_gives_the_motions_acceleration():
    """The hip carries most of the mass and the legs shorten symmetrically: the centre of
    mass's vertical acceleration is that of the samples' (central differences of the model's
    COM on the 1 ms grid): within 0.5 % of its amplitude from 20 ms outside the phase on, and
    5 % over the whole window (its padded 50 ms ends included)."""
    biped = planar_biped()
    time_s = np.arange(-0.05, DURATION + 0.05 + 1e-9, 0.001)
    q = _hip_motion(biped, time_s)
    reference = centre_of_mass_reference(biped, time_s, q, -0.05, DURATION + 0.05, 40)
    com = np.asarray(biped.centre_of_mass.map(time_s.size)(q.T)).T
    step = time_s[1] - time_s[0]
    measured = (com[2:, 2] - 2 * com[1:-1, 2] + com[:-2, 2]) / step**2
    fitted = reference.acceleration(time_s[1:-1])[:, 2]
    amplitude = np.abs(measured).max()
    assert amplitude > 0.5 * AMPLITUDE_M * OMEGA**2
    error = np.abs(fitted - measured)
    inside = (time_s[1:-1] >= -0.02) & (time_s[1:-1] <= DURATION + 0.02)
    assert error[inside].max() < 0.005 * amplitude
    assert error.max() < 0.05 * amplitude
    assert reference.acceleration(time_s)[:, 0] == pytest.approx(0.0, abs=1e-6)


def _problem(biped, weight: float):
    """Double support for 0.3 s from rest at the motion's first frame: hip angles held
    (weight 10), small torques, and the term with ``weight`` against the motion's COM."""
    time_s = np.arange(-0.05, DURATION + 0.05 + 1e-9, 0.001)
    samples = _hip_motion(biped, time_s)
    reference = centre_of_mass_reference(biped, time_s, samples, -0.05, DURATION + 0.05, 40)
    q0 = samples[np.argmin(np.abs(time_s))]
    contacts = (Contact("foot_left", "xz"), Contact("foot_right", "xz"))
    phase = Phase("double", biped, intervals=INTERVALS, duration=DURATION, contacts=contacts)
    problem = OptimalControlProblem()
    problem.add_phase(phase)
    at_rest = NodeConstraint(lambda n: ca.vertcat(n.q - ca.DM(q0), n.qdot), "double", "start")
    problem.add_constraint("start", at_rest)
    x = biped.dof_names.index("x")
    problem.add_objective("hold_x", LeastSquares(lambda n: n.q[x] - q0[x], "double"), 10.0)
    problem.add_objective("torques", Lagrange(lambda n: ca.sumsqr(n.tau)), 1e-6)
    problem.add_objective("still", LeastSquares(lambda n: n.qddot, "double"), 1e-2)
    mass = biped.tree.total_mass_kg
    if weight > 0:
        problem.add_objective(
            "com_force",
            LeastSquares(lambda n: com_force_residual(n, reference, mass, 9.81, 0.0), "double"),
            weight**2,
        )
    problem.set_initial_guess("double", "q", guess.constant(q0))
    problem.set_initial_guess("double", "contact_forces", guess.constant([0, mass * 4.9] * 2))
    solution = problem.solve(Ipopt(max_iterations=200))
    assert solution.success
    part = solution.phase("double")
    vertical = sum(
        part.contact_forces[part.contact_axes.index((f"foot_{s}", "z"))] for s in ("left", "right")
    )
    implied = mass * (reference.acceleration(part.time)[:, 2] + 9.81)
    return vertical, implied, mass * 9.81


def test_the_total_force_follows_the_implied_force_where_the_term_is_on():
    """On: the feet's vertical forces sum to m (a_com + g) of the reference within 1 % BW at
    every node, although the reference's swing is over 10 % BW. Off: nothing moves the hip
    and the sum is the weight within 0.5 % BW."""
    biped = planar_biped()
    vertical, implied, weight = _problem(biped, 30.0)
    assert np.ptp(implied) > 0.1 * weight
    assert np.abs(vertical - implied).max() < 0.01 * weight
    still, _, _ = _problem(biped, 0.0)
    assert np.abs(still - weight).max() < 0.005 * weight


@pytest.mark.parametrize("name", ["com_force_weight", "impulse_regularisation"])
def test_negative_weights_are_refused(name):
    with pytest.raises(InputError, match=name.replace("_", " ")):
        ReconstructionSettings(**{name: -0.1})

"""The smooth-transition prior of double support (docs/reconstruction.md): the trailing foot's
share curve, and on a small problem whose load split between two feet is statically
indeterminate, that the split follows the prior where it is on and is symmetric where not."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from humoc.errors import InputError
from humoc.mocap import Side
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
from humoc.studies.gait_reconstruction.stages import DoubleSupport, trailing_share
from humoc.studies.gait_reconstruction.terms import share_residual

from ocp_models import planar_biped


@pytest.mark.parametrize("decay", [0.2, 0.5, 2.0])
def test_trailing_share_falls_from_one_to_zero(decay):
    """1 at the heel strike, 0 at the toe off, strictly falling, convex; its slope at the heel
    strike -1 / (decay (1 - exp(-1/decay))) against central differences; numpy and CasADi
    give the same values."""
    tau = np.linspace(0.0, 1.0, 101)
    share = trailing_share(tau, decay)
    assert share[0] == pytest.approx(1.0, abs=1e-12)
    assert share[-1] == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.diff(share) < 0)
    assert np.all(np.diff(share, 2) > 0)
    h = 1e-6
    slope = (trailing_share(h, decay) - trailing_share(-h, decay)) / (2 * h)
    assert slope == pytest.approx(-1.0 / (decay * (1.0 - np.exp(-1.0 / decay))), rel=1e-6)
    symbol = ca.SX.sym("tau")
    function = ca.Function("s", [symbol], [trailing_share(symbol, decay)])
    assert np.asarray(function(tau.reshape(1, -1))).ravel() == pytest.approx(share, abs=1e-12)
    with pytest.raises(InputError, match="decay"):
        trailing_share(0.5, 0.0)


DURATION = 0.3
INTERVALS = 10


def _standing(biped, share_weight: float):
    """The planar biped (hip translating only, so no moment balance ties the feet's forces;
    its legs' torques can carry any split) standing still on both feet 0.25 m apart for
    0.3 s: hold the posture, small torques, and with ``share_weight`` > 0 the prior with the
    left foot trailing."""
    names = biped.dof_names
    angle = np.arcsin(0.125)
    posture = dict.fromkeys(names, 0.0)
    posture.update({"z": np.cos(angle), "hip_left": angle, "hip_right": -angle})
    q0 = np.array([posture[n] for n in names])
    left, right = Contact("foot_left", "xz"), Contact("foot_right", "xz")
    phase = Phase("double", biped, intervals=INTERVALS, duration=DURATION, contacts=(left, right))
    problem = OptimalControlProblem()
    problem.add_phase(phase)
    at_rest = NodeConstraint(lambda n: ca.vertcat(n.q - ca.DM(q0), n.qdot), "double", "start")
    problem.add_constraint("start", at_rest)
    problem.add_objective("posture", LeastSquares(lambda n: n.q - ca.DM(q0), "double"), 10.0)
    problem.add_objective("still", LeastSquares(lambda n: n.qddot, "double"), 1.0)
    problem.add_objective("torques", Lagrange(lambda n: ca.sumsqr(n.tau)), 1e-6)
    weight = 9.81 * biped.tree.total_mass_kg
    support = DoubleSupport((0,), Side.LEFT, Side.RIGHT, 0.0, DURATION)
    if share_weight > 0:
        problem.add_objective(
            "share",
            LeastSquares(lambda n: share_residual(n, support, 0.0, weight, 0.5), "double"),
            share_weight,
        )
    problem.set_initial_guess("double", "q", guess.constant(q0))
    problem.set_initial_guess("double", "contact_forces", guess.constant([0, weight / 2] * 2))
    solution = problem.solve(Ipopt(max_iterations=200))
    assert solution.success
    forces = solution.phase("double")
    vertical = {
        side: forces.contact_forces[forces.contact_axes.index((f"foot_{side}", "z"))]
        for side in ("left", "right")
    }
    feet = np.asarray(biped.marker_positions(q0))
    return solution, vertical, weight, feet


def test_the_split_follows_the_prior_where_statics_leave_it_free():
    """Standing still, the total vertical force is the weight at every node either way. The
    split is left to the torques without the prior (the symmetric stance gives 50/50 within
    1 %), and follows the prior's trailing share at every node within 0.005 with it."""
    biped = planar_biped()
    _, free, weight, feet = _standing(biped, 0.0)
    left, right = (biped.point_index(f"foot_{s}") for s in ("left", "right"))
    assert feet[2, left] == pytest.approx(0.0, abs=1e-9)
    assert feet[2, right] == pytest.approx(0.0, abs=1e-9)
    assert free["left"] + free["right"] == pytest.approx(np.full(INTERVALS + 1, weight), rel=1e-4)
    assert free["left"] / weight == pytest.approx(np.full(INTERVALS + 1, 0.5), abs=0.01)
    solution, prior, _, _ = _standing(biped, 10.0)
    total = prior["left"] + prior["right"]
    assert total == pytest.approx(np.full(INTERVALS + 1, weight), rel=1e-4)
    tau = solution.phase("double").time / DURATION
    assert prior["left"] / total == pytest.approx(trailing_share(tau, 0.5), abs=0.005)
    assert prior["left"][0] / weight > 0.98 and prior["left"][-1] / weight < 0.02

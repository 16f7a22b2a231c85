"""Tiny models for optimal-control tests, built as segment trees (no anthropometry)."""

from __future__ import annotations

from humoc.dynamics import ModelFunctions
from humoc.model import Axis, ContactPoint, DegreeOfFreedom, DofKind, Marker, Segment, SegmentTree

INF = 1e3


def dof(name, kind, axis, bounds=(-INF, INF), torque=(-INF, INF)):
    return DegreeOfFreedom(name, kind, axis, bounds, (-INF, INF), torque)


def point_mass_1d(mass=1.0) -> ModelFunctions:
    """A mass sliding along x without gravity: the double integrator m x'' = u."""
    segment = Segment(
        "mass",
        None,
        (0.0, 0.0, 0.0),
        (dof("x", DofKind.TRANSLATION, Axis.X),),
        mass,
        (0.0, 0.0, 0.0),
        (1e-3, 1e-3, 1e-3),
    )
    tree = SegmentTree(
        (segment,), markers=(Marker("centre", "mass", (0.0, 0.0, 0.0)),), gravity=(0.0, 0.0, 0.0)
    )
    return ModelFunctions(tree)


def pendulum(mass=1.0, length=1.0, torque_limit=INF) -> ModelFunctions:
    """A point-like mass on a massless rod about y; q = 0 hangs down, q = pi is upright."""
    segment = Segment(
        "rod",
        None,
        (0.0, 0.0, 0.0),
        (dof("theta", DofKind.ROTATION, Axis.Y, torque=(-torque_limit, torque_limit)),),
        mass,
        (0.0, 0.0, -length),
        (1e-6, 1e-6, 1e-6),
    )
    tree = SegmentTree((segment,), markers=(Marker("tip", "rod", (0.0, 0.0, -length)),))
    return ModelFunctions(tree)


def point_mass_2d(mass=1.0) -> ModelFunctions:
    """An unactuated mass moving in the x-z plane under gravity, with a contact point."""
    segment = Segment(
        "ball",
        None,
        (0.0, 0.0, 0.0),
        (
            dof("x", DofKind.TRANSLATION, Axis.X, torque=None),
            dof("z", DofKind.TRANSLATION, Axis.Z, torque=None),
        ),
        mass,
        (0.0, 0.0, 0.0),
        (1e-3, 1e-3, 1e-3),
    )
    tree = SegmentTree((segment,), contact_points=(ContactPoint("foot", "ball", (0.0, 0.0, 0.0)),))
    return ModelFunctions(tree)


def planar_biped(leg_mass=4.0, hip_mass=20.0) -> ModelFunctions:
    """A planar biped: a hip (x, z translations, unactuated) with two legs, each a hip rotation
    about y and a prismatic knee-like extension along the leg; point feet 1 m below the hip."""
    free = (-INF, INF)

    def leg(side):
        upper = Segment(
            f"thigh_{side}",
            "hip",
            (0.0, 0.0, 0.0),
            (
                DegreeOfFreedom(
                    f"hip_{side}", DofKind.ROTATION, Axis.Y, (-1.5, 1.5), free, (-300.0, 300.0)
                ),
            ),
            leg_mass / 2,
            (0.0, 0.0, -0.25),
            (0.02, 0.02, 0.002),
        )
        lower = Segment(
            f"shin_{side}",
            f"thigh_{side}",
            (0.0, 0.0, -0.5),
            (
                DegreeOfFreedom(
                    f"extension_{side}",
                    DofKind.TRANSLATION,
                    Axis.Z,
                    (-0.3, 0.1),
                    free,
                    (-1500.0, 1500.0),
                ),
            ),
            leg_mass / 2,
            (0.0, 0.0, -0.25),
            (0.02, 0.02, 0.002),
        )
        return upper, lower

    hip = Segment(
        "hip",
        None,
        (0.0, 0.0, 0.0),
        (
            DegreeOfFreedom("x", DofKind.TRANSLATION, Axis.X, free, free, None),
            DegreeOfFreedom("z", DofKind.TRANSLATION, Axis.Z, (0.5, 1.5), free, None),
        ),
        hip_mass,
        (0.0, 0.0, 0.0),
        (0.5, 0.5, 0.5),
    )
    left_upper, left_lower = leg("left")
    right_upper, right_lower = leg("right")
    tree = SegmentTree(
        (hip, left_upper, right_upper, left_lower, right_lower),
        contact_points=(
            ContactPoint("foot_left", "shin_left", (0.0, 0.0, -0.5)),
            ContactPoint("foot_right", "shin_right", (0.0, 0.0, -0.5)),
        ),
    )
    return ModelFunctions(tree)


class MassAsParameter:
    """:func:`point_mass_1d` whose mass is a model parameter ``p = [m]``: a parametric model
    (the interface of :func:`humoc.ocp.phase.bind_parameters`) with a closed-form optimum."""

    def __init__(self):
        self.unit = point_mass_1d(1.0)

    def __getattr__(self, name):
        return getattr(self.unit, name)

    def inverse_dynamics(self, q, qdot, qddot, p):
        return p[0] * self.unit.inverse_dynamics(q, qdot, qddot)

    def forward_dynamics(self, q, qdot, tau, p):
        return tau / p[0]

    def mass_matrix(self, q, p):
        return p[0] * self.unit.mass_matrix(q)

    def marker_positions(self, q, p):
        return self.unit.marker_positions(q)

    def centre_of_mass(self, q, p):
        return self.unit.centre_of_mass(q)

    def axis_rows(self, point_axes):
        rows = self.unit.axis_rows(point_axes)
        return lambda q, qdot, p: rows(q, qdot)


def pendulum_swing_up_problem():
    """Minimum time and effort swing-up of a torque-limited pendulum (4 N m) from hanging at
    rest to upright at rest, free duration in [0.5, 8] s, 80 intervals, linear guess."""
    import casadi as ca
    import numpy as np

    from humoc.ocp import (
        FreeDuration,
        Lagrange,
        Mayer,
        NodeConstraint,
        OptimalControlProblem,
        Phase,
        guess,
    )

    problem = OptimalControlProblem()
    problem.add_phase(
        Phase(
            "swing", pendulum(torque_limit=4.0), intervals=80, duration=FreeDuration(3.0, 0.5, 8.0)
        )
    )
    problem.add_objective("effort", Lagrange(lambda n: ca.sumsqr(n.tau)), weight=1e-2)
    problem.add_objective("time", Mayer(lambda n: n.duration, "swing"))
    problem.add_constraint(
        "start", NodeConstraint(lambda n: ca.vertcat(n.q, n.qdot), "swing", "start")
    )
    problem.add_constraint(
        "upright", NodeConstraint(lambda n: ca.vertcat(n.q - np.pi, n.qdot), "swing", "end")
    )
    problem.set_initial_guess("swing", "q", guess.linear([0.0], [np.pi]))
    return problem


def falling_ball_problem(restitution: float, impulse_weight: float = 0.0):
    """The ball of :func:`point_mass_2d` dropped from 1 m with 2 m/s forward speed: falling
    for sqrt(2/g) s (10 intervals), an impact of its foot on the ground with ``restitution``
    (its squared impulse charged with ``impulse_weight``), then 0.2 s of flight (10
    intervals)."""
    import casadi as ca
    import numpy as np

    from humoc.ocp import Contact, Impact, NodeConstraint, OptimalControlProblem, Phase

    model = point_mass_2d()
    problem = OptimalControlProblem()
    problem.add_phase(Phase("fall", model, intervals=10, duration=np.sqrt(2 * 1.0 / 9.81)))
    problem.add_phase(
        Phase("rise", model, intervals=10, duration=0.2),
        transition=Impact(
            restitution, contacts=(Contact("foot", "z"),), impulse_weight=impulse_weight
        ),
    )
    problem.add_constraint(
        "drop",
        NodeConstraint(
            lambda n: ca.vertcat(n.q - ca.DM([0.0, 1.0]), n.qdot - ca.DM([2.0, 0.0])),
            "fall",
            "start",
        ),
    )
    return problem

"""Planar models of the sit-to-stand assistance devices of thesis Chapter 7.

Both devices stand on a fixed base (the wheels locked, §7.1.1 and §7.3.1) and move a few rigid
levers in the sagittal plane. Left and right levers perform the same motion, so each pair is
one virtual lever of double mass and inertia; the joint torques of the model are the sum of
both sides and :func:`per_side` halves them for the real device (§7.1.1).

Conventions: the ground frame of the sit-to-stand model (x forward from the subject's ankle,
z up, y to the left; points have y = 0). Absolute lever angles are measured in the x-z plane
from +x towards +z (a rotation about -y); a joint angle is the angle of its lever relative to
the proximal one. Design parameters ``p`` enter every function as the last argument (the
parametric-model interface of :func:`humoc.ocp.phase.bind_parameters`).

* :class:`NurseDevice` (§7.1.1, Fig. 7.1): three chains on the base. Arm support: joint AS1
  at (AS1_x, AS1_z), lever 1, joint AS2, lever 2 ending at the forearm support. Trunk support:
  MTS1, lever 3, MTS2, lever 4, MTS3 and lever 5, which stays horizontal, pointing from MTS3
  back to the subject's mid-trunk: the MTS3 angle is ``-(phi_MTS1 + phi_MTS2)`` (7.1), so it
  is no coordinate of its own and MTS3 is driven with MTS1-2 (a parallel linkage). Knee
  support: KS1 and lever 6 ending at the knee pad. Coordinates ``q`` = (AS1, AS2, MTS1, MTS2,
  KS1), five torques (ten states, five controls as in §7.1.2). Parameters: the lever lengths
  l1-l6 and the positions of AS1, MTS1 and KS1 (Table 7.1 lists all but l6 and KS1).
* :class:`RollatorDevice` (§7.3.1, Fig. 7.5): Joint 1 on the STS frame, segment 1, Joint 2,
  segment 2, Joint 3 and the handle, kept horizontal (Joint 3 angle ``-(phi_1 + phi_2)``).
  Linear actuator 1 runs from A (frame, ground coordinates) to B (segment 1, Joint-1 frame),
  actuator 2 from C (segment 1, Joint-1 frame) to D (segment 2, Joint-2 frame); a lever's local
  frame has x' along the lever and z' normal to it (Table 7.3's frames). Parameters in Table
  7.3's order, in metres.

Mass assumptions (the thesis gives none; documented here, per side, doubled in the model):
levers are uniform rods of ``LEVER_DENSITY_KG_M`` with inertia ``m l^2 / 12`` about their
middle; a gear motor of ``MOTOR_KG`` sits at each driven joint carried by a moving lever (AS2,
MTS2, MTS3; Joint 2 of the rollator has a linear actuator, counted as massless); the support
pads are point masses at the support points (``PAD_KG``). Gravity is 9.81 m/s^2 along -z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from humoc.model.tree import STANDARD_GRAVITY_M_S2, Axis, DegreeOfFreedom, DofKind

#: Linear density of a lever (an aluminium tube with its fittings), per side [kg/m].
LEVER_DENSITY_KG_M = 1.5
#: A gear motor at a driven joint carried by a moving lever, per side [kg].
MOTOR_KG = 0.8
#: Support pads, per side [kg].
PAD_KG = {"forearm": 0.4, "trunk": 0.8, "knee": 0.3, "handle": 0.4}

#: Housing length of a linear actuator beyond its stroke (§7.3.1) [m].
ACTUATOR_HOUSING_M = 0.170
#: Largest linear actuator force (§7.3.1) [N].
ACTUATOR_FORCE_MAX_N = 550.0

#: Rollator base (§7.3.1: STS frame, control unit and four wheels; the thesis gives no masses
#: or dimensions): its mass [kg], and, relative to Joint 1 along x, its rear and front wheel
#: contacts and its centre of mass [m], which lies ``BASE_COM_HEIGHT_M`` above the floor. The
#: base is rigid with the STS frame, so it moves with Joint 1 when the design changes.
BASE_KG = 20.0
REAR_WHEEL_DX_M = -0.10
FRONT_WHEEL_DX_M = 0.50
BASE_COM_DX_M = 0.20
BASE_COM_HEIGHT_M = 0.25

_AXIS_ROW = {"x": 0, "y": 1, "z": 2}


def per_side(values):
    """Torques or forces of one real lever or actuator: half the merged model's (§7.1.1)."""
    return 0.5 * np.asarray(values, dtype=float)


@dataclass(frozen=True)
class DeviceTree:
    """What the optimal-control engine reads of a model besides its functions: the DoFs with
    position, velocity and torque bounds, and a nominal mass (initial design) [kg]."""

    dofs: tuple[DegreeOfFreedom, ...]
    total_mass_kg: float


def _unit(angle):
    return ca.vertcat(ca.cos(angle), ca.sin(angle))


def _rotate(angle, local):
    """A local (x', z') vector of a lever at ``angle`` in ground (x, z) coordinates."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(c * local[0] - s * local[1], s * local[0] + c * local[1])


@dataclass
class _Body:
    mass: object  # kg (merged left and right)
    com: object  # (x, z) [m]
    angle: object  # absolute angle [rad]
    inertia: object  # about the centre of mass [kg m^2]


def _rod(start, angle, length, extra_points=()):
    """A lever from ``start`` along ``angle``: a merged uniform rod plus point masses
    ``(mass_per_side, (x, z))``; returns one body with the combined centre of mass."""
    rod_mass = 2.0 * LEVER_DENSITY_KG_M * length
    rod_com = start + 0.5 * length * _unit(angle)
    mass, moment = rod_mass, rod_mass * rod_com
    for m, _ in extra_points:
        mass = mass + 2.0 * m
    for m, position in extra_points:
        moment = moment + 2.0 * m * position
    com = moment / mass
    inertia = rod_mass * length**2 / 12 + rod_mass * ca.sumsqr(rod_com - com)
    for m, position in extra_points:
        inertia = inertia + 2.0 * m * ca.sumsqr(position - com)
    return _Body(mass, com, angle, inertia)


class PlanarDevice:
    """A planar linkage on a fixed base as a parametric model (the interface of
    :func:`humoc.ocp.phase.bind_parameters`).

    Subclasses define ``dof_names``, ``parameter_names``, ``point_names``, the bounds and
    ``_geometry(q, p) -> (bodies, points)``. Dynamics follow from Lagrange's equations written
    with the lever Jacobians (equivalent to projected Newton-Euler):
    ``M(q, p) = sum m Jc^T Jc + I Jw^T Jw``, ``h = sum m Jc^T (dJc/dt qdot) + gravity``, and
    ``inverse_dynamics = M qddot + h`` (eq. 2.17 without contacts, the generalized forces that
    the joint torques and external forces must supply).
    """

    dof_names: tuple[str, ...] = ()
    parameter_names: tuple[str, ...] = ()
    point_names: tuple[str, ...] = ()
    #: Point chains to draw as levers (and actuators), base first.
    drawing_chains: tuple[tuple[str, ...], ...] = ()
    position_bounds: tuple[float, float] = (-2 * math.pi, 2 * math.pi)
    velocity_bounds: tuple[float, float] = (-10.0, 10.0)
    torque_bounds: tuple[float, float] = (-1000.0, 1000.0)

    def __init__(self, nominal_parameters):
        self.nq = len(self.dof_names)
        self.actuated = tuple(range(self.nq))
        q, qd, qdd = (ca.SX.sym(s, self.nq) for s in ("q", "qdot", "qddot"))
        p = ca.SX.sym("p", len(self.parameter_names))
        bodies, points = self._geometry(q, p)
        mass_matrix = ca.SX.zeros(self.nq, self.nq)
        bias = ca.SX.zeros(self.nq)
        total_mass, moment = 0, ca.SX.zeros(2)
        for body in bodies:
            jc = ca.jacobian(body.com, q)
            jw = ca.jacobian(body.angle, q)
            dj_qd = ca.mtimes(ca.jacobian(ca.mtimes(jc, qd), q), qd)
            mass_matrix += body.mass * ca.mtimes(jc.T, jc) + body.inertia * ca.mtimes(jw.T, jw)
            dw_qd = ca.mtimes(ca.jacobian(ca.mtimes(jw, qd), q), qd)
            bias += body.mass * ca.mtimes(jc.T, dj_qd) + body.inertia * ca.mtimes(jw.T, dw_qd)
            bias += body.mass * STANDARD_GRAVITY_M_S2 * jc[1, :].T
            total_mass = total_mass + body.mass
            moment = moment + body.mass * body.com
        markers = ca.horzcat(*[ca.vertcat(pt[0], 0, pt[1]) for pt in points])
        com = moment / total_mass
        energy = (
            0.5 * ca.mtimes([qd.T, mass_matrix, qd]) + total_mass * STANDARD_GRAVITY_M_S2 * com[1]
        )
        self._points = ca.Function("marker_positions", [q, p], [markers])
        self._mass = ca.Function("mass_matrix", [q, p], [mass_matrix])
        self._id = ca.Function(
            "inverse_dynamics", [q, qd, qdd, p], [ca.mtimes(mass_matrix, qdd) + bias]
        )
        tau = ca.SX.sym("tau", self.nq)
        self._fd = ca.Function(
            "forward_dynamics", [q, qd, tau, p], [ca.solve(mass_matrix, tau - bias)]
        )
        self._com = ca.Function("centre_of_mass", [q, p], [ca.vertcat(com[0], 0, com[1])])
        self._energy = ca.Function("energy", [q, qd, p], [energy])
        self._total_mass = ca.Function("total_mass", [p], [total_mass])
        self.nominal_parameters = np.asarray(nominal_parameters, dtype=float)
        bound = (-math.inf, math.inf)
        dofs = tuple(
            DegreeOfFreedom(
                name,
                DofKind.ROTATION,
                Axis.Y,
                self.position_bounds if self.position_bounds else bound,
                self.velocity_bounds,
                self.torque_bounds,
            )
            for name in self.dof_names
        )
        self.tree = DeviceTree(dofs, float(self._total_mass(self.nominal_parameters)))

    # --- the parametric-model interface -----------------------------------------------------

    def point_index(self, name: str) -> int:
        return self.point_names.index(name)

    def marker_positions(self, q, p):
        """3 x points in the ground frame [m]."""
        return self._points(q, p)

    def mass_matrix(self, q, p):
        return self._mass(q, p)

    def inverse_dynamics(self, q, qdot, qddot, p):
        return self._id(q, qdot, qddot, p)

    def forward_dynamics(self, q, qdot, tau, p):
        return self._fd(q, qdot, tau, p)

    def centre_of_mass(self, q, p):
        return self._com(q, p)

    def energy(self, q, qdot, p):
        """Kinetic plus potential energy [J] (for tests of the passive linkage)."""
        return self._energy(q, qdot, p)

    def total_mass_kg(self, p) -> float:
        return float(self._total_mass(p))

    def axis_rows(self, point_axes):
        """``(q, qdot, p) -> (position, jacobian, bias)`` of ground-frame point axes."""
        q, qd = ca.SX.sym("q", self.nq), ca.SX.sym("qdot", self.nq)
        p = ca.SX.sym("p", len(self.parameter_names))
        points = self._points(q, p)
        rows = [points[_AXIS_ROW[str(a)], self.point_index(name)] for name, a in point_axes]
        position = ca.vertcat(*rows) if rows else ca.SX(0, 1)
        jacobian = ca.jacobian(position, q)
        bias = ca.mtimes(ca.jacobian(ca.mtimes(jacobian, qd), q), qd)
        return ca.Function("axis_rows", [q, qd, p], [position, jacobian, bias])

    def joint_angles(self, q) -> dict[str, np.ndarray]:
        """Every joint angle [rad] by name, the dependent one (7.1) included; ``q`` is
        (nq,) or (nq, nodes)."""
        q = np.asarray(q, dtype=float)
        angles = dict(zip(self.dof_names, q, strict=True))
        angles[self.dependent_joint] = -np.sum(q[list(self.horizontal_chain)], axis=0)
        return angles

    def parameters_dict(self, p) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.parameter_names, np.ravel(p), strict=True)}

    def _geometry(self, q, p):  # pragma: no cover - defined by subclasses
        raise NotImplementedError


class NurseDevice(PlanarDevice):
    """The nurse-type device of §7.1.1 (see the module docstring)."""

    dof_names = ("AS1", "AS2", "MTS1", "MTS2", "KS1")
    #: MTS3 keeps lever 5 horizontal: minus the sum of MTS1 and MTS2 (7.1).
    dependent_joint = "MTS3"
    horizontal_chain = (2, 3)
    drawing_chains = (
        ("AS1", "AS2", "support_forearm"),
        ("MTS1", "MTS2", "MTS3", "support_mid_trunk"),
        ("KS1", "support_knee"),
    )
    parameter_names = (
        "l1",
        "l2",
        "l3",
        "l4",
        "l5",
        "l6",
        "AS1_x",
        "AS1_z",
        "MTS1_x",
        "MTS1_z",
        "KS1_x",
        "KS1_z",
    )
    point_names = (
        "support_forearm",
        "support_mid_trunk",
        "support_knee",
        "AS1",
        "AS2",
        "MTS1",
        "MTS2",
        "MTS3",
        "KS1",
    )

    def __init__(self, nominal_parameters=None):
        super().__init__(NURSE_EXAMPLE_DESIGN if nominal_parameters is None else nominal_parameters)

    def _geometry(self, q, p):
        l1, l2, l3, l4, l5, l6 = (p[i] for i in range(6))
        as1, mts1, ks1 = p[6:8], p[8:10], p[10:12]
        a1, a2 = q[0], q[0] + q[1]
        m1, m2 = q[2], q[2] + q[3]
        as2 = as1 + l1 * _unit(a1)
        forearm = as2 + l2 * _unit(a2)
        mts2 = mts1 + l3 * _unit(m1)
        mts3 = mts2 + l4 * _unit(m2)
        trunk = mts3 - ca.vertcat(l5, 0)
        knee = ks1 + l6 * _unit(q[4])
        motor = MOTOR_KG
        bodies = [
            _rod(as1, a1, l1, [(motor, as2)]),
            _rod(as2, a2, l2, [(PAD_KG["forearm"], forearm)]),
            _rod(mts1, m1, l3, [(motor, mts2)]),
            _rod(mts2, m2, l4, [(motor, mts3)]),
            # lever 5 has a constant orientation: a translating body (no rotational energy)
            _Body(
                2.0 * (LEVER_DENSITY_KG_M * l5 + PAD_KG["trunk"]),
                (LEVER_DENSITY_KG_M * l5 * (mts3 - ca.vertcat(l5 / 2, 0)) + PAD_KG["trunk"] * trunk)
                / (LEVER_DENSITY_KG_M * l5 + PAD_KG["trunk"]),
                ca.SX(0),
                ca.SX(0),
            ),
            _rod(ks1, q[4], l6, [(PAD_KG["knee"], knee)]),
        ]
        points = [forearm, trunk, knee, as1, as2, mts1, mts2, mts3, ks1]
        return bodies, points


#: An example nurse-type design (not the thesis's, which gives no initial values): Table 7.1's
#: values where it has them, with the ground frame of the sit-to-stand model.
NURSE_EXAMPLE_DESIGN = (0.21, 0.25, 0.21, 0.17, 0.16, 0.40, 0.40, 0.95, 0.30, 0.88, 0.30, 0.10)


class RollatorDevice(PlanarDevice):
    """The rollator-type device of §7.3.1 (see the module docstring)."""

    dof_names = ("joint1", "joint2")
    dependent_joint = "joint3"
    horizontal_chain = (0, 1)
    drawing_chains = (("joint1", "joint2", "joint3", "handle"), ("A", "B"), ("C", "D"))
    parameter_names = (
        "joint1_x",
        "joint1_z",
        "l1",
        "l2",
        "A_x",
        "A_z",
        "B_x",
        "B_z",
        "C_x",
        "C_z",
        "D_x",
        "D_z",
        "s_act1",
        "s_act2",
    )
    point_names = ("handle", "joint1", "joint2", "joint3", "A", "B", "C", "D")
    #: Half the handle's sagittal length: mid-handle lies this far behind Joint 3 [m].
    HANDLE_HALF_M = 0.05

    def __init__(self, nominal_parameters=None):
        super().__init__(TABLE_7_3_INITIAL if nominal_parameters is None else nominal_parameters)

    def _geometry(self, q, p):
        j1, l1, l2 = p[0:2], p[2], p[3]
        a, b, c, d = p[4:6], p[6:8], p[8:10], p[10:12]
        t1, t2 = q[0], q[0] + q[1]
        j2 = j1 + l1 * _unit(t1)
        j3 = j2 + l2 * _unit(t2)
        handle = j3 - ca.vertcat(self.HANDLE_HALF_M, 0)
        b_ground = j1 + _rotate(t1, b)
        c_ground = j1 + _rotate(t1, c)
        d_ground = j2 + _rotate(t2, d)
        pad = PAD_KG["handle"]
        bodies = [
            _rod(j1, t1, l1),
            _rod(j2, t2, l2),
            _Body(2.0 * pad, handle, ca.SX(0), ca.SX(0)),
        ]
        points = [handle, j1, j2, j3, a, b_ground, c_ground, d_ground]
        return bodies, points

    def actuator_lengths(self, q, p):
        """Lengths of actuators 1 (A-B) and 2 (C-D) [m]."""
        points = self.marker_positions(q, p)
        i = self.point_index
        return ca.vertcat(
            ca.norm_2(points[:, i("B")] - points[:, i("A")]),
            ca.norm_2(points[:, i("D")] - points[:, i("C")]),
        )

    def lever_arms(self, q, p):
        """``d l_i / d phi_i`` [m]: actuator i's force f gives the joint torque f r_i."""
        qs = ca.SX.sym("q", self.nq)
        ps = ca.SX.sym("p", len(self.parameter_names))
        lengths = self.actuator_lengths(qs, ps)
        jac = ca.jacobian(lengths, qs)
        arms = ca.Function("lever_arms", [qs, ps], [ca.vertcat(jac[0, 0], jac[1, 1])])
        return arms(q, p)

    @staticmethod
    def crank_radii(p):
        """Distances of the turning attachment points from their joints [m]: B from Joint 1
        and D from Joint 2 (their local coordinates' norms). A lever arm is at most its crank
        radius; their ratio is the sine of the transmission angle between actuator and crank."""
        return ca.vertcat(ca.norm_2(p[6:8]), ca.norm_2(p[10:12]))

    def wheel_contacts_x(self, p):
        """Ground x of the rear and front wheel contacts [m] (they move with Joint 1)."""
        return ca.vertcat(p[0] + REAR_WHEEL_DX_M, p[0] + FRONT_WHEEL_DX_M)

    def wheel_loads(self, q, qdot, qddot, handle_force, p):
        """Vertical ground forces on the rear and front wheels [N] (both sides together).

        The base stands still on its wheel contacts (x_r, 0) and (x_f, 0); the levers move
        with (q, qdot, qddot) and ``handle_force`` (x, z) [N] acts on the mid-handle. The
        balance of angular momentum about one contact gives the load on the other
        (the friction forces pass through both contacts):
        ``N_r (x_r - x_f) = sum_i [(r_i - O_f) x m_i (a_i - g) + I_i alpha_i]
        - (r_h - O_f) x F``, with ``a x b = a_x b_z - a_z b_x``. A negative load means
        the base lifts off that wheel pair: the device tips (7.5f, unilateral ground
        contact)."""
        if not hasattr(self, "_wheel_loads"):
            self._wheel_loads = self._wheel_load_function()
        return self._wheel_loads(q, qdot, qddot, handle_force, p)

    def _wheel_load_function(self):
        q, qd, qdd = (ca.SX.sym(s, self.nq) for s in ("q", "qdot", "qddot"))
        force = ca.SX.sym("handle_force", 2)
        p = ca.SX.sym("p", len(self.parameter_names))
        bodies, points = self._geometry(q, p)
        handle = points[self.point_index("handle")]
        rear, front = self.wheel_contacts_x(p)[0], self.wheel_contacts_x(p)[1]
        gravity = ca.vertcat(0, -STANDARD_GRAVITY_M_S2)
        base_com = ca.vertcat(p[0] + BASE_COM_DX_M, BASE_COM_HEIGHT_M)

        def cross(a, b):
            return a[0] * b[1] - a[1] * b[0]

        def moment_about(x0):
            origin = ca.vertcat(x0, 0)
            # what the contact loads must supply: the rate of angular momentum minus the
            # moments of gravity and of the handle force
            total = cross(base_com - origin, -BASE_KG * gravity)
            for body in bodies:
                jc = ca.jacobian(body.com, q)
                accel = ca.mtimes(jc, qdd) + ca.mtimes(ca.jacobian(ca.mtimes(jc, qd), q), qd)
                jw = ca.jacobian(body.angle, q)
                alpha = ca.mtimes(jw, qdd) + ca.mtimes(ca.jacobian(ca.mtimes(jw, qd), q), qd)
                total += cross(body.com - origin, body.mass * (accel - gravity))
                total += body.inertia * alpha
            return total - cross(handle - origin, force)

        loads = ca.vertcat(
            moment_about(front) / (rear - front), moment_about(rear) / (front - rear)
        )
        return ca.Function("wheel_loads", [q, qd, qdd, force, p], [loads])


#: Table 7.3, initial values (the prototype of Fig. 7.5b), converted to metres.
TABLE_7_3_INITIAL = (
    0.305,
    0.415,
    0.300,
    0.200,
    0.075,
    0.265,
    -0.200,
    -0.050,
    0.070,
    0.100,
    0.060,
    0.086,
    0.126,
    0.147,
)
#: Table 7.3, optimised values [m].
TABLE_7_3_OPTIMISED = (
    0.225,
    0.439,
    0.445,
    0.350,
    0.165,
    0.235,
    -0.236,
    -0.035,
    0.120,
    0.062,
    0.039,
    0.100,
    0.134,
    0.207,
)

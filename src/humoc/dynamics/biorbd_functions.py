"""CasADi functions of a model's kinematics and dynamics, built once through biorbd-casadi.

The model stays immutable; :class:`ModelFunctions` is the evaluation side (like Pinocchio's
``Data``): it owns the biorbd model and CasADi functions expanded to SX, which evaluate on
numbers (numpy) and on symbols (CasADi SX/MX) alike. Units are SI; generalized coordinates
follow the tree's ``dof_names``; points (markers and contact points) follow ``point_names``.

The functions here are what the optimal-control layer needs for an *implicit* transcription:
inverse dynamics (about 2.7k SX nodes for the 34-DoF model) rather than forward dynamics
with contact constraints (about 200k), point Jacobians and the bias accelerations
``dJ/dt qdot`` for contact acceleration constraints, and the mass matrix for impact maps.
"""

from __future__ import annotations

import tempfile
from functools import cached_property
from pathlib import Path

import biorbd_casadi as biorbd
import casadi as ca
import numpy as np

from humoc.model import HumanModel, SegmentTree, biomod_text

_AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


def _tree_of(model: HumanModel | SegmentTree) -> SegmentTree:
    return model.tree if isinstance(model, HumanModel) else model


def load_biorbd_model(model: HumanModel | SegmentTree | str | Path):
    """A ``biorbd_casadi.Model`` of a model or tree (written to a temporary bioMod) or a file."""
    if isinstance(model, HumanModel | SegmentTree):
        title = model.name if isinstance(model, HumanModel) else "humoc model"
        with tempfile.TemporaryDirectory(prefix="humoc-") as folder:
            path = Path(folder) / "model.bioMod"
            path.write_text(biomod_text(_tree_of(model), title))
            return biorbd.Model(str(path))
    return biorbd.Model(str(model))


class ModelFunctions:
    """Kinematic and dynamic CasADi functions of one model (expanded to SX).

    Attributes (each a ``casadi.Function``):
        mass_matrix: q -> M(q), (nq x nq).
        centre_of_mass: q -> whole-body COM in the ground frame (3,) [m].
        marker_positions: q -> every point, (3 x n_points) [m], in the order of ``point_names``.
        inverse_dynamics: (q, qdot, qddot) -> generalized forces [N, N m] with no contact.
        forward_dynamics: (q, qdot, tau) -> qddot with no contact (tau over all DoFs).
        segment_frames: q -> every segment's frame as a 4x4 transform, stacked.
    """

    def __init__(self, model: HumanModel | SegmentTree):
        self.model = model
        self.tree = _tree_of(model)
        self.biorbd_model = load_biorbd_model(model)
        nq = self.biorbd_model.nbQ()
        if nq != self.tree.nq:
            raise RuntimeError(
                f"biorbd reads {nq} DoFs from the bioMod, the model has {self.tree.nq}"
            )
        self._q = ca.MX.sym("q", nq)
        self._qdot = ca.MX.sym("qdot", nq)
        self._qddot = ca.MX.sym("qddot", nq)
        self.point_names = tuple(m.to_string() for m in self.biorbd_model.markerNames())
        self.actuated = tuple(i for i, d in enumerate(self.tree.dofs) if d.actuated)

    @property
    def nq(self) -> int:
        return self.tree.nq

    @property
    def dof_names(self) -> tuple[str, ...]:
        return self.tree.dof_names

    @cached_property
    def mass_matrix(self) -> ca.Function:
        m = self.biorbd_model.massMatrix(self._q).to_mx()
        return ca.Function("mass_matrix", [self._q], [m], ["q"], ["M"]).expand()

    @cached_property
    def centre_of_mass(self) -> ca.Function:
        com = self.biorbd_model.CoM(self._q).to_mx()
        return ca.Function("centre_of_mass", [self._q], [com], ["q"], ["com"]).expand()

    @cached_property
    def marker_positions(self) -> ca.Function:
        points = ca.horzcat(*[m.to_mx() for m in self.biorbd_model.markers(self._q)])
        return ca.Function("marker_positions", [self._q], [points], ["q"], ["points"]).expand()

    @cached_property
    def inverse_dynamics(self) -> ca.Function:
        tau = self.biorbd_model.InverseDynamics(self._q, self._qdot, self._qddot).to_mx()
        return ca.Function(
            "inverse_dynamics",
            [self._q, self._qdot, self._qddot],
            [tau],
            ["q", "qdot", "qddot"],
            ["tau"],
        ).expand()

    @cached_property
    def forward_dynamics(self) -> ca.Function:
        tau = ca.MX.sym("tau", self.nq)
        qddot = self.biorbd_model.ForwardDynamics(self._q, self._qdot, tau).to_mx()
        return ca.Function(
            "forward_dynamics",
            [self._q, self._qdot, tau],
            [qddot],
            ["q", "qdot", "tau"],
            ["qddot"],
        ).expand()

    @cached_property
    def segment_frames(self) -> ca.Function:
        """q -> the homogeneous transforms of every segment frame in the ground frame, stacked
        (4 n_segments x 4), in the tree's segment order."""
        frames = ca.vertcat(*[rt.to_mx() for rt in self.biorbd_model.allGlobalJCS(self._q)])
        return ca.Function("segment_frames", [self._q], [frames], ["q"], ["frames"]).expand()

    def point_index(self, name: str) -> int:
        try:
            return self.point_names.index(name)
        except ValueError:
            raise KeyError(
                f"no point {name!r} in the model; known points: {', '.join(self.point_names)}"
            ) from None

    def point_position(self, q, name: str):
        """Position of one named point [m]: numpy for numeric ``q``, CasADi for symbolic."""
        value = self.marker_positions(q)[:, self.point_index(name)]
        return np.asarray(value).ravel() if isinstance(q, np.ndarray | list | tuple) else value

    def axis_rows(self, point_axes) -> ca.Function:
        """Positions, velocities and bias accelerations of chosen point axes.

        Args:
            point_axes: sequence of ``(point name, axis)`` pairs, axis ``"x"``, ``"y"`` or ``"z"``
                of the ground frame.

        Returns:
            ``(q, qdot) -> (position, jacobian, bias)`` with ``position`` (n,), ``jacobian``
            (n x nq) and ``bias = d(jacobian)/dt qdot`` (n,): the axis accelerations are
            ``jacobian @ qddot + bias``.
        """
        q = ca.SX.sym("q", self.nq)
        qdot = ca.SX.sym("qdot", self.nq)
        points = self.marker_positions(q)
        rows = [points[_AXIS_INDEX[str(axis)], self.point_index(name)] for name, axis in point_axes]
        position = ca.vertcat(*rows) if rows else ca.SX(0, 1)
        jacobian = ca.jacobian(position, q)
        velocity = ca.mtimes(jacobian, qdot)
        bias = ca.mtimes(ca.jacobian(velocity, q), qdot)
        return ca.Function(
            "axis_rows",
            [q, qdot],
            [position, jacobian, bias],
            ["q", "qdot"],
            ["position", "jacobian", "bias"],
        )

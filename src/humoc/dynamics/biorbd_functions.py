"""CasADi functions built once from a :class:`humoc.model.HumanModel` through biorbd-casadi.

The model stays immutable; :class:`ModelFunctions` is the evaluation side (like Pinocchio's
``Data``): it owns the biorbd model and the compiled CasADi functions, and evaluates on numbers
(numpy) or symbols (CasADi SX/MX) alike. Units are SI; generalized coordinates follow
``model.dof_names``.
"""

from __future__ import annotations

import tempfile
from functools import cached_property
from pathlib import Path

import biorbd_casadi as biorbd
import casadi as ca
import numpy as np

from humoc.model import HumanModel, biomod_text


def load_biorbd_model(model: HumanModel | str | Path):
    """A ``biorbd_casadi.Model`` for a human model (written to a temporary bioMod) or a file."""
    if isinstance(model, HumanModel):
        with tempfile.TemporaryDirectory(prefix="humoc-") as folder:
            path = Path(folder) / f"{model.kind}.bioMod"
            path.write_text(biomod_text(model.tree, model.name))
            return biorbd.Model(str(path))
    return biorbd.Model(str(model))


class ModelFunctions:
    """Kinematic and dynamic CasADi functions of one model.

    Attributes (each a ``casadi.Function``):
        mass_matrix: q -> M(q), (nq x nq) [kg, kg m, kg m^2].
        centre_of_mass: q -> whole-body COM in the ground frame (3,) [m].
        marker_positions: q -> every marker and contact point, (3 x n_points) [m], in the order
            of ``point_names``.
        inverse_dynamics: (q, qdot, qddot) -> generalized forces tau [N, N m] with no contact.
        forward_dynamics: (q, qdot, tau) -> qddot with no contact.
    """

    def __init__(self, model: HumanModel):
        self.model = model
        self.biorbd_model = load_biorbd_model(model)
        nq = self.biorbd_model.nbQ()
        if nq != model.nq:
            raise RuntimeError(f"biorbd reads {nq} DoFs from the bioMod, the model has {model.nq}")
        self._q = ca.MX.sym("q", nq)
        self._qdot = ca.MX.sym("qdot", nq)
        self._qddot = ca.MX.sym("qddot", nq)
        self.point_names = tuple(m.to_string() for m in self.biorbd_model.markerNames())

    @property
    def nq(self) -> int:
        return self.model.nq

    @cached_property
    def mass_matrix(self) -> ca.Function:
        m = self.biorbd_model.massMatrix(self._q).to_mx()
        return ca.Function("mass_matrix", [self._q], [m], ["q"], ["M"])

    @cached_property
    def centre_of_mass(self) -> ca.Function:
        com = self.biorbd_model.CoM(self._q).to_mx()
        return ca.Function("centre_of_mass", [self._q], [com], ["q"], ["com"])

    @cached_property
    def marker_positions(self) -> ca.Function:
        points = ca.horzcat(*[m.to_mx() for m in self.biorbd_model.markers(self._q)])
        return ca.Function("marker_positions", [self._q], [points], ["q"], ["points"])

    @cached_property
    def inverse_dynamics(self) -> ca.Function:
        tau = self.biorbd_model.InverseDynamics(self._q, self._qdot, self._qddot).to_mx()
        return ca.Function(
            "inverse_dynamics",
            [self._q, self._qdot, self._qddot],
            [tau],
            ["q", "qdot", "qddot"],
            ["tau"],
        )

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
        )

    def point_position(self, q, name: str) -> np.ndarray:
        """Position of one named marker or contact point for numeric ``q`` [m]."""
        index = self.point_names.index(name)
        return np.asarray(self.marker_positions(q))[:, index]

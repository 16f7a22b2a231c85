"""The formulations and the building blocks of a transcription: variable blocks, node
functions and their parts, constraint and objective blocks, the symbols of a phase."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import casadi as ca
import numpy as np

from humoc.ocp.phase import Phase


class Formulation(StrEnum):
    """How the dynamics enter the NLP inside the shooting intervals
    (:mod:`humoc.ocp.transcription`)."""

    IMPLICIT = "implicit"
    IMPLICIT_SIMPSON = "implicit_simpson"
    EXPLICIT_RK4 = "explicit_rk4"


@dataclass
class VariableBlock:
    """A named block of decision variables (rows x columns) inside ``x``."""

    name: str
    symbol: ca.MX
    lower: np.ndarray
    upper: np.ndarray
    initial: np.ndarray
    scale: float = 1.0


@dataclass(frozen=True)
class NodePart:
    """One summand of a node function: ``function`` of chosen rows of chosen arguments
    (``inputs``: (argument index, row indices) pairs, in order) adds to the output rows
    ``outputs``. A node function given as a sum of parts has its node derivatives built part
    by part (:mod:`humoc.ocp.hessian`), and a part shared by several phases (the inverse
    dynamics of one model, one contact point) is differentiated once."""

    function: ca.Function
    inputs: tuple
    outputs: tuple


@dataclass
class NodeTerm:
    """``function`` evaluated column by column on ``args`` (MX, ``count`` columns each);
    ``parts``, if given, sum to ``function`` (:class:`NodePart`)."""

    function: ca.Function
    args: list
    count: int
    parts: tuple = ()
    #: d(args)/dx once computed (:func:`humoc.ocp.hessian._linear_map`; False: not linear).
    argument_map: object = field(default=None, repr=False, compare=False)


@dataclass
class ConstraintBlock:
    name: str
    expression: ca.MX
    lower: np.ndarray
    upper: np.ndarray
    term: NodeTerm | None = None


@dataclass
class ObjectiveTerm:
    """A scalar node function summed over nodes, scaled by ``weight``; for a least-squares
    term also its residual function (for the Gauss-Newton Hessian)."""

    node: NodeTerm
    weight: float
    residual: NodeTerm | None = None


@dataclass
class PhaseVariables:
    """The decision-variable symbols of one phase (columns are nodes or control nodes)."""

    phase: Phase
    q: ca.MX
    qdot: ca.MX
    qddot: ca.MX | None
    tau: ca.MX
    contact_forces: ca.MX
    external_forces: ca.MX
    duration: ca.MX
    start_time: ca.MX
    node_qddot: ca.MX = None  # accelerations at the nodes (variables or expressions)
    node_tau: ca.MX = None  # controls evaluated at every node
    node_external: ca.MX = None
    qddot_mid: ca.MX | None = None  # IMPLICIT_SIMPSON: accelerations at interval midpoints
    contact_forces_mid: ca.MX | None = None
    tau_mid: ca.MX | None = None  # controls at the midpoints (expressions)
    external_mid: ca.MX | None = None
    model_parameter: ca.MX | None = None  # the shared parameter the model functions take

    def times(self, fractions) -> ca.MX:
        """The times ``start_time + duration * fractions`` (a row, one column per fraction of
        the phase), linear in the decision variables.

        The start time is repeated to the row's width before the sum: CasADi 3.8's Jacobian
        of an MX scalar broadcast in a sum with a matrix, when taken in reverse mode (a
        scalar of many symbols, such as a start time summing free durations, against few
        nodes), keeps the scalar's dependencies in the first column only, which would
        silently drop terms of the node-structured derivatives
        (``tests/test_ocp_time_variables.py``)."""
        fractions = np.asarray(fractions, dtype=float).reshape(1, -1)
        return ca.repmat(self.start_time, 1, fractions.shape[1]) + self.duration * fractions

"""Objective and constraint terms, written as functions of a node's variables.

A term is a Python callable taking a :class:`NodeView` and returning a CasADi expression. The
transcription calls it once on symbols and evaluates the resulting function at every node it
applies to (in parallel over nodes where asked), so a term costs one symbolic trace whatever
the number of nodes.

Objectives (thesis eq. 3.4): :class:`Lagrange` (integrated over a phase), :class:`Mayer` (at one
node), :class:`LeastSquares` (sum of squared residuals over nodes; the Gauss-Newton Hessian uses
its residuals). Constraints (3.11, 3.12): :class:`NodeConstraint` with lower and upper bounds at
chosen nodes: all nodes for a path constraint, ``"start"`` or ``"end"`` for a point constraint
at a phase boundary (a switching condition such as "vertical chair force = 0 at the end of the
phase" is one), or explicit node indices.

Cross-node terms (a force rate, a jump across a phase switch) take a :class:`NodePair`, the
symbols of two nodes: :class:`PairLeastSquares` and :class:`PairConstraint` apply to the pairs
of consecutive nodes of one phase (:class:`ConsecutiveNodes`) or to the last node of one phase
and the first of the next (:class:`PhaseSwitch`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np

from humoc.errors import InputError

#: Nodes of a phase: all of them, its first, its last, all but those two, an index (negative
#: from the end) or a list of indices; checked by :func:`select_nodes`.
NodeSelection = Literal["all", "start", "end", "interior"] | int | Sequence[int]


@dataclass
class NodeView:
    """The symbols of one node of one phase, handed to user terms.

    Attributes:
        phase: phase name.
        t: absolute time [s]; duration: the phase duration [s].
        q, qdot, qddot: generalized positions, velocities, accelerations.
        tau: actuated generalized forces (controls) [N or N m], in the order of the model's
            actuated DoFs.
        contact_forces: vector of all contact force components [N] in the phase's
            ``contact_axes`` order; ``contact_force(point, axis)`` picks one.
        external_forces: vector of the external-force controls [N] in ``external_axes`` order.
        parameters: shared parameters by name.
    """

    phase: str
    model: object
    t: ca.SX
    duration: ca.SX
    q: ca.SX
    qdot: ca.SX
    qddot: ca.SX
    tau: ca.SX
    contact_forces: ca.SX
    external_forces: ca.SX
    parameters: dict
    contact_axes: tuple
    external_axes: tuple

    def contact_force(self, point: str, axis: str):
        try:
            return self.contact_forces[self.contact_axes.index((point, axis))]
        except ValueError:
            raise InputError(
                "contact_force",
                f"phase {self.phase} has no contact force {point}/{axis}",
                f"its contact axes are {self.contact_axes}",
            ) from None

    def external_force(self, point: str, axis: str):
        try:
            return self.external_forces[self.external_axes.index((point, axis))]
        except ValueError:
            raise InputError(
                "external_force",
                f"phase {self.phase} has no external force {point}/{axis}",
                f"its external force axes are {self.external_axes}",
            ) from None

    def point_position(self, name: str):
        """Ground-frame position of a named point [m]."""
        return self.model.marker_positions(self.q)[:, self.model.point_index(name)]

    def point_velocity(self, name: str):
        """Ground-frame velocity of a named point [m/s]."""
        position = self.point_position(name)
        return ca.jtimes(position, self.q, self.qdot)

    def centre_of_mass(self):
        return self.model.centre_of_mass(self.q)


Term = Callable[[NodeView], object]


@dataclass(frozen=True)
class Lagrange:
    """``integral of integrand dt`` over the phases named (all phases if ``phases`` is None).

    Piecewise-constant controls: the rectangle rule over intervals with the control of each
    interval; piecewise-linear controls: the trapezoidal rule over nodes.
    """

    integrand: Term
    phases: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Mayer:
    """``value(node)`` at one node of one phase (default: its last node)."""

    value: Term
    phase: str
    node: NodeSelection = "end"


@dataclass(frozen=True)
class LeastSquares:
    """``sum over nodes of ||residual(node)||^2`` (scale with the objective's weight)."""

    residual: Term
    phase: str
    nodes: NodeSelection = "all"


@dataclass(frozen=True)
class NodeConstraint:
    """``lower <= function(node) <= upper`` at the selected nodes of one phase."""

    function: Term
    phase: str
    nodes: NodeSelection = "all"
    lower: object = 0.0
    upper: object = 0.0


@dataclass(frozen=True)
class ConsecutiveNodes:
    """The pairs (k, k+1) of consecutive nodes of ``phase``; their step is ``duration /
    intervals`` of the phase."""

    phase: str

    @property
    def phases(self) -> tuple[str, ...]:
        return (self.phase,)


@dataclass(frozen=True)
class PhaseSwitch:
    """One pair: the last node of phase ``before`` and the first node of phase ``after``, which
    must follow it. Both nodes lie at the switch time; the step handed to the term is that of
    the phase after the switch (``duration / intervals``)."""

    before: str
    after: str

    @property
    def phases(self) -> tuple[str, ...]:
        return (self.before, self.after)


Pairs = ConsecutiveNodes | PhaseSwitch


@dataclass
class NodePair:
    """The symbols of two nodes handed to a cross-node term: ``first`` and ``second``
    (:class:`NodeView`, possibly of different phases) and ``step``, the time [s] between them
    as :class:`ConsecutiveNodes` and :class:`PhaseSwitch` define it."""

    first: NodeView
    second: NodeView
    step: ca.SX


PairTerm = Callable[[NodePair], object]


@dataclass(frozen=True)
class PairLeastSquares:
    """``sum over the pairs of ||residual(pair)||^2`` (scale with the objective's weight), for
    example a rate ``(f_{k+1} - f_k) / sqrt(h)`` whose sum approximates ``int |df/dt|^2 dt``."""

    residual: PairTerm
    pairs: Pairs

    @property
    def phases(self) -> tuple[str, ...]:
        return self.pairs.phases


@dataclass(frozen=True)
class PairConstraint:
    """``lower <= function(pair) <= upper`` for each of the pairs."""

    function: PairTerm
    pairs: Pairs
    lower: object = 0.0
    upper: object = 0.0

    @property
    def phases(self) -> tuple[str, ...]:
        return self.pairs.phases


Objective = Lagrange | Mayer | LeastSquares | PairLeastSquares
Constraint = NodeConstraint | PairConstraint


def select_nodes(selection: NodeSelection, n_nodes: int, where: str) -> list[int]:
    """Node indices of ``selection`` ("all", "start", "end", "interior", an int or a list)."""
    if isinstance(selection, str):
        named = {
            "all": list(range(n_nodes)),
            "start": [0],
            "end": [n_nodes - 1],
            "interior": list(range(1, n_nodes - 1)),
        }
        if selection not in named:
            raise InputError(
                where,
                f"unknown node selection {selection!r}",
                "use 'all', 'start', 'end', 'interior', an index or a list",
            )
        return named[selection]
    indices = [int(selection)] if np.isscalar(selection) else [int(i) for i in selection]
    resolved = [i + n_nodes if i < 0 else i for i in indices]
    if any(not 0 <= i < n_nodes for i in resolved):
        raise InputError(where, f"node {indices} outside 0..{n_nodes - 1}")
    return resolved


def contact_start(phase, ground_height: float = 0.0, velocity: bool = True) -> NodeConstraint:
    """The invariants (2.24, 2.25) of a phase's contacts at its first node.

    Every contact point with a unilateral (normal) axis lies at ``ground_height`` [m] along
    it, and, if ``velocity``, every constrained axis of every contact is at rest. Do not add
    it after an :class:`~humoc.ocp.transitions.Impact`, whose map already sets the velocities.

    Args:
        phase: the :class:`~humoc.ocp.phase.Phase` whose contacts start.
    """
    axes_index = {"x": 0, "y": 1, "z": 2}

    def invariants(node: NodeView):
        rows = []
        for contact in phase.contacts:
            if contact.unilateral_axis is not None:
                position = node.point_position(contact.point)
                rows.append(position[axes_index[contact.unilateral_axis]] - ground_height)
            if velocity:
                speed = node.point_velocity(contact.point)
                rows += [speed[axes_index[a]] for a in contact.axes]
        return ca.vertcat(*rows)

    return NodeConstraint(invariants, phase.name, "start")

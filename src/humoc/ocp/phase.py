"""A phase of a multi-phase optimal control problem: a model, its contacts, grid and duration.

A phase holds what is fixed about one stage of the motion (thesis §3.1): the model's
functions, the rigid contacts active throughout (named points and ground-frame axes), the
number of shooting intervals, the duration (fixed or free within bounds), how the controls
vary over an interval (piecewise constant, eq. 3.6, or continuous piecewise linear, eq. 3.7)
and the external forces acting at named points, which are extra controls.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.options import choice

_AXES = ("x", "y", "z")


class _ParameterBoundModel:
    """A parametric model seen through the parameterless interface, with ``p`` fixed."""

    def __init__(self, model, p):
        self._model, self._p = model, p

    def __getattr__(self, name):
        return getattr(self._model, name)

    def inverse_dynamics(self, q, qdot, qddot):
        return self._model.inverse_dynamics(q, qdot, qddot, self._p)

    def forward_dynamics(self, q, qdot, tau):
        return self._model.forward_dynamics(q, qdot, tau, self._p)

    def mass_matrix(self, q):
        return self._model.mass_matrix(q, self._p)

    def marker_positions(self, q):
        return self._model.marker_positions(q, self._p)

    def centre_of_mass(self, q):
        return self._model.centre_of_mass(q, self._p)

    def point_position(self, q, name):
        return self.marker_positions(q)[:, self._model.point_index(name)]

    def axis_rows(self, point_axes):
        rows, p = self._model.axis_rows(point_axes), self._p
        return lambda q, qdot: rows(q, qdot, p)


def bind_parameters(model, p):
    """``model`` with its parameter argument fixed to ``p`` (a symbol or a value); the model
    itself when ``p`` is None.

    A parametric model provides what :class:`~humoc.dynamics.ModelFunctions` provides (``nq``,
    ``dof_names``, ``actuated``, ``tree`` with bounds and mass, ``point_names``,
    ``point_index``), with one more trailing argument ``p`` to ``inverse_dynamics(q, qdot,
    qddot, p)``, ``forward_dynamics(q, qdot, tau, p)``, ``mass_matrix(q, p)``,
    ``marker_positions(q, p)`` (3 x points), ``centre_of_mass(q, p)`` and the functions
    returned by ``axis_rows(point_axes)``: ``(q, qdot, p) -> (position, jacobian, bias)``.
    """
    return model if p is None else _ParameterBoundModel(model, p)


class ControlInterpolation(StrEnum):
    PIECEWISE_CONSTANT = "piecewise_constant"
    PIECEWISE_LINEAR = "piecewise_linear"


def _parse_axes(axes: str | tuple[str, ...], field_name: str) -> tuple[str, ...]:
    parsed = tuple(str(a).lower() for a in axes)
    if not parsed or any(a not in _AXES for a in parsed) or len(set(parsed)) != len(parsed):
        raise InputError(field_name, f"axes {axes!r} are not a non-empty subset of x, y, z")
    return parsed


@dataclass(frozen=True)
class Contact:
    """A rigid contact of a named point with the ground along some ground-frame axes.

    Attributes:
        point: a marker or contact point of the model.
        axes: constrained axes, e.g. ``"xyz"`` for a heel, ``"yz"`` for a hallux and ``"z"``
            for Meta5 in the thesis's non-redundant flat-foot set.
        unilateral_axis: the axis whose force must be non-negative (the ground normal, ``"z"``);
            ``None`` for a bilateral contact.
    """

    point: str
    axes: str | tuple[str, ...] = "xyz"
    unilateral_axis: str | None = "z"

    def __post_init__(self):
        object.__setattr__(self, "axes", _parse_axes(self.axes, f"contact {self.point} axes"))
        if self.unilateral_axis is not None and self.unilateral_axis not in self.axes:
            object.__setattr__(self, "unilateral_axis", None)


@dataclass(frozen=True)
class ExternalForce:
    """A force applied at a named point along ground-frame axes, optimised as a control [N]."""

    point: str
    axes: str | tuple[str, ...] = "xz"

    def __post_init__(self):
        object.__setattr__(self, "axes", _parse_axes(self.axes, f"external force {self.point}"))


@dataclass(frozen=True)
class FreeDuration:
    """A phase duration that is a decision variable within ``[lower, upper]`` [s]."""

    initial: float
    lower: float
    upper: float

    def __post_init__(self):
        if not 0 <= self.lower <= self.initial <= self.upper:
            raise InputError(
                "duration",
                f"need 0 <= lower <= initial <= upper, got {self.lower}, "
                f"{self.initial}, {self.upper}",
            )


@dataclass(frozen=True)
class Phase:
    """One phase (stage) of the motion.

    Attributes:
        name: unique within a problem.
        model: the model's :class:`~humoc.dynamics.ModelFunctions`.
        intervals: number of shooting intervals (nodes are intervals + 1).
        duration: fixed duration [s] or a :class:`FreeDuration`.
        contacts: rigid contacts active during the whole phase.
        external_forces: forces at named points, optimised as controls.
        controls: continuous piecewise linear (default; second-order accurate in the implicit
            formulation) or piecewise constant.
        model_parameter: name of a :class:`~humoc.ocp.SharedParameter` that the model's
            functions take as their last argument (design parameters such as lever lengths);
            ``None`` for a model without parameters. See :func:`bind_parameters`.
    """

    name: str
    model: ModelFunctions
    intervals: int
    duration: float | FreeDuration
    contacts: tuple[Contact, ...] = ()
    external_forces: tuple[ExternalForce, ...] = ()
    controls: ControlInterpolation = ControlInterpolation.PIECEWISE_LINEAR
    model_parameter: str | None = None

    def __post_init__(self):
        object.__setattr__(self, "contacts", tuple(self.contacts))
        object.__setattr__(self, "external_forces", tuple(self.external_forces))
        controls = choice(ControlInterpolation, self.controls, f"phase {self.name}: controls")
        object.__setattr__(self, "controls", controls)
        if not isinstance(self.intervals, int) or self.intervals < 1:
            raise InputError(
                f"phase {self.name}: intervals",
                f"must be a positive integer, got {self.intervals!r}",
            )
        if not isinstance(self.duration, FreeDuration) and not self.duration > 0:
            raise InputError(
                f"phase {self.name}: duration", f"must be positive, got {self.duration!r}"
            )
        for item in (*self.contacts, *self.external_forces):
            if item.point not in self.model.point_names:
                raise InputError(
                    f"phase {self.name}: point",
                    f"{item.point!r} is not a point of the model",
                    f"use one of {', '.join(self.model.point_names)}",
                )
        points = [c.point for c in self.contacts]
        if len(set(points)) != len(points):
            raise InputError(f"phase {self.name}: contacts", "a point is listed twice")

    @property
    def contact_axes(self) -> tuple[tuple[str, str], ...]:
        """``(point, axis)`` of every contact force component, in order."""
        return tuple((c.point, a) for c in self.contacts for a in c.axes)

    @property
    def external_axes(self) -> tuple[tuple[str, str], ...]:
        return tuple((f.point, a) for f in self.external_forces for a in f.axes)

    @property
    def free_duration(self) -> bool:
        return isinstance(self.duration, FreeDuration)

    @property
    def initial_duration(self) -> float:
        return self.duration.initial if self.free_duration else float(self.duration)

    @property
    def n_nodes(self) -> int:
        return self.intervals + 1

    @property
    def n_control_nodes(self) -> int:
        """Control values per phase: one per interval (constant) or per node (linear)."""
        if self.controls is ControlInterpolation.PIECEWISE_LINEAR:
            return self.intervals + 1
        return self.intervals

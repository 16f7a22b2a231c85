"""Vector arithmetic that works on numpy arrays and on CasADi symbols alike.

Stability formulas are written once with these helpers and ``+ - * / **``, so the same code
evaluates a recorded motion (numpy) and builds objectives or constraints of an optimal-control
problem (CasADi). Conventions:

* numpy: a point or vector has its x, y, z components on the last axis, ``(3,)`` or ``(n, 3)``.
* CasADi (SX, MX, DM): a point is a column ``(3, 1)``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

_CASADI_TYPES = (ca.SX, ca.MX, ca.DM)


def is_symbolic(*values) -> bool:
    """Whether any value is a CasADi matrix (then every result is CasADi)."""
    return any(isinstance(v, _CASADI_TYPES) for v in values)


def component(vector, axis: int):
    """Component ``axis`` (0 = x, 1 = y, 2 = z) of a point or of every point of a trajectory."""
    if isinstance(vector, _CASADI_TYPES):
        return vector[axis]
    return np.asarray(vector, dtype=float)[..., axis]


def stack(components, like):
    """Components back into a point: a CasADi column if ``like`` is CasADi, else last axis."""
    if is_symbolic(like, *components):
        return ca.vertcat(*components)
    return np.stack(np.broadcast_arrays(*[np.asarray(c, dtype=float) for c in components]), -1)


def zero_like(value):
    """A zero of the shape and kind of ``value`` (a component); NaN stays NaN in numpy."""
    return 0 * value


def as_casadi(value):
    """A CasADi matrix from a CasADi value or a numeric vector (as a column)."""
    if isinstance(value, _CASADI_TYPES):
        return value
    return ca.DM(np.asarray(value, dtype=float).reshape(-1, 1))

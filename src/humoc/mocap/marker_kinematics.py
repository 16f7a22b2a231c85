"""Positions of a model's markers, their Jacobian and the normal equations of a weighted
marker fit, as CasADi SX functions called through preallocated buffers: the evaluations
inside :class:`humoc.mocap.inverse_kinematics.InverseKinematics`'s Levenberg-Marquardt loop."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np
from scipy.linalg.lapack import dposv as _dposv

from humoc.dynamics import ModelFunctions
from humoc.model import HumanModel


class MarkerKinematics:
    """Positions of chosen model markers, their Jacobian dp/dq and the Gauss-Newton normal
    equations of the weighted marker fit, as CasADi SX functions of the model.

    ``evaluate(q)`` returns ``(positions (m, 3), jacobian (3m, nq))``; rows of the Jacobian are
    ordered marker by marker, x, y, z. Functions are called through preallocated CasADi
    buffers (no argument conversion). With ``compile=True`` the normal equations are compiled
    to C by CasADi's just-in-time compiler (a C compiler on the path; seconds once per model
    and marker set, then several times faster per call than CasADi's SX virtual machine:
    docs/mocap.md, ``ik_speed`` in benchmarks/RESULTS.md).

    Args:
        model: the human model.
        marker_names: model markers to evaluate, in this order.
        compile: compile the normal equations to C (falls back to the SX virtual machine,
            with ``compiled`` False, when compilation fails).
    """

    def __init__(self, model: HumanModel, marker_names: Sequence[str], compile: bool = False):
        functions = ModelFunctions(model)
        self.model = model
        self.marker_names = tuple(marker_names)
        self.nq = functions.nq
        n = 3 * len(self.marker_names)
        indices = [functions.point_index(name) for name in self.marker_names]
        q = ca.SX.sym("q", self.nq)
        stacked = ca.vec(functions.marker_positions(q)[:, indices])
        jacobian = ca.jacobian(stacked, q)
        self.sparsity = np.array(ca.DM(jacobian.sparsity(), 1)) != 0  # (3m, nq)
        # J^T in CasADi's column-major layout is J in numpy's row-major layout.
        self.function = ca.Function(
            "marker_kinematics", [q], [stacked, ca.densify(jacobian.T)], ["q"], ["p", "J_T"]
        )
        self._q = np.zeros(self.nq)
        self._p = np.zeros(n)
        self._jacobian = np.zeros((n, self.nq))
        self._call = _bind(self.function, [self._q], [self._p, self._jacobian])
        self.compiled = False
        self._last_target = self._last_sqrt_w = None
        if compile:
            target = ca.SX.sym("target", n)
            sqrt_w = ca.SX.sym("sqrt_w", n)
            residual = (stacked - target) * sqrt_w
            weighted = jacobian * ca.repmat(sqrt_w, 1, self.nq)
            outputs = [
                ca.dot(residual, residual),
                weighted.T @ residual,
                ca.densify(weighted.T @ weighted),
                stacked,
            ]
            try:
                normal = ca.Function(
                    "marker_normal_equations",
                    [q, target, sqrt_w],
                    outputs,
                    {"jit": True, "compiler": "shell", "jit_options": {"flags": ["-O1"]}},
                )
                self._target = np.zeros(n)
                self._sqrt_w = np.zeros(n)
                self._cost = np.zeros(1)
                self._gradient = np.zeros(self.nq)
                self._hessian = np.zeros((self.nq, self.nq))
                self._normal = _bind(
                    normal,
                    [self._q, self._target, self._sqrt_w],
                    [self._cost, self._gradient, self._hessian, self._p],
                )
                self.compiled = True
            except RuntimeError:
                self.compiled = False

    def _evaluate_in_place(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._q[:] = q
        self._call()
        return self._p, self._jacobian

    def normal_equations(self, q, target, sqrt_w):
        """``(cost, gradient, Gauss-Newton Hessian, positions)`` of the weighted fit
        ``sum (sqrt_w * (p(q) - target))^2``; the arrays are reused by the next call."""
        self._q[:] = q
        if self.compiled:
            if target is not self._last_target or sqrt_w is not self._last_sqrt_w:
                self._target[:] = target  # copied once per frame, not per evaluation
                self._sqrt_w[:] = sqrt_w
                self._last_target, self._last_sqrt_w = target, sqrt_w
            self._normal()
            return self._cost[0], self._gradient, self._hessian, self._p
        self._call()
        residual = (self._p - target) * sqrt_w
        weighted = self._jacobian * sqrt_w[:, None]
        return residual @ residual, weighted.T @ residual, weighted.T @ weighted, self._p

    def evaluate(self, q) -> tuple[np.ndarray, np.ndarray]:
        p, jacobian = self._evaluate_in_place(np.asarray(q, dtype=float))
        return p.reshape(-1, 3).copy(), jacobian.copy()

    def positions(self, q) -> np.ndarray:
        """Marker positions (m, 3) [m] at ``q``."""
        return self.evaluate(q)[0]


def cholesky_solve(matrix: np.ndarray, rhs: np.ndarray):
    """Solve a symmetric positive definite system by LAPACK's dposv; returns (x, info)."""
    _, x, info = _dposv(matrix, rhs, lower=0, overwrite_a=1, overwrite_b=0)
    return x, info


def _bind(function: ca.Function, inputs, outputs):
    """A call of ``function`` reading ``inputs`` and writing ``outputs`` (numpy arrays)."""
    buffer, call = function.buffer()
    for k, array in enumerate(inputs):
        buffer.set_arg(k, memoryview(array))
    for k, array in enumerate(outputs):
        buffer.set_res(k, memoryview(array))
    call._buffer = buffer  # keep the buffer alive with the call
    return call

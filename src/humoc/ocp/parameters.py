"""Free parameters shared by several phases (thesis eq. 3.17)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humoc.errors import InputError


@dataclass(frozen=True)
class SharedParameter:
    """A decision vector shared by every phase and term that names it.

    Attributes:
        name: how terms find it (``view.parameters[name]``).
        size: its length.
        initial, lower, upper: scalars or arrays of ``size`` (units of the quantity).
    """

    name: str
    size: int = 1
    initial: object = 0.0
    lower: object = -np.inf
    upper: object = np.inf

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        def full(value, what):
            array = np.broadcast_to(np.asarray(value, dtype=float), (self.size,)).copy()
            if array.shape != (self.size,):
                raise InputError(f"parameter {self.name}: {what}", f"needs {self.size} values")
            return array

        initial, lower, upper = (
            full(v, w)
            for v, w in ((self.initial, "initial"), (self.lower, "lower"), (self.upper, "upper"))
        )
        if np.any(lower > upper) or np.any(initial < lower) or np.any(initial > upper):
            raise InputError(f"parameter {self.name}", "needs lower <= initial <= upper")
        return initial, lower, upper

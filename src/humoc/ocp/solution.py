"""The result of a solve, and its file format.

A :class:`Solution` holds, per phase, the time grid and the node values of positions,
velocities, accelerations, controls, contact forces and external forces; the impulses of the
impact transitions; durations and shared parameters; the objective terms by name; the maximum
constraint violation; solver status, iterations and timings.

File format (``save``/``load``): one UTF-8 JSON object ``{"format": "humoc-solution",
"version": 1, "status", "success", "iterations", "objective", "objective_terms",
"max_constraint_violation", "timings_s", "solver", "parameters", "impulses", "phases"}``, where
``phases`` is a list of ``{"name", "duration", "time", "q", "qdot", "qddot", "tau",
"contact_forces", "external_forces", "dof_names", "contact_axes", "external_axes"}``; arrays
are nested lists, rows are variables and columns are nodes (``tau`` and ``external_forces``
have one column per control node). No CasADi object is stored.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

FORMAT = "humoc-solution"
VERSION = 1
_ARRAYS = ("time", "q", "qdot", "qddot", "tau", "contact_forces", "external_forces")


@dataclass
class PhaseSolution:
    name: str
    duration: float
    time: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    tau: np.ndarray
    contact_forces: np.ndarray
    external_forces: np.ndarray
    dof_names: tuple[str, ...] = ()
    contact_axes: tuple[tuple[str, str], ...] = ()
    external_axes: tuple[tuple[str, str], ...] = ()

    def contact_force(self, point: str, axis: str) -> np.ndarray:
        return self.contact_forces[self.contact_axes.index((point, axis))]

    def to_dict(self) -> dict:
        data = {
            "name": self.name,
            "duration": self.duration,
            "dof_names": list(self.dof_names),
            "contact_axes": [list(a) for a in self.contact_axes],
            "external_axes": [list(a) for a in self.external_axes],
        }
        data.update({key: np.asarray(getattr(self, key)).tolist() for key in _ARRAYS})
        return data

    @classmethod
    def from_dict(cls, data: dict) -> PhaseSolution:
        arrays = {key: np.asarray(data[key], dtype=float) for key in _ARRAYS}
        # JSON keeps no column count for an array without rows ([] for (0, n)): give it back
        # (control nodes for the controls' blocks, nodes for the others)
        nodes = arrays["time"].size
        controls = arrays["tau"].shape[1] if arrays["tau"].ndim == 2 else nodes
        for key in _ARRAYS[1:]:
            if arrays[key].size == 0 and arrays[key].ndim < 2:
                columns = controls if key in ("tau", "external_forces") else nodes
                arrays[key] = np.zeros((0, columns))
        return cls(
            name=data["name"],
            duration=float(data["duration"]),
            dof_names=tuple(data["dof_names"]),
            contact_axes=tuple(tuple(a) for a in data["contact_axes"]),
            external_axes=tuple(tuple(a) for a in data["external_axes"]),
            **arrays,
        )


@dataclass
class Solution:
    status: str
    success: bool
    iterations: int
    objective: float
    objective_terms: dict[str, float]
    max_constraint_violation: float
    phases: list[PhaseSolution]
    parameters: dict[str, np.ndarray] = field(default_factory=dict)
    impulses: dict[str, np.ndarray] = field(default_factory=dict)
    timings_s: dict[str, float] = field(default_factory=dict)
    solver: str = ""
    x: np.ndarray | None = None  # the raw decision vector, to warm-start a solve
    multipliers: dict | None = None  # raw "lam_x" and "lam_g" of the NLP, for a warm start

    def phase(self, name: str) -> PhaseSolution:
        for p in self.phases:
            if p.name == name:
                return p
        raise KeyError(name)

    @property
    def durations(self) -> dict[str, float]:
        return {p.name: p.duration for p in self.phases}

    def to_dict(self) -> dict:
        return {
            "format": FORMAT,
            "version": VERSION,
            "status": self.status,
            "success": self.success,
            "iterations": self.iterations,
            "objective": self.objective,
            "objective_terms": self.objective_terms,
            "max_constraint_violation": self.max_constraint_violation,
            "timings_s": self.timings_s,
            "solver": self.solver,
            "parameters": {k: np.asarray(v).tolist() for k, v in self.parameters.items()},
            "impulses": {k: np.asarray(v).tolist() for k, v in self.impulses.items()},
            "phases": [p.to_dict() for p in self.phases],
        }

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_text(json.dumps(self.to_dict()) + "\n", encoding="utf-8")
        return path

    @classmethod
    def load(cls, path: str | Path) -> Solution:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        if data.get("format") != FORMAT:
            raise ValueError(f"{path}: not a humoc solution file (format {data.get('format')!r})")
        return cls(
            status=data["status"],
            success=bool(data["success"]),
            iterations=int(data["iterations"]),
            objective=float(data["objective"]),
            objective_terms={k: float(v) for k, v in data["objective_terms"].items()},
            max_constraint_violation=float(data["max_constraint_violation"]),
            phases=[PhaseSolution.from_dict(p) for p in data["phases"]],
            parameters={k: np.asarray(v) for k, v in data["parameters"].items()},
            impulses={k: np.asarray(v) for k, v in data["impulses"].items()},
            timings_s=dict(data["timings_s"]),
            solver=data["solver"],
        )

"""Compiling a reconstruction's node derivatives ahead of time, once for every subject.

The compiled node derivatives (:mod:`humoc.ocp.codegen`) are cached by the structure of the
problem, not by the subject's or the trial's numbers, so one preparation serves every later
``humoc reconstruct --codegen`` of a stride with the same structure: the default stage
sequence, starting with either foot. :func:`prepare_reconstruction` builds those problems on
humoc's synthetic walk (:mod:`humoc.mocap.synthetic`) and compiles what their solves use.

The template's joint angles get a small smooth offset (``TEMPLATE_OFFSET_RAD``) on every
coordinate: the synthetic walk holds some coordinates at exactly zero (the head's), whose
reference coefficients would then be exact zeros, which CasADi folds into another structure
than a recorded trial's.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from humoc.mocap import EventKind, Side
from humoc.mocap.synthetic import synthetic_walk
from humoc.ocp import codegen
from humoc.studies.gait_reconstruction import GaitReconstruction, ReconstructionSettings
from humoc.studies.gait_reconstruction.settings import DEFAULT_SOLVER

TEMPLATE_OFFSET_RAD = 1e-3


@dataclass(frozen=True)
class Preparation:
    """What :func:`prepare_reconstruction` did.

    Attributes:
        cache_folder: where the libraries are.
        strides: the template strides prepared, by the foot whose toe off starts them.
        compiled: libraries compiled now (0: the cache had them all).
        seconds: wall time [s].
    """

    cache_folder: Path
    strides: tuple[str, ...]
    compiled: int
    seconds: float

    def to_dict(self) -> dict:
        return {
            "cache_folder": str(self.cache_folder),
            "strides": list(self.strides),
            "compiled": self.compiled,
            "seconds": self.seconds,
        }


def _template_q(time_s: np.ndarray, q: np.ndarray) -> np.ndarray:
    phase = 2 * np.pi * (time_s - time_s[0]) / (time_s[-1] - time_s[0])
    offsets = np.sin(phase[:, None] + np.arange(q.shape[1])[None, :])
    return q + TEMPLATE_OFFSET_RAD * (1.0 + 0.5 * offsets)


def prepare_reconstruction(
    settings: ReconstructionSettings | None = None,
    sides: tuple[Side, ...] = (Side.LEFT, Side.RIGHT),
    solver=None,
) -> Preparation:
    """Compile the node derivatives of a one-stride reconstruction with ``settings`` (default
    :class:`ReconstructionSettings`) solved by ``solver`` (default: the study's) with compiled
    derivatives, for strides starting with each of ``sides``' toe off; progress goes to
    standard error (:func:`humoc.ocp.codegen.report_to_stderr`)."""
    settings = settings or ReconstructionSettings()
    solver = dataclasses.replace(solver or DEFAULT_SOLVER, max_iterations=0)
    started = time.perf_counter()
    before = codegen.compilations
    walk = synthetic_walk()
    q = _template_q(walk.time_s, walk.q)
    done = []
    for side in sides:
        toe_offs = sorted(
            e.time_s for e in walk.events if e.kind is EventKind.TOE_OFF and e.side is side
        )
        study = GaitReconstruction(
            walk.model,
            walk.time_s,
            q,
            walk.events,
            settings,
            start_s=toe_offs[0],
            plates=walk.plates,
            source="synthetic template",
        )
        study.solve(solver, codegen=True)
        done.append(str(side))
    return Preparation(
        codegen.cache_folder(),
        tuple(done),
        codegen.compilations - before,
        time.perf_counter() - started,
    )

"""Compiling a reconstruction's node derivatives ahead of time, once for every subject.

The compiled node derivatives (:mod:`humoc.ocp.codegen`) are cached by the structure of the
problem, not by the subject's or the trial's numbers, so one preparation serves every later
``humoc reconstruct --codegen`` of a stride with the same structure: the default stage
sequence, starting with either foot, on a model with the same degrees of freedom.
:func:`prepare_reconstruction` builds those problems on humoc's synthetic walk
(:mod:`humoc.mocap.synthetic`) and compiles what their solves use, for each body of
:data:`PREPARED_BODIES`: the DoF sets the reconstruction gets from the marker sets labs use
(the joints no marker sees are made rigid, :func:`humoc.model.joints_without_observed_dofs`).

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

from humoc.errors import InputError
from humoc.mocap import EventKind, Side
from humoc.mocap.synthetic import synthetic_walk
from humoc.model import with_rigid_joints
from humoc.ocp import codegen
from humoc.studies.gait_reconstruction import GaitReconstruction, ReconstructionSettings
from humoc.studies.gait_reconstruction.settings import DEFAULT_SOLVER

TEMPLATE_OFFSET_RAD = 1e-3

#: The bodies prepared, by name: the joints made rigid. ``full``: the 34-DoF model (a
#: full-body marker set); ``trunk``: head and arms rigid, 23 DoFs (a lower-body set with trunk
#: markers: C7, T10, clavicle, sternum); ``lower``: the trunk too, 20 DoFs (pelvis and legs).
PREPARED_BODIES: dict[str, tuple[str, ...]] = {
    "full": (),
    "trunk": ("head", "shoulder", "elbow"),
    "lower": ("middle_trunk", "head", "shoulder", "elbow"),
}


@dataclass(frozen=True)
class Preparation:
    """What :func:`prepare_reconstruction` did.

    Attributes:
        cache_folder: where the libraries are.
        strides: the template strides prepared: the body (a key of :data:`PREPARED_BODIES`)
            and the foot whose toe off starts the stride, ``"lower/left"``.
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


def checked_bodies(bodies) -> tuple[str, ...]:
    """``bodies`` as a tuple of keys of :data:`PREPARED_BODIES`.

    Raises:
        InputError: an unknown body, or none.
    """
    bodies = tuple(bodies)
    unknown = [b for b in bodies if b not in PREPARED_BODIES]
    if unknown or not bodies:
        raise InputError(
            "--body",
            f"unknown body {', '.join(unknown)}" if unknown else "no body given",
            f"use one or more of {', '.join(map(repr, PREPARED_BODIES))}",
        )
    return bodies


def template_strides(
    settings: ReconstructionSettings | None = None,
    sides: tuple[Side, ...] = (Side.LEFT, Side.RIGHT),
    bodies: tuple[str, ...] = tuple(PREPARED_BODIES),
):
    """(name, study) of each template stride: humoc's synthetic walk on each body of
    ``bodies`` (keys of :data:`PREPARED_BODIES`), from the first toe off of each of
    ``sides``, with ``settings`` (default :class:`ReconstructionSettings`)."""
    settings = settings or ReconstructionSettings()
    bodies = checked_bodies(bodies)
    walk = synthetic_walk()
    q = _template_q(walk.time_s, walk.q)
    for body in bodies:
        rigid = PREPARED_BODIES[body]
        model = with_rigid_joints(walk.model, rigid) if rigid else walk.model
        columns = [walk.model.dof_names.index(n) for n in model.dof_names]
        for side in sides:
            toe_offs = sorted(
                e.time_s for e in walk.events if e.kind is EventKind.TOE_OFF and e.side is side
            )
            study = GaitReconstruction(
                model,
                walk.time_s,
                q[:, columns],
                walk.events,
                settings,
                start_s=toe_offs[0],
                plates=walk.plates,
                source="synthetic template",
            )
            yield f"{body}/{side}", study


def prepare_reconstruction(
    settings: ReconstructionSettings | None = None,
    sides: tuple[Side, ...] = (Side.LEFT, Side.RIGHT),
    solver=None,
    bodies: tuple[str, ...] = tuple(PREPARED_BODIES),
) -> Preparation:
    """Compile the node derivatives of a one-stride reconstruction with ``settings`` (default
    :class:`ReconstructionSettings`) solved by ``solver`` (default: the study's) with compiled
    derivatives, for each template stride of :func:`template_strides` (``bodies`` and
    ``sides``); progress goes to standard error (:func:`humoc.ocp.codegen.report_to_stderr`)."""
    solver = dataclasses.replace(solver or DEFAULT_SOLVER, max_iterations=0)
    started = time.perf_counter()
    before = codegen.compilations
    done = []
    for name, study in template_strides(settings, sides, bodies):
        study.solve(solver, codegen=True)
        done.append(name)
    return Preparation(
        codegen.cache_folder(),
        tuple(done),
        codegen.compilations - before,
        time.perf_counter() - started,
    )

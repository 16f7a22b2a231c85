"""The preparation step: compile a default reconstruction's node derivatives ahead, once for
every subject (:func:`humoc.studies.preparation.prepare_reconstruction`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from humoc.errors import InputError
from humoc.mocap import Side
from humoc.options import choice
from humoc.studies.gait_reconstruction import ReconstructionSettings
from humoc.studies.preparation import PREPARED_BODIES, checked_bodies, prepare_reconstruction
from humoc.workflows.output import Reporter, write_results

NAME = "prepare"


@dataclass(frozen=True)
class PreparationSettings:
    """``sides``: the feet whose toe off starts a template stride; ``bodies``: the DoF sets
    prepared (keys of :data:`~humoc.studies.preparation.PREPARED_BODIES`: ``full``,
    ``trunk``, ``lower``); ``problem``: the reconstruction's settings the libraries are
    compiled for (the study's defaults)."""

    sides: tuple[Side, ...] = (Side.LEFT, Side.RIGHT)
    bodies: tuple[str, ...] = tuple(PREPARED_BODIES)
    problem: ReconstructionSettings = field(default_factory=ReconstructionSettings)

    def __post_init__(self):
        sides = tuple(choice(Side, side, "--side") for side in self.sides)
        if not sides:
            raise InputError("--side", "no side given", "use left, right or both")
        object.__setattr__(self, "sides", sides)
        object.__setattr__(self, "bodies", checked_bodies(self.bodies))


def preparation_folder(out: Path | None, settings: PreparationSettings, reporter: Reporter) -> dict:
    """Fill the code-generation cache (the compiler's progress goes to standard error) and,
    with ``out``, write ``out/results.json``: the cache folder, the strides, the libraries
    compiled now and the seconds it took."""
    reporter.progress("building the template strides (the compiler's progress follows)")
    results = prepare_reconstruction(
        settings.problem, settings.sides, bodies=settings.bodies
    ).to_dict()
    if out is not None:
        write_results(Path(out), NAME, results)
    return results

"""The reconstruction step: whole-stride dynamic reconstruction of a recorded walk (thesis
ch. 5).

Steps: gait events from the trial (plates first); the least-squares optimal control problem of
:mod:`humoc.studies.gait_reconstruction` for each stride, on the scaled model of an IK folder
(the ik step; :func:`reconstruct_trial` runs it first when there is none); its solution as
OpenSim storages (``reconstruction.mot`` in degrees, ``.sto``) and the engine's
``solution.json``; the ground forces against the plates (``grf_validation.csv``, in body
weights); gait parameters (Table 5.5) and residual orbital energies (Table 5.6) of the
reconstructed motion; figures; ``results.json``.
"""

from __future__ import annotations

import enum
import json
import resource
import time
from dataclasses import dataclass, field
from pathlib import Path

from humoc.anthropometry import PROSTHETIC_SHANKS
from humoc.errors import InputError
from humoc.figures import save_figure
from humoc.mocap import detect_gait_events, load_ik_result, load_trial
from humoc.mocap.body_size import check_walking
from humoc.model import (
    PROSTHETIC_RIGID_JOINTS,
    Side,
    joints_without_observed_dofs,
    prosthetic_variant,
    with_rigid_joints,
)
from humoc.ocp.codegen import CACHED
from humoc.options import choice
from humoc.studies.gait_reconstruction import (
    GaitReconstruction,
    ReconstructionResult,
    ReconstructionSettings,
    consecutive_strides,
    files,
    grf_validation,
    reconstruction_events,
    stability_analysis,
    stride_events,
)
from humoc.studies.gait_reconstruction.foot_slip import slip_line
from humoc.studies.gait_reconstruction.opensim import write_opensim_files
from humoc.studies.gait_reconstruction.stages import heel_single_supports
from humoc.workflows.analysis import results_of, write_gait_parameters, write_orbital_energy
from humoc.workflows.ik import IKSettings, ik_folder
from humoc.workflows.output import Reporter, write_results

NAME = "reconstruct"


class EventTiming(enum.StrEnum):
    """Which events time a reconstruction's phase switches.

    ``PLATES``: :func:`reconstruction_events` (plate events, held within 5 ms; the file's own
    events elsewhere; kinematic ones where neither exists). ``KINEMATICS``: the kinematic
    detection alone (no plate or file timing; each switch free within 50 ms of its event), so
    the plates are independent of the timing they are compared with.
    """

    PLATES = "plates"
    KINEMATICS = "kinematics"


def timing_events(trial, timing: EventTiming) -> tuple:
    """The gait events of ``trial`` for ``timing``."""
    if EventTiming(timing) is EventTiming.KINEMATICS:
        return detect_gait_events(trial, method="kinematics")
    return reconstruction_events(trial)


@dataclass(frozen=True)
class ReconstructionStepSettings:
    """Which strides to reconstruct, with which model and problem.

    Attributes:
        problem: the optimal control problem's settings (default
            :class:`ReconstructionSettings`).
        strides: consecutive strides, solved as one problem, or with ``one_by_one`` each on
            its own (``out/stride_<n>`` when > 1).
        start_s: first toe off [s] (default: the stride with the most plate events).
        one_by_one: solve the strides one after another, each on its own.
        marker_map: the trial's label renaming (as in :class:`IKSettings`).
        prosthesis: a key of ``PROSTHETIC_SHANKS``: reconstruct with the prosthetic variant of
            the scaled model on ``prosthesis_side`` (23 DoFs; 25 with ``elbows_free``).
        prosthesis_side: a :class:`~humoc.model.Side` or its value (``"left"``, the
            thesis's, or ``"right"``).
        event_timing: which events time the phase switches (:class:`EventTiming`).

    Raises:
        InputError: fewer than one stride, an unknown prosthesis, side or event timing.
    """

    problem: ReconstructionSettings = field(default_factory=ReconstructionSettings)
    strides: int = 1
    start_s: float | None = None
    one_by_one: bool = False
    marker_map: str | None = None
    prosthesis: str | None = None
    prosthesis_side: Side = Side.LEFT
    elbows_free: bool = False
    event_timing: EventTiming = EventTiming.PLATES

    def __post_init__(self):
        timing = choice(EventTiming, self.event_timing, "--events")
        object.__setattr__(self, "event_timing", timing)
        if self.strides < 1:
            raise InputError("--strides", f"must be at least 1, got {self.strides}")
        if self.prosthesis is not None:
            check_prosthesis(self.prosthesis)
        side = choice(Side, self.prosthesis_side, "--prosthesis-side")
        object.__setattr__(self, "prosthesis_side", side)


def stride_starts(
    events, strides: int, start_s: float | None, one_by_one: bool, source
) -> list[float]:
    """The first toe off [s] of each stride solved on its own (one start for a joint solve).

    Raises:
        InputError: fewer than ``strides`` complete strides from the first.
    """
    first = stride_events(events, start_s, source)
    if strides < 1:
        raise InputError("--strides", f"must be at least 1, got {strides}")
    if not one_by_one:
        consecutive_strides(events, strides, start_s, source)  # enough strides?
        return [first["toe_off_A"].time_s]
    starts = [first["toe_off_A"].time_s]
    for _ in range(strides - 1):
        previous = stride_events(events, starts[-1], source)
        following = stride_events(events, previous["toe_off_A_end"].time_s, source)
        if following["toe_off_A"].time_s <= starts[-1] + 1e-6:
            raise InputError(
                "--strides",
                f"the trial has only {len(starts)} complete stride(s) from {starts[0]:.3f} s",
                "ask for fewer strides",
                source,
            )
        starts.append(following["toe_off_A"].time_s)
    return starts


def check_prosthesis(name: str) -> None:
    """Raises InputError unless ``name`` is a key of ``PROSTHETIC_SHANKS``."""
    if name not in PROSTHETIC_SHANKS:
        raise InputError(
            "--prosthesis",
            f"unknown prosthesis {name!r}",
            "use one of " + ", ".join(sorted(PROSTHETIC_SHANKS)),
        )


def prosthetic_model_and_q(
    model, q, name: str, side: Side | str = Side.LEFT, elbows_free: bool = False
):
    """The prosthetic variant (:func:`humoc.model.prosthetic_variant`) of a scaled gait model
    with the shank ``PROSTHETIC_SHANKS[name]`` on ``side``, and the columns of the IK ``q``
    (n, model.nq) of its remaining DoFs, taken by name.

    Raises:
        InputError: an unknown prosthesis, or a model without one of the variant's DoFs.
    """
    check_prosthesis(name)
    rigid = tuple(j for j in PROSTHETIC_RIGID_JOINTS if not (elbows_free and j == "elbow"))
    variant = prosthetic_variant(model, PROSTHETIC_SHANKS[name], side=side, rigid_joints=rigid)
    return variant, _columns_of(variant, model, q, "--prosthesis")


def observed_model_and_q(model, q, locked_dofs) -> tuple:
    """``model`` with the joints rigid that no marker of the IK saw
    (:func:`humoc.model.joints_without_observed_dofs`: the arms and head of a lower-body
    recording, thesis §5.1), the IK ``q`` columns of its remaining DoFs, and those joints."""
    rigid = joints_without_observed_dofs(model, locked_dofs)
    if not rigid:
        return model, q, ()
    variant = with_rigid_joints(model, rigid)
    return variant, _columns_of(variant, model, q, "ik"), rigid


def _columns_of(variant, model, q, flag: str):
    """The columns of ``q`` (n, model.nq) of ``variant``'s DoFs, by name."""
    missing = [n for n in variant.dof_names if n not in model.dof_names]
    if missing:
        raise InputError(
            flag,
            f"the IK model has no DoF {', '.join(missing)}",
            "use an IK folder of the 34-DoF gait model",
        )
    return q[:, [model.dof_names.index(n) for n in variant.dof_names]]


def write_stride(result: ReconstructionResult, plates, folder: Path) -> dict:
    """Write the files of one solved stride into ``folder`` (created when missing); return its
    ``results.json`` entry (the result's summary, the GRF validation, Table 5.5/5.6 values)."""
    folder.mkdir(parents=True, exist_ok=True)
    files.write_motion(result, folder)
    write_opensim_files(result, folder)
    result.solution.save(folder / "solution.json")
    validation = grf_validation(result, plates)
    files.write_grf_validation(validation, folder / "grf_validation.csv")
    files.write_joint_errors(result, folder / "joint_errors.csv")
    files.write_stages(result, folder / "stages.csv")
    save_figure(files.joint_figure(result), folder, "joint_angles", crop=False)
    save_figure(
        files.ground_force_figure(result, plates, validation.get("plate_assignment", {})),
        folder,
        "ground_forces",
        crop=False,
    )
    analysis, motion = stability_analysis(result, plates)
    write_gait_parameters(analysis, folder / "gait_parameters.csv")
    write_orbital_energy(analysis, folder / "orbital_energy.csv")
    stability = results_of(analysis, motion)
    return {
        **result.summary(),
        "grf_validation": validation,
        "gait_parameters": stability["gait_parameters"],
        "heel_strikes": stability.get("heel_strikes"),
        "unavailable": stability.get("unavailable"),
    }


def reconstruction_folder(
    trial_path: Path,
    ik_path: Path,
    out: Path,
    settings: ReconstructionStepSettings | None = None,
    *,
    forces: Path | None = None,
    reporter: Reporter | None = None,
    solver=None,
    parallel_threads: int = 1,
    codegen: bool | str = CACHED,
) -> dict:
    """Reconstruct the strides of a trial from its IK folder into ``out`` (created when
    missing): the files of the module doc, ``results.json`` last. Returns the results (without
    the header keys of ``results.json``); ``converged`` says whether every stride converged.

    Args:
        trial_path: the walk (.c3d, or .trc with ``forces``): events and plates.
        ik_path: an IK folder of that trial (:func:`humoc.workflows.ik.ik_folder`: the scaled
            model and its joint angles).
        settings: strides, model and problem (default :class:`ReconstructionStepSettings`).
        forces: with a .trc, the ground reactions recorded with it (.mot/.sto).
        solver: the solver of each stride's problem (None: the study's default IPOPT).
        parallel_threads: threads for the node functions of the solve.
        codegen: True compiles the node derivatives to C (cached) for the solve; ``"cached"``
            (default) uses them where the cache holds every one the solve needs (after
            ``humoc prepare``), CasADi's otherwise; False never.
    Raises:
        InputError: an unreadable trial or IK folder, missing or out-of-order events, too
            few strides, an unknown prosthesis.
    """
    reporter = reporter or Reporter(echo=False)
    step = settings or ReconstructionStepSettings()
    problem = step.problem
    marker_map, prosthesis = step.marker_map, step.prosthesis
    prosthesis_side, elbows_free = step.prosthesis_side, step.elbows_free
    strides, start_s, one_by_one = step.strides, step.start_s, step.one_by_one
    out.mkdir(parents=True, exist_ok=True)
    trial = load_trial(trial_path, marker_map, forces)
    ik = load_ik_result(ik_path)
    model, ik_q = ik.model, ik.result.q
    if prosthesis is not None:
        model, ik_q = prosthetic_model_and_q(model, ik_q, prosthesis, prosthesis_side, elbows_free)
        reporter.progress(f"prosthetic model: {'; '.join(model.notes[-2:])}, {model.nq} DoFs")
    model, ik_q, unobserved = observed_model_and_q(model, ik_q, ik.result.locked_dofs)
    if unobserved:
        reporter.progress(
            f"joints no marker sees made rigid: {', '.join(unobserved)} ({model.nq} DoFs)"
        )
    events = timing_events(trial, step.event_timing)
    starts = stride_starts(events, strides, start_s, one_by_one, trial.source)
    joint = 1 if one_by_one else strides
    entries, converged = [], True
    for index, start in enumerate(starts):
        started = time.perf_counter()
        study = GaitReconstruction.from_trial(
            trial,
            ik,
            problem,
            start_s=start,
            strides=joint,
            model=model,
            ik_q=ik_q,
            events=events,
        )
        label = f"strides 1-{joint}" if joint > 1 else f"stride {index + 1}"
        reporter.progress(f"{label}: {slip_line(study.ik_contact_slip)}")
        for side, begin, end in heel_single_supports(study.stages):
            reporter.progress(
                f"{label}: the {side} foot stands on its heel alone {begin:.3f}-{end:.3f} s"
                " (the IK's forefoot reaches the floor after the other foot's toe off)"
            )
        reporter.progress(
            f"{label}: {study.start_s:.3f}-{study.end_s:.3f}"
            f" s, {len(study.stages)} phases ({problem.sequence}, forefoot"
            f" {problem.forefoot_contact}), solving ..."
        )
        result = study.solve(
            solver,
            progress=reporter.solver_progress(every_s=2.0),
            parallel_threads=parallel_threads,
            codegen=codegen,
        )
        folder = out if len(starts) == 1 else out / f"stride_{index + 1}"
        entry = write_stride(result, trial.force_plates, folder)
        entry["wall_s"] = time.perf_counter() - started
        entry["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        entry["folder"] = str(folder.relative_to(out)) if folder != out else "."
        entries.append(entry)
        converged &= result.converged
        state = "converged" if result.converged else f"NOT CONVERGED ({result.solution.status})"
        validation = entry["grf_validation"]
        vertical = (
            ", ".join(
                f"{foot} r {r:.3f} RMSE {100 * validation['vertical_rmse_bw'][foot]:.1f}% BW"
                for foot, r in validation["vertical_r"].items()
            )
            if validation.get("available")
            else f"no GRF validation ({validation.get('reason')})"
        )
        reporter.result(
            f"{label}: {state}, {result.solution.iterations} iterations, "
            f"{entry['wall_s']:.1f} s; joint RMS {entry['joint_rms_deg']:.2f} deg, max defect "
            f"{entry['max_defect']:.1e}; {vertical}"
        )
    results = {
        "trial": trial.source,
        "ik": str(ik_path),
        "model_dofs": model.nq,
        "prosthesis": None
        if prosthesis is None
        else {"name": prosthesis, "side": prosthesis_side, "elbows_free": elbows_free},
        "rigid_unobserved_joints": list(unobserved),
        "event_timing": step.event_timing.value,
        "ik_markers_dropped": list(ik.result.excluded_markers),
        "ik_bound_warnings": ik.result.bound_warnings(),
        **entries[0],
    }
    if len(entries) > 1:
        results["strides"] = entries
        results["converged"] = converged
    ik_results = Path(ik_path) / "results.json"
    if ik_results.is_file():  # where the mass and height came from, the marker set used
        ik_summary = json.loads(ik_results.read_text())
        results["body"] = ik_summary.get("body")
        results["marker_set"] = ik_summary.get("marker_set")
    path = write_results(out, NAME, results)
    reporter.progress(f"wrote {path}")
    return results


def reconstruct_trial(
    trial_path: Path,
    out: Path,
    settings: ReconstructionStepSettings | None = None,
    *,
    ik_path: Path | None = None,
    static: Path | None = None,
    ik_settings: IKSettings | None = None,
    forces: Path | None = None,
    reporter: Reporter | None = None,
    solver=None,
    parallel_threads: int = 1,
    codegen: bool | str = CACHED,
) -> dict:
    """:func:`reconstruction_folder` of a trial, with the inverse kinematics into ``out/ik``
    first when no IK folder ``ik_path`` is given (``ik_settings``, the static trial
    ``static``; the marker map of ``settings``); ``solver``, ``parallel_threads`` and
    ``codegen`` (as for :func:`reconstruction_folder`) are the solve's runtime options. The
    trial is read first, so that a bad trial is refused before the inverse kinematics runs.

    Raises:
        InputError: as :func:`reconstruction_folder` and :func:`humoc.workflows.ik.ik_folder`.
    """
    settings = settings or ReconstructionStepSettings()
    check_walking(load_trial(trial_path, settings.marker_map, forces))  # refused before the IK
    if ik_path is None:
        ik_settings = ik_settings or IKSettings(marker_map=settings.marker_map, joint_range="gait")
        ik_path = out / "ik"
        ik_folder(trial_path, ik_path, ik_settings, static=static, forces=forces, reporter=reporter)
    return reconstruction_folder(
        trial_path,
        ik_path,
        out,
        settings,
        forces=forces,
        reporter=reporter,
        solver=solver,
        parallel_threads=parallel_threads,
        codegen=codegen,
    )

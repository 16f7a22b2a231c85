"""The inverse-kinematics step: scale the gait model to a subject and fit its joint angles to
a recording.

Steps: read the trial (and the static trial) with its marker set; find the body mass and
height (given, in the file, from the plates or the markers:
:func:`humoc.mocap.body_size.body_size`); scale the 34-DoF model from the static trial (or
from a frame of the walk when there is none: :func:`humoc.mocap.scaling.scale_model_from_walk`);
fill short gaps and low-pass the markers; inverse kinematics of every frame; gait events from
the force plates and the kinematics, compared with the file's; write the IK folder
(:mod:`humoc.mocap.ik_files`: ``ik.mot`` in degrees, residuals in m, ``model.bioMod``,
``model.osim``), the fitted markers as ``markers.trc`` with ``ik_setup.xml``, OpenSim's IK
of the same problem (:mod:`humoc.mocap.ik_setup`), ``events.csv`` (times in s) and
``results.json``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Literal

import numpy as np

from humoc.anthropometry.subject import Sex, parse_sex
from humoc.errors import InputError
from humoc.mocap import (
    PLUG_IN_GAIT,
    compare_with_file_events,
    detect_gait_events,
    fill_gaps,
    load_trial,
    low_pass,
)
from humoc.mocap.body_size import body_size
from humoc.mocap.ik_files import OSIM_FILE, write_ik_folder
from humoc.mocap.ik_robust import DEFAULT_ROBUST
from humoc.mocap.ik_setup import SETUP_FILE, effective_marker_weights, write_ik_setup
from humoc.mocap.inverse_kinematics import (
    NEUTRAL_WEIGHT_M_PER_RAD,
    InverseKinematics,
    InverseKinematicsResult,
    JointRange,
    absent_marker_weights,
    lower_body_weights,
    tight_gait_bounds,
    window,
)
from humoc.mocap.loading import loading_notes
from humoc.mocap.scaling import scale_model, scale_model_from_walk, sex_note, subject_of
from humoc.mocap.trc_writer import write_trc
from humoc.model import DofKind, build_gait_model
from humoc.options import choice
from humoc.workflows.output import Reporter, write_results

NAME = "ik"
EVENTS_FILE = "events.csv"
#: The markers the IK fitted (gaps filled, filtered), for OpenSim's IK with model.osim.
TRC_FILE = "markers.trc"
#: Frames from which the normal equations are compiled to C (the compilation costs seconds,
#: so it pays off on long trials only).
COMPILE_FROM_FRAMES = 5000


class IKBody(StrEnum):
    """Which markers the inverse kinematics fits: ``LOWER``: arm and head markers weighted out
    and those joints held; ``FULL``: all; ``AUTO``: lower when the trial lacks Plug-in-Gait's
    upper-body markers."""

    AUTO = "auto"
    FULL = "full"
    LOWER = "lower"


#: The IK step's joint range besides the :class:`JointRange` members: gait, widened to
#: anatomical where the gait bounds hold the motion (:func:`tight_gait_bounds`).
AUTO_RANGE = "auto"


def parse_frames(text: str | None) -> slice | None:
    """A ``START:STOP`` frame window (either end may be empty) as a slice; None for none.

    Raises:
        InputError: text that is not ``START:STOP`` with integer ends.
    """
    if not text:
        return None
    try:
        start, stop = (int(v) if v else None for v in text.split(":"))
    except ValueError:
        raise InputError("--frames", f"{text!r} is not START:STOP", "e.g. --frames 0:100") from None
    return slice(start, stop)


@dataclass(frozen=True)
class IKSettings:
    """Subject, markers and filtering of the inverse kinematics.

    Attributes:
        mass_kg: body mass [kg] (default: the file's, else what the plates weigh).
        height_m: body height [m] (default: the file's, else from the markers).
        sex: ``"female"``, ``"male"`` or ``"unspecified"``: which de Leva table scales
            the segment masses; None takes the file's, else unspecified (the mean of the
            two tables, reported).
        marker_map: a marker set (a bundled set's name or a JSON definition,
            :mod:`humoc.mocap.marker_definitions`), or a JSON/CSV file renaming the trial's
            labels, or a bundled map's name; None recognises the set from the labels.
        joint_range: a :class:`JointRange` or its value, ``"gait"`` (Table B.1 bounds) or
            ``"anatomical"`` (wider, sit-to-stand), or ``"auto"`` (:data:`AUTO_RANGE`): gait,
            then anatomical when a hip or knee flexion or the trunk tilt sits at a gait bound
            the anatomical range widens in more than 20 % of the frames
            (:func:`humoc.mocap.inverse_kinematics.tight_gait_bounds`).
        body: an :class:`IKBody` or its value (``"auto"``, ``"full"``, ``"lower"``).
        cutoff_hz: marker low-pass cut-off [Hz] (0: no filtering).
        frames: a window of frames only (None: all).

    Raises:
        InputError: an unknown ``joint_range`` or ``body``, a negative cut-off.
    """

    mass_kg: float | None = None
    height_m: float | None = None
    sex: str | None = None
    marker_map: str | None = None
    joint_range: JointRange | Literal["auto"] = AUTO_RANGE
    body: IKBody = IKBody.AUTO
    cutoff_hz: float = 6.0
    frames: slice | None = None

    def __post_init__(self):
        joint_range = choice(JointRange, self.joint_range, "--range", also=(AUTO_RANGE,))
        object.__setattr__(self, "joint_range", joint_range)
        object.__setattr__(self, "body", choice(IKBody, self.body, "--body"))
        if self.sex is not None:
            object.__setattr__(self, "sex", str(parse_sex(self.sex, "--sex")))
        if not self.cutoff_hz >= 0:
            raise InputError("--cutoff", f"must be 0 or positive, got {self.cutoff_hz}")


def ik_folder(
    trial_path: Path,
    out: Path,
    settings: IKSettings | None = None,
    *,
    static: Path | None = None,
    forces: Path | None = None,
    reporter: Reporter | None = None,
) -> dict:
    """Scale, fit and write the IK folder of one trial into ``out`` (created when missing).

    The steps of the module doc, with the static trial ``static`` (.c3d or .trc) scaling the
    model when given, and ``forces`` the ground reactions of a .trc trial; ``results.json`` is
    written last, so a folder without it is incomplete.
    Returns the results (without the header keys of ``results.json``).

    Raises:
        InputError: an unreadable trial, a missing subject mass, height or sex, missing
            markers.
    """
    settings = settings or IKSettings()
    reporter = reporter or Reporter(echo=False)
    mass_kg, height_m, sex = settings.mass_kg, settings.height_m, settings.sex
    marker_map, joint_range, body = settings.marker_map, settings.joint_range, settings.body
    cutoff_hz, frames = settings.cutoff_hz, settings.frames
    trial = load_trial(trial_path, marker_map, forces)
    static_trial = None if static is None else load_trial(static, marker_map)
    size = body_size(trial, static_trial, mass_kg, height_m)
    for line in [*loading_notes(trial), *loading_notes(static_trial), size.describe()]:
        reporter.progress(line)
    note = size.mass_note()
    if note:
        reporter.result(f"warning: {note}")
    mass_kg, height_m = size.mass_kg, size.height_m
    absent = absent_marker_weights(trial.markers)
    recorded = [label for label in trial.markers.labels if label not in absent]
    lower = body is IKBody.LOWER or (
        body is IKBody.AUTO
        and any(
            entry not in PLUG_IN_GAIT.lower_body_required
            for entry in PLUG_IN_GAIT.missing(recorded, full_body=True)
        )
    )
    subject = subject_of(static_trial or trial, mass_kg, height_m, sex or trial.sex)
    unspecified = sex_note(subject)
    if unspecified:
        reporter.result(f"warning: {unspecified}")
    weights = lower_body_weights(build_gait_model(subject)) if lower else None
    reporter.progress(f"scaling from {static or 'the walk (no static trial)'} ...")
    scale = scale_model if static_trial is not None else scale_model_from_walk
    scaling = scale(
        static_trial or trial,
        mass_kg=subject.mass_kg,
        height_m=subject.height_m,
        sex=subject.sex,
        weights=weights,
    )
    model = scaling.model
    set_weights = {} if trial.marker_set is None else dict(trial.marker_set.weights)
    weights = {**set_weights, **absent, **(lower_body_weights(model) if lower else {})}

    markers = fill_gaps(trial.markers)
    if cutoff_hz > 0:
        markers = low_pass(markers, cutoff_hz)
    if frames is not None:
        markers = window(markers, frames)
    requested = joint_range
    joint_range = JointRange.GAIT if joint_range == AUTO_RANGE else joint_range

    def fit(bounds: JointRange) -> tuple[InverseKinematics, InverseKinematicsResult]:
        solver = InverseKinematics(
            model,
            markers.labels,
            weights=weights,
            joint_range=bounds,
            source=trial.source,
            compile=markers.n_frames >= COMPILE_FROM_FRAMES,
        )
        reporter.progress(
            f"inverse kinematics: {markers.n_frames} frames, {len(solver.marker_names)} markers ..."
        )
        return solver, solver.solve(markers, robust=DEFAULT_ROBUST)

    solver, result = fit(joint_range)
    widened = tight_gait_bounds(result, model) if requested == AUTO_RANGE else {}
    if widened:
        reporter.result(
            "joint range: anatomical, the gait bounds hold "
            + ", ".join(f"{n} in {100 * f:.0f} %" for n, f in widened.items())
            + " of the frames; solving again"
        )
        joint_range = JointRange.ANATOMICAL
        solver, result = fit(joint_range)
    for verdict in result.robust.markers if result.robust else ():
        reporter.result(f"warning: marker {verdict.describe()}")
    for name, fraction in result.bound_warnings().items():
        reporter.result(f"warning: {name} at a bound in {100 * fraction:.0f} % of the frames")
    out.mkdir(parents=True, exist_ok=True)
    write_ik_folder(out, result, model, clamp=_joint_bounds(solver))
    fitted = markers.without(result.excluded_markers)
    write_trc(out / TRC_FILE, fitted)
    _write_opensim_setup(out, result, solver, fitted.labels)

    detected = detect_gait_events(trial)
    comparisons = compare_with_file_events(detected, trial.events)
    events = [
        {
            "kind": str(c.detected.kind),
            "side": str(c.detected.side),
            "time_s": c.detected.time_s,
            "source": c.detected.source,
            "file_time_s": c.file_time_s,
            "difference_s": c.difference_s,
        }
        for c in comparisons
    ]
    with open(out / EVENTS_FILE, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(events[0]) if events else ["kind"])
        writer.writeheader()
        writer.writerows(
            {k: ("" if v is None else v) for k, v in event.items()} for event in events
        )

    from_static = scaling if static_trial is not None else None
    summary = _summary(result, model, solver, joint_range, trial, from_static, events, lower)
    summary["walk_scaling"] = None if from_static is not None else scaling.to_dict()
    summary["joint_range_requested"] = requested
    if widened:
        summary["joint_range_widened_for"] = widened
    summary["body"] = size.to_dict()
    summary["body"]["sex"] = str(subject.sex)
    summary["body"]["sex_source"] = (
        "given" if sex else "file" if subject.sex is not Sex.UNSPECIFIED else "unspecified"
    )
    summary["marker_set"] = None if trial.marker_set is None else trial.marker_set.to_dict()
    summary["loading_notes"] = loading_notes(trial) + loading_notes(static_trial)
    path = write_results(out, NAME, summary)
    reporter.result(
        f"{result.n_frames} frames at {result.frames_per_second:.0f} frames/s; marker residual "
        f"mean {summary['marker_mean_residual_m'] * 100:.2f} cm, RMS "
        f"{summary['marker_rms_m'] * 100:.2f} cm; {len(events)} events"
    )
    reporter.progress(f"wrote {path}")
    return summary


def _joint_bounds(solver: InverseKinematics) -> dict[str, tuple[float, float]]:
    """The IK's bounds of the joint DoFs (not the free pelvis), by DoF name."""
    root = set(solver.root_dofs.tolist())
    return {
        name: (float(solver.bounds[k, 0]), float(solver.bounds[k, 1]))
        for k, name in enumerate(solver.model.dof_names)
        if k not in root
    }


def _write_opensim_setup(out: Path, result, solver: InverseKinematics, labels) -> Path:
    """``ik_setup.xml``: OpenSim's IK of the problem the IK solved (:mod:`humoc.mocap.ik_setup`)
    on ``markers.trc`` with ``model.osim``; the model's markers in the TRC that the IK did not
    fit are written with their task off."""
    base = dict(zip(solver.marker_names, solver.weights, strict=True))
    weights = effective_marker_weights(result, base)
    names = {m.name for m in solver.model.tree.markers}
    weights.update({label: 0.0 for label in labels if label in names and label not in weights})
    return write_ik_setup(
        out / SETUP_FILE,
        weights,
        list(_joint_bounds(solver)),
        NEUTRAL_WEIGHT_M_PER_RAD,
        (float(result.time_s[0]), float(result.time_s[-1])),
        model_file=OSIM_FILE,
        marker_file=TRC_FILE,
    )


def _summary(result, model, solver, joint_range, trial, scaling, events, lower) -> dict:
    finite = np.isfinite(result.q).all(axis=1)
    q = result.q[finite]
    steps = np.abs(np.diff(q, axis=0))
    rotations = [k for k, d in enumerate(model.tree.dofs) if d.kind is DofKind.ROTATION]
    largest = steps[:, rotations].max(axis=0) if len(steps) else np.zeros(len(rotations))
    return {
        "trial": trial.source,
        "frames": result.n_frames,
        "time_s": [float(result.time_s[0]), float(result.time_s[-1])],
        "frames_per_second": result.frames_per_second,
        "compiled": solver.kinematics.compiled,
        "marker_rms_m": float(np.nanmean(result.rms_m)),
        "marker_mean_residual_m": result.mean_residual_m,
        "markers": list(result.marker_names),
        "marker_residuals_m": result.marker_statistics(),
        "joint_range": joint_range,
        "lower_body_only": lower,
        "locked_dofs": list(result.locked_dofs),
        "fraction_at_bound": dict(result.fraction_at_bound),
        "bound_warnings": result.bound_warnings(),
        "robust": None if result.robust is None else result.robust.to_dict(),
        "markers_dropped": list(result.excluded_markers),
        "markers_down_weighted": [] if result.robust is None else list(result.robust.down_weighted),
        "largest_frame_step_rad": {
            model.dof_names[k]: float(v) for k, v in zip(rotations, largest, strict=True)
        },
        "events": events,
        "frame_conversion": None if trial.frame is None else trial.frame.to_dict(),
        "model": {
            "kind": str(model.kind),
            "subject": model.subject.to_dict(),
            "n_dof": model.nq,
            "dof_names": list(model.dof_names),
            "n_markers": len(model.tree.markers),
            "total_mass_kg": model.tree.total_mass_kg,
            "biomod": "model.bioMod",
            "notes": list(model.notes),
        },
        "scaling": None if scaling is None else scaling.to_dict(),
    }

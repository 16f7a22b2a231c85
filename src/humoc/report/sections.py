"""Report sections, one builder per ``results.json`` command.

A builder takes a :class:`ResultFolder` and returns a list of ``(anchor, title, html)``
sections. :data:`SECTION_BUILDERS` maps a command to its builder; a command without one gets
a short note. Every builder reads only the files its command writes and says, in a note, what
it could not show.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from humoc.anthropometry import Subject
from humoc.errors import InputError
from humoc.mocap import load_ik_result, load_trial, read_storage
from humoc.model import build_sts_model
from humoc.report import html
from humoc.report.animation import marker_cloud, stick_figure, with_markers

Section = tuple[str, str, str]
_SIDE_COLOURS = {"left": "tab:green", "right": "tab:red"}


@dataclass(frozen=True)
class ResultFolder:
    """A folder holding a ``results.json`` (its ``command`` key names what wrote it)."""

    path: Path
    results: dict

    @property
    def command(self) -> str:
        return str(self.results.get("command", "unknown"))

    @property
    def anchor(self) -> str:
        return "".join(c if c.isalnum() else "-" for c in f"{self.command}-{self.path.name}")


def _resolve(recorded: str | None, folder: Path) -> Path | None:
    if not recorded:
        return None
    for candidate in (Path(recorded), folder / recorded, folder.parent / recorded):
        if candidate.exists():
            return candidate
    return None


def _read_csv(path: Path) -> tuple[list[str], list[list]]:
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    if not rows:
        return [], []

    def value(text: str):
        try:
            return float(text)
        except ValueError:
            return text

    return rows[0], [[value(v) for v in row] for row in rows[1:]]


def _figure_or_note(folder: Path, stem: str, alt: str) -> str:
    path = folder / f"{stem}.png"
    if path.is_file():
        return f"<h3>{html.escape(alt)}</h3>" + html.image_file(path, alt)
    return html.note(f"{stem}.png not found in {folder}")


# --- ik ------------------------------------------------------------------------------------

#: Joint-angle panels: (title, [(dof, label)]).
GAIT_PANELS = (
    ("Pelvis", [("pelvis_rotY", "tilt"), ("pelvis_rotX", "roll"), ("pelvis_rotZ", "yaw")]),
    ("Hip flexion (-) / extension (+)", [("hip_left_rotY", "left"), ("hip_right_rotY", "right")]),
    ("Hip adduction / abduction", [("hip_left_rotX", "left"), ("hip_right_rotX", "right")]),
    ("Knee flexion", [("knee_left_rotY", "left"), ("knee_right_rotY", "right")]),
    (
        "Ankle plantar (+) / dorsal flexion",
        [("ankle_left_rotY", "left"), ("ankle_right_rotY", "right")],
    ),
    (
        "Trunk",
        [
            ("middle_trunk_rotY", "tilt"),
            ("middle_trunk_rotX", "roll"),
            ("middle_trunk_rotZ", "yaw"),
        ],
    ),
    (
        "Shoulder flexion (-) / extension (+)",
        [("shoulder_left_rotY", "left"), ("shoulder_right_rotY", "right")],
    ),
    ("Elbow", [("elbow_left_rotY", "left"), ("elbow_right_rotY", "right")]),
    ("Head", [("head_rotY", "tilt"), ("head_rotX", "roll"), ("head_rotZ", "yaw")]),
)


def joint_figure(
    time_s, columns: dict[str, np.ndarray], panels, unit: str, events=(), reference=None
) -> Figure:
    """A grid of panels of named columns over time; heel strikes as vertical lines.

    ``reference``: an optional ``(time_s, columns)`` drawn dashed in the same colours and
    labelled "IK" (the inverse kinematics beside a reconstruction)."""
    panels = [(t, [(d, lab) for d, lab in entries if d in columns]) for t, entries in panels]
    panels = [(t, entries) for t, entries in panels if entries]
    n_cols = 3
    n_rows = max(1, -(-len(panels) // n_cols))
    figure = Figure(figsize=(12, 2.6 * n_rows))
    for k, (title, entries) in enumerate(panels):
        axes = figure.add_subplot(n_rows, n_cols, k + 1)
        for n, (dof, label) in enumerate(entries):
            colour = _SIDE_COLOURS.get(label) or f"C{n}"
            axes.plot(time_s, columns[dof], label=label, color=colour, lw=1.3)
            if reference is not None and dof in reference[1]:
                axes.plot(
                    reference[0],
                    reference[1][dof],
                    "--",
                    color=colour,
                    lw=0.9,
                    label=f"{label}, IK",
                )
        for event in events:
            if event.get("kind") == "heel_strike":
                axes.axvline(
                    event["time_s"], color=_SIDE_COLOURS.get(event["side"]), lw=0.6, ls=":"
                )
        axes.set_title(title, fontsize=9)
        axes.set_ylabel(unit, fontsize=8)
        axes.tick_params(labelsize=7)
        axes.legend(fontsize=7, loc="best")
    figure.supxlabel("time [s]", fontsize=9)
    figure.tight_layout()
    return figure


def _plates_figure(plates, events=()) -> Figure:
    figure = Figure(figsize=(12, 3.2))
    for k, (component, title) in enumerate(((2, "vertical"), (0, "anterior-posterior"))):
        axes = figure.add_subplot(1, 2, k + 1)
        for plate in plates:
            axes.plot(plate.time_s, plate.force_n[:, component], lw=1.1, label=plate.name)
        axes.set_title(f"Measured ground reaction, {title} [N]", fontsize=9)
        axes.set_xlabel("time [s]", fontsize=8)
        axes.tick_params(labelsize=7)
        axes.legend(fontsize=7)
    figure.tight_layout()
    return figure


def ik_sections(folder: ResultFolder) -> list[Section]:
    r = folder.results
    rows = [
        ("trial", r.get("trial")),
        ("frames", r.get("frames")),
        ("time span [s]", " to ".join(f"{t:.3f}" for t in r.get("time_s", []))),
        ("frames per second", r.get("frames_per_second")),
        ("compiled normal equations", r.get("compiled")),
        ("mean per-frame marker RMS [cm]", 100 * r.get("marker_rms_m", float("nan"))),
        ("mean marker residual [cm]", 100 * r.get("marker_mean_residual_m", float("nan"))),
        ("joint range", r.get("joint_range")),
        ("lower body only", r.get("lower_body_only")),
        ("locked DoFs", ", ".join(r.get("locked_dofs", [])) or "none"),
    ]
    scaling = r.get("scaling")
    if scaling:
        rows.append(("static-trial marker RMS [cm]", 100 * scaling.get("static_marker_rms_m", 0)))
    model = r.get("model") or {}
    rows.append(("model", f"{model.get('kind', '?')}, {model.get('n_dof', '?')} DoFs"))
    body = html.table(["inverse kinematics", "value"], rows)
    at_bound = r.get("fraction_at_bound") or {}
    if at_bound:
        body += html.table(
            ["DoF at a bound", "fraction of frames"],
            sorted(at_bound.items(), key=lambda kv: -kv[1]),
        )
    events = r.get("events") or []
    if events:
        body += "<h3>Gait events</h3>" + html.table(
            ["kind", "side", "time [s]", "source", "file time [s]", "difference [s]"],
            [
                (
                    e["kind"],
                    e["side"],
                    e["time_s"],
                    e["source"],
                    e.get("file_time_s"),
                    e.get("difference_s"),
                )
                for e in events
            ],
        )
    residuals = r.get("marker_residuals_m") or {}
    marker_table = html.table(
        ["marker", "mean [mm]", "SD [mm]", "max [mm]", "present"],
        [
            (m, 1000 * v["mean_m"], 1000 * v["sd_m"], 1000 * v["max_m"], v.get("present"))
            for m, v in sorted(residuals.items(), key=lambda kv: -(kv[1]["mean_m"] or 0))
        ],
    )
    sections = [(folder.anchor, f"Inverse kinematics ({folder.path.name})", body)]
    try:
        ik = load_ik_result(folder.path)
    except InputError as error:
        sections.append((folder.anchor + "-angles", "Joint angles", html.note(str(error))))
        return sections
    result, model_obj = ik.result, ik.model
    time_s = result.time_s
    degrees = {}
    for k, dof in enumerate(model_obj.tree.dofs):
        if dof.kind.value == "rotation":
            degrees[dof.name] = np.degrees(result.q[:, k])
    step = np.gradient(time_s) if time_s.size > 1 else np.ones(1)
    velocities = {name: np.gradient(v) / step for name, v in degrees.items()}
    angles = html.figure_image(
        joint_figure(time_s, degrees, GAIT_PANELS, "deg", events), "joint angles"
    )
    speeds = html.figure_image(
        joint_figure(time_s, velocities, GAIT_PANELS, "deg/s", events), "joint velocities"
    )
    sections.append(
        (
            folder.anchor + "-angles",
            "Joint angles and velocities",
            "<h3>Joint angles</h3>"
            + angles
            + "<h3>Joint velocities (central differences of the angles)</h3>"
            + speeds
            + html.note(
                "Joint torques need the ground reactions in a dynamic reconstruction "
                "(humoc reconstruct); inverse kinematics alone gives none."
            ),
        )
    )
    data = stick_figure(model_obj, time_s, result.q)
    trial_path = _resolve(r.get("trial"), folder.path)
    trial = None
    if trial_path is not None and trial_path.is_file():
        try:
            trial = load_trial(trial_path)
        except InputError:
            trial = None
    caption = "Model segments (joint centres) from ik.mot."
    if trial is not None:
        data = with_markers(
            data, trial.markers.labels, trial.markers.time_s, trial.markers.positions_m
        )
        caption += " Orange dots: the measured markers."
    motion = html.player(folder.anchor + "-motion", data, caption)
    sections.append((folder.anchor + "-motion", "Motion (3D stick figure)", motion))
    forces = html.note(
        "Reconstructed ground reactions come from humoc reconstruct; none in this folder."
    )
    if trial is not None and trial.force_plates:
        forces = html.figure_image(_plates_figure(trial.force_plates), "ground reactions") + forces
    elif trial is None:
        forces = (
            html.note("The trial of this IK folder was not found: no measured forces.") + forces
        )
    sections.append((folder.anchor + "-forces", "Ground reaction forces", forces))
    sections.append(
        (folder.anchor + "-markers", "Marker residuals (Tables 5.1/5.2 layout)", marker_table)
    )
    return sections


# --- analyze -------------------------------------------------------------------------------

GAIT_PARAMETERS = (
    ("step_length_m", "Step length", "m"),
    ("step_width_m", "Step width", "m"),
    ("step_duration_s", "Step duration", "s"),
    ("single_support_s", "Single support", "s"),
    ("double_support_s", "Double support", "s"),
    ("stance_fraction", "Stance", "fraction"),
    ("swing_fraction", "Swing", "fraction"),
    ("front_foot_outreach_m", "Front-foot outreach", "m"),
    ("rear_foot_outreach_m", "Rear-foot outreach", "m"),
    ("n_steps", "Steps", ""),
)


def analyze_sections(folder: ResultFolder) -> list[Section]:
    r = folder.results
    info = r.get("input") or {}
    plates = ", ".join(
        f"{k}: {v or 'unassigned'}" for k, v in (info.get("force_plates") or {}).items()
    )
    body = html.table(
        ["analysis input", "value"],
        [
            ("motion", info.get("motion")),
            ("COM source", info.get("com_source")),
            ("mass [kg]", info.get("mass_kg")),
            ("samples", info.get("n_samples")),
            ("events", info.get("n_events")),
            ("force plates", plates or "none"),
            ("post-impact state", info.get("post_impact")),
            ("pendulum base", info.get("pendulum_base")),
        ],
    )
    stability = r.get("stability") or {}
    stats = [
        (name, s.get("min"), s.get("mean"), s.get("max"))
        for name, s in stability.items()
        if isinstance(s, dict)
    ]
    if stats:
        body += html.table(["measure", "min", "mean", "max"], stats)
    for measure, reason in (r.get("unavailable") or {}).items():
        body += html.note(f"not computed: {measure}: {reason}")
    for text in r.get("notes") or []:
        body += html.note(text)
    sections = [(folder.anchor, f"Stability analysis ({folder.path.name})", body)]

    gait = r.get("gait_parameters")
    if gait:
        rows = [
            ("Gait velocity", "m/s", gait.get("gait_velocity_m_s"), gait.get("gait_velocity_m_s"))
        ]
        for key, label, unit in GAIT_PARAMETERS:
            rows.append(
                (label, unit, (gait.get("left") or {}).get(key), (gait.get("right") or {}).get(key))
            )
        table = html.table(["gait parameter", "unit", "left", "right"], rows)
    else:
        table = html.note("No gait parameters: the motion has too few gait events.")
    sections.append((folder.anchor + "-gait", "Gait parameters (Table 5.5)", table))

    strikes = r.get("heel_strikes") or []
    if strikes:
        rows = []
        for hs in strikes:
            before = hs.get("energy_before_m2_s2") or [None, None]
            after = hs.get("energy_after_m2_s2") or [None, None]
            loss = hs.get("energy_loss_m2_s2") or [None, None]
            rows.append((hs["side"], hs["time_s"], *before, *after, *loss))
        energies = (
            html.table(
                [
                    "heel strike",
                    "time [s]",
                    "E before x",
                    "E before y",
                    "E after x",
                    "E after y",
                    "loss x",
                    "loss y",
                ],
                rows,
            )
            + '<p class="small">Residual orbital energies [m^2/s^2] at each heel strike.</p>'
        )
    else:
        energies = html.note("No heel strikes: no residual orbital energies.")
    sections.append((folder.anchor + "-energy", "Residual orbital energies (Table 5.6)", energies))
    figures = (
        _figure_or_note(
            folder.path,
            "footprints_capture_point",
            "Footprints, capture point and gCOM (Fig. 5.15)",
        )
        + _figure_or_note(folder.path, "orbital_energy", "Orbital energy (Fig. 5.17)")
        + _figure_or_note(folder.path, "com_velocity", "COM velocity")
    )
    sections.append((folder.anchor + "-figures", "Stability figures", figures))
    motion = _resolve(info.get("motion"), folder.path)
    if motion is not None and motion.is_file():  # a trial, not an IK folder: its markers
        try:
            trial = load_trial(motion)
        except InputError as error:
            player = html.note(f"no animation: {error}")
        else:
            data = marker_cloud(
                trial.markers.labels, trial.markers.time_s, trial.markers.positions_m
            )
            player = html.player(folder.anchor + "-motion", data, "The trial's markers.")
        sections.append((folder.anchor + "-motion", "Motion (markers)", player))
    return sections


# --- sts -----------------------------------------------------------------------------------


def _sts_motion(case_folder: Path, subject: dict):
    """(model, time, q) of one sit-to-stand case from its sts.mot and subject."""
    model = build_sts_model(
        Subject(
            subject["sex"],
            subject["height_m"],
            subject["mass_kg"],
            subject.get("age_group", "elderly"),
            subject.get("name", ""),
        )
    )
    storage = read_storage(case_folder / "sts.mot")
    q = np.zeros((storage.time_s.size, model.nq))
    for k, dof in enumerate(model.tree.dofs):
        column = storage.columns.get(dof.name, storage.columns.get(dof.name.removesuffix("_rotY")))
        if column is None:
            raise InputError("sts.mot", f"no column for {dof.name}", "", str(case_folder))
        q[:, k] = np.radians(column) if dof.kind.value == "rotation" else column
    return model, storage.time_s, q


def _velocity_figure(cases: list[tuple[str, Path]]) -> Figure | None:
    series = []
    for name, case_folder in cases:
        path = case_folder / "motion.csv"
        if path.is_file():
            header, rows = _read_csv(path)
            series.append((name, header, rows))
    if not series:
        return None
    columns = [c for c in series[0][1] if c.endswith("_deg_s")]
    n_cols = 4
    n_rows = max(1, -(-len(columns) // n_cols))
    figure = Figure(figsize=(12, 2.4 * n_rows))
    for k, column in enumerate(columns):
        axes = figure.add_subplot(n_rows, n_cols, k + 1)
        for name, header, rows in series:
            t = [row[header.index("time_s")] for row in rows]
            axes.plot(t, [row[header.index(column)] for row in rows], lw=1.1, label=name)
        axes.set_title(column.removesuffix("_deg_s"), fontsize=9)
        axes.tick_params(labelsize=7)
        if k == 0:
            axes.legend(fontsize=7)
    figure.supylabel("joint velocity [deg/s]", fontsize=9)
    figure.supxlabel("time [s]", fontsize=9)
    figure.tight_layout()
    return figure


def sts_sections(folder: ResultFolder) -> list[Section]:
    r = folder.results
    cases = r.get("cases") or []
    summary = html.table(
        ["sit-to-stand", "value"],
        [
            ("all converged", r.get("converged")),
            ("iterations (all cases)", r.get("iterations")),
            ("largest constraint violation", r.get("max_constraint_violation")),
            ("wall time [s]", r.get("wall_s")),
        ],
    )
    summary += html.table(
        [
            "case",
            "level",
            "converged",
            "status",
            "iterations",
            "wall [s]",
            "preparation [s]",
            "transfer [s]",
            "objective",
            "interval error [rad]",
        ],
        [
            (
                c.get("folder"),
                c.get("level"),
                c.get("converged"),
                c.get("solver_status"),
                c.get("iterations"),
                c.get("wall_s"),
                (c.get("phase_durations_s") or {}).get("preparation"),
                (c.get("phase_durations_s") or {}).get("transfer"),
                c.get("objective"),
                c.get("max_interval_error_rad"),
            )
            for c in cases
        ],
    )
    durations = folder.path / str(r.get("durations_table", "durations.csv"))
    if durations.is_file():
        header, rows = _read_csv(durations)
        summary += "<h3>Phase durations beside the thesis (Tables 6.2/6.4)</h3>" + html.table(
            header, rows
        )
    sections = [(folder.anchor, f"Sit-to-stand ({folder.path.name}): solver summary", summary)]
    case_folders = [(c.get("folder"), folder.path / str(c.get("folder"))) for c in cases]
    figures = ""
    for stem, title in (
        ("joint_angles", "Joint angles"),
        ("joint_torques", "Joint torques"),
        ("support", "Support forces"),
    ):
        if (folder.path / f"{stem}.png").is_file():
            figures += f"<h3>{title}</h3>" + html.image_file(folder.path / f"{stem}.png", title)
    if not figures and case_folders:
        name, first = case_folders[0]
        for stem, title in (("joint_angles", "Joint angles"), ("joint_torques", "Joint torques")):
            if (first / f"{stem}.png").is_file():
                figures += f"<h3>{title} ({name})</h3>" + html.image_file(
                    first / f"{stem}.png", title
                )
    velocity = _velocity_figure(case_folders)
    if velocity is not None:
        figures += "<h3>Joint velocities</h3>" + html.figure_image(velocity, "joint velocities")
    sections.append(
        (
            folder.anchor + "-joints",
            "Sit-to-stand joint angles, velocities, torques",
            figures or html.note("no figures found"),
        )
    )
    motions = ""
    for entry, (name, case_folder) in zip(cases, case_folders, strict=True):
        if (case_folder / "sequence.png").is_file():
            motions += f"<h3>{html.escape(name)}</h3>" + html.image_file(
                case_folder / "sequence.png", f"{name} sequence"
            )
        try:
            model, time_s, q = _sts_motion(case_folder, entry["subject"])
        except (OSError, InputError, KeyError) as error:
            motions += html.note(f"{name}: no animation ({error})")
            continue
        motions += html.player(
            f"{folder.anchor}-{name}-motion",
            {
                **stick_figure(model, time_s, q),
                "view": {"yaw": -1.45, "pitch": 0.1, "distance": 3.2},
            },
            f"{name}: the planar model from sts.mot.",
        )
    sections.append(
        (folder.anchor + "-motion", "Sit-to-stand motions", motions or html.note("no cases"))
    )
    return sections


# --- other commands ------------------------------------------------------------------------


def models_sections(folder: ResultFolder) -> list[Section]:
    r = folder.results
    models = r.get("models") or ([r["model"]] if r.get("model") else [])
    rows = [
        (m.get("kind"), m.get("name"), m.get("n_dof"), m.get("total_mass_kg"), m.get("biomod"))
        for m in models
    ]
    return [
        (
            folder.anchor,
            f"Models ({folder.path.name})",
            html.table(["kind", "name", "DoFs", "mass [kg]", "bioMod"], rows),
        )
    ]


def synthetic_sections(folder: ResultFolder) -> list[Section]:
    r = folder.results
    rows = [
        (k, json.dumps(v) if isinstance(v, dict | list) else v)
        for k, v in r.items()
        if k not in ("command", "humoc_version", "created_utc", "events")
    ]
    return [
        (
            folder.anchor,
            f"Synthetic trial ({folder.path.name})",
            html.table(["synthetic trial", "value"], rows),
        )
    ]


def reconstruct_sections(folder: ResultFolder) -> list[Section]:
    """Solver summary, reconstructed against measured forces, gait parameters and the
    figures a ``humoc reconstruct`` folder holds."""
    r = folder.results
    durations = r.get("phase_durations_s") or {}
    drift = r.get("interval_errors") or {}
    summary = html.table(
        ["reconstruction", "value"],
        [
            ("converged", r.get("converged")),
            ("solver status", r.get("solver_status")),
            ("iterations", r.get("iterations")),
            ("wall time [s]", r.get("wall_s")),
            ("peak memory [MB]", r.get("peak_rss_mb")),
            ("joint-angle RMS vs IK [deg]", r.get("joint_rms_deg")),
            ("largest constraint violation", r.get("max_defect")),
            ("largest interval drift, joint angle [rad]", drift.get("max_joint_angle_rad")),
            ("largest interval drift, pelvis [m]", drift.get("max_translation_m")),
            ("largest interval drift, contact point [m]", drift.get("max_contact_point_m")),
            ("stages", len(r.get("stages") or [])),
            ("stride [s]", r.get("stride_s")),
        ],
    )
    if durations:
        summary += html.table(["stage", "duration [s]"], list(durations.items()))
    body = summary
    validation = folder.path / "grf_validation.csv"
    grf = r.get("grf_validation") or {}
    if validation.is_file():
        header, rows = _read_csv(validation)
        body += "<h3>Reconstructed against measured ground reaction forces</h3>"
        body += html.table(header, rows)
    else:
        body += html.note(f"no force-plate validation: {grf.get('reason', 'not written')}")
    body += _figure_or_note(folder.path, "ground_forces", "Ground reaction forces")
    gait = folder.path / "gait_parameters.csv"
    if gait.is_file():
        header, rows = _read_csv(gait)
        body += "<h3>Gait parameters of the reconstructed motion (Table 5.5)</h3>"
        body += html.table(header, rows)
    return [
        (folder.anchor, f"Dynamic reconstruction ({folder.path.name})", body),
        (
            folder.anchor + "-joints",
            "Reconstructed joint angles, velocities and torques",
            _reconstructed_joints(folder),
        ),
    ]


def _ik_reference(folder: ResultFolder):
    """The IK angles [deg] and velocities [deg/s] of a reconstruction's IK folder, or the
    reason they are missing."""
    ik_path = _resolve(folder.results.get("ik"), folder.path)
    if ik_path is None:
        return None, None, f"the IK folder {folder.results.get('ik')} was not found"
    try:
        ik = load_ik_result(ik_path)
    except InputError as error:
        return None, None, str(error)
    angles = {
        dof.name: np.degrees(ik.result.q[:, k])
        for k, dof in enumerate(ik.model.tree.dofs)
        if dof.kind.value == "rotation"
    }
    step = np.gradient(ik.result.time_s)
    speeds = {name: np.gradient(v) / step for name, v in angles.items()}
    return (ik.result.time_s, angles), (ik.result.time_s, speeds), None


def _within(reference, start_s: float, end_s: float):
    time_s, columns = reference
    inside = (time_s >= start_s) & (time_s <= end_s)
    return time_s[inside], {name: values[inside] for name, values in columns.items()}


def _reconstructed_joints(folder: ResultFolder) -> str:
    """Joint angles and velocities of reconstruction.mot/.sto with the IK dashed beside them
    (over the stride), and the joint torques."""
    try:
        motion = read_storage(folder.path / "reconstruction.mot")
        states = read_storage(folder.path / "reconstruction.sto")
    except InputError as error:
        return html.note(f"no reconstructed motion: {error}")
    time_s = motion.time_s
    angles = dict(motion.columns)
    speeds = {
        name.removesuffix("_u"): np.degrees(values)
        for name, values in states.columns.items()
        if name.endswith("_u")
    }
    torques = {
        name.removesuffix("_tau"): values
        for name, values in states.columns.items()
        if name.endswith("_tau")
    }
    angle_reference, speed_reference, missing = _ik_reference(folder)
    if angle_reference is not None:
        angle_reference = _within(angle_reference, time_s[0] - 0.02, time_s[-1] + 0.02)
        speed_reference = _within(speed_reference, time_s[0] - 0.02, time_s[-1] + 0.02)
    events = folder.results.get("stride_events") or {}
    strikes = [
        {"kind": "heel_strike", "side": e["side"], "time_s": e["time_s"]}
        for name, e in events.items()
        if name.startswith("heel_strike") and time_s[0] <= e["time_s"] <= time_s[-1]
    ]
    body = "<h3>Joint angles (solid: reconstruction; dashed: inverse kinematics)</h3>"
    body += html.figure_image(
        joint_figure(time_s, angles, GAIT_PANELS, "deg", strikes, angle_reference),
        "reconstructed joint angles",
    )
    body += "<h3>Joint velocities (solid: reconstruction; dashed: differences of the IK)</h3>"
    body += html.figure_image(
        joint_figure(time_s, speeds, GAIT_PANELS, "deg/s", strikes, speed_reference),
        "reconstructed joint velocities",
    )
    body += "<h3>Joint torques of the reconstruction [N m]</h3>"
    body += html.figure_image(
        joint_figure(time_s, torques, GAIT_PANELS, "N m", strikes), "reconstructed joint torques"
    )
    if missing:
        body += html.note(f"no inverse kinematics beside the reconstruction: {missing}")
    body += html.note(
        "Torques exist only for the reconstruction: they need its ground reactions, which the "
        "inverse kinematics alone does not give. Pelvis rows are unactuated."
    )
    return body


SECTION_BUILDERS: dict[str, Callable[[ResultFolder], list[Section]]] = {
    "reconstruct": reconstruct_sections,
    "ik": ik_sections,
    "analyze": analyze_sections,
    "sts": sts_sections,
    "demo": models_sections,
    "model": models_sections,
    "synthetic": synthetic_sections,
}

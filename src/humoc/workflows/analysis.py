"""The analysis step: stability and gait analysis of a recorded motion (thesis ch. 4, §5.3).

The motion is a C3D or TRC trial (its markers, the CentreOfMass model output if present, force
plates and events) or an IK folder of the ik step (the COM, pelvis COM, contact points and
centroidal momentum from its model and ``ik.mot``; events, plates and the file's CentreOfMass
from the trial its ``results.json`` names): :func:`load_motion`. :func:`analysis_folder`
writes ``gait_parameters.csv`` (Table 5.5 layout: lengths in cm, durations in s),
``orbital_energy.csv`` (Table 5.6, m^2/s^2), ``com_comparison.csv`` (Table 5.4, cm),
``time_series.csv`` (SI units), figures like Figs. 5.15-5.17 (PNG and SVG) and
``results.json`` (SI units).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from humoc.errors import InputError
from humoc.mocap import EventKind, GaitEvent, Side, load_trial
from humoc.mocap.ik_files import load_ik_result
from humoc.stability.analysis import (
    COM_CUTOFF_HZ,
    GaitAnalysis,
    MotionData,
    analyze_motion,
    motion_from_model,
    motion_from_trial,
)
from humoc.stability.figures import write_figures
from humoc.stability.gait import PendulumBase, PostImpact
from humoc.workflows.output import RESULTS_FILE, Reporter, write_results

NAME = "analyze"

#: Table 5.5 rows per side: (key in GaitParameters.per_side, row label, unit, factor from SI).
GAIT_ROWS = (
    ("step_length_m", "Step length", "cm", 100.0),
    ("step_width_m", "Step width", "cm", 100.0),
    ("step_duration_s", "Step duration", "s", 1.0),
    ("single_support_s", "SS duration", "s", 1.0),
    ("double_support_s", "DS duration", "s", 1.0),
    ("stance_fraction", "Stance", "s/s", 1.0),
    ("swing_fraction", "Swing", "s/s", 1.0),
    ("front_foot_outreach_m", "FFO", "cm", 100.0),
    ("rear_foot_outreach_m", "RFO", "cm", 100.0),
)


def _ik_trial(folder: Path) -> Path | None:
    """The trial an IK folder was computed from (its results.json ``trial``), if it exists."""
    try:
        recorded = json.loads((folder / RESULTS_FILE).read_text()).get("trial")
    except (OSError, ValueError):
        return None
    if not recorded:
        return None
    for candidate in (Path(recorded), folder / recorded, folder.parent / recorded):
        if candidate.is_file():
            return candidate
    return None


def _events_csv(path: Path) -> tuple[GaitEvent, ...]:
    if not path.is_file():
        return ()
    with path.open() as handle:
        return tuple(
            GaitEvent(
                EventKind(row["kind"]),
                Side(row["side"]),
                float(row["time_s"]),
                row.get("source", "ik"),
            )
            for row in csv.DictReader(handle)
        )


def load_motion(
    path: Path, forces: Path | None = None, cutoff_hz: float = COM_CUTOFF_HZ
) -> MotionData:
    """The motion of a trial file (.c3d, or .trc with the ground reactions ``forces``), or of
    an IK folder (with its trial's events, plates and COM as the reference); ``cutoff_hz`` [Hz]
    low-passes the model's COM of an IK folder.

    Raises:
        InputError: an unreadable file, or a trial in which no frame gives the COM.
    """
    if not path.is_dir():
        motion = motion_from_trial(load_trial(path, forces=forces))
        if motion.com_m is None or not np.isfinite(motion.com_m).any():
            raise InputError(
                "markers",
                "no frame gives the centre of mass (no CentreOfMass output, and the pelvis "
                "markers LASI, RASI, LPSI, RPSI are not all recorded in any frame)",
                "record or rename the pelvis markers, or analyse the folder of humoc ik",
                str(path),
            )
        return motion
    ik = load_ik_result(path)
    trial_path = _ik_trial(path)
    notes = []
    if trial_path is not None:
        trial = load_trial(trial_path, forces=forces)
        from_trial = motion_from_trial(trial, pelvis_com_fallback=False)
        events, plates = from_trial.events, trial.force_plates
        reference = from_trial.com_m
        reference_source = from_trial.com_source
        notes += list(from_trial.notes)
    else:
        events, plates, reference, reference_source = _events_csv(path / "events.csv"), (), None, ""
        notes.append("the IK folder's trial was not found: events from events.csv, no plates")
    motion = motion_from_model(
        ik.model, ik.result.q, ik.result.time_s, events, plates, str(path), cutoff_hz
    )
    if reference is not None:
        times = motion.time_s
        trial_time = trial.markers.time_s
        reference = np.stack(
            [
                np.interp(times, trial_time, reference[:, i], left=np.nan, right=np.nan)
                for i in range(3)
            ],
            axis=1,
        )
    return replace(
        motion,
        reference_com_m=reference,
        reference_com_source=reference_source,
        notes=motion.notes + tuple(notes),
    )


def _number(value: float, digits: int = 4) -> str:
    return "" if value is None or not np.isfinite(value) else f"{value:.{digits}g}"


def write_gait_parameters(analysis: GaitAnalysis, path: Path) -> None:
    """Table 5.5's layout: gait velocity, then per side the rows of :data:`GAIT_ROWS`."""
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["side", "gait_parameter", "unit", "value", "n_steps"])
        gait = analysis.gait
        velocity = gait.gait_velocity_m_s if gait else float("nan")
        writer.writerow(["", "Gait velocity", "m/s", _number(velocity), ""])
        if gait is None:
            return
        for side in (Side.LEFT, Side.RIGHT):
            values = gait.per_side[side]
            for key, label, unit, factor in GAIT_ROWS:
                writer.writerow(
                    [
                        str(side).capitalize(),
                        label,
                        unit,
                        _number(values[key] * factor),
                        int(values["n_steps"]),
                    ]
                )


def write_orbital_energy(analysis: GaitAnalysis, path: Path) -> None:
    """Table 5.6's layout: residual orbital energy [m^2/s^2] before, after and lost at each
    heel strike, x and y."""
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["event", "time_s", "quantity", "unit", "x", "y"])
        for hs in analysis.heel_strikes:
            event = f"{str(hs.side).capitalize()} HS"
            rows = (
                ("E_res,inst,-", hs.energy_before),
                ("E_res,inst,+", hs.energy_after),
                ("Delta E_res,inst", hs.loss),
            )
            for quantity, value in rows:
                writer.writerow(
                    [
                        event,
                        f"{hs.heel_strike_s:.3f}",
                        quantity,
                        "m^2/s^2",
                        _number(value[0]),
                        _number(value[1]),
                    ]
                )


def write_com_comparison(analysis: GaitAnalysis, path: Path) -> None:
    """Table 5.4 rows (COM minus pelvis COM), then the model COM minus the file's COM."""
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["comparison", "direction", "deviation", "value_cm", "std_cm"])
        for name, c in (
            ("com_minus_pelvis_com", analysis.com_comparison),
            ("model_com_minus_file_com", analysis.reference_com_comparison),
        ):
            if c is None:
                continue
            for i, axis in enumerate("xyz"):
                rows = (
                    ("ave", c.mean_m[i], c.std_m[i]),
                    ("min", c.min_m[i], None),
                    ("max", c.max_m[i], None),
                    ("rms", c.rms_m[i], None),
                )
                for label, value, spread in rows:
                    writer.writerow(
                        [
                            name,
                            axis,
                            label,
                            _number(100 * value, 3),
                            "" if spread is None else _number(100 * spread, 3),
                        ]
                    )


def _comparison(c) -> dict | None:
    if c is None:
        return None
    return {
        "mean_m": c.mean_m,
        "std_m": c.std_m,
        "min_m": c.min_m,
        "max_m": c.max_m,
        "rms_m": c.rms_m,
        "rms_3d_m": float(np.sqrt((c.rms_m**2).sum())),
        "n_samples": c.n_samples,
        "of": c.com_source,
        "minus": c.pelvis_source,
    }


def write_time_series(analysis: GaitAnalysis, path: Path) -> None:
    """One row per sample: COM, capture point, CoP/CMP/ZMP, orbital energy and margin of
    stability (SI units, named in the column headers)."""
    t = analysis.time_s
    columns = {"time_s": t}

    def add(name, values, axes="xyz"):
        if values is None:
            return
        values = np.asarray(values)
        if values.ndim == 1:
            columns[name] = values
            return
        for i, axis in enumerate(axes):
            columns[f"{name}_{axis}"] = values[:, i]

    add("com_m", analysis.com_m)
    add("com_velocity_m_s", analysis.com_velocity_m_s)
    add("capture_point_m", analysis.capture_point_m, "xy")
    add("gcom_m", analysis.gcom_m, "xy")
    add("centre_of_pressure_m", analysis.centre_of_pressure_m, "xy")
    add("centroidal_moment_pivot_m", analysis.centroidal_moment_pivot_m, "xy")
    add("zero_moment_point_m", analysis.zero_moment_point_m, "xy")
    add("orbital_energy_inst_m2_s2", analysis.orbital_energy, "xy")
    add("margin_of_stability_m", analysis.margin_of_stability_m)
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(list(columns))
        for k in range(t.size):
            writer.writerow([_number(v[k], 6) for v in columns.values()])


def _stats(values) -> dict | None:
    if values is None:
        return None
    finite = np.asarray(values)[np.isfinite(values)]
    if not finite.size:
        return None
    return {"min": finite.min(), "mean": finite.mean(), "max": finite.max(), "n": finite.size}


def results_of(analysis: GaitAnalysis, motion: MotionData) -> dict:
    """The analysis as the ``results.json`` of the analysis step (SI units, per-key names)."""
    gait = analysis.gait
    return {
        "input": {
            "motion": motion.source,
            "com_source": analysis.com_source,
            "mass_kg": motion.mass_kg,
            "height_m": motion.height_m,
            "n_samples": int(analysis.time_s.size),
            "time_span_s": [analysis.time_s[0], analysis.time_s[-1]],
            "n_events": len(motion.events),
            "force_plates": {
                p.name: analysis.plate_assignment.get(p.name) for p in motion.force_plates
            },
            "post_impact": str(analysis.post_impact),
            "pendulum_base": str(analysis.pendulum_base),
        },
        "gait_parameters": None
        if gait is None
        else {
            "gait_velocity_m_s": gait.gait_velocity_m_s,
            **{str(side): values for side, values in gait.per_side.items()},
        },
        "steps": []
        if gait is None
        else [
            {
                "side": str(s.step.side),
                "start_s": s.step.start_s,
                "heel_strike_s": s.step.heel_strike_s,
                "toe_off_s": s.step.toe_off_s,
                "duration_s": s.step.duration_s,
                "double_support_s": s.step.double_support_s,
                "single_support_s": s.step.single_support_s,
                "length_m": s.length_m,
                "width_m": s.width_m,
                "front_foot_outreach_m": s.front_foot_outreach_m,
                "rear_foot_outreach_m": s.rear_foot_outreach_m,
                "mean_com_velocity_m_s": s.mean_com_velocity_m_s,
            }
            for s in gait.steps
        ],
        "heel_strikes": [
            {
                "side": str(hs.side),
                "time_s": hs.heel_strike_s,
                "post_impact_s": hs.post_impact_s,
                "energy_before_m2_s2": hs.energy_before,
                "energy_after_m2_s2": hs.energy_after,
                "energy_loss_m2_s2": hs.loss,
                "base_before_m": hs.base_before_m,
                "base_after_m": hs.base_after_m,
                "base_sources": list(hs.base_sources),
                "capture_point_before_m": hs.capture_point_before_m,
                "capture_point_after_m": hs.capture_point_after_m,
                "gcom_m": hs.gcom_m,
                "com_velocity_before_m_s": hs.velocity_before_m_s,
                "com_velocity_after_m_s": hs.velocity_after_m_s,
                "com_velocity_loss_m_s": hs.velocity_loss_m_s,
                "foot_placement_estimator_m": analysis.foot_placement_estimator_m.get(
                    hs.heel_strike_s
                ),
            }
            for hs in analysis.heel_strikes
        ],
        "com_comparison": _comparison(analysis.com_comparison),
        "model_com_vs_file_com": _comparison(analysis.reference_com_comparison),
        "stability": {
            "margin_of_stability_m": _stats(analysis.margin_of_stability_m),
            "largest_impulse_n_s": _stats(analysis.largest_impulse_n_s),
            "omega0_1_s": _stats(analysis.omega0_1_s),
            "centre_of_pressure_samples": 0
            if analysis.centre_of_pressure_m is None
            else int(np.isfinite(analysis.centre_of_pressure_m[:, 0]).sum()),
        },
        "unavailable": analysis.unavailable,
        "notes": list(analysis.notes),
    }


@dataclass(frozen=True)
class AnalysisSettings:
    """Options of the analysis.

    Attributes:
        mass_kg: body mass [kg], used when the motion stores none (impulses and the FPE).
        post_impact: when the state after a heel strike is taken for Table 5.6.
        pendulum_base: the LIPM base of each support phase (Fig. 5.18).
        omega0_1_s: a fixed pendulum eigenfrequency [1/s] for the capture point (None:
            ``sqrt(g / z_com(t))``).
        com_cutoff_hz: low-pass cut-off [Hz] of the COM before differentiation.

    Raises:
        InputError: a non-positive mass, eigenfrequency or cut-off; an unknown option.
    """

    mass_kg: float | None = None
    post_impact: PostImpact = PostImpact.HEEL_STRIKE
    pendulum_base: PendulumBase = PendulumBase.HEEL_STRIKE_LOCATION
    omega0_1_s: float | None = None
    com_cutoff_hz: float = COM_CUTOFF_HZ

    def __post_init__(self):
        for flag, value in (("--com-cutoff", self.com_cutoff_hz), ("--mass", self.mass_kg)):
            if value is not None and not value > 0:
                raise InputError(flag, f"must be positive, got {value}")
        if self.omega0_1_s is not None and not self.omega0_1_s > 0:
            raise InputError("--omega0", f"must be positive, got {self.omega0_1_s}")
        for flag, name, kind in (
            ("--post-impact", "post_impact", PostImpact),
            ("--pendulum-base", "pendulum_base", PendulumBase),
        ):
            try:
                object.__setattr__(self, name, kind(getattr(self, name)))
            except ValueError:
                raise InputError(
                    flag,
                    f"unknown value {getattr(self, name)!r}",
                    "use one of " + ", ".join(str(k) for k in kind),
                ) from None


def analysis_folder(
    motion: MotionData,
    out: Path,
    settings: AnalysisSettings | None = None,
    reporter: Reporter | None = None,
) -> dict:
    """Analyse one motion (:func:`load_motion`) and write its tables, figures and
    ``results.json`` (last) into ``out`` (created when missing). Returns the results (without
    the header keys of ``results.json``)."""
    settings = settings or AnalysisSettings()
    reporter = reporter or Reporter(echo=False)
    if settings.mass_kg is not None and motion.mass_kg is None:
        motion = replace(motion, mass_kg=settings.mass_kg)
    analysis = analyze_motion(
        motion,
        post_impact=settings.post_impact,
        pendulum_base=settings.pendulum_base,
        omega0_1_s=settings.omega0_1_s,
        com_cutoff_hz=settings.com_cutoff_hz,
    )
    out.mkdir(parents=True, exist_ok=True)
    write_gait_parameters(analysis, out / "gait_parameters.csv")
    write_orbital_energy(analysis, out / "orbital_energy.csv")
    write_com_comparison(analysis, out / "com_comparison.csv")
    write_time_series(analysis, out / "time_series.csv")
    figures = write_figures(analysis, motion.events, out)
    results = results_of(analysis, motion)
    results["files"] = sorted(
        ["gait_parameters.csv", "orbital_energy.csv", "com_comparison.csv", "time_series.csv"]
        + [p.name for p in figures]
    )
    path = write_results(out, NAME, results)
    gait = analysis.gait
    reference = analysis.reference_com_comparison
    if reference is not None:
        rms = 100 * np.sqrt((reference.rms_m**2).sum())
        reporter.progress(f"model COM vs file CentreOfMass: RMS {rms:.2f} cm")
    if gait is not None:
        reporter.progress(
            f"gait velocity {gait.gait_velocity_m_s:.3f} m/s, {len(gait.steps)} steps, "
            f"{len(analysis.heel_strikes)} heel strikes"
        )
    by_reason: dict[str, list[str]] = {}
    for measure, reason in analysis.unavailable.items():
        by_reason.setdefault(reason, []).append(measure)
    for reason, measures in by_reason.items():
        reporter.progress(f"not computed: {', '.join(measures)}: {reason}")
    for note in analysis.notes:
        reporter.progress(f"note: {note}")
    reporter.progress(f"wrote {path}")
    return results

"""``humoc reconstruct``: whole-stride dynamic reconstruction of a recorded walk (thesis ch. 5).

Steps: inverse kinematics (``humoc ik`` into DIR/ik, or an existing IK folder with ``--ik``);
gait events from the trial (plates first); the least-squares optimal control problem of
:mod:`humoc.studies.gait_reconstruction` for each stride; its solution as OpenSim storages and
the engine's solution.json; the ground forces against the plates; gait parameters (Table 5.5)
and residual orbital energies (Table 5.6) of the reconstructed motion; figures; results.json.
"""

from __future__ import annotations

import argparse
import enum
import resource
import time
from pathlib import Path

from humoc.anthropometry import PROSTHETIC_SHANKS
from humoc.cli import ik as ik_command
from humoc.cli.analyze import results_of, write_gait_parameters, write_orbital_energy
from humoc.cli.common import EXIT_FAILURE, EXIT_OK, add_common
from humoc.cli.output import Reporter, prepare_output_folder, write_results
from humoc.errors import InputError
from humoc.figures import save_figure
from humoc.mocap import detect_gait_events, load_ik_result, load_trial
from humoc.model import (
    PROSTHETIC_RIGID_JOINTS,
    joints_without_observed_dofs,
    prosthetic_variant,
    with_rigid_joints,
)
from humoc.ocp import Ipopt
from humoc.studies.gait_reconstruction import (
    DEFAULT_TORQUE_LIMIT_NM,
    FOREFOOT_CONTACTS,
    SEQUENCES,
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


def add_parser(commands) -> argparse.ArgumentParser:
    parser = commands.add_parser(
        NAME,
        help="dynamic reconstruction of a recorded stride (thesis ch. 5)",
        description="Fit the scaled 34-DoF gait model to the inverse kinematics of whole "
        "strides by least-squares optimal control with rigid flat feet, heel- and toe-strike "
        "impacts and unilateral contacts (Fig. 5.2). Writes the reconstructed motion "
        "(reconstruction.mot/.sto, solution.json), the ground forces against the plates "
        "(grf_validation.csv), gait_parameters.csv, orbital_energy.csv, figures and "
        "results.json.",
        epilog="example:\n  humoc reconstruct walk.c3d --static static.c3d --out out/recon",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("trial", type=Path, help="the walk: .c3d, or .trc with --forces")
    parser.add_argument(
        "--forces",
        type=Path,
        metavar="MOT",
        help="with a .trc: the ground reactions recorded with it (.mot/.sto, same clock and "
        "lab axes), the plates of the validation and of the events",
    )
    parser.add_argument("--static", type=Path, help="static trial for scaling")
    parser.add_argument("--ik", type=Path, metavar="DIR", help="use this humoc ik folder")
    parser.add_argument("--mass", type=float, metavar="KG", help="body mass (default: file's)")
    parser.add_argument("--height", type=float, metavar="M", help="body height (default: file's)")
    parser.add_argument("--sex", default="female", help="female (default) or male")
    parser.add_argument("--marker-map", metavar="FILE", help="label renaming (see humoc ik)")
    parser.add_argument(
        "--strides",
        type=int,
        default=1,
        metavar="N",
        help="consecutive strides, solved as one problem (default 1)",
    )
    parser.add_argument(
        "--one-by-one",
        action="store_true",
        help="with --strides N: solve the strides one after another, each on its own",
    )
    parser.add_argument(
        "--start",
        type=float,
        metavar="S",
        help="first toe off of the stride [s] (default: "
        "the stride with the most force-plate events)",
    )
    parser.add_argument(
        "--events",
        choices=[t.value for t in EventTiming],
        default=EventTiming.PLATES.value,
        help="plates (default): switches timed by the plates' events (within 5 ms), the file's "
        "events elsewhere; kinematics: by the kinematic detection alone (no plate timing)",
    )
    parser.add_argument(
        "--sequence",
        choices=sorted(SEQUENCES),
        default=ReconstructionSettings.sequence,
        help="hallux-push-off (default): the 12 stages of Fig. 5.2 with each trailing foot "
        "pushing off on its medial forefoot point alone; thesis: Fig. 5.2 as drawn; flat: flat "
        "feet only (6 stages)",
    )
    parser.add_argument(
        "--forefoot",
        choices=FOREFOOT_CONTACTS,
        default=ReconstructionSettings.forefoot_contact,
        help="how the stance foot touches the floor once its heel is off: hinge (default): "
        "about its metatarsophalangeal joints, fitted to the inverse kinematics (toes flat on "
        "the floor); sole: on its hallux and Meta5 points at the metatarsal heads (the thesis)",
    )
    parser.add_argument(
        "--torque-limit",
        type=float,
        default=DEFAULT_TORQUE_LIMIT_NM,
        metavar="NM",
        help="joint torque bound [N m] (default %(default)s; Table B.3: 50)",
    )
    parser.add_argument(
        "--marker-weight", type=float, default=0.0, help="extra marker tracking weight [1/m]"
    )
    parser.add_argument(
        "--grf-weight", type=float, default=0.0, help="extra vertical GRF tracking weight [1/BW]"
    )
    parser.add_argument(
        "--prosthesis",
        metavar="NAME",
        help="reconstruct with the prosthetic variant of §5.1: one shank with the measured "
        f"parameters of Table 5.3 ({', '.join(sorted(PROSTHETIC_SHANKS))}), head, shoulders "
        "and elbows rigid (23 DoFs)",
    )
    parser.add_argument(
        "--prosthesis-side",
        choices=("left", "right"),
        default="left",
        help="the prosthetic side (default left, the thesis's)",
    )
    parser.add_argument(
        "--elbows-free",
        action="store_true",
        help="with --prosthesis: keep the elbows free (25 DoFs, the thesis's count)",
    )
    parser.add_argument("--max-iterations", type=int, default=500, help="IPOPT iterations")
    parser.add_argument("--threads", type=int, default=1, help="threads for node functions")
    parser.add_argument(
        "--codegen",
        action="store_true",
        help="compile the node derivatives to C (cached; the first run compiles for minutes)",
    )
    add_common(parser, needs_out=True)
    return parser


def _ik(args, out: Path, reporter: Reporter) -> None:
    ik_args = argparse.Namespace(
        trial=args.trial,
        static=args.static,
        mass=args.mass,
        height=args.height,
        sex=args.sex,
        marker_map=args.marker_map,
        joint_range="gait",
        body="auto",
        cutoff=6.0,
        frames=None,
        out=out / "ik",
        force=True,
    )
    ik_command.run(ik_args, reporter)


def _stride_starts(
    events, strides: int, start_s: float | None, one_by_one: bool, source
) -> list[float]:
    """The first toe off of each stride solved on its own (one start for a joint solve)."""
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


def _check_prosthesis(name: str | None) -> None:
    if name is not None and name not in PROSTHETIC_SHANKS:
        raise InputError(
            "--prosthesis",
            f"unknown prosthesis {name!r}",
            "use one of " + ", ".join(sorted(PROSTHETIC_SHANKS)),
        )


def prosthetic_model_and_q(model, q, name: str, side: str = "left", elbows_free: bool = False):
    """The prosthetic variant (:func:`humoc.model.prosthetic_variant`) of a scaled gait model
    with the shank ``PROSTHETIC_SHANKS[name]`` on ``side``, and the columns of the IK ``q``
    (n, model.nq) of its remaining DoFs, taken by name."""
    if name not in PROSTHETIC_SHANKS:
        raise InputError(
            "--prosthesis",
            f"unknown prosthesis {name!r}",
            "use one of " + ", ".join(sorted(PROSTHETIC_SHANKS)),
        )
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


def _columns_of(variant, model, q, field: str):
    """The columns of ``q`` (n, model.nq) of ``variant``'s DoFs, by name."""
    missing = [n for n in variant.dof_names if n not in model.dof_names]
    if missing:
        raise InputError(
            field,
            f"the IK model has no DoF {', '.join(missing)}",
            "use an IK folder of the 34-DoF gait model",
        )
    return q[:, [model.dof_names.index(n) for n in variant.dof_names]]


def _settings(args) -> ReconstructionSettings:
    return ReconstructionSettings(
        sequence=args.sequence,
        forefoot_contact=args.forefoot,
        torque_limit_nm=args.torque_limit,
        marker_weight=args.marker_weight,
        grf_weight=args.grf_weight,
    )


def _write_stride(result: ReconstructionResult, plates, folder: Path) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    files.write_motion(result, folder)
    result.solution.save(folder / "solution.json")
    validation = grf_validation(result, plates)
    files.write_grf_validation(validation, folder / "grf_validation.csv")
    files.write_joint_errors(result, folder / "joint_errors.csv")
    files.write_stages(result, folder / "stages.csv")
    save_figure(files.joint_figure(result), folder, "joint_angles")
    save_figure(
        files.ground_force_figure(result, plates, validation.get("plate_assignment", {})),
        folder,
        "ground_forces",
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
    settings: ReconstructionSettings | None = None,
    *,
    strides: int = 1,
    start_s: float | None = None,
    one_by_one: bool = False,
    marker_map: str | None = None,
    forces: Path | None = None,
    prosthesis: str | None = None,
    prosthesis_side: str = "left",
    elbows_free: bool = False,
    event_timing: EventTiming = EventTiming.PLATES,
    reporter: Reporter | None = None,
    solver=None,
    parallel_threads: int = 1,
    codegen: bool = False,
) -> dict:
    """Reconstruct the strides of a trial from its IK folder into ``out`` (an existing
    folder): the files of the module doc, ``results.json`` last. Returns the results (without
    the header keys of ``results.json``); ``converged`` says whether every stride converged.

    Args:
        trial_path: the walk (.c3d, or .trc with ``forces``): events and plates.
        ik_path: a ``humoc ik`` folder of that trial (the scaled model and its IK).
        settings: the problem's settings (default :class:`ReconstructionSettings`).
        strides: consecutive strides, solved as one problem, or with ``one_by_one`` each on
            its own (``out/stride_<n>`` when > 1).
        start_s: first toe off [s] (default: the stride with the most plate events).
        prosthesis: a key of ``PROSTHETIC_SHANKS``: reconstruct with the prosthetic variant of
            the scaled model on ``prosthesis_side`` (23 DoFs; 25 with ``elbows_free``).
        event_timing: which events time the phase switches (:class:`EventTiming`).
    Raises:
        InputError: an unreadable trial or IK folder, missing or out-of-order events, too
            few strides, an unknown prosthesis.
    """
    reporter = reporter or Reporter(echo=False)
    settings = settings or ReconstructionSettings()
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
    events = timing_events(trial, event_timing)
    starts = _stride_starts(events, strides, start_s, one_by_one, trial.source)
    joint = 1 if one_by_one else strides
    entries, converged = [], True
    for index, start in enumerate(starts):
        started = time.perf_counter()
        study = GaitReconstruction.from_trial(
            trial,
            ik,
            settings,
            start_s=start,
            strides=joint,
            model=model,
            ik_q=ik_q,
            events=events,
        )
        label = f"strides 1-{joint}" if joint > 1 else f"stride {index + 1}"
        reporter.progress(
            f"{label}: {study.start_s:.3f}-{study.end_s:.3f}"
            f" s, {len(study.stages)} phases ({settings.sequence}, forefoot"
            f" {settings.forefoot_contact}), solving ..."
        )
        result = study.solve(
            solver,
            progress=reporter.solver_progress(every_s=2.0),
            parallel_threads=parallel_threads,
            codegen=codegen,
        )
        folder = out if len(starts) == 1 else out / f"stride_{index + 1}"
        entry = _write_stride(result, trial.force_plates, folder)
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
        "event_timing": EventTiming(event_timing).value,
        **entries[0],
    }
    if len(entries) > 1:
        results["strides"] = entries
        results["converged"] = converged
    path = write_results(out, NAME, results)
    reporter.progress(f"wrote {path}")
    return results


def run(args, reporter: Reporter) -> int:
    out = prepare_output_folder(args.out, args.force)
    load_trial(args.trial, args.marker_map, args.forces)  # refused before the IK runs
    _check_prosthesis(args.prosthesis)
    if args.ik is None:
        _ik(args, out, reporter)
    results = reconstruction_folder(
        args.trial,
        args.ik or out / "ik",
        out,
        _settings(args),
        strides=args.strides,
        start_s=args.start,
        one_by_one=args.one_by_one,
        marker_map=args.marker_map,
        forces=args.forces,
        prosthesis=args.prosthesis,
        prosthesis_side=args.prosthesis_side,
        elbows_free=args.elbows_free,
        event_timing=EventTiming(args.events),
        reporter=reporter,
        solver=Ipopt(max_iterations=args.max_iterations),
        parallel_threads=args.threads,
        codegen=args.codegen,
    )
    return EXIT_OK if results["converged"] else EXIT_FAILURE

"""Diagnosis: is the single-support vertical force already low in the IK or its reference?

In single support the ground carries the whole body, so its vertical force is
``m (g + z''_com)``. This script computes that force from a motion alone (no solve) and
compares it with the plate under the stance foot, per single-support window of the stride the
reconstruction takes (toe off A to heel strike A carries B; toe off B to heel strike B
carries A), for:

- ``ik``: the IK's q at the frame rate, its model COM differentiated twice (central
  differences);
- ``reference``: :class:`~humoc.studies.gait_reconstruction.reference.Reference` fitted to
  that IK as the reconstruction fits it (the curve its tracking and acceleration terms pull
  toward), evaluated and differentiated on a 1 ms grid.

Each walk of ``benchmarks/lab_corpus.py`` goes through ``humoc ik`` at every ``--cutoffs``
value (folders kept under ``--out``, reused when present). A window counts when the stance
foot's plate reads over half the body weight on average in it.

    OPENBLAS_NUM_THREADS=1 PYTHONPATH=src .venv/bin/python benchmarks/peak_diagnosis.py \
        [--cutoffs 6 10] [--trend linear|hermite] [--mass-from-plates] [--out DIR] \
        [--json FILE] [--solve [NAME=VALUE ...] --] [name ...]

``--trend`` picks the reference's trend (:class:`ReferenceTrend`); ``--mass-from-plates``
gives the IK the mass the plates weigh; ``--solve`` also reconstructs from each IK folder
with those :class:`ReconstructionSettings` changed (``--solve --`` for the defaults) and
prints each covered foot's vertical r, RMSE and peaks, the joint RMS vs IK and iterations.
Measured figures: docs/reconstruction.md, "Single-support peaks".
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from lab_corpus import DATA, RECORDINGS, _error_line, run_asking  # noqa: E402

from humoc.dynamics import ModelFunctions  # noqa: E402
from humoc.mocap import Side, load_ik_result, load_trial  # noqa: E402
from humoc.mocap.body_size import mass_from_plates  # noqa: E402
from humoc.stability.contact import foot_loads  # noqa: E402
from humoc.studies.gait_reconstruction.events import (  # noqa: E402
    consecutive_strides,
    reconstruction_events,
)
from humoc.studies.gait_reconstruction.reference import (  # noqa: E402
    REFERENCE_TERMS,
    Reference,
    ReferenceTrend,
)
from humoc.studies.gait_reconstruction.settings import ReconstructionSettings  # noqa: E402
from humoc.studies.gait_reconstruction.validation import _assign_plates  # noqa: E402
from humoc.workflows.reconstruction import (  # noqa: E402
    ReconstructionStepSettings,
    reconstruction_folder,
)

WALKS = [r for r in RECORDINGS if r.command == "reconstruct" and "noplates" not in r.path]


def run_ik(recording, cutoff_hz: float, folder: Path, mass_kg: float | None = None) -> Path | None:
    """``humoc ik`` of the recording into ``folder`` (skipped when already there), with
    ``--mass mass_kg`` when given."""
    if (folder / "results.json").is_file():
        return folder
    arguments = ["ik", str(DATA / recording.path)]
    if recording.static:
        arguments += ["--static", str(DATA / recording.static)]
    if recording.forces:
        arguments += ["--forces", str(DATA / recording.forces)]
    arguments += [
        "--range",
        "gait",
        "--cutoff",
        f"{cutoff_hz:g}",
        "--out",
        str(folder),
        "--force",
        "--quiet",
    ]
    given: list[str] = [] if mass_kg is None else ["--mass", f"{mass_kg:.2f}"]
    code, output, _, _ = run_asking(recording, arguments + given)
    if code != 0:
        print(f"{recording.path}: ik failed: {_error_line(output)}")
        return None
    return folder


def _com_z(functions: ModelFunctions, q: np.ndarray) -> np.ndarray:
    return np.asarray(functions.centre_of_mass.map(q.shape[0])(q.T))[2]


def _second_derivative(x: np.ndarray, dt: float) -> np.ndarray:
    out = np.full_like(x, np.nan)
    out[1:-1] = (x[2:] - 2 * x[1:-1] + x[:-2]) / dt**2
    return out


def diagnose(trial, ik, trend: ReferenceTrend = ReferenceTrend.LINEAR) -> list[dict]:
    """Per single-support window on a plate: peak and fit of m (g + z''_com) vs the plate."""
    model = ik.model
    functions = ModelFunctions(model)
    t, q = ik.result.time_s, ik.result.q
    mass, g = model.tree.total_mass_kg, model.tree.gravity_m_s2
    bw = mass * g
    events = consecutive_strides(reconstruction_events(trial), 1, None, trial.source)[0]
    first, last = events["toe_off_A"].time_s, events["toe_off_A_end"].time_s
    reference = Reference.fit(t, q, first - 0.05, last + 0.05, REFERENCE_TERMS, trend)
    fine = np.arange(first - 0.04, last + 0.04, 1e-3)
    ik_force = mass * (g + _second_derivative(_com_z(functions, q), np.mean(np.diff(t))))
    ref_force = mass * (g + _second_derivative(_com_z(functions, reference(fine)), 1e-3))
    loads = foot_loads(trial.force_plates, _assign_plates(functions, t, q, trial.force_plates), t)
    side_a = events["toe_off_A"].side
    side_b = Side.LEFT if side_a is Side.RIGHT else Side.RIGHT
    windows = (
        (side_b, events["toe_off_A"].time_s, events["heel_strike_A"].time_s),
        (side_a, events["toe_off_B"].time_s, events["heel_strike_B"].time_s),
    )
    rows = []
    for stance, start, end in windows:
        inside = (t >= start) & (t <= end)
        if stance not in loads or inside.sum() < 5:
            continue
        plate = loads[stance].force_n[inside, 2]
        if plate.mean() < 0.5 * bw:
            continue
        thirds = np.array_split(np.arange(plate.size), 3)
        row = {
            "foot": str(stance.value),
            "start_s": start,
            "end_s": end,
            "plate_peak_n": float(plate.max()),
            "plate_thirds_bw": [float(plate[i].mean() / bw) for i in thirds],
        }
        for name, force in (
            ("ik", ik_force[inside]),
            ("reference", np.interp(t[inside], fine, ref_force)),
        ):
            row[f"{name}_peak_n"] = float(np.nanmax(force))
            row[f"{name}_rmse_bw"] = float(np.sqrt(np.nanmean((force - plate) ** 2)) / bw)
            row[f"{name}_r"] = float(np.corrcoef(force, plate)[0, 1])
            row[f"{name}_thirds_bw"] = [float(np.nanmean(force[i]) / bw) for i in thirds]
        rows.append(row)
    return rows


def solve(recording, ik: Path, out: Path, changes: dict[str, float]) -> dict:
    """``humoc reconstruct --ik`` of the folder with ``changes`` to the problem's settings:
    per foot vertical r, RMSE and peaks, joint RMS vs IK, iterations."""
    problem = ReconstructionSettings(**changes)
    forces = DATA / recording.forces if recording.forces else None
    done = reconstruction_folder(
        DATA / recording.path, ik, out, ReconstructionStepSettings(problem=problem), forces=forces
    )
    validation = done.get("grf_validation", {})
    feet = {}
    for foot, entry in (validation.get("feet") or {}).items():
        if entry.get("available"):
            z = entry.get("z", {})
            feet[foot] = {
                "r": validation["vertical_r"].get(foot),
                "rmse_bw": validation["vertical_rmse_bw"].get(foot),
                "peak_model_n": z.get("peak_model_n"),
                "peak_measured_n": z.get("peak_measured_n"),
            }
    return {
        "converged": done.get("converged"),
        "iterations": done.get("iterations"),
        "joint_rms_deg": done.get("joint_rms_deg"),
        "feet": feet,
    }


def _setting(text: str) -> tuple[str, float | str]:
    name, value = text.split("=")
    try:
        return name, float(value)
    except ValueError:
        return name, value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*")
    parser.add_argument("--cutoffs", type=float, nargs="+", default=[6.0, 10.0])
    parser.add_argument("--out", type=Path, default=Path("/tmp/humoc_peak_diagnosis"))
    parser.add_argument("--json", type=Path)
    parser.add_argument(
        "--mass-from-plates",
        action="store_true",
        help="give the IK the mass the plates weigh (humoc.mocap.body_size.mass_from_plates)",
    )
    parser.add_argument("--trend", choices=[t.value for t in ReferenceTrend], default="linear")
    parser.add_argument(
        "--solve",
        nargs="*",
        type=_setting,
        metavar="NAME=VALUE",
        help="also reconstruct from each IK folder, with these ReconstructionSettings changed",
    )
    args = parser.parse_args()
    chosen = [r for r in WALKS if not args.names or any(n in r.path for n in args.names)]
    table = []
    for recording in chosen:
        trial = load_trial(
            DATA / recording.path, None, DATA / recording.forces if recording.forces else None
        )
        for cutoff in args.cutoffs:
            name = Path(recording.path).stem
            mass = mass_from_plates(trial).value if args.mass_from_plates else None
            suffix = "" if mass is None else f"_m{mass:.1f}"
            folder = run_ik(recording, cutoff, args.out / f"{name}_c{cutoff:g}{suffix}", mass)
            if folder is None:
                continue
            for row in diagnose(trial, load_ik_result(folder), ReferenceTrend(args.trend)):
                row.update(file=name, cutoff_hz=cutoff)
                table.append(row)
                print(
                    f"{name:38s} {cutoff:4g} Hz {row['foot']:5s} plate {row['plate_peak_n']:6.0f} "
                    f"| ik {row['ik_peak_n']:6.0f} r {row['ik_r']:.2f} "
                    f"rmse {100 * row['ik_rmse_bw']:4.1f} % "
                    f"| ref {row['reference_peak_n']:6.0f} r {row['reference_r']:.2f} "
                    f"rmse {100 * row['reference_rmse_bw']:4.1f} % | thirds plate "
                    + "/".join(f"{x:.2f}" for x in row["plate_thirds_bw"])
                    + " ik "
                    + "/".join(f"{x:.2f}" for x in row["ik_thirds_bw"])
                    + " ref "
                    + "/".join(f"{x:.2f}" for x in row["reference_thirds_bw"]),
                    flush=True,
                )
            if args.solve is not None:
                changes = dict(args.solve)
                tag = "_".join(f"{k}{v}" for k, v in changes.items()) or "defaults"
                done = solve(recording, folder, folder / f"solve_{tag}", changes)
                done.update(file=name, cutoff_hz=cutoff, changes=changes)
                table.append(done)
                feet = "; ".join(
                    f"{foot} r {f['r']:.3f} RMSE {100 * f['rmse_bw']:.1f} % "
                    f"peak {f['peak_model_n']:.0f}/{f['peak_measured_n']:.0f}"
                    for foot, f in sorted(done["feet"].items())
                )
                print(
                    f"{name:38s} {cutoff:4g} Hz solve {tag}: converged {done['converged']} "
                    f"{done['iterations']} it, joint {done['joint_rms_deg']:.2f} deg; {feet}",
                    flush=True,
                )
    if args.json:
        args.json.write_text(json.dumps(table, indent=1, default=float))


if __name__ == "__main__":
    main()

"""Benchmark: kinematic heel strikes, as detected and moved to the IK foot's touchdown,
against the force plates' heel strikes on every walking recording of ``lab_corpus``.

An out-of-sample check of ``heel_strike_timing="ik-contact"``: the plates are the ground
truth and nothing here is fitted to them. For each recording:

* (a) the kinematic detector alone (``detect_gait_events(trial, "kinematics")``, plates
  ignored);
* (b) the same events moved by :func:`ik_touchdowns` with the trial's IK (``humoc ik`` run
  through the command line, ``--range gait`` as ``humoc reconstruct`` runs it), on the model
  the reconstruction would build (hallux at the metatarsals, contact points fitted on the
  flat-foot windows of the stride that holds the heel strike, from the kinematic events);
* each plate heel strike (``force_plate`` events) is matched with the kinematic heel strike
  of the same foot nearest it within ``MATCH_S``; the table gives the count and the mean
  signed (detected - plate) and mean absolute differences [ms] of (a) and (b), and on how
  many strikes (b) is the closer.

    OPENBLAS_NUM_THREADS=1 PYTHONPATH=src .venv/bin/python benchmarks/heel_strike_timing.py \
        [name ...] [--ik-dir DIR]

``name`` picks recordings by a part of their file name; ``--ik-dir`` keeps the IK folders
there and reuses those already written (default a temporary folder).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from lab_corpus import (  # noqa: E402
    DATA,
    RECORDINGS,
    Recording,
    _commit,
    _error_line,
    run_asking,
)

from humoc.dynamics import ModelFunctions  # noqa: E402
from humoc.errors import InputError  # noqa: E402
from humoc.mocap import EventKind, detect_gait_events, load_ik_result, load_trial  # noqa: E402
from humoc.studies.gait_reconstruction.events import (  # noqa: E402
    flat_foot_windows,
    stride_events,
)
from humoc.studies.gait_reconstruction.foot_contacts import (  # noqa: E402
    fit_contact_points,
    hallux_at_metatarsals,
)
from humoc.studies.gait_reconstruction.ik_timing import ik_touchdowns  # noqa: E402

#: A kinematic heel strike this close [s] to a plate heel strike of the same foot is the same
#: foot contact (as ``compare_with_file_events``).
MATCH_S = 0.2
_STRIDE_HEEL_STRIKES = ("heel_strike_A", "heel_strike_B", "heel_strike_B_before")


def run_ik(recording: Recording, folder: Path) -> str | None:
    """``humoc ik`` into ``folder`` (kept when it holds a result); None or the reason it failed."""
    if (folder / "results.json").is_file():
        return None
    arguments = ["ik", str(DATA / recording.path), "--range", "gait"]
    if recording.static:
        arguments += ["--static", str(DATA / recording.static)]
    if recording.forces:
        arguments += ["--forces", str(DATA / recording.forces)]
    arguments += ["--out", str(folder), "--force"]
    code, output, _, _ = run_asking(recording, arguments)
    return None if code == 0 else _error_line(output)


def moved_heel_strikes(kinematic, ik) -> dict[float, float]:
    """Each kinematic heel strike's time [s] -> its time after :func:`ik_touchdowns`, on the
    model of the first stride (from a toe off) that holds it; strikes in no stride are left
    out."""
    q, time_s = ik.result.q, ik.result.time_s
    base = hallux_at_metatarsals(ik.model)
    moved: dict[float, float] = {}
    for toe_off in (e for e in kinematic if e.kind is EventKind.TOE_OFF):
        try:
            stride = stride_events(kinematic, toe_off.time_s)
        except InputError:
            continue
        if abs(stride["toe_off_A"].time_s - toe_off.time_s) > 1e-9:
            continue
        strikes = sorted(
            (stride[k] for k in _STRIDE_HEEL_STRIKES if k in stride), key=lambda e: e.time_s
        )
        if all(s.time_s in moved for s in strikes):
            continue
        model, _ = fit_contact_points(base, q, time_s, flat_foot_windows(stride))
        events, _ = ik_touchdowns(ModelFunctions(model), q, time_s, strikes)
        for before, after in zip(strikes, events, strict=True):
            moved.setdefault(before.time_s, after.time_s)
    return moved


def _nearest(event, candidates):
    same = [c for c in candidates if c.side is event.side]
    if not same:
        return None
    best = min(same, key=lambda c: abs(c.time_s - event.time_s))
    return best if abs(best.time_s - event.time_s) <= MATCH_S else None


def recording_row(recording: Recording, ik_root: Path) -> dict:
    """Plate heel strikes of one recording beside (a) and (b) (module doc)."""
    row: dict = {"file": recording.path, "pairs": []}
    forces = DATA / recording.forces if recording.forces else None
    trial = load_trial(DATA / recording.path, None, forces)
    plates = [
        e for e in detect_gait_events(trial, "force_plate") if e.kind is EventKind.HEEL_STRIKE
    ]
    kinematic = detect_gait_events(trial, "kinematics")
    strikes = [e for e in kinematic if e.kind is EventKind.HEEL_STRIKE]
    row["plate_heel_strikes"] = len(plates)
    if not plates:
        row["status"] = "no plate heel strike"
        return row
    if not strikes:
        row["status"] = "no kinematic heel strike"
        return row
    folder = ik_root / Path(recording.path).stem
    failure = run_ik(recording, folder)
    if failure:
        row["status"] = f"ik failed: {failure}"
        return row
    moved = moved_heel_strikes(kinematic, load_ik_result(folder))
    for plate in plates:
        match = _nearest(plate, strikes)
        if match is None or match.time_s not in moved:
            continue
        row["pairs"].append((match.time_s - plate.time_s, moved[match.time_s] - plate.time_s))
    row["status"] = ""
    return row


def _stats(pairs) -> str:
    if not pairs:
        return "| 0 | | | | | |"
    a, b = (1000.0 * np.array([p[k] for p in pairs]) for k in (0, 1))
    return (
        f"| {len(pairs)} | {a.mean():+.0f} | {np.abs(a).mean():.0f} "
        f"| {b.mean():+.0f} | {np.abs(b).mean():.0f} | {int(np.sum(np.abs(b) < np.abs(a)))} |"
    )


def table(rows) -> str:
    lines = [
        "| recording | plate heel strikes matched | (a) kinematic: signed [ms] "
        "| (a) absolute [ms] | (b) IK touchdown: signed [ms] | (b) absolute [ms] "
        "| (b) closer | note |",
        "|---|---|---|---|---|---|---|---|",
    ]
    everything = []
    for row in rows:
        everything += row["pairs"]
        note = row["status"] or (
            f"{row['plate_heel_strikes'] - len(row['pairs'])} unmatched"
            if len(row["pairs"]) < row["plate_heel_strikes"]
            else ""
        )
        lines.append(f"| {Path(row['file']).name} {_stats(row['pairs'])} {note} |")
    lines.append(f"| all {_stats(everything)} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help="parts of recording file names")
    parser.add_argument("--ik-dir", type=Path, help="keep (and reuse) the IK folders here")
    args = parser.parse_args(argv)
    chosen = [
        r
        for r in RECORDINGS
        if r.command == "reconstruct" and (not args.names or any(n in r.path for n in args.names))
    ]
    with tempfile.TemporaryDirectory() as temporary:
        root = args.ik_dir or Path(temporary)
        rows = []
        for recording in chosen:
            rows.append(recording_row(recording, root))
            print(f"{recording.path}: {rows[-1]['status'] or 'done'}", file=sys.stderr)
    print(table(rows))
    print(f"\ncommit {_commit()}, load average {os.getloadavg()[0]:.1f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark: every walking recording under ../shared/data/mocap/ through ``humoc reconstruct``.

Each recording is run as a user would run it: the command line in a subprocess, with only
what the file lacks: its static trial where one exists, ``--forces`` for a TRC's ground
reactions, and ``--mass``/``--height`` only when the run is refused for want of them (the
run is then repeated with the value below, and the table says it was given). The sit-to-stand
recording is not a walk: it goes through ``humoc ik`` only (its IK marker RMS is a target
too). A recording that cannot be reconstructed appears with the reason humoc gives.

Writes ``benchmarks/results/lab_corpus.json`` (every row, the commit and the date) and
``benchmarks/results/lab_corpus.md`` (the table of ``benchmarks/RESULTS.md``).

    OPENBLAS_NUM_THREADS=1 PYTHONPATH=src .venv/bin/python benchmarks/lab_corpus.py [name ...]

``name`` picks recordings by a part of their file name; ``--out DIR`` keeps the result
folders there (default a temporary folder).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "mocap"
RESULTS = Path(__file__).parent / "results"
TIMEOUT_S = 1500


@dataclass(frozen=True)
class Recording:
    """One recording: its file, its static trial and ground reactions where they exist, the
    vendor, and the values to give when humoc asks for a mass, height or sex (the subject's
    where the source publishes them, else 70 kg, 1.70 m, female); ``tuning``: the
    reconstruction's weights were chosen on this recording, so its figures are in-sample."""

    path: str
    vendor: str
    static: str | None = None
    forces: str | None = None
    mass_kg: float = 70.0
    height_m: float = 1.70
    sex: str = "female"
    command: str = "reconstruct"
    tuning: bool = False


RECORDINGS = (
    Recording(
        "gait_fullbody/btk_PiG_Motion-FlatFoot-Full.c3d",
        "Vicon Nexus (Plug-in-Gait full body)",
        "gait_fullbody/btk_PiG_Calibration-FlatFoot-Full.c3d",
        mass_kg=47.5,
        height_m=1.505,
        tuning=True,
    ),
    Recording(
        "gait_multistride/c3dparser_RCH.08.c3d",
        "Vicon (lower body + trunk)",
        "gait_multistride/c3dparser_RCH.01_static.c3d",
        mass_kg=48.8,
        tuning=True,
    ),
    Recording(
        "gait_multistride/btk_FunctionalWalk.c3d",
        "Vicon (Plug-in-Gait, BTK sample)",
        "gait_multistride/btk_FunctionalStatic.c3d",
        mass_kg=60.0,
    ),
    Recording(
        "gait_trc_mot/osm_rajagopal_motion_capture_walk.trc",
        "OpenSim TRC/MOT (Rajagopal)",
        "gait_trc_mot/osm_rajagopal_static_walk_1.trc",
        forces="gait_trc_mot/osm_rajagopal_grf_walk.mot",
    ),
    Recording("labs/ezc3d_BTS_walk.c3d", "BTS (Davis)"),
    Recording("labs/c3dorg_codamotion_gaitwands.c3d", "Codamotion (wands)"),
    Recording(
        "labs/c3dorg_ist_gait.c3d",
        "Innovative Sports Training (anatomical landmarks)",
        "labs/c3dorg_ist_static.c3d",
    ),
    Recording("labs/c3dorg_vicon_cgm24_walk.c3d", "Vicon pyCGM2 (CGM 2.4)"),
    Recording("labs/c3dorg_gait_pig_prefixed.c3d", "Vicon (Plug-in-Gait, prefixed labels)"),
    Recording("labs/c3dorg_newwalk_duplicates.c3d", "Motion Analysis (Helen Hayes)"),
    Recording("labs/c3dorg_nexgen_noplates.c3d", "NexGen Ergonomics"),
    Recording(
        "sit_to_stand/nimble_Subject4_STS1.trc",
        "OpenSim TRC (nimblephysics, sit-to-stand)",
        "sit_to_stand/nimble_Subject4_static1.trc",
        mass_kg=62.6,
        height_m=1.68,
        command="ik",
    ),
)

_ASKS = {name: re.compile(f"--{name}") for name in ("mass", "height", "sex")}


def _run(arguments: list[str]) -> tuple[int, str, float]:
    path = os.pathsep.join(p for p in (str(ROOT / "src"), os.environ.get("PYTHONPATH")) if p)
    env = {**os.environ, "PYTHONPATH": path, "OPENBLAS_NUM_THREADS": "1"}
    started = time.perf_counter()
    try:
        done = subprocess.run(
            [sys.executable, "-m", "humoc.cli.main", *arguments],
            capture_output=True,
            text=True,
            env=env,
            timeout=TIMEOUT_S,
            cwd=ROOT,
        )
        output, code = done.stdout + done.stderr, done.returncode
    except subprocess.TimeoutExpired as error:
        output, code = f"{error.stdout or ''}\ntimeout after {TIMEOUT_S} s", -1
    return code, output, time.perf_counter() - started


def run_asking(recording: Recording, arguments: list[str]) -> tuple[int, str, float, list[str]]:
    """Run the command line; where humoc refuses for want of a mass, height or sex, run it
    again with the recording's value for it (as a user answering the message would).
    Returns the last exit code and output, the wall time of all runs [s] and the options
    added."""
    given: list[str] = []
    wall = 0.0
    while True:
        code, output, seconds = _run(arguments + given)
        wall += seconds
        asked = [
            name
            for name, pattern in _ASKS.items()
            if code != 0 and pattern.search(_error_line(output)) and f"--{name}" not in given
        ]
        if not asked:
            return code, output, wall, given
        for name in asked:
            value = {"mass": recording.mass_kg, "height": recording.height_m}.get(name)
            given += [f"--{name}", recording.sex if value is None else f"{value:g}"]


def _error_line(output: str) -> str:
    lines = [line for line in output.splitlines() if "error" in line.lower()]
    text = lines[-1] if lines else (output.strip().splitlines() or ["no output"])[-1]
    return text.replace("humoc: error: ", "").strip()


def _json(path: Path) -> dict:
    return json.loads(path.read_text()) if path.is_file() else {}


def _marker_set(ik: dict, output: str) -> str:
    value = ik.get("marker_set")
    if isinstance(value, dict) and value.get("name"):
        return str(value["name"])
    match = re.search(r"marker set[: ]+([\w.+/-]+)", output, re.IGNORECASE)
    return match.group(1) if match else ""


def run_recording(recording: Recording, out: Path) -> dict:
    """One row of the table: run, re-run with a mass/height when asked, read the folders."""
    trial = DATA / recording.path
    arguments = [recording.command, str(trial)]
    if recording.static:
        arguments += ["--static", str(DATA / recording.static)]
    if recording.forces:
        arguments += ["--forces", str(DATA / recording.forces)]
    arguments += ["--out", str(out), "--force"]
    code, output, wall, given = run_asking(recording, arguments)
    ik_folder = out if recording.command == "ik" else out / "ik"
    ik = _json(ik_folder / "results.json")
    row = {
        "file": recording.path,
        "vendor": recording.vendor,
        "command": recording.command,
        "given": " ".join(_file_options(recording) + given),
        "exit_code": code,
        "wall_s": wall,
        "marker_set": _marker_set(ik, output),
    }
    if ik:
        row.update(
            {
                "markers_used": len(ik.get("markers", [])) - len(ik.get("markers_dropped", [])),
                "markers_dropped": ik.get("markers_dropped", []),
                "markers_down_weighted": ik.get("markers_down_weighted", []),
                "ik_marker_rms_m": ik.get("marker_rms_m"),
                "joint_range": ik.get("joint_range"),
                "bound_warnings": ik.get("bound_warnings", {}),
                "events": _events(ik.get("events", [])),
                "mass_kg": (ik.get("model") or {}).get("subject", {}).get("mass_kg"),
                "height_m": (ik.get("model") or {}).get("subject", {}).get("height_m"),
                "mass_source": (ik.get("body") or {}).get("mass_source"),
                "mass_estimate": (ik.get("body") or {}).get("mass_estimate"),
                "height_source": (ik.get("body") or {}).get("height_source"),
            }
        )
    if recording.command == "ik":
        row["status"] = "ik only (not a walk)" if code == 0 else _error_line(output)
        return row
    recon = _json(out / "results.json")
    if not recon:
        row["status"] = _error_line(output)
        return row
    validation = recon.get("grf_validation", {})
    row.update(
        {
            "status": "converged" if recon.get("converged") else "not converged",
            "converged": bool(recon.get("converged")),
            "iterations": recon.get("iterations"),
            "solve_s": recon.get("solve_s"),
            "joint_rms_deg": recon.get("joint_rms_deg"),
            "vertical_r": validation.get("vertical_r", {}),
            "vertical_rmse_bw": validation.get("vertical_rmse_bw", {}),
            "grf_reason": None if validation.get("available") else validation.get("reason"),
            "joint_rms_largest_deg": dict(
                sorted((recon.get("joint_rms_by_dof_deg") or {}).items(), key=lambda kv: -kv[1])[:3]
            ),
            "feet": _feet(validation),
            "stride_s": recon.get("stride_s"),
        }
    )
    return row


def _feet(validation: dict) -> dict:
    """Per covered foot: the vertical peaks (model / plate), their times, the covered span."""
    feet = {}
    for foot, entry in (validation.get("feet") or {}).items():
        strikes = [
            {
                k: s.get(k)
                for k in (
                    "plate",
                    "loaded_s",
                    "clean",
                    "farthest_outside_m",
                    "farthest_point",
                    "other_foot_inside_m",
                    "reason",
                )
            }
            for s in entry.get("strikes", [])
        ]
        if not entry.get("available"):
            feet[foot] = {
                "reason": entry.get("reason"),
                "strikes": strikes,
                "z_if_counted": entry.get("z_if_counted"),
            }
            continue
        z = entry.get("z", {})
        feet[foot] = {
            "plates": entry.get("plates"),
            "covered_s": entry.get("covered_s"),
            "nodes": entry.get("nodes"),
            "peak_model_n": z.get("peak_model_n"),
            "peak_measured_n": z.get("peak_measured_n"),
            "peak_model_s": z.get("peak_model_s"),
            "peak_measured_s": z.get("peak_measured_s"),
            "cop_rmse_m": entry.get("cop_rmse_m"),
            "strikes": strikes,
            "left_out": entry.get("left_out"),
        }
    return feet


def _file_options(recording: Recording) -> list[str]:
    return (["--static"] if recording.static else []) + (["--forces"] if recording.forces else [])


def _events(events: list[dict]) -> str:
    counts: dict[str, int] = {}
    for event in events:
        counts[event["kind"]] = counts.get(event["kind"], 0) + 1
    return ", ".join(f"{n} {kind}" for kind, n in sorted(counts.items()))


def _commit() -> str:
    try:
        return subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT
        ).stdout.strip()
    except OSError:
        return "unknown"


def _mass(row: dict) -> str:
    if row.get("mass_kg") is None:
        return ""
    estimate = row.get("mass_estimate") or {}
    if estimate.get("method"):
        method = estimate["method"].split(",")[0].split(" (")[0]
        return f"{row['mass_kg']:.1f} ± {estimate['spread']:.1f} (plates: {method})"
    return f"{row['mass_kg']:.1f} ({row.get('mass_source') or '?'})"


def _not_covered(row: dict) -> str:
    """The feet the plates touch but do not cover cleanly, with why."""
    parts = []
    for foot, entry in sorted((row.get("feet") or {}).items()):
        if entry.get("reason") and entry.get("strikes"):
            parts.append(f"{foot[0].upper()}: {entry['reason']}")
        elif entry.get("left_out"):
            parts.append(f"{foot[0].upper()} (part left out): {entry['left_out']}")
    return "; ".join(parts).replace("|", "/") or "-"


def _cm(value) -> str:
    return "" if value is None else f"{100 * value:.2f}"


#: The recordings the reconstruction's weights were chosen on (in-sample).
TUNING = frozenset(r.path for r in RECORDINGS if r.tuning)


def _role(row: dict) -> str:
    return "tuning (in-sample)" if row["file"] in TUNING else "held out"


def table(rows: list[dict]) -> str:
    """The markdown table of the rows."""
    head = (
        "| file | vendor | role | given | mass kg (source) | marker set | markers used / dropped |"
        " IK RMS cm | events | result | iterations | wall s | joint RMS vs IK deg | vertical r |"
        " vertical RMSE % BW | not covered (clean-strike check) |"
    )
    lines = [head, "|" + "---|" * 16]
    for row in rows:
        dropped = ", ".join(row.get("markers_dropped", [])) or "none"
        used = f"{row['markers_used']} / {dropped}" if "markers_used" in row else ""
        feet = sorted(row.get("vertical_r", {}))
        r = ", ".join(f"{f[0].upper()} {row['vertical_r'][f]:.3f}" for f in feet)
        rmse = ", ".join(f"{f[0].upper()} {100 * row['vertical_rmse_bw'][f]:.1f}" for f in feet)
        joint = row.get("joint_rms_deg")
        lines.append(
            "| "
            + " | ".join(
                [
                    Path(row["file"]).name,
                    row["vendor"],
                    _role(row),
                    row["given"] or "-",
                    _mass(row),
                    row.get("marker_set", ""),
                    used,
                    _cm(row.get("ik_marker_rms_m")),
                    row.get("events", ""),
                    row["status"].replace("|", "/"),
                    "" if row.get("iterations") is None else str(row["iterations"]),
                    f"{row['wall_s']:.0f}",
                    "" if joint is None else f"{joint:.2f}",
                    r,
                    rmse,
                    _not_covered(row),
                ]
            )
            + " |"
        )
    return "\n".join(lines) + "\n"


#: Issue targets: IK marker RMS [m], joint RMS vs IK [deg], vertical r and RMSE [BW] per foot.
TARGETS = {"ik_rms_m": 0.02, "joint_rms_deg": 2.0, "vertical_r": 0.9, "vertical_rmse_bw": 0.10}


def acceptance(rows: list[dict]) -> dict:
    """The targets over the rows: recordings reconstructed and converged, IK RMS and joint RMS
    within their targets, and the covered feet with r and RMSE both within theirs."""
    walks = [r for r in rows if r["command"] == "reconstruct" and "converged" in r]
    feet = [(r, f) for r in walks for f in r.get("vertical_r", {})]
    good = [
        f"{Path(r['file']).stem}:{f}"
        for r, f in feet
        if r["vertical_r"][f] >= TARGETS["vertical_r"]
        and r["vertical_rmse_bw"][f] <= TARGETS["vertical_rmse_bw"]
    ]
    ik_rows = [r for r in rows if r.get("ik_marker_rms_m") is not None]
    held_walks = [r for r in walks if r["file"] not in TUNING]
    held_feet = [(r, f) for r in held_walks for f in r.get("vertical_r", {})]
    return {
        "reconstructed": len(walks),
        "converged": sum(r["converged"] for r in walks),
        "ik_rms_within": sum(r["ik_marker_rms_m"] <= TARGETS["ik_rms_m"] for r in ik_rows),
        "ik_rms_rows": len(ik_rows),
        "joint_rms_within": sum(r["joint_rms_deg"] <= TARGETS["joint_rms_deg"] for r in walks),
        "feet": len(feet),
        "feet_within": len(good),
        "feet_within_list": good,
        "held_out_walks": len(held_walks),
        "held_out_joint_rms_within": sum(
            r["joint_rms_deg"] <= TARGETS["joint_rms_deg"] for r in held_walks
        ),
        "held_out_feet": len(held_feet),
        "held_out_feet_within": sum(f"{Path(r['file']).stem}:{f}" in good for r, f in held_feet),
        "refused": {
            Path(r["file"]).name: r["status"] for r in rows if r["exit_code"] not in (0, 1)
        },
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="parts of file names to run (default all)")
    parser.add_argument("--out", type=Path, help="keep the result folders here")
    parser.add_argument(
        "--summarise", action="store_true", help="only rewrite the table of the last run's JSON"
    )
    args = parser.parse_args()
    if args.summarise:
        payload = json.loads((RESULTS / "lab_corpus.json").read_text())
        payload["acceptance"] = acceptance(payload["rows"])
        (RESULTS / "lab_corpus.json").write_text(json.dumps(payload, indent=2) + "\n")
        (RESULTS / "lab_corpus.md").write_text(table(payload["rows"]))
        print(table(payload["rows"]), json.dumps(payload["acceptance"], indent=1))
        return 0
    chosen = [r for r in RECORDINGS if not args.names or any(n in r.path for n in args.names)]
    folder = args.out or Path(tempfile.mkdtemp(prefix="humoc_corpus_"))
    rows = []
    load = os.getloadavg()[0]
    for recording in chosen:
        name = Path(recording.path).stem
        print(f"{name} ...", flush=True)
        row = run_recording(recording, folder / name)
        print(f"  {row['status']} ({row['wall_s']:.0f} s)", flush=True)
        rows.append(row)
    RESULTS.mkdir(exist_ok=True)
    payload = {
        "benchmark": "lab_corpus",
        "commit": _commit(),
        "date_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "load_average_at_start": load,
            "load_average_at_end": os.getloadavg()[0],
        },
        "rows": rows,
        "acceptance": acceptance(rows),
    }
    (RESULTS / "lab_corpus.json").write_text(json.dumps(payload, indent=2) + "\n")
    markdown = table(rows)
    (RESULTS / "lab_corpus.md").write_text(markdown)
    print()
    print(markdown)
    print(json.dumps(payload["acceptance"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())

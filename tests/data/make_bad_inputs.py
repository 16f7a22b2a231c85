"""Write humoc's corpus of bad inputs (and two good controls) into a folder.

Every file is made from humoc's own synthetic data: the Plug-in-Gait markers of the 34-DoF
gait model (a 1.70 m, 60 kg subject) walking at 1.2 m/s along file +x, Z up, 100 Hz, 1.2 s,
written as C3D (mm, PROCESSING:Bodymass/Height) and TRC (mm). The defects:

===================== ==============================================================
``good.c3d``           control: no defect (and no force plates: events from kinematics)
``good.trc``           control: the same markers as TRC (no subject data in the file)
``truncated.c3d``      the first half of good.c3d
``nan_gaps.c3d``       the pelvis markers missing (NaN) in every frame, gaps elsewhere
``zeros.c3d``          the same gaps stored as exact zeros, as some exporters do
``duplicate.c3d``      two points labelled LASI
``duplicate.trc``      two columns labelled LASI
``no_mass.c3d``        good.c3d without PROCESSING:Bodymass and Height
``wrong_units.trc``    metre values in a file that says ``Units mm``
``wrong_scale.c3d``    millimetre values in a file whose POINT:UNITS says m
``unreadable.trc``     bytes that are no TRC
``short.trc``          the first four lines of good.trc (a header cut short)
``ragged.trc``         good.trc with its last row cut after 20 values
``empty/``             an empty folder
===================== ==============================================================

    .venv/bin/python tests/data/make_bad_inputs.py FOLDER
"""

from __future__ import annotations

import sys
from pathlib import Path

import ezc3d
import numpy as np

from humoc.anthropometry import Subject
from humoc.mocap.inverse_kinematics import MarkerKinematics
from humoc.model import PLUG_IN_GAIT_FULL_BODY, build_gait_model

RATE_HZ = 100.0
N_FRAMES = 120
SUBJECT = Subject("female", 1.70, 60.0)
PELVIS = ("LASI", "RASI", "LPSI", "RPSI")


def synthetic_walk() -> tuple[tuple[str, ...], np.ndarray]:
    """(labels, positions [m], (frames, markers, 3)) of the model walking along +x."""
    model = build_gait_model(SUBJECT)
    kinematics = MarkerKinematics(model, PLUG_IN_GAIT_FULL_BODY)
    names = list(model.dof_names)
    t = np.arange(N_FRAMES) / RATE_HZ
    phase = 2.0 * np.pi * 0.9 * t  # strides per second
    q = np.zeros((N_FRAMES, model.nq))
    q[:, names.index("pelvis_transX")] = 1.2 * t
    for side, shift in (("right", 0.0), ("left", np.pi)):
        q[:, names.index(f"hip_{side}_rotY")] = -0.3 * np.sin(phase + shift)
        q[:, names.index(f"knee_{side}_rotY")] = 0.35 * (1.0 - np.cos(phase + shift))
    positions = np.stack([kinematics.positions(frame) for frame in q])
    heels = [PLUG_IN_GAIT_FULL_BODY.index(m) for m in ("LHEE", "RHEE", "LTOE", "RTOE")]
    positions[..., 2] -= np.nanmin(positions[:, heels, 2]) - 0.02  # the feet on the floor
    return PLUG_IN_GAIT_FULL_BODY, positions


def write_c3d(path: Path, labels, positions_m, unit: str = "mm", subject: bool = True) -> Path:
    factor = 1000.0 if unit == "mm" else 1.0
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [RATE_HZ]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(labels)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = [unit]
    points = np.ones((4, len(labels), positions_m.shape[0]))
    points[:3] = np.transpose(factor * positions_m, (2, 1, 0))
    c3d["data"]["points"] = points
    if subject:
        c3d.add_parameter("PROCESSING", "Bodymass", [SUBJECT.mass_kg])
        c3d.add_parameter("PROCESSING", "Height", [1000.0 * SUBJECT.height_m])
    c3d.write(str(path))
    return path


def write_trc(path: Path, labels, positions, unit: str = "mm") -> Path:
    """A TRC of ``positions`` as given (already in the unit the header states)."""
    n = positions.shape[0]
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
        "\tOrigNumFrames",
        f"{RATE_HZ:g}\t{RATE_HZ:g}\t{n}\t{len(labels)}\t{unit}\t{RATE_HZ:g}\t1\t{n}",
        "Frame#\tTime\t" + "\t\t\t".join(labels),
        "\t\t" + "\t".join(f"{a}{i + 1}" for i in range(len(labels)) for a in "XYZ"),
        "",
    ]
    for k in range(n):
        cells = ["" if np.isnan(v) else f"{v:.6g}" for v in positions[k].ravel()]
        lines.append(f"{k + 1}\t{k / RATE_HZ:.4f}\t" + "\t".join(cells))
    path.write_text("\n".join(lines) + "\n")
    return path


def _with_gaps(labels, positions_m, fill: float) -> np.ndarray:
    gappy = positions_m.copy()
    for name in PELVIS:
        gappy[:, labels.index(name), :] = fill
    gappy[30:45, labels.index("LKNE"), :] = fill
    gappy[60:70, labels.index("RHEE"), :] = fill
    return gappy


def make_bad_inputs(folder: str | Path) -> dict[str, Path]:
    """Write the corpus (module doc) into ``folder``; return the paths by name."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    labels, positions = synthetic_walk()
    labels = list(labels)
    files = {
        "good.c3d": write_c3d(folder / "good.c3d", labels, positions),
        "good.trc": write_trc(folder / "good.trc", labels, 1000.0 * positions),
        "nan_gaps.c3d": write_c3d(
            folder / "nan_gaps.c3d", labels, _with_gaps(labels, positions, np.nan)
        ),
        "zeros.c3d": write_c3d(folder / "zeros.c3d", labels, _with_gaps(labels, positions, 0.0)),
        "no_mass.c3d": write_c3d(folder / "no_mass.c3d", labels, positions, subject=False),
        "wrong_units.trc": write_trc(folder / "wrong_units.trc", labels, positions, unit="mm"),
        "wrong_scale.c3d": write_c3d(
            folder / "wrong_scale.c3d", labels, 1000.0 * positions, unit="m"
        ),
    }
    twice = [*labels[:-1], "LASI"]  # the last marker's column carries a second LASI
    files["duplicate.c3d"] = write_c3d(folder / "duplicate.c3d", twice, positions)
    files["duplicate.trc"] = write_trc(folder / "duplicate.trc", twice, 1000.0 * positions)
    whole = files["good.c3d"].read_bytes()
    files["truncated.c3d"] = folder / "truncated.c3d"
    files["truncated.c3d"].write_bytes(whole[: len(whole) // 2])
    lines = files["good.trc"].read_text().splitlines(keepends=True)
    files["short.trc"] = folder / "short.trc"
    files["short.trc"].write_text("".join(lines[:4]))
    files["ragged.trc"] = folder / "ragged.trc"
    last = "\t".join(lines[-1].split("\t")[:20])
    files["ragged.trc"].write_text("".join(lines[:-1]) + last + "\n")
    files["unreadable.trc"] = folder / "unreadable.trc"
    files["unreadable.trc"].write_bytes(bytes(range(256)) * 8)
    files["empty"] = folder / "empty"
    files["empty"].mkdir(exist_ok=True)
    return files


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    for name, path in make_bad_inputs(sys.argv[1]).items():
        print(f"{name}: {path}")

"""Writes marker trajectories as an OpenSim TRC file (``PathFileType 4``), the markers' input of
OpenSim's scaling and inverse-kinematics tools.

Positions are written in metres in humoc's frame (x forward, y left, z up: the frame of the
exported ``model.osim``), 6 decimals (1 micrometre); a gap is ``NaN``, which OpenSim's tools
skip; markers never recorded are left out. :func:`humoc.mocap.opensim_files.read_trc` reads
the file back.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from humoc.mocap.trial import MarkerTrajectories


def write_trc(path: str | Path, markers: MarkerTrajectories) -> Path:
    """Write ``markers`` to ``path`` (parent folders are created); returns the path."""
    path = Path(path)
    seen = np.isfinite(markers.positions_m).all(axis=2).any(axis=0)
    labels = [label for label, kept in zip(markers.labels, seen, strict=True) if kept]
    positions = markers.positions_m[:, seen]
    n, rate = markers.n_frames, f"{markers.rate_hz:g}"
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
        "\tOrigNumFrames",
        f"{rate}\t{rate}\t{n}\t{len(labels)}\tm\t{rate}\t1\t{n}",
        "Frame#\tTime\t" + "\t\t\t".join(labels),
        "\t\t" + "\t".join(f"X{k}\tY{k}\tZ{k}" for k in range(1, len(labels) + 1)),
    ]
    for frame, t in enumerate(markers.time_s):
        cells = [str(frame + 1), f"{t:.6f}"]
        cells += [f"{v:.6f}" if np.isfinite(v) else "NaN" for v in positions[frame].ravel()]
        lines.append("\t".join(cells))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path

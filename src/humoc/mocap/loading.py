"""One entry point for recordings: :func:`load_trial` picks the reader from the suffix."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from humoc.errors import InputError
from humoc.mocap.c3d import read_c3d
from humoc.mocap.frames import check_body_size, detect_frame, to_internal
from humoc.mocap.marker_definitions import resolve_markers
from humoc.mocap.marker_sets import MarkerMap, is_model_output, strip_prefix
from humoc.mocap.opensim_files import (
    ground_reaction_columns,
    ground_reactions,
    read_storage,
    read_trc,
)
from humoc.mocap.trial import MarkerTrajectories, Trial

_LENGTH_SCALE = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
SUFFIXES = (".c3d", ".trc", ".mot", ".sto")


def load_trial(
    path: str | Path,
    marker_map: MarkerMap | Mapping[str, str] | str | Path | None = None,
    forces: str | Path | None = None,
) -> Trial:
    """Read a C3D or TRC recording into a :class:`Trial` in the internal frame.

    Args:
        path: a ``.c3d`` (markers, plates, events, subject data) or ``.trc`` (markers).
        marker_map: the marker set: a definition or the name or file of one
            (:mod:`humoc.mocap.marker_definitions`), or a renaming map (a
            :class:`MarkerMap`, a dict, a JSON/CSV file of :mod:`humoc.mocap.marker_sets`, or
            a bundled map's name); None recognises a bundled set from the labels.
        forces: for a TRC, the ground-reaction ``.mot``/``.sto`` recorded with it (same lab
            axes and clock); ignored plates are not read.
    Raises:
        InputError: missing file, unknown suffix, unreadable or truncated file, no marker
            points, mismatched rates, a forces file that does not overlap the markers in time,
            duplicated labels holding different data, no marker set that fits.
    """
    path = Path(path)
    source = str(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise InputError(
            "file", f"unknown suffix {path.suffix!r}", f"give one of {', '.join(SUFFIXES)}", source
        )
    if not path.is_file():
        raise InputError("file", "not found", "check the path", source)
    if suffix == ".c3d":
        if forces is not None:
            raise InputError("forces", "a C3D carries its own force plates", "leave it out", source)
        return read_c3d(path, marker_map)
    if suffix in (".mot", ".sto"):
        raise InputError(
            "file",
            "a .mot/.sto holds no marker trajectories",
            "load the .trc with load_trial(trc, forces=this file), or use read_storage",
            source,
        )
    return _read_trc_trial(path, marker_map, forces)


def marker_choice(marker_map, marker_set):
    """The one of ``--marker-map`` and ``--marker-set`` given (both is an InputError)."""
    if marker_map is not None and marker_set is not None:
        raise InputError("--marker-set", "given together with --marker-map", "give one of the two")
    return marker_set if marker_set is not None else marker_map


def loading_notes(trial: Trial | None) -> list[str]:
    """What reading ``trial`` resolved on its own, and the marker set it used, as lines."""
    if trial is None:
        return []
    name = Path(trial.source).name
    lines = [f"{name}: {note}" for note in trial.notes]
    if trial.marker_set is not None:
        lines.append(f"{name}: {trial.marker_set.describe()}")
    return lines


def _read_trc_trial(path: Path, marker_map, forces) -> Trial:
    source = str(path)
    trc = read_trc(path)
    bare = [strip_prefix(label) for label in trc.labels]
    columns = [i for i, label in enumerate(bare) if not is_model_output(label)]
    if not columns:
        raise InputError("markers", "no marker columns", "", source)
    scale = _LENGTH_SCALE[trc.units]
    xyz = trc.positions[:, columns, :].copy()
    xyz[np.all(xyz == 0.0, axis=2) | np.any(np.isnan(xyz), axis=2)] = np.nan
    xyz *= scale
    labels, xyz, notes, used = resolve_markers(
        [bare[i] for i in columns], xyz, marker_map, source, [i + 1 for i in columns]
    )
    if not np.isfinite(xyz).any():
        raise InputError(
            "markers",
            "no marker has a position in any frame (every value is empty, NaN or zero)",
            "export the marker trajectories again",
            source,
        )
    check_body_size(xyz, trc.units, source, "TRC Units")

    storage, raw_forces = None, []
    if forces is not None:
        storage = read_storage(forces)
        for names in ground_reaction_columns(list(storage.columns)).values():
            raw_forces.append(np.column_stack([storage.columns[n] for n in names["force"]]))
    frame = detect_frame(labels, xyz, trc.units, scale, raw_forces)
    markers = MarkerTrajectories(
        labels=tuple(labels),
        positions_m=to_internal(xyz, frame, scale=1.0),
        rate_hz=trc.rate_hz,
        first_time_s=float(trc.time_s[0]),
    )
    plates = ()
    if storage is not None:
        times = storage.time_s
        end = markers.time_s[-1]
        if len(times) == 0 or times[-1] < markers.first_time_s or times[0] > end:
            raise InputError(
                "forces",
                f"time {times[0] if len(times) else 0:g}-{times[-1] if len(times) else 0:g} s "
                f"does not overlap the markers' {markers.first_time_s:g}-{end:g} s",
                "give the force file recorded with this marker file",
                str(forces),
            )
        plates = ground_reactions(storage, frame, str(forces))
    return Trial(
        source=source,
        markers=markers,
        force_plates=plates,
        frame=frame,
        notes=tuple(trc.notes) + tuple(notes) + (() if storage is None else storage.notes),
        marker_set=used,
    )

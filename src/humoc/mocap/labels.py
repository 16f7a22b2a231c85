"""Marker labels as files spell them: normalised spelling and duplicated labels.

* :func:`normalise_label` gives the spelling labels are matched by: the subject prefix
  (``"A22:RKNE"``, ``"Subject:RASI"``) removed, upper case, and no blanks, dots, underscores
  or hyphens, so ``"r asis"``, ``"R_ASIS"``, ``"R.ASIS"`` and ``"RASIS"`` are the same label.
* :func:`merge_duplicates` resolves labels stored more than once (some capture software
  writes a second, empty copy): the copy that holds data is kept, and copies that hold the
  same data are merged; two copies that hold different data are an error that names them.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from humoc.errors import InputError

#: Two copies of a label hold "the same data" when they differ by less than this [m]
#: wherever both are recorded.
SAME_DATA_TOLERANCE_M = 1e-4
_SEPARATORS = re.compile(r"[\s._\-]+")


def strip_prefix(label: str) -> str:
    """``"Subject:LASI"`` -> ``"LASI"``; surrounding blanks removed."""
    return label.strip().rsplit(":", 1)[-1].strip()


def normalise_label(label: str) -> str:
    """The spelling labels are compared in: no prefix, upper case, no ``" ._-"``."""
    return _SEPARATORS.sub("", strip_prefix(label)).upper()


def merge_duplicates(
    labels: Sequence[str],
    positions: np.ndarray,
    source: str | None = None,
    points: Sequence[int] | None = None,
) -> tuple[list[str], np.ndarray, list[str]]:
    """Resolve labels that appear more than once (compared by :func:`normalise_label`).

    Args:
        labels: one label per column of ``positions``.
        positions: (n_frames, n_labels, 3) [m]; NaN is a gap.
        source: the file, named in errors.
        points: the file's point number of each column (1-based), named in messages;
            default the column numbers.
    Returns:
        (labels, positions, notes): one column per distinct label, in the order of first
        appearance, keeping the spelling of the copy kept; a note for each resolved label.
    Raises:
        InputError: two copies of one label both hold data and differ by more than
            :data:`SAME_DATA_TOLERANCE_M` in a frame where both are recorded (copies recorded
            in different frames are merged).
    """
    groups: dict[str, list[int]] = {}
    for column, label in enumerate(labels):
        groups.setdefault(normalise_label(label), []).append(column)
    if all(len(columns) == 1 for columns in groups.values()):
        return list(labels), positions, []
    recorded = np.isfinite(positions).all(axis=2)
    number = list(points) if points is not None else [c + 1 for c in range(len(labels))]
    kept_labels, kept_columns, notes = [], [], []
    merged = {}
    for columns in groups.values():
        if len(columns) == 1:
            kept_labels.append(labels[columns[0]])
            kept_columns.append(columns[0])
            continue
        names = " and ".join(f"{labels[c]!r} (point {number[c]})" for c in columns)
        holding = [c for c in columns if recorded[:, c].any()]
        if len(holding) <= 1:
            keep = holding[0] if holding else columns[0]
            kept_labels.append(labels[keep])
            kept_columns.append(keep)
            notes.append(
                f"{labels[keep]} is stored {len(columns)} times ({names}): kept point "
                f"{number[keep]}, the "
                + ("copy that holds data" if holding else "first (no copy holds data)")
            )
            continue
        _check_same(labels, positions, recorded, holding, source, number)
        values = positions[:, holding[0], :].copy()
        for c in holding[1:]:
            fill = ~recorded[:, holding[0]] & recorded[:, c]
            values[fill] = positions[fill, c, :]
        merged[len(kept_columns)] = values
        kept_labels.append(labels[holding[0]])
        kept_columns.append(holding[0])
        notes.append(
            f"{labels[holding[0]]} is stored {len(columns)} times ({names}), the copies "
            "agreeing wherever both hold data: merged into one"
        )
    out = positions[:, kept_columns, :].copy()
    for index, values in merged.items():
        out[:, index, :] = values
    return kept_labels, out, notes


def _check_same(labels, positions, recorded, holding, source, number) -> None:
    first = holding[0]
    for other in holding[1:]:
        both = recorded[:, first] & recorded[:, other]
        gap = (
            float(np.max(np.linalg.norm(positions[both, first] - positions[both, other], axis=1)))
            if both.any()
            else 0.0
        )
        if gap > SAME_DATA_TOLERANCE_M:
            raise InputError(
                "marker labels",
                f"{labels[first]!r} (point {number[first]}) and {labels[other]!r} (point "
                f"{number[other]}) are the same label and both hold data, but they differ by up to "
                f"{gap:.4g} m in {int(both.sum())} frames recorded in both",
                "rename or delete one of them in the capture software, or give a marker set "
                "that uses only one",
                source,
            )

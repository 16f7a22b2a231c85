"""OpenSim text files: TRC marker files, MOT/STO storage files (read and write).

* **TRC** (``PathFileType 4``): header keys ``DataRate ... Units ...`` on line 2 with values on
  line 3, labels on line 4 (``Frame#``, ``Time``, then one label per marker), ``X1 Y1 Z1 ...``
  on line 5, then tab-separated rows; an empty field is a gap. Units (mm, cm or m) come
  from the header. The ``Time`` column is the clock (absolute time of frame 0 = its first
  value). The rate is ``DataRate``; the Time column must agree with it to its printed
  precision (OpenSim rounds it, e.g. 0.017 s steps at 60 Hz), and the clock is then
  ``time[0] + k / DataRate``.
* **MOT/STO**: optional name line, ``key=value`` lines (``nRows``, ``nColumns``,
  ``inDegrees``, ``version``, ...) up to ``endheader``, a tab-separated label row whose first
  label is ``time``, then rows of numbers. :func:`read_storage` returns the columns as they
  are, except a time column rounded to its printed precision (600 Hz printed with 3
  decimals), which becomes the regular clock it stands for; :func:`write_storage` writes a
  file it reads back (version 1 header).
* **Ground reactions in a MOT**: columns named ``<p>force_<id>_v{x,y,z}`` (force on the
  subject), ``<p>force_<id>_p{x,y,z}`` (centre of pressure) and ``<p>torque_<id>_{x,y,z}`` or
  ``<p>force_<id>_m{x,y,z}`` (free moment), as in the OpenSim Rajagopal files
  (``ground_force_r_vx``, ``ground_torque_r_x``) and nimblephysics' (``ground_force_1_vx``,
  ``ground_force_1_mx``); also OpenSim's ``[<n>_]ground_force_vx`` / ``ground_torque_x``.
  An id ``r``/``l``/``right``/``left`` sets the record's foot. Points in m, or mm when a loaded
  centre of pressure lies farther than 10 from the origin (moments then in N mm).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from humoc.errors import InputError
from humoc.mocap.trial import ForcePlateRecord, FrameConversion, Side

_LENGTH_SCALE = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
#: Vertical force [N] below which the centre of pressure is undefined (set to NaN).
COP_THRESHOLD_N = 20.0


@dataclass(frozen=True)
class TrcData:
    """A TRC file as read: labels, positions in the file's axes and unit, the clock."""

    labels: tuple[str, ...]
    positions: np.ndarray  # (n_frames, n_markers, 3) in ``units``; NaN gaps
    time_s: np.ndarray
    rate_hz: float
    units: str
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class Storage:
    """An OpenSim MOT/STO file: its time column and the other columns by label."""

    name: str
    time_s: np.ndarray
    columns: dict[str, np.ndarray]
    in_degrees: bool | None = None
    header: dict[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()


def _number(text: str) -> float:
    text = text.strip()
    return float(text) if text else np.nan


def _trc_row(line: str, number: int, width: int, source: str) -> list[float]:
    """One TRC data row: frame, time and 3 values a marker (an empty cell is a gap)."""
    cells = line.split("\t") if "\t" in line else line.split()
    if len(cells) < width or any(cell.strip() for cell in cells[width:]):
        raise InputError(
            f"TRC line {number}",
            f"{len(cells)} values where the header's NumMarkers gives {width} "
            "(frame, time, x y z per marker): a ragged or truncated row",
            "write an empty field for each missing coordinate",
            source,
        )
    try:
        row = [_number(cell) for cell in cells[:width]]
    except ValueError as error:
        raise InputError(
            f"TRC line {number}", f"not a row of numbers ({error})", "", source
        ) from error
    if not np.isfinite(row[1]) or np.isinf(row).any():
        raise InputError(
            f"TRC line {number}",
            "no time" if not np.isfinite(row[1]) else "an infinite value",
            "give each row its time and finite coordinates (an empty field is a gap)",
            source,
        )
    return row


def read_trc(path: str | Path) -> TrcData:
    """Read a TRC marker file (format in the module doc).

    Raises:
        InputError: missing file, malformed header, unknown units, rows that do not parse, or a
            DataRate that disagrees with the Time column.
    """
    source = str(path)
    if not Path(path).is_file():
        raise InputError("file", "not found", "give the path of an existing .trc file", source)
    text = Path(path).read_text(encoding="utf-8", errors="replace")
    lines = text.splitlines()
    if not lines or not lines[0].startswith("PathFileType"):
        raise InputError(
            "TRC header", "first line is not 'PathFileType ...'", "give an OpenSim .trc", source
        )
    if len(lines) < 5:
        raise InputError(
            "TRC header",
            f"{len(lines)} line(s): a TRC has 5 header lines (PathFileType, keys, values, "
            "labels, X1 Y1 Z1 ...) before its rows",
            "the file looks truncated: export it again",
            source,
        )
    keys, values = lines[1].split(), lines[2].split()
    if len(keys) != len(values):
        raise InputError("TRC header", "line 2 and line 3 differ in length", "", source)
    header = dict(zip(keys, values, strict=True))
    try:
        rate = float(header["DataRate"])
        n_markers = int(header["NumMarkers"])
    except (KeyError, ValueError) as error:
        raise InputError(
            "TRC header", f"DataRate/NumMarkers unreadable ({error})", "", source
        ) from error
    if not (np.isfinite(rate) and rate > 0) or n_markers < 1:
        raise InputError(
            "TRC header",
            f"DataRate {rate:g} Hz and NumMarkers {n_markers}",
            "a positive rate and at least one marker",
            source,
        )
    units = header.get("Units", "").strip().lower()
    if units not in _LENGTH_SCALE:
        raise InputError("TRC Units", f"unknown unit {units!r}", "write mm, cm or m", source)
    names = [cell.strip() for cell in lines[3].split("\t") if cell.strip()]
    labels = tuple(names[2:])
    if len(labels) != n_markers:
        raise InputError(
            "TRC labels", f"{len(labels)} labels for NumMarkers={n_markers}", "", source
        )
    width = 2 + 3 * n_markers
    rows = []
    for number, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        rows.append(_trc_row(line, number, width, source))
    if rows and not text.endswith(("\n", "\r")):
        raise InputError(
            f"TRC line {len(lines)}",
            "the file ends inside this row (no line break after it)",
            "the file looks truncated: export it again",
            source,
        )
    if not rows:
        raise InputError("TRC data", "no frames", "", source)
    announced = header.get("NumFrames", "")
    if announced.isdigit() and len(rows) < int(announced):
        raise InputError(
            "TRC data",
            f"{len(rows)} frames where the header's NumFrames says {announced}",
            "the file looks truncated: export it again (or correct NumFrames)",
            source,
        )
    data = np.asarray(rows)
    time, notes = data[:, 1], []
    if len(time) > 1:
        decimals = _decimals([line.split()[1] for line in lines[5:] if len(line.split()) > 1])
        time, note = regular_clock(time, rate, decimals, "TRC Time", source)
        notes += [note] if note else []
    positions = data[:, 2:].reshape(len(data), n_markers, 3)
    return TrcData(labels, positions, time, rate, units, tuple(notes))


def _decimals(cells: Sequence[str]) -> int:
    """The most digits after the decimal point among ``cells`` (the printed precision)."""
    most = 0
    for cell in cells:
        mantissa = cell.strip().lower().split("e")[0]
        if "." in mantissa:
            most = max(most, len(mantissa.split(".", 1)[1]))
    return most


def regular_clock(
    time: np.ndarray, rate_hz: float, decimals: int, field: str, source: str
) -> tuple[np.ndarray, str]:
    """The clock ``time[0] + k / rate_hz`` when ``time`` agrees with it to its printed
    precision (half a unit of the last of ``decimals`` digits, and 1 % of a step), with a
    note when the printed times were rounded; InputError when they disagree.
    """
    regular = time[0] + np.arange(len(time)) / rate_hz
    tolerance = 0.5 * 10.0 ** (-decimals) + 0.01 / rate_hz + 1e-9
    error = np.abs(time - regular)
    worst = int(np.argmax(error))
    if not np.isfinite(error[worst]) or error[worst] > tolerance:
        step = float(np.median(np.diff(time)))
        raise InputError(
            field,
            f"the rate {rate_hz:g} Hz gives {regular[worst]:.6g} s at row {worst + 1} but the "
            f"column says {time[worst]:.6g} s (it advances by {step:g} s per row; printed "
            f"with {decimals} decimals, it must agree to {tolerance:.2g} s)",
            "make the rate (DataRate) match the time column, or export the file again",
            source,
        )
    note = ""
    if error.max() > 1e-9:
        note = (
            f"{field} is printed to {decimals} decimals: used {time[0]:g} s + k / "
            f"{rate_hz:g} Hz (agrees to {error.max():.2g} s)"
        )
    return regular, note


def read_storage(path: str | Path) -> Storage:
    """Read an OpenSim .mot/.sto file (format in the module doc)."""
    source = str(path)
    if not Path(path).is_file():
        raise InputError("file", "not found", "give the path of an existing .mot/.sto", source)
    text = Path(path).read_text(encoding="utf-8", errors="replace")
    lines = text.splitlines()
    try:
        end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    except StopIteration:
        raise InputError(
            "header", "no 'endheader' line", "give an OpenSim .mot/.sto", source
        ) from None
    name, header = "", {}
    for line in lines[:end]:
        if "=" in line:
            key, _, value = line.partition("=")
            header[key.strip()] = value.strip()
        elif line.strip() and not name:
            name = line.strip()
    label_index = next((i for i in range(end + 1, len(lines)) if lines[i].strip()), None)
    if label_index is None:
        raise InputError("columns", "no column labels after endheader", "", source)
    labels = [cell.strip() for cell in lines[label_index].split("\t")]
    labels = [label for label in labels if label] if len(labels) > 1 else lines[label_index].split()
    if not labels or labels[0].lower() != "time":
        raise InputError("columns", "first column is not 'time'", "", source)
    twice = sorted({label for label in labels if labels.count(label) > 1})
    if twice:
        raise InputError(
            "columns", f"{', '.join(twice)} appear more than once", "give each column once", source
        )
    rows = []
    for number in range(label_index + 1, len(lines)):
        values = lines[number].split()
        if not values:
            continue
        if len(values) != len(labels):
            raise InputError(
                "data",
                f"line {number + 1} has {len(values)} values where the {len(labels)} labels "
                "need one each (a ragged or truncated row)",
                "",
                source,
            )
        try:
            rows.append([float(v) for v in values])
        except ValueError as error:
            raise InputError(
                "data", f"line {number + 1} is not a row of numbers ({error})", "", source
            ) from error
    if rows and not text.endswith(("\n", "\r")):
        raise InputError(
            "data",
            f"the file ends inside line {len(lines)} (no line break after it)",
            "the file looks truncated: export it again",
            source,
        )
    announced = header.get("nRows", "")
    if announced.isdigit() and len(rows) < int(announced):
        raise InputError(
            "data",
            f"{len(rows)} rows where the header's nRows says {announced}",
            "the file looks truncated: export it again (or correct nRows)",
            source,
        )
    data = np.asarray(rows, dtype=float).reshape(len(rows), len(labels))
    in_degrees = header.get("inDegrees")
    time, notes = _storage_clock(data[:, 0].copy(), lines[label_index + 1 :], source)
    return Storage(
        name=name,
        time_s=time,
        columns={label: data[:, i].copy() for i, label in enumerate(labels[1:], start=1)},
        in_degrees=None if in_degrees is None else in_degrees.lower() == "yes",
        header=header,
        notes=notes,
    )


def _storage_clock(time: np.ndarray, rows: Sequence[str], source: str):
    """A time column printed with too few decimals for its rate (1000 Hz rounded to 2
    decimals, 600 Hz to 3) is the regular clock from its first to its last value when it
    agrees with it to its printed precision; other (variable-step) time columns are kept."""
    if len(time) < 3 or not np.isfinite(time).all() or time[-1] <= time[0]:
        return time, ()
    steps = np.diff(time)
    if np.ptp(steps) <= 1e-9 * max(abs(time[-1]), 1.0):
        return time, ()
    decimals = _decimals([row.split()[0] for row in rows if row.strip()])
    rate = (len(time) - 1) / (time[-1] - time[0])
    try:
        regular, note = regular_clock(time, rate, decimals, "MOT time", source)
    except InputError:
        return time, ()  # a variable step: the times are what they say
    return regular, (note,) if note else ()


def write_storage(
    path: str | Path,
    time: Sequence[float] | np.ndarray,
    columns: Mapping[str, Sequence[float] | np.ndarray],
    in_degrees: bool,
    name: str,
) -> Path:
    """Write an OpenSim .mot/.sto (version 1 header) that :func:`read_storage` reads back.

    Args:
        path: output file; its folder must exist.
        time: (n,) times [s].
        columns: label -> (n,) values, written in the mapping's order.
        in_degrees: the ``inDegrees`` flag (angles in degrees, else radians).
        name: first line of the file (OpenSim's storage name).
    Returns:
        The path written.
    """
    time = np.asarray(time, dtype=float).ravel()
    table = [time]
    for label, values in columns.items():
        values = np.asarray(values, dtype=float).ravel()
        if not label or any(c in label for c in "\t\n\r ") or label.lower() == "time":
            raise InputError(f"column {label!r}", "not a valid label", "no blanks, not 'time'")
        if values.shape != time.shape:
            raise InputError(f"column {label!r}", f"{values.size} values for {time.size} times", "")
        table.append(values)
    if "\n" in name:
        raise InputError("name", "contains a line break", "give a one-line name")
    data = np.column_stack(table) if table else np.zeros((0, 1))
    lines = [
        name,
        "version=1",
        f"nRows={len(time)}",
        f"nColumns={len(table)}",
        f"inDegrees={'yes' if in_degrees else 'no'}",
        "endheader",
        "\t".join(["time", *columns]),
    ]
    lines += ["\t".join(f"{v:.12g}" for v in row) for row in data]
    path = Path(path)
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


_FORCE_PATTERNS = (
    # <prefix>force_<id>_v<axis>: point <prefix>force_<id>_p<axis>,
    # moment <prefix>torque_<id>_<axis> or <prefix>force_<id>_m<axis>.
    (
        re.compile(r"^(?P<prefix>.*?)force_(?P<id>[^_]+)_v(?P<axis>[xyz])$"),
        ("{prefix}force_{id}_p{axis}",),
        ("{prefix}torque_{id}_{axis}", "{prefix}force_{id}_m{axis}", "{prefix}moment_{id}_{axis}"),
    ),
    # [<n>_]ground_force_v<axis>: point [<n>_]ground_force_p<axis>, [<n>_]ground_torque_<axis>.
    (
        re.compile(r"^(?P<id>(\d+_)?)ground_force_v(?P<axis>[xyz])$"),
        ("{id}ground_force_p{axis}",),
        ("{id}ground_torque_{axis}",),
    ),
)
_FOOT_IDS = {"r": Side.RIGHT, "right": Side.RIGHT, "l": Side.LEFT, "left": Side.LEFT}


def ground_reaction_columns(labels: Sequence[str]) -> dict[str, dict[str, tuple[str, ...]]]:
    """Group MOT labels into force records: ``{id: {"force": (x, y, z), "point": ..., "moment":
    ...}}``; "moment" may be missing."""
    present = set(labels)
    groups: dict[str, dict[str, tuple[str, ...]]] = {}
    for pattern, point_forms, moment_forms in _FORCE_PATTERNS:
        for label in labels:
            match = pattern.match(label)
            if not match or match["axis"] != "x":
                continue
            fields = {k: v for k, v in match.groupdict().items() if k != "axis"}
            force = tuple(label[:-1] + a for a in "xyz")
            if not all(f in present for f in force):
                continue
            record = {"force": force}
            for role, forms in (("point", point_forms), ("moment", moment_forms)):
                for form in forms:
                    names = tuple(form.format(axis=a, **fields) for a in "xyz")
                    if all(n in present for n in names):
                        record[role] = names
                        break
            if "point" in record:
                key = (fields.get("prefix", "") + fields["id"]).strip("_") or "1"
                groups.setdefault(key, record)
    return groups


def ground_reactions(
    storage: Storage, frame: FrameConversion, source: str = ""
) -> tuple[ForcePlateRecord, ...]:
    """Force records of a ground-reaction MOT (module doc), in the internal frame.

    ``frame`` is that of the marker file recorded with it (same lab axes); its length scale is
    not used: the MOT's point unit is decided from the values (module doc).
    """
    groups = ground_reaction_columns(list(storage.columns))
    if not groups:
        raise InputError(
            "columns",
            "no ground-reaction columns (...force_<id>_vx/vy/vz with ..._px/py/pz)",
            "give a ground-reaction .mot as written by OpenSim",
            source,
        )
    rotation = np.asarray(frame.rotation)
    records = []
    for key, names in groups.items():
        force_file = np.column_stack([storage.columns[n] for n in names["force"]])
        point_file = np.column_stack([storage.columns[n] for n in names["point"]])
        loaded = np.isfinite(force_file).all(axis=1) & np.isfinite(point_file).all(axis=1)
        loaded[loaded] = np.linalg.norm(force_file[loaded], axis=1) > COP_THRESHOLD_N
        reach = np.abs(point_file[loaded]).max() if loaded.any() else 0.0
        length_scale = 1e-3 if reach > 10.0 else 1.0
        force = _rotated(force_file, rotation)
        centre = length_scale * _rotated(point_file, rotation)
        unloaded = ~np.isfinite(force[:, 2])
        unloaded[~unloaded] = force[~unloaded, 2] < COP_THRESHOLD_N
        centre[unloaded] = np.nan
        if "moment" in names:
            moment_file = np.column_stack([storage.columns[n] for n in names["moment"]])
            moment = length_scale * _rotated(moment_file, rotation)
        else:
            moment = np.zeros_like(force)
        short = key.rsplit("_", 1)[-1].lower()
        records.append(
            ForcePlateRecord(
                name=key,
                time_s=storage.time_s.copy(),
                force_n=force,
                centre_of_pressure_m=centre,
                free_moment_nm=moment,
                corners_m=np.full((4, 3), np.nan),
                foot=_FOOT_IDS.get(short),
            )
        )
    return tuple(records)


def _rotated(vectors: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """``vectors @ rotation.T`` row by row, NaN rows kept NaN (without numpy's warnings)."""
    out = np.full(vectors.shape, np.nan)
    finite = np.isfinite(vectors).all(axis=1)
    out[finite] = vectors[finite] @ rotation.T
    return out

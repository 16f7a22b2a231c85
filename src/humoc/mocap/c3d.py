"""C3D reader (through ezc3d): markers, force plates, events and subject data as a Trial.

What is read, and how it is converted (internal frame: :mod:`humoc.mocap.trial`):

* **Points.** ``POINT:UNITS`` gives mm or m. Points stored as exact zeros (all three
  coordinates) or NaN, or with a negative residual, are gaps (NaN). Labels lose subject
  prefixes and are renamed by the marker map. Points the capture software computed
  (:func:`humoc.mocap.marker_sets.is_model_output`: labels listed in POINT:ANGLES, FORCES,
  MOMENTS, POWERS, SCALARS, REACTIONS, MODELED_MARKERS, or matching the name patterns) go to
  ``Trial.model_outputs``; positions among them (segment axes, centre of mass) are converted
  to metres and the internal frame, the others (angles in degrees, moments, powers, ...) keep
  the file's values and axes.
* **Force plates** (``extract_forceplat_data=True``): kept at the analog rate, times
  ``first_frame / point_rate + k / analog_rate``. ezc3d's ``force`` is already the reaction
  on the subject (vertical component positive when loaded), so it is kept with its sign;
  ``Tz`` is the free moment, ``center_of_pressure`` the centre of pressure (NaN where the
  vertical force is below :data:`COP_THRESHOLD_N`), ``corners`` the plate's corners; all
  rotated with the markers and converted N mm -> N m, mm -> m. A plate that reads a steady
  non-zero force while unloaded (:func:`humoc.mocap.plates.unloaded_samples`; files whose
  ``FORCE_PLATFORM:ZERO`` was not applied) has that offset removed from its force and from
  its moment about the plate centre, and its centre of pressure and free moment recomputed
  from them; offsets over :data:`OFFSET_NOTE_N` are named in ``Trial.notes``.
* **Events** ``EVENT:TIMES`` (2 x n [minutes; seconds], or flattened [min, sec, ...]) with
  ``EVENT:LABELS`` "Foot Strike"/"Foot Off" and ``EVENT:CONTEXTS`` "Left"/"Right" become
  :class:`GaitEvent` (source "file"); t = 60 min + sec, on the absolute clock.
* **Subject**: ``PROCESSING:Bodymass`` [kg] and ``PROCESSING:Height`` (mm when > 3, else m),
  or fields ``BODYMASS``/``MASS``/``WEIGHT`` and ``HEIGHT`` of ``SUBJECTS`` where present;
  zeros mean unknown.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import ezc3d
import numpy as np

from humoc.errors import InputError
from humoc.mocap.frames import check_body_size, detect_frame, to_internal
from humoc.mocap.marker_definitions import resolve_markers
from humoc.mocap.marker_sets import (
    MarkerMap,
    is_model_output,
    is_position_output,
    strip_prefix,
)
from humoc.mocap.plates import unloaded_samples
from humoc.mocap.trial import (
    EventKind,
    ForcePlateRecord,
    GaitEvent,
    MarkerTrajectories,
    Side,
    Trial,
)

#: Vertical force [N] below which the centre of pressure is undefined (set to NaN).
COP_THRESHOLD_N = 20.0
#: A plate's zero offset over this [N] (vertical) is reported in the trial's notes.
OFFSET_NOTE_N = 5.0

_OUTPUT_GROUPS = ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS")
_LENGTH_SCALE = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}
_EVENT_KINDS = {"foot strike": EventKind.HEEL_STRIKE, "foot off": EventKind.TOE_OFF}
_EVENT_SIDES = {"left": Side.LEFT, "right": Side.RIGHT}


def _value(parameters: Mapping, group: str, name: str):
    try:
        return parameters[group][name]["value"]
    except KeyError:
        return None


def _list(parameters: Mapping, group: str, name: str) -> list:
    value = _value(parameters, group, name)
    return [] if value is None else list(value)


def _first_number(value) -> float | None:
    if value is None:
        return None
    array = np.asarray(value, dtype=float).ravel()
    if array.size == 0 or not np.isfinite(array[0]) or array[0] <= 0:
        return None
    return array[0].item()


def _labels(parameters: Mapping) -> list[str]:
    labels = list(_list(parameters, "POINT", "LABELS"))
    for extra in ("LABELS2", "LABELS3", "LABELS4"):
        labels += list(_list(parameters, "POINT", extra))
    return labels


def _length_unit(parameters: Mapping, source: str) -> tuple[str, float]:
    units = _value(parameters, "POINT", "UNITS")
    unit = (units[0] if units else "mm").strip().lower()
    if unit not in _LENGTH_SCALE:
        raise InputError("POINT:UNITS", f"unknown length unit {unit!r}", "use mm or m", source)
    return unit, _LENGTH_SCALE[unit]


def read_events(parameters: Mapping, source: str = "") -> tuple[GaitEvent, ...]:
    """Foot strikes and foot offs stored in ``EVENT`` (see the module doc), sorted by time."""
    labels = list(_list(parameters, "EVENT", "LABELS"))
    contexts = list(_list(parameters, "EVENT", "CONTEXTS"))
    raw_times = _value(parameters, "EVENT", "TIMES")
    times = np.asarray([] if raw_times is None else raw_times, dtype=float)
    if not labels or times.size == 0:
        return ()
    n = len(labels)
    if times.ndim == 2 and times.shape == (2, n):
        minutes, seconds = times
    elif times.size == 2 * n:
        minutes, seconds = times.reshape(n, 2).T
    else:
        raise InputError(
            "EVENT:TIMES", f"{times.size} values for {n} labels", "2 values per event", source
        )
    events = []
    for label, context, minute, second in zip(labels, contexts, minutes, seconds, strict=False):
        kind = _EVENT_KINDS.get(label.strip().lower())
        side = _EVENT_SIDES.get(context.strip().lower())
        if kind is not None and side is not None:
            events.append(GaitEvent(kind, side, (60.0 * minute + second).item(), "file"))
    return tuple(sorted(events, key=lambda e: e.time_s))


def read_subject(parameters: Mapping) -> tuple[float | None, float | None]:
    """(mass [kg], height [m]) from PROCESSING or SUBJECTS; None where absent or zero."""
    mass = _first_number(_value(parameters, "PROCESSING", "Bodymass"))
    height = _first_number(_value(parameters, "PROCESSING", "Height"))
    subjects = parameters.get("SUBJECTS", {})
    for key in ("BODYMASS", "MASS", "WEIGHT"):
        if mass is None and key in subjects:
            mass = _first_number(subjects[key]["value"])
    if height is None and "HEIGHT" in subjects:
        height = _first_number(subjects["HEIGHT"]["value"])
    if height is not None and height > 3.0:
        height = height / 1000.0
    return mass, height


def read_sex(parameters: Mapping) -> str | None:
    """``"female"``/``"male"`` from SUBJECTS (GENDER or SEX) or PROCESSING (Gender, Sex)."""
    for group, name in (
        ("SUBJECTS", "GENDER"),
        ("SUBJECTS", "SEX"),
        ("PROCESSING", "Gender"),
        ("PROCESSING", "Sex"),
    ):
        value = _value(parameters, group, name)
        if value is None or isinstance(value, int | float) or not len(value):
            continue
        text = str(list(value)[0]).strip().lower()
        if text in ("f", "female", "woman", "w"):
            return "female"
        if text in ("m", "male", "man"):
            return "male"
    return None


def read_c3d(path: str | Path, marker_map: MarkerMap | Mapping | str | Path | None = None) -> Trial:
    """Read a C3D file into a :class:`Trial` in the internal frame (module doc).

    Raises:
        InputError: the file is missing, not a readable C3D, or holds no marker points.
    """
    source = str(path)
    if not Path(path).is_file():
        raise InputError("file", "not found", "give the path of an existing .c3d file", source)
    header_words = _check_parameter_section(Path(path), source)
    try:
        c3d = ezc3d.c3d(source, extract_forceplat_data=True)
    except Exception as error:  # ezc3d raises RuntimeError/IOError with C++ messages
        raise InputError(
            "file", f"not a readable C3D file ({error})", "check the file is complete", source
        ) from error
    parameters = c3d["parameters"]
    header = c3d["header"]
    _check_data_section(Path(path), header_words, parameters, source)
    rate = _first_number(_value(parameters, "POINT", "RATE")) or header["points"]["frame_rate"]
    if not rate or rate <= 0:
        raise InputError("POINT:RATE", "missing or not positive", "", source)
    first_time = header["points"]["first_frame"] / rate
    points = np.asarray(c3d["data"]["points"], dtype=float)
    labels = _labels(parameters)[: points.shape[1]]
    labels += [f"point_{i + 1}" for i in range(len(labels), points.shape[1])]  # unlabelled
    if points.shape[1] == 0 or points.shape[2] == 0:
        raise InputError("POINT", "no points in the file", "export markers with the C3D", source)
    unit, scale = _length_unit(parameters, source)

    xyz = np.transpose(points[:3], (2, 1, 0)).copy()  # (frames, points, 3)
    missing = np.all(xyz == 0.0, axis=2) | np.any(np.isnan(xyz), axis=2)
    if points.shape[0] > 3:
        missing |= np.transpose(points[3]) < 0
    xyz[missing] = np.nan

    output_groups = set()
    for group in _OUTPUT_GROUPS:
        output_groups.update(_list(parameters, "POINT", group))
    modelled = set(_list(parameters, "POINT", "MODELED_MARKERS"))
    bare = [strip_prefix(label) for label in labels]
    is_output = [is_model_output(b, output_groups | modelled) or not b or b == "#" for b in bare]
    marker_columns = [i for i, o in enumerate(is_output) if not o]
    if not marker_columns:
        raise InputError("POINT", "no marker points (only model outputs)", "", source)
    marker_labels, marker_xyz, notes, used = resolve_markers(
        [bare[i] for i in marker_columns],
        scale * xyz[:, marker_columns, :],
        marker_map,
        source,
        [i + 1 for i in marker_columns],
    )
    if not np.isfinite(marker_xyz).any():
        raise InputError(
            "POINT",
            "no marker has a position in any frame (every point is NaN, zero or invalid)",
            "export the marker trajectories again",
            source,
        )

    check_body_size(marker_xyz, unit, source, "POINT:UNITS")
    plates_raw = list(c3d["data"].get("platform", []))
    frame = detect_frame(
        marker_labels,
        marker_xyz,
        unit,
        scale,
        [np.asarray(p["force"], dtype=float).T for p in plates_raw],
    )
    markers = MarkerTrajectories(
        labels=tuple(marker_labels),
        positions_m=to_internal(marker_xyz, frame, scale=1.0),
        rate_hz=float(rate),
        first_time_s=float(first_time),
    )
    outputs = {}
    for i, output in enumerate(is_output):
        if output and bare[i] and bare[i] != "#":
            values = xyz[:, i, :]
            if is_position_output(bare[i]) or bare[i] in modelled:
                values = to_internal(values, frame)
            outputs[bare[i]] = values

    analog_rate = header["analogs"]["frame_rate"] or rate
    records = [
        _plate(index, raw, frame, first_time, float(analog_rate))
        for index, raw in enumerate(plates_raw)
    ]
    plates = tuple(record for record, _ in records)
    notes = [*notes, *(note for _, note in records if note)]
    mass, height = read_subject(parameters)
    return Trial(
        source=source,
        markers=markers,
        force_plates=plates,
        events=read_events(parameters, source),
        mass_kg=mass,
        height_m=height,
        frame=frame,
        model_outputs=outputs,
        notes=tuple(notes),
        marker_set=used,
        mass_source=None if mass is None else "file",
        height_source=None if height is None else "file",
        sex=read_sex(parameters),
    )


def _truncated(source: str, size: int, expected: int) -> InputError:
    return InputError(
        "file",
        f"truncated: {size} bytes where the header announces {expected}",
        "copy or export the C3D file again",
        source,
    )


def _check_parameter_section(path: Path, source: str) -> dict:
    """Check the file against its own header before ezc3d reads it (ezc3d is slow on a cut
    parameter section and silently shortens a cut data section); return the header words.

    C3D header (16-bit words): 1 parameter block and 0x50, 2 points, 3 analog values per
    frame, 4 first frame, 5 last frame, 9 first data block; the parameter section's own
    header gives its length in 512-byte blocks (byte 3) and the processor (byte 4; 86 = MIPS,
    big-endian).
    """
    size = path.stat().st_size
    with path.open("rb") as stream:
        head = stream.read(512)
        if len(head) >= 2 and head[1] == 0x50 and len(head) < 512:
            raise _truncated(source, size, 512)
        if len(head) < 512 or head[1] != 0x50 or head[0] < 2:
            raise InputError("file", "not a C3D file (no C3D header)", "give a .c3d file", source)
        stream.seek((head[0] - 1) * 512)
        parameter_header = stream.read(4)
    if len(parameter_header) < 4:
        raise _truncated(source, size, head[0] * 512)
    expected = (head[0] - 1 + parameter_header[2]) * 512
    if size < expected:
        raise _truncated(source, size, expected)
    order = ">" if parameter_header[3] == 86 else "<"
    words = np.frombuffer(head[:20], dtype=f"{order}u2")
    return {
        "points": int(words[1]),
        "analog_values": int(words[2]),
        "first_frame": int(words[3]),
        "last_frame": int(words[4]),
        "data_start": int(words[8]),
    }


def _check_data_section(path: Path, words: dict, parameters: Mapping, source: str) -> None:
    """The file must hold every frame its header announces."""
    n_frames = words["last_frame"] - words["first_frame"] + 1
    if words["data_start"] < 2 or n_frames <= 0 or words["last_frame"] == 0xFFFF:
        return  # long files keep their frame count elsewhere; ezc3d checks those
    scale = _value(parameters, "POINT", "SCALE")
    word = 4 if scale is not None and len(scale) and float(np.ravel(scale)[0]) < 0 else 2
    per_frame = word * (4 * words["points"] + words["analog_values"])
    expected = (words["data_start"] - 1) * 512 + n_frames * per_frame
    size = path.stat().st_size
    if size < expected:
        raise _truncated(source, size, expected)


def _plate(index: int, raw: Mapping, frame, first_time: float, analog_rate: float):
    """One plate's record; its zero offset removed (:func:`_zeroed`). Returns the record
    and a note when the offset was over :data:`OFFSET_NOTE_N`."""
    position_scale = _LENGTH_SCALE.get(str(raw.get("unit_position", "mm")).lower(), 1e-3)
    moment_scale = 1e-3 if str(raw.get("unit_moment", "Nmm")).lower() == "nmm" else 1.0
    force = to_internal(np.asarray(raw["force"], dtype=float).T, frame, scale=1.0)
    centre = to_internal(
        np.asarray(raw["center_of_pressure"], dtype=float).T, frame, scale=position_scale
    )
    free_moment = to_internal(np.asarray(raw["Tz"], dtype=float).T, frame, scale=moment_scale)
    corners = to_internal(np.asarray(raw["corners"], dtype=float).T, frame, scale=position_scale)
    name = f"FP{index + 1}"
    note = None
    unloaded = unloaded_samples(force[:, 2], analog_rate)
    if unloaded is not None and "moment" in raw and np.isfinite(corners).all():
        moment = to_internal(np.asarray(raw["moment"], dtype=float).T, frame, scale=moment_scale)
        offset = np.nanmean(force[unloaded], axis=0)
        force, centre, free_moment = _zeroed(force, moment, corners, unloaded)
        if abs(offset[2]) > OFFSET_NOTE_N:
            note = (
                f"force plate {name} reads {offset[2]:.1f} N vertical (and "
                f"{np.hypot(offset[0], offset[1]):.1f} N horizontal) while unloaded "
                f"({unloaded.sum() / analog_rate:.1f} s): that zero offset was removed from "
                "its forces and moments"
            )
    centre[force[:, 2] < COP_THRESHOLD_N] = np.nan
    n = force.shape[0]
    record = ForcePlateRecord(
        name=name,
        time_s=first_time + np.arange(n) / analog_rate,
        force_n=force,
        centre_of_pressure_m=centre,
        free_moment_nm=free_moment,
        corners_m=corners,
    )
    return record, note


def _zeroed(force, moment, corners, unloaded):
    """Force, centre of pressure and free moment after removing the mean of the unloaded
    samples from the force and from the moment about the plate's centre (the corners' mean;
    ezc3d's convention), the plate's top horizontal (internal frame, z up):
    r = (-M_y / F_z, M_x / F_z), free moment M_z - (r_x F_y - r_y F_x)."""
    force = force - np.nanmean(force[unloaded], axis=0)
    moment = moment - np.nanmean(moment[unloaded], axis=0)
    plate_centre = corners.mean(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        rx = -moment[:, 1] / force[:, 2]
        ry = moment[:, 0] / force[:, 2]
    centre = np.column_stack([plate_centre[0] + rx, plate_centre[1] + ry])
    centre = np.column_stack([centre, np.full(len(force), plate_centre[2])])
    free = np.zeros_like(force)
    free[:, 2] = moment[:, 2] - (rx * force[:, 1] - ry * force[:, 0])
    low = ~np.isfinite(centre).all(axis=1) | (np.abs(force[:, 2]) < 1e-9)
    centre[low] = np.nan
    free[low] = 0.0
    return force, centre, free

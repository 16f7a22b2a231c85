"""A fuzzed-input corpus for the recording readers (C3D, TRC, MOT), generated from seeds.

One synthetic walk (tests/data/make_bad_inputs.py: the gait model's Plug-in-Gait markers, 100
Hz) is written as C3D (ezc3d), TRC and a ground-reaction MOT, then damaged: files cut at many
byte offsets, columns dropped, ragged rows, NaN and zero runs, wrong or unknown units, labels
missing. Every case must give either a correct load (checked against the undamaged data) or
a ``humoc.errors.InputError`` that names the file and a field; never another exception and
never a warning (warnings are errors here). Nothing is committed: the files are written into
the test's temporary folder.
"""

from __future__ import annotations

import importlib.util
import warnings
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import ezc3d
import numpy as np
import pytest

from humoc.errors import InputError
from humoc.mocap import load_trial
from humoc.mocap.opensim_files import ground_reactions, read_storage
from humoc.mocap.trial import FrameConversion

_GENERATOR = Path(__file__).parent / "data" / "make_bad_inputs.py"
_spec = importlib.util.spec_from_file_location("make_bad_inputs", _GENERATOR)
corpus = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(corpus)

RATE = corpus.RATE_HZ


@cache
def walk() -> tuple[list[str], np.ndarray]:
    labels, positions = corpus.synthetic_walk()
    return list(labels), positions


def c3d_bytes(tmp: Path, labels=None, positions_m=None, unit="mm", edit=None) -> Path:
    base_labels, base = walk()
    labels = base_labels if labels is None else labels
    positions_m = base if positions_m is None else positions_m
    path = corpus.write_c3d(tmp / "walk.c3d", labels, positions_m, unit=unit)
    if edit is not None:
        c3d = ezc3d.c3d(str(path))
        edit(c3d)
        c3d.write(str(path))
    return path


def trc_text(labels, positions_mm, unit="mm") -> str:
    n = positions_mm.shape[0]
    lines = [
        "PathFileType\t4\t(X/Y/Z)\twalk.trc",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
        "\tOrigNumFrames",
        f"{RATE:g}\t{RATE:g}\t{n}\t{len(labels)}\t{unit}\t{RATE:g}\t1\t{n}",
        "Frame#\tTime\t" + "\t\t\t".join(labels),
        "\t\t" + "\t".join(f"{a}{i + 1}" for i in range(len(labels)) for a in "XYZ"),
    ]
    for k in range(n):
        cells = ["" if np.isnan(v) else f"{v:.6f}" for v in positions_mm[k].ravel()]
        lines.append(f"{k + 1}\t{k / RATE:.4f}\t" + "\t".join(cells))
    return "\n".join(lines) + "\n"


def mot_text(rows: int = 240, labels_row: bool = True) -> str:
    """A ground-reaction MOT of two feet at 200 Hz (forces in N, points in m)."""
    t = np.arange(rows) / 200.0
    columns = {"time": t}
    for foot, shift in (("r", 0.0), ("l", 0.6)):
        load = 600.0 * np.clip(np.sin(np.pi * (t - shift) / 0.6), 0.0, None)
        columns |= {
            f"ground_force_{foot}_vx": 0.1 * load,
            f"ground_force_{foot}_vy": load,
            f"ground_force_{foot}_vz": 0.02 * load,
            f"ground_force_{foot}_px": 0.3 + t,
            f"ground_force_{foot}_py": np.zeros(rows),
            f"ground_force_{foot}_pz": 0.1 * np.ones(rows),
            f"ground_torque_{foot}_x": np.zeros(rows),
            f"ground_torque_{foot}_y": 0.01 * load,
            f"ground_torque_{foot}_z": np.zeros(rows),
        }
    header = ["walk_grf", "version=1", f"nRows={rows}", f"nColumns={len(columns)}"]
    header += ["inDegrees=no", "endheader"]
    lines = [*header, *(["\t".join(columns)] if labels_row else [])]
    data = np.column_stack(list(columns.values()))
    lines += ["\t".join(f"{v:.6f}" for v in row) for row in data]
    return "\n".join(lines) + "\n"


#: The lab frame of the MOT cases: file y up, x forward (OpenSim's).
Y_UP = FrameConversion(
    "m", "+y", "+x", 1.0, np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
)


@dataclass(frozen=True)
class Case:
    """A damaged file: ``make(tmp)`` writes it; ``expect`` is a field of the InputError it
    must raise (None: it must load, and ``check(result)`` holds)."""

    name: str
    make: object
    expect: str | None
    check: object = None


def _load(path: Path):
    if path.suffix == ".mot":
        storage = read_storage(path)
        return storage, ground_reactions(storage, Y_UP, str(path))
    return load_trial(path)


def _write(tmp: Path, name: str, data: str | bytes) -> Path:
    path = tmp / name
    (path.write_bytes if isinstance(data, bytes) else path.write_text)(data)
    return path


# --- the cases ----------------------------------------------------------------------------------


def _markers_equal(expected_m: np.ndarray, frames: int | None = None):
    def check(trial):
        got = trial.markers.positions_m
        want = expected_m if frames is None else expected_m[:frames]
        assert got.shape == want.shape
        assert np.array_equal(np.isnan(got), np.isnan(want))
        # the same points in the internal frame: distances between markers are kept
        finite = np.isfinite(got).all(axis=2) & np.isfinite(want).all(axis=2)
        k = int(np.flatnonzero(finite.sum(axis=1) >= 2)[0])
        inside = np.flatnonzero(finite[k])
        a, b = got[k, inside], want[k, inside]
        assert np.allclose(
            np.linalg.norm(a - a[0], axis=1), np.linalg.norm(b - b[0], axis=1), atol=2e-6
        )

    return check


def c3d_cases(rng: np.random.Generator) -> list[Case]:
    labels, positions = walk()
    cases = []
    whole = {}

    def full(tmp):
        if "bytes" not in whole:
            whole["bytes"] = c3d_bytes(tmp).read_bytes()
        return whole["bytes"]

    def cut(fraction_or_bytes):
        def make(tmp):
            data = full(tmp)
            at = (
                fraction_or_bytes
                if isinstance(fraction_or_bytes, int)
                else int(fraction_or_bytes * len(data))
            )
            return _write(tmp, "cut.c3d", data[: min(at, len(data) - 1)])

        return make

    for at in [0, 1, 2, 100, 511, 512, 513, 1024, 1500]:
        cases.append(Case(f"c3d cut at byte {at}", cut(at), "file"))
    for fraction in sorted(rng.uniform(0.02, 0.999, 16)):
        cases.append(Case(f"c3d cut at {fraction:.3f}", cut(float(fraction)), "file"))

    for run in range(6):
        marker = int(rng.integers(len(labels)))
        start = int(rng.integers(0, 100))
        length = int(rng.integers(1, 20))
        fill = np.nan if run % 2 else 0.0
        damaged = positions.copy()
        damaged[start : start + length, marker] = fill
        expected = damaged.copy()
        expected[start : start + length, marker] = np.nan
        cases.append(
            Case(
                f"c3d {'NaN' if run % 2 else 'zero'} run of {labels[marker]} {start}+{length}",
                lambda tmp, d=damaged: c3d_bytes(tmp, positions_m=d),
                None,
                lambda trial, e=expected: _markers_equal(e)(trial),
            )
        )
    gone = positions.copy()
    gone[:] = np.nan
    cases.append(
        Case("c3d every marker NaN", lambda tmp: c3d_bytes(tmp, positions_m=gone), "POINT")
    )
    zeros = np.zeros_like(positions)
    cases.append(
        Case("c3d every marker zero", lambda tmp: c3d_bytes(tmp, positions_m=zeros), "POINT")
    )

    cases.append(
        Case(
            "c3d mm values said to be m",
            lambda tmp: c3d_bytes(tmp, positions_m=1000 * positions, unit="m"),
            "POINT:UNITS",
        )
    )
    cases.append(
        Case(
            "c3d m values said to be mm",
            lambda tmp: c3d_bytes(tmp, positions_m=positions / 1000),
            "POINT:UNITS",
        )
    )

    def unit(name):
        def edit(c3d):
            c3d["parameters"]["POINT"]["UNITS"]["value"] = [name]

        return edit

    for name in ("in", "furlong", ""):
        expect = None if name == "" else "POINT:UNITS"  # empty: the C3D default, mm
        cases.append(
            Case(
                f"c3d POINT:UNITS {name!r}",
                lambda tmp, n=name: c3d_bytes(tmp, edit=unit(n)),
                expect,
                None if expect else _markers_equal(positions),
            )
        )

    for count in (1, 5, 20):
        blanked = sorted(rng.choice(len(labels), size=count, replace=False))

        def fewer(c3d, blanked=blanked):
            c3d["parameters"]["POINT"]["LABELS"]["value"] = [
                "" if i in blanked else label for i, label in enumerate(labels)
            ]

        def named(trial, blanked=blanked):
            kept = [i for i in range(len(labels)) if i not in blanked]
            assert trial.markers.labels == tuple(labels[i] for i in kept)
            _markers_equal(positions[:, kept])(trial)

        cases.append(
            Case(
                f"c3d {count} label(s) blank",
                lambda tmp, e=fewer: c3d_bytes(tmp, edit=e),
                None,
                named,
            )
        )

    def blank(c3d):
        c3d["parameters"]["POINT"]["LABELS"]["value"] = [""] * len(labels)

    cases.append(Case("c3d every label blank", lambda tmp: c3d_bytes(tmp, edit=blank), "POINT"))

    for drop in range(4):
        keep = sorted(rng.choice(len(labels), size=len(labels) - 1 - 5 * drop, replace=False))
        names = [labels[i] for i in keep]
        cases.append(
            Case(
                f"c3d {len(labels) - len(keep)} marker(s) dropped",
                lambda tmp, n=names, k=keep: c3d_bytes(tmp, labels=n, positions_m=positions[:, k]),
                None,
                lambda trial, n=names, k=keep: (
                    trial.markers.labels == tuple(n) and _markers_equal(positions[:, k])(trial)
                ),
            )
        )

    def events(times):
        def edit(c3d):
            c3d.add_parameter("EVENT", "LABELS", ["Foot Strike", "Foot Off", "Foot Strike"])
            c3d.add_parameter("EVENT", "CONTEXTS", ["Left", "Left", "Right"])
            c3d.add_parameter("EVENT", "TIMES", times)

        return edit

    cases.append(
        Case(
            "c3d EVENT:TIMES too short",
            lambda tmp: c3d_bytes(tmp, edit=events([0.0, 0.1, 0.0, 0.5])),
            "EVENT:TIMES",
        )
    )
    return cases


def trc_cases(rng: np.random.Generator) -> list[Case]:
    labels, positions = walk()
    mm = 1000.0 * positions
    text = trc_text(labels, mm)
    lines = text.splitlines(keepends=True)
    header_end = sum(len(line) for line in lines[:5])
    cases = []

    for at in [0, 10, 40, len(lines[0]) + 5, header_end - 3, header_end]:
        cases.append(
            Case(
                f"trc cut at byte {at} (header)",
                lambda tmp, a=at: _write(tmp, "cut.trc", text[:a]),
                # four whole lines or fewer: the header is short; in the fifth: no frames
                "TRC header" if at <= header_end - len(lines[4]) else "TRC data",
            )
        )
    offsets = sorted(rng.integers(header_end + 1, len(text) - 1, 18))
    for at in offsets:
        cases.append(
            Case(
                f"trc cut at byte {at}",
                lambda tmp, a=int(at): _write(tmp, "cut.trc", text[:a]),
                "TRC",
            )
        )
    for rows in (1, 37, 119):  # cut at a line break: fewer rows than NumFrames
        at = sum(len(line) for line in lines[: 5 + rows])
        cases.append(
            Case(
                f"trc cut after {rows} rows",
                lambda tmp, a=at: _write(tmp, "cut.trc", text[:a]),
                "TRC data",
            )
        )

    def ragged(row, keep):
        def make(tmp):
            damaged = list(lines)
            cells = damaged[5 + row].rstrip("\n").split("\t")
            damaged[5 + row] = "\t".join(cells[:keep]) + "\n"
            return _write(tmp, "ragged.trc", "".join(damaged))

        return make

    for row in (0, 50, len(mm) - 1):
        for keep in (2, 2 + 3 * (len(labels) // 2) + 1, 2 + 3 * len(labels) - 1):
            cases.append(Case(f"trc row {row} cut to {keep} cells", ragged(row, keep), "TRC line"))

    def extra(tmp):
        damaged = list(lines)
        damaged[7] = damaged[7].rstrip("\n") + "\t12.5\t13.5\n"
        return _write(tmp, "extra.trc", "".join(damaged))

    cases.append(Case("trc row with extra values", extra, "TRC line"))

    for run in range(6):
        marker = int(rng.integers(len(labels)))
        start = int(rng.integers(0, 100))
        length = int(rng.integers(1, 20))
        damaged = mm.copy()
        damaged[start : start + length, marker] = 0.0 if run % 2 else np.nan
        expected = positions.copy()
        expected[start : start + length, marker] = np.nan
        cases.append(
            Case(
                f"trc {'zero' if run % 2 else 'blank'} run of {labels[marker]} {start}+{length}",
                lambda tmp, d=damaged: _write(tmp, "gaps.trc", trc_text(labels, d)),
                None,
                lambda trial, e=expected: _markers_equal(e)(trial),
            )
        )
    nan_text = text.replace("\t", "\tNaN\t", 0)
    literal = lines[:5] + [line.replace(f"\t{mm[5 + 0, 3, 0]:.6f}", "\tNaN") for line in lines[5:]]
    del nan_text
    cases.append(
        Case(
            "trc literal NaN cells",
            lambda tmp: _write(tmp, "nan.trc", "".join(literal)),
            None,
            lambda trial: np.isfinite(trial.markers.positions_m).any(),
        )
    )
    inf = list(lines)
    inf[9] = inf[9].replace(f"{mm[4, 0, 0]:.6f}", "inf", 1)
    cases.append(
        Case("trc an infinite value", lambda tmp: _write(tmp, "inf.trc", "".join(inf)), "TRC line")
    )
    everything = np.full_like(mm, np.nan)
    cases.append(
        Case(
            "trc every marker blank",
            lambda tmp: _write(tmp, "blank.trc", trc_text(labels, everything)),
            "markers",
        )
    )

    cases.append(
        Case(
            "trc m values said to be mm",
            lambda tmp: _write(tmp, "u.trc", trc_text(labels, positions)),
            "TRC Units",
        )
    )
    cases.append(
        Case(
            "trc mm values said to be m",
            lambda tmp: _write(tmp, "u.trc", trc_text(labels, mm, unit="m")),
            "TRC Units",
        )
    )
    cases.append(
        Case(
            "trc unit furlong",
            lambda tmp: _write(tmp, "u.trc", trc_text(labels, mm, unit="furlong")),
            "TRC Units",
        )
    )
    cases.append(
        Case(
            "trc cm values said cm",
            lambda tmp: _write(tmp, "u.trc", trc_text(labels, mm / 10, unit="cm")),
            None,
            _markers_equal(positions),
        )
    )

    def header_line(index, new):
        def make(tmp):
            damaged = list(lines)
            damaged[index] = new + "\n"
            return _write(tmp, "h.trc", "".join(damaged))

        return make

    values = lines[2].rstrip("\n").split("\t")
    for field, column, value in (
        ("TRC header", 0, "fast"),
        ("TRC header", 0, "nan"),
        ("TRC header", 0, "-100"),
        ("TRC header", 3, "0"),
        ("TRC header", 3, "x"),
        ("TRC labels", 3, str(len(labels) + 1)),
        ("TRC Time", 0, "50"),
    ):
        changed = list(values)
        changed[column] = value
        cases.append(
            Case(f"trc header value {column} = {value}", header_line(2, "\t".join(changed)), field)
        )
    cases.append(
        Case("trc line 3 shorter than line 2", header_line(2, "\t".join(values[:3])), "TRC header")
    )

    label_cells = lines[3].rstrip("\n").split("\t")
    for count in (1, 5):
        kept = label_cells[:2] + [c for c in label_cells[2:] if c][: len(labels) - count]
        cases.append(
            Case(f"trc {count} label(s) missing", header_line(3, "\t\t\t".join(kept)), "TRC labels")
        )
    cases.append(Case("trc no label row", header_line(3, ""), "TRC labels"))

    def dropped(count):
        keep = sorted(rng.choice(len(labels), size=len(labels) - count, replace=False))
        names = [labels[i] for i in keep]
        return Case(
            f"trc {count} marker column(s) dropped",
            lambda tmp: _write(tmp, "d.trc", trc_text(names, mm[:, keep])),
            None,
            lambda trial: (
                trial.markers.labels == tuple(names) and _markers_equal(positions[:, keep])(trial)
            ),
        )

    cases += [dropped(1), dropped(7)]

    def time_cells(tmp):
        damaged = list(lines)
        cells = damaged[20].split("\t")
        cells[1] = ""
        damaged[20] = "\t".join(cells)
        return _write(tmp, "t.trc", "".join(damaged))

    cases.append(Case("trc a row without its time", time_cells, "TRC line"))
    cases.append(
        Case("trc not text", lambda tmp: _write(tmp, "b.trc", bytes(range(256)) * 4), "TRC header")
    )
    return cases


def mot_cases(rng: np.random.Generator) -> list[Case]:
    text = mot_text()
    lines = text.splitlines(keepends=True)
    header_end = sum(len(line) for line in lines[:6])
    labels_end = header_end + len(lines[6])
    cases = []
    for at in [0, 20, header_end - 2, header_end, header_end + 10, labels_end]:
        expect = (
            "header"
            if "endheader" not in text[:at].splitlines()
            else ("columns" if at <= header_end else "data")  # a cut label row: too few rows
        )
        cases.append(
            Case(
                f"mot cut at byte {at} (header)",
                lambda tmp, a=at: _write(tmp, "cut.mot", text[:a]),
                expect,
            )
        )
    for at in sorted(rng.integers(labels_end + 1, len(text) - 1, 14)):
        cases.append(
            Case(
                f"mot cut at byte {at}",
                lambda tmp, a=int(at): _write(tmp, "cut.mot", text[:a]),
                "data",
            )
        )

    def ragged(row, keep):
        def make(tmp):
            damaged = list(lines)
            damaged[7 + row] = "\t".join(damaged[7 + row].split("\t")[:keep]) + "\n"
            return _write(tmp, "r.mot", "".join(damaged))

        return make

    for row, keep in ((0, 1), (100, 10), (239, 18)):
        cases.append(Case(f"mot row {row} cut to {keep} values", ragged(row, keep), "data"))

    def drop(names, expect, feet):
        def make(tmp):
            table = [line.rstrip("\n").split("\t") for line in lines[6:]]
            keep = [i for i, label in enumerate(table[0]) if label not in names]
            body = ["\t".join(row[i] for i in keep) for row in table]
            header = [line for line in lines[:6] if not line.startswith("nColumns")]
            return _write(tmp, "d.mot", "".join(header) + "\n".join(body) + "\n")

        def check(result):
            _, records = result
            assert sorted(r.name for r in records) == sorted(feet)

        return Case(f"mot without {', '.join(names)}", make, expect, None if expect else check)

    cases.append(drop(["ground_force_l_vy"], None, ["ground_r"]))
    cases.append(drop(["ground_force_r_px", "ground_force_l_vx"], "columns", []))
    cases.append(drop(["ground_torque_r_x"], None, ["ground_r", "ground_l"]))

    def nan_run(value):
        def make(tmp):
            table = [line.rstrip("\n").split("\t") for line in lines[6:]]
            for row in table[1 + 20 : 1 + 80]:
                for column in (1, 2, 3, 4, 5, 6):
                    row[column] = value
            return _write(
                tmp, "n.mot", "".join(lines[:6]) + "\n".join("\t".join(r) for r in table) + "\n"
            )

        def check(result):
            _, records = result
            right = next(r for r in records if r.name == "ground_r")
            assert np.isnan(right.centre_of_pressure_m[20:80]).all()

        return make, check

    for value in ("nan", "NaN", "0"):
        make, check = nan_run(value)
        cases.append(Case(f"mot a run of {value} in the right foot", make, None, check))

    duplicated = list(lines)
    duplicated[6] = duplicated[6].replace("ground_force_l_vx", "ground_force_r_vx")
    cases.append(
        Case(
            "mot a label twice", lambda tmp: _write(tmp, "dup.mot", "".join(duplicated)), "columns"
        )
    )
    cases.append(
        Case(
            "mot no label row",
            lambda tmp: _write(tmp, "nl.mot", mot_text(labels_row=False)),
            "columns",
        )
    )
    no_end = [line for line in lines if line.strip() != "endheader"]
    cases.append(
        Case("mot no endheader", lambda tmp: _write(tmp, "ne.mot", "".join(no_end)), "header")
    )
    words = list(lines)
    words[30] = words[30].replace("0.", "x.", 1)
    cases.append(
        Case(
            "mot a word among the numbers", lambda tmp: _write(tmp, "w.mot", "".join(words)), "data"
        )
    )
    mm_points = mot_text().replace("\t0.1", "\t100.0")  # centres of pressure in mm: detected
    cases.append(
        Case(
            "mot points in mm",
            lambda tmp: _write(tmp, "mm.mot", mm_points),
            None,
            lambda result: all(np.nanmax(np.abs(r.centre_of_pressure_m)) < 5 for r in result[1]),
        )
    )
    return cases


CASES = (
    c3d_cases(np.random.default_rng(19))
    + trc_cases(np.random.default_rng(20))
    + mot_cases(np.random.default_rng(21))
)


def test_the_corpus_is_large_enough():
    assert len(CASES) >= 100
    assert len({case.name for case in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[case.name for case in CASES])
def test_reader_loads_correctly_or_names_file_and_field(case, tmp_path):
    path = case.make(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            result = _load(path)
        except InputError as error:
            assert case.expect is not None, f"refused a good file: {error}"
            assert error.source is not None and Path(error.source).name == path.name, error
            assert path.name in str(error)
            assert error.field.startswith(case.expect), f"field {error.field!r}: {error}"
            return
    assert case.expect is None, f"loaded a file that should be refused ({case.expect})"
    if case.check is not None:
        assert case.check(result) is not False


SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "mocap"
RECORDINGS = sorted(SHARED.glob("*/*.c3d")) + sorted(SHARED.glob("*/*.trc"))
FORCES = {
    "osm_rajagopal_motion_capture_walk.trc": "gait_trc_mot/osm_rajagopal_grf_walk.mot",
    "nimble_Subject4_STS1.trc": "sit_to_stand/nimble_Subject4_STS1_grf.mot",
}


@pytest.mark.skipif(not RECORDINGS, reason="../shared/data/mocap is not beside the repository")
@pytest.mark.parametrize("path", RECORDINGS, ids=[p.name for p in RECORDINGS])
def test_every_shared_recording_loads_without_a_warning(path):
    """The undamaged recordings of every laboratory: a load or an InputError, no warning
    (an infinite centre of pressure under an unloaded plate once leaked numpy's)."""
    forces = FORCES.get(path.name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            trial = load_trial(path, forces=None if forces is None else SHARED / forces)
        except InputError as error:
            assert path.name in str(error)
            return
    assert np.isfinite(trial.markers.positions_m).any()

"""A cohort folder: its trials, their static trials, forces and subject data.

Layout (``COHORT_DIR``; names are case-insensitive where a rule reads them)::

    COHORT_DIR/
      cohort.json | cohort.csv    optional: subject data and files per trial (below)
      walk01.c3d                  a trial in the top folder: its subject is the file stem
      S01/                        a folder per subject (any depth below it is S01's too)
        walk1.c3d                 trials: .c3d, or .trc with its forces .mot beside it
        walk2.trc, walk2_grf.mot
        static.c3d                a static trial: "static" or "calibration" in its name

* **Trials** are the ``.c3d`` and ``.trc`` files under ``COHORT_DIR`` (hidden files and
  folders, and the batch's own output folder, are left out) that are not static trials.
  A trial's id is its path relative to ``COHORT_DIR`` without the suffix
  (``S01/walk1``); its results go to ``DIR/<id>/``.
* **Subject**: the first folder below ``COHORT_DIR``, or the file stem for a trial in the
  top folder, unless the cohort file names one.
* **Static trial**: the one static trial in the trial's folder, if there is exactly one
  (several: the trial fails and asks for a ``static`` entry); else none, and the model is
  built from anthropometry (mass and height from the file or the cohort file).
* **Forces** of a TRC: ``<stem>.mot``, ``<stem>_grf.mot`` or ``<stem>_forces.mot`` (or
  ``.sto``) beside it, or the only ``.mot`` of a folder with a single TRC trial.
* **Mass, height** [kg, m]: the cohort file's, else the trial's (C3D ``PROCESSING``), else
  the static trial's. **Sex** (which de Leva table scales the segments): the cohort file's,
  else the trial's; with neither, ``unspecified`` (the mean of de Leva's two tables, reported).

``cohort.json``: ``{"defaults": {...}, "subjects": {"S01": {...}}, "trials": {"S01/walk1":
{...}}}``, each entry with any of ``subject, mass_kg, height_m, sex, static, forces, frames``
(``frames``: "START:STOP" of the IK window); a trial entry wins over its subject's, which wins
over the defaults. ``cohort.csv``: a header row with ``trial`` and any of those columns, one
row per trial. Trial keys are paths relative to ``COHORT_DIR``, with or without the suffix;
``static`` and ``forces`` are paths relative to ``COHORT_DIR``. A trial the cohort file lists
but that does not exist is kept, and fails as "not found".
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

from humoc.anthropometry.subject import parse_sex
from humoc.errors import InputError

TRIAL_SUFFIXES = (".c3d", ".trc")
FORCE_SUFFIXES = (".mot", ".sto")
STATIC_WORDS = ("static", "calibration")
COHORT_FILES = ("cohort.json", "cohort.csv")
ENTRY_KEYS = ("subject", "mass_kg", "height_m", "sex", "static", "forces", "frames")


@dataclass(frozen=True)
class TrialSpec:
    """One trial of a cohort and what the per-trial pipeline needs to process it.

    ``problem`` is set when the cohort itself makes the trial unusable (an ambiguous static
    trial): the trial then fails with that message without being read.
    """

    trial_id: str
    subject: str
    path: Path
    static: Path | None = None
    forces: Path | None = None
    mass_kg: float | None = None
    height_m: float | None = None
    sex: str | None = None
    frames: tuple[int | None, int | None] | None = None
    problem: str | None = None

    @property
    def frame_window(self) -> slice | None:
        return None if self.frames is None else slice(*self.frames)

    def to_dict(self) -> dict:
        return {
            "trial": self.trial_id,
            "subject": self.subject,
            "path": str(self.path),
            "static": None if self.static is None else str(self.static),
            "forces": None if self.forces is None else str(self.forces),
            "mass_kg": self.mass_kg,
            "height_m": self.height_m,
            "sex": self.sex,
            "frames": None if self.frames is None else list(self.frames),
            "problem": self.problem,
        }


def is_static(path: Path) -> bool:
    name = path.stem.lower()
    return any(word in name for word in STATIC_WORDS)


def _visible_files(folder: Path, exclude: Path | None) -> list[Path]:
    files = []
    for path in sorted(folder.rglob("*")):
        relative = path.relative_to(folder)
        if any(part.startswith(".") for part in relative.parts):
            continue
        if exclude is not None and (path == exclude or exclude in path.parents):
            continue
        if path.is_file():
            files.append(path)
    return files


def _frames(value, source: str, key: str) -> tuple[int | None, int | None]:
    text = value if isinstance(value, str) else ":".join("" if v is None else str(v) for v in value)
    try:
        start, stop = (int(v) if v.strip() else None for v in text.split(":"))
    except ValueError:
        raise InputError(
            f"{key}.frames", f"{value!r} is not START:STOP", 'e.g. "frames": "0:200"', source
        ) from None
    return start, stop


def _positive(value, source: str, key: str, name: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = float("nan")
    if not number > 0:
        raise InputError(f"{key}.{name}", f"must be a positive number, got {value!r}", "", source)
    return number


def _entry(raw, source: str, key: str, root: Path) -> dict:
    """A cohort-file entry checked and converted (paths absolute, numbers float)."""
    if not isinstance(raw, dict):
        raise InputError(key, "must be an object of trial settings", "", source)
    unknown = sorted(set(raw) - set(ENTRY_KEYS))
    if unknown:
        raise InputError(
            f"{key}.{unknown[0]}", "unknown setting", f"use {', '.join(ENTRY_KEYS)}", source
        )
    entry = {}
    for name, value in raw.items():
        if value is None or value == "":
            continue
        if name in ("mass_kg", "height_m"):
            entry[name] = _positive(value, source, key, name)
        elif name == "sex":
            entry[name] = str(parse_sex(str(value), f"{key}.sex"))
        elif name in ("static", "forces"):
            entry[name] = (root / str(value)).resolve()
        elif name == "frames":
            entry[name] = _frames(value, source, key)
        else:
            entry[name] = str(value)
    return entry


def read_cohort_file(root: Path) -> tuple[dict, dict, dict]:
    """(defaults, subjects, trials) of ``cohort.json`` or ``cohort.csv`` (module doc)."""
    present = [root / name for name in COHORT_FILES if (root / name).is_file()]
    if not present:
        return {}, {}, {}
    if len(present) > 1:
        raise InputError(
            "cohort file", "both cohort.json and cohort.csv exist", "keep one", str(root)
        )
    path = present[0]
    source = str(path)
    if path.suffix == ".csv":
        with path.open(newline="", encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
        if rows and "trial" not in rows[0]:
            raise InputError("trial", "column missing", "add a 'trial' column", source)
        trials = {}
        for row in rows:
            key = (row.pop("trial") or "").strip()
            if key:
                trials[key] = _entry({k.strip(): v for k, v in row.items()}, source, key, root)
        return {}, {}, trials
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except ValueError as error:
        raise InputError("cohort.json", f"not valid JSON ({error})", "", source) from None
    if not isinstance(data, dict):
        raise InputError("cohort.json", "must hold one object", "", source)
    unknown = sorted(set(data) - {"defaults", "subjects", "trials"})
    if unknown:
        raise InputError(unknown[0], "unknown key", "use defaults, subjects, trials", source)
    defaults = _entry(data.get("defaults", {}), source, "defaults", root)
    subjects = {
        str(name): _entry(raw, source, f"subjects.{name}", root)
        for name, raw in data.get("subjects", {}).items()
    }
    trials = {
        str(name): _entry(raw, source, f"trials.{name}", root)
        for name, raw in data.get("trials", {}).items()
    }
    return defaults, subjects, trials


def _trial_id(root: Path, path: Path) -> str:
    return path.relative_to(root).with_suffix("").as_posix()


def _forces_for(trial: Path, forces_files: list[Path], trials_here: list[Path]) -> Path | None:
    if trial.suffix.lower() != ".trc":
        return None
    beside = [f for f in forces_files if f.parent == trial.parent]
    stem = trial.stem.lower()
    for wanted in (stem, f"{stem}_grf", f"{stem}_forces"):
        for candidate in beside:
            if candidate.stem.lower() == wanted:
                return candidate
    trcs = [t for t in trials_here if t.suffix.lower() == ".trc"]
    if len(beside) == 1 and len(trcs) == 1:
        return beside[0]
    return None


def discover_cohort(root: str | Path, exclude: str | Path | None = None) -> list[TrialSpec]:
    """The trials of a cohort folder (module doc), sorted by id.

    Args:
        root: the cohort folder.
        exclude: a folder under ``root`` to leave out (the batch's output folder).
    Raises:
        InputError: the folder is missing or holds no trial, two trials share an id, or the
            cohort file is malformed.
    """
    root = Path(root).resolve()
    if not root.is_dir():
        raise InputError("COHORT_DIR", f"{root} is not a folder", "give the cohort folder")
    excluded = None if exclude is None else Path(exclude).resolve()
    files = _visible_files(root, excluded)
    recordings = [f for f in files if f.suffix.lower() in TRIAL_SUFFIXES]
    statics = [f for f in recordings if is_static(f)]
    trials = [f for f in recordings if not is_static(f)]
    forces_files = [f for f in files if f.suffix.lower() in FORCE_SUFFIXES]
    defaults, subjects, listed = read_cohort_file(root)

    by_id: dict[str, Path] = {}
    for path in trials:
        trial_id = _trial_id(root, path)
        if trial_id in by_id:
            raise InputError(
                "trials",
                f"{by_id[trial_id].name} and {path.name} share the id {trial_id!r}",
                "rename one of them",
                str(path.parent),
            )
        by_id[trial_id] = path
    entries: dict[str, dict] = {}
    for key, entry in listed.items():
        trial_id = Path(key).with_suffix("").as_posix() if Path(key).suffix else key
        if trial_id not in by_id:
            by_id[trial_id] = root / key if Path(key).suffix else root / f"{key}.c3d"
        entries[trial_id] = entry
    if not by_id:
        raise InputError(
            "COHORT_DIR",
            f"no trials (.c3d or .trc that are not static trials) in {root}",
            "give the folder that holds the recordings (see humoc batch --help)",
        )

    specs = []
    for trial_id, path in sorted(by_id.items()):
        parts = Path(trial_id).parts
        folder_subject = parts[0] if len(parts) > 1 else Path(trial_id).name
        subject = entries.get(trial_id, {}).get("subject", folder_subject)
        merged = {**defaults, **subjects.get(subject, {}), **entries.get(trial_id, {})}
        problem = None
        static = merged.get("static")
        if static is None:
            here = [s for s in statics if s.parent == path.parent]
            if len(here) == 1:
                static = here[0]
            elif len(here) > 1:
                names = ", ".join(s.name for s in here)
                problem = (
                    f"{path}: static: several static trials beside it ({names}) (name one as "
                    f'"static" of this trial or its subject in cohort.json)'
                )
        forces = merged.get("forces")
        if forces is None:
            forces = _forces_for(path, forces_files, [t for t in trials if t.parent == path.parent])
        specs.append(
            TrialSpec(
                trial_id=trial_id,
                subject=subject,
                path=path,
                static=static,
                forces=forces,
                mass_kg=merged.get("mass_kg"),
                height_m=merged.get("height_m"),
                sex=merged.get("sex"),
                frames=merged.get("frames"),
                problem=problem,
            )
        )
    return specs

"""The report page of one or more result folders (``humoc report``).

:func:`find_result_folders` collects every folder holding a ``results.json`` (the given
folders and their direct subfolders); :func:`build_report` turns them into one
self-contained HTML page, a section builder per ``command`` (:mod:`humoc.report.sections`),
with a note for each main part (ik, analyze, reconstruct, sts) that none of them holds.
"""

from __future__ import annotations

import datetime as _dt
import json
from collections.abc import Iterable
from pathlib import Path

from humoc.errors import InputError
from humoc.report import html
from humoc.report.sections import SECTION_BUILDERS, ResultFolder

RESULTS_FILE = "results.json"
REPORT_FILE = "report.html"
#: Parts a full report has, in page order, with what they show.
PARTS = {
    "ik": "inverse kinematics: joint angles and velocities, marker residuals, 3D motion",
    "analyze": "gait parameters (Table 5.5), residual orbital energies (Table 5.6), "
    "footprints with capture point and gCOM (Fig. 5.15), orbital energy (Fig. 5.17)",
    "reconstruct": "dynamic reconstruction: joint torques, reconstructed vs measured forces",
    "sts": "sit-to-stand optimal control: durations, joint angles, torques, motions",
}
_ORDER = ["synthetic", "demo", "model", "ik", "analyze", "reconstruct", "sts"]


def _read(folder: Path) -> ResultFolder | None:
    path = folder / RESULTS_FILE
    if not path.is_file():
        return None
    try:
        results = json.loads(path.read_text())
    except ValueError as error:
        raise InputError(
            RESULTS_FILE, f"not JSON ({error})", "rerun the command", str(path)
        ) from None
    if not isinstance(results, dict):
        raise InputError(RESULTS_FILE, "not a JSON object", "rerun the command", str(path))
    return ResultFolder(folder, results)


def find_result_folders(folders: Iterable[str | Path]) -> list[ResultFolder]:
    """Every folder with a results.json among ``folders`` and their direct subfolders.

    Raises:
        InputError: a folder does not exist, or none holds a results.json.
    """
    found: dict[Path, ResultFolder] = {}
    given = [Path(f) for f in folders]
    for folder in given:
        if not folder.is_dir():
            raise InputError("DIR", f"{folder} is not a folder", "give a humoc results folder")
        for candidate in [folder, *sorted(p for p in folder.iterdir() if p.is_dir())]:
            entry = _read(candidate)
            if entry is not None:
                found.setdefault(candidate.resolve(), entry)
    if not found:
        raise InputError(
            "DIR",
            f"no {RESULTS_FILE} in {', '.join(map(str, given))} or its subfolders",
            "give a folder written by humoc ik, analyze, sts or reconstruct",
        )

    def rank(entry: ResultFolder) -> tuple:
        command = entry.command
        return (_ORDER.index(command) if command in _ORDER else len(_ORDER), str(entry.path))

    return sorted(found.values(), key=rank)


def build_report(folders: Iterable[str | Path], title: str = "humoc report") -> str:
    """The HTML page of the result folders (module doc)."""
    entries = find_result_folders(folders)
    overview_rows = [
        (e.command, str(e.path), e.results.get("humoc_version"), e.results.get("created_utc"))
        for e in entries
    ]
    overview = html.table(["command", "folder", "humoc", "created (UTC)"], overview_rows)
    commands = {e.command for e in entries}
    for part, content in PARTS.items():
        if part not in commands:
            overview += html.note(f"no humoc {part} results here, so no {content}")
    sections = [("overview", "Contents", overview)]
    for entry in entries:
        builder = SECTION_BUILDERS.get(entry.command)
        if builder is None:
            sections.append(
                (
                    entry.anchor,
                    f"{entry.command} ({entry.path.name})",
                    html.note(f"this humoc version has no report section for '{entry.command}'"),
                )
            )
            continue
        try:
            sections += builder(entry)
        except (InputError, OSError, KeyError, ValueError) as error:
            sections.append(
                (
                    entry.anchor,
                    f"{entry.command} ({entry.path.name})",
                    html.note(f"not shown: {error}"),
                )
            )
    created = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    subtitle = f"{len(entries)} result folder(s); made {created} UTC; opens offline."
    return html.page(title, subtitle, sections)


def write_report(folders: Iterable[str | Path], path: str | Path | None = None) -> Path:
    """Write the page to ``path`` (default ``report.html`` in the first folder)."""
    folders = [Path(f) for f in folders]
    text = build_report(folders)
    target = Path(path) if path is not None else folders[0] / REPORT_FILE
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(text, encoding="utf-8")
    return target

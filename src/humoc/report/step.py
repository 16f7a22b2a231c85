"""The report step: one self-contained HTML page of result folders.

Each folder holds a ``results.json`` (written by a step of :mod:`humoc.workflows`) or has
direct subfolders that do (such as the demo's output). The page opens without network access.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from humoc.errors import InputError
from humoc.report.html import GENERATOR
from humoc.report.page import write_report
from humoc.workflows.output import Reporter

NAME = "report"
REPORT_FILE = "report.html"


@dataclass(frozen=True)
class ReportSettings:
    """How the page is written.

    Attributes:
        force: replace the target file even if humoc did not write it.
    """

    force: bool = False


def check_target(path: Path, force: bool = False) -> None:
    """Refuse a folder, or an existing file that is not a humoc report unless ``force``.

    Raises:
        InputError: naming the file and the fix.
    """
    if path.is_dir():
        raise InputError("--out", f"{path} is a folder", "give a file name such as report.html")
    if path.exists() and not force and GENERATOR not in path.read_text(errors="replace")[:2000]:
        raise InputError(
            "--out", f"{path} exists and is not a humoc report", "choose another file or --force"
        )


def report_file(
    folders: Sequence[Path],
    target: Path | None = None,
    settings: ReportSettings | None = None,
    reporter: Reporter | None = None,
) -> Path:
    """Write the page of ``folders`` to ``target`` (default ``folders[0]/report.html``) and
    return its path.

    Raises:
        InputError: as :func:`check_target`, or folders without results.
    """
    settings = settings or ReportSettings()
    reporter = reporter or Reporter(echo=False)
    target = target if target is not None else Path(folders[0]) / REPORT_FILE
    check_target(target, settings.force)
    reporter.progress(f"building the report of {', '.join(map(str, folders))} ...")
    path = write_report(folders, target)
    reporter.result(f"report: {path}")
    return path

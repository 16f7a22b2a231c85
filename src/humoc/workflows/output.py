"""Result folders, ``results.json`` and progress reporting, shared by every workflow step.

A result folder holds the files of one step and its ``results.json`` (written last, so a
folder without it is incomplete). :func:`prepare_output_folder` never lets a step overwrite a
user's files unless asked to; :class:`Reporter` carries progress, results and errors to the
terminal and a log file.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

from humoc.errors import InputError

RESULTS_FILE = "results.json"


def prepare_output_folder(folder: str | Path, force: bool) -> Path:
    """Create ``folder`` or accept an existing one.

    An existing folder that already holds files is refused unless ``force`` is set; with
    ``force`` files humoc writes replace same-named ones and other files are left alone.

    Raises:
        InputError: if ``folder`` is a file, or is non-empty and ``force`` is not set.
    """
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise InputError("--out", f"{path} is a file, not a folder", "give a folder path")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise InputError(
            "--out",
            f"{path} already holds files",
            "choose a new folder, or pass --force to overwrite humoc's files in it",
        )
    path.mkdir(parents=True, exist_ok=True)
    return path


def json_ready(value):
    """``value`` with numpy arrays as lists, tuples as lists and non-finite floats as None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if hasattr(value, "tolist"):
        return json_ready(value.tolist())
    return value


def write_results(folder: Path, command: str, results: dict) -> Path:
    """Write ``folder/results.json``: command, humoc_version, created_utc, then ``results``."""
    try:
        humoc_version = version("humoc")
    except PackageNotFoundError:
        humoc_version = "unknown"
    payload = {
        "command": command,
        "humoc_version": humoc_version,
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        **results,
    }
    path = folder / RESULTS_FILE
    path.write_text(json.dumps(json_ready(payload), indent=2) + "\n")
    return path


class Reporter:
    """Progress to stdout unless quiet; errors always to stderr; everything to ``log``.

    Args:
        quiet: no progress on stdout (results and errors are still shown).
        log: a file that receives every progress, result and error line, each prefixed with
            its UTC time and kind (appended to; its folder is created when missing).
        echo: False to write to the log only (nothing on stdout or stderr).
    """

    def __init__(self, quiet: bool = False, log: str | Path | None = None, echo: bool = True):
        self.quiet = quiet
        self.log = None if log is None else Path(log)
        self.echo = echo

    def _write_log(self, kind: str, message: str) -> None:
        if self.log is None:
            return
        stamp = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        self.log.parent.mkdir(parents=True, exist_ok=True)
        with self.log.open("a", encoding="utf-8") as handle:
            for line in message.splitlines() or [""]:
                handle.write(f"{stamp} {kind} {line}\n")

    def progress(self, message: str) -> None:
        self._write_log("progress", message)
        if self.echo and not self.quiet:
            print(message, flush=True)

    def solver_progress(self, every_s: float = 1.0):
        """A ``progress`` callable for solves: one line per ``every_s`` seconds with the
        iteration, objective, constraint violation and elapsed time (nothing when quiet)."""
        last = [-float("inf")]

        def report(step) -> None:
            if self.quiet or step.elapsed_s - last[0] < every_s:
                return
            last[0] = step.elapsed_s
            self.progress(
                f"  iteration {step.iteration:4d}  objective {step.objective:10.4g}  "
                f"violation {step.constraint_violation:8.2e}  {step.elapsed_s:6.1f} s"
            )

        return report

    def result(self, text: str) -> None:
        self._write_log("result", text)
        if self.echo:
            print(text, flush=True)

    def error(self, message: str) -> None:
        self._write_log("error", message)
        if self.echo:
            print(f"humoc: error: {message}", file=sys.stderr, flush=True)

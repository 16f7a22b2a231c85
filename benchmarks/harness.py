"""Run benchmark cases in fresh processes and report wall time, iterations and peak memory.

Each case is a function name in a benchmark module; it runs in its own process (spawned, so
memory is that case's alone) and returns a dict with at least ``status`` and ``iterations``.
``wall_s`` is measured around the case (building, transcription and solve); ``peak_rss_mb``
is the child's maximum resident set size; ``load_average`` the machine's one-minute load
average when the case started. ``status`` is the solver's own return status,
never relabelled.

Every run writes one file, ``results/NAME/<UTC date and time>_<commit>.json``, with the cases
of that run only, the commit (``+dirty`` when the tree had uncommitted changes), the machine
and its load average at the end (each case records its own at its start); no run overwrites
or merges into another.
``make_results_tables.py`` renders the tables of ``RESULTS.md`` from these files.
"""

from __future__ import annotations

import importlib
import json
import multiprocessing
import os
import platform
import resource
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

RESULTS = Path(__file__).parent / "results"


def _child(module: str, case: str, queue) -> None:
    sys.path.insert(0, str(Path(__file__).parent))
    function = getattr(importlib.import_module(module), case)
    started = time.perf_counter()
    try:
        outcome = function()
    except Exception as error:  # a failing case is a result, not a crash of the benchmark
        outcome = {"status": f"error: {error!r}", "iterations": -1}
    outcome["wall_s"] = time.perf_counter() - started
    outcome["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    queue.put(outcome)


def run_cases(
    module: str,
    cases: list[str],
    timeout_s: float = 900.0,
    timeouts: dict[str, float] | None = None,
) -> list[dict]:
    """Run each case in a fresh process; ``timeouts`` overrides ``timeout_s`` per case."""
    context = multiprocessing.get_context("spawn")
    rows = []
    for case in cases:
        limit = (timeouts or {}).get(case, timeout_s)
        load = os.getloadavg()[0]  # other jobs on the machine slow the case: say how many
        queue = context.Queue()
        process = context.Process(target=_child, args=(module, case, queue))
        process.start()
        process.join(limit)
        if process.is_alive():
            process.kill()
            row = {
                "status": f"timeout after {limit:.0f} s",
                "iterations": -1,
                "wall_s": limit,
                "peak_rss_mb": float("nan"),
            }
        else:
            row = (
                queue.get()
                if not queue.empty()
                else {
                    "status": "crashed",
                    "iterations": -1,
                    "wall_s": float("nan"),
                    "peak_rss_mb": float("nan"),
                }
            )
        row["case"] = case
        row.setdefault("load_average", load)
        rows.append(row)
        print(f"  {case}: {row['status']}, {row['wall_s']:.2f} s", flush=True)
    return rows


#: The columns of a solver benchmark's table.
SOLVE_COLUMNS = [
    "case",
    "status",
    "iterations",
    "wall_s",
    "solve_s",
    "peak_rss_mb",
    "objective",
    "max_constraint_violation",
]


def commit() -> str:
    """The repository's commit (short hash), ``+dirty`` with uncommitted changes to tracked
    files, ``unknown`` outside a git checkout."""
    root = Path(__file__).resolve().parents[1]

    def git(*args: str) -> str:
        done = subprocess.run(["git", *args], cwd=root, capture_output=True, text=True)
        return done.stdout.strip() if done.returncode == 0 else ""

    head = git("rev-parse", "--short=10", "HEAD")
    if not head:
        return "unknown"
    return head + ("+dirty" if git("status", "--porcelain", "--untracked-files=no") else "")


def report(
    name: str,
    rows: list[dict],
    columns: list[str] = SOLVE_COLUMNS,
) -> Path:
    """Print the run's table and write it as a new file under ``results/name/``."""
    widths = [max(len(c), 12) for c in columns]
    print()
    print("  ".join(c.ljust(w) for c, w in zip(columns, widths, strict=True)))
    for row in rows:
        cells = []
        for c, w in zip(columns, widths, strict=True):
            value = row.get(c, "")
            text = f"{value:.3g}" if isinstance(value, float) else str(value)
            cells.append(text.ljust(w))
        print("  ".join(cells))
    now = datetime.now(UTC)
    stamp = now.isoformat(timespec="seconds")
    for row in rows:
        row.setdefault("date_utc", stamp)
    revision = commit()
    payload = {
        "benchmark": name,
        "date_utc": stamp,
        "commit": revision,
        "columns": list(columns),
        "machine": {
            "python": platform.python_version(),
            "platform": platform.platform(),
            "processor": platform.processor(),
            "cpus": multiprocessing.cpu_count(),
            "load_average_after": os.getloadavg()[0],
        },
        "cases": rows,
    }
    folder = RESULTS / name
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{now.strftime('%Y-%m-%dT%H%M%SZ')}_{revision.replace('+', '-')}.json"
    path.write_text(json.dumps(payload, indent=2) + "\n")
    print(f"\nwrote {path}; regenerate the tables: python benchmarks/make_results_tables.py")
    return path

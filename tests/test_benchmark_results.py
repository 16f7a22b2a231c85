"""Benchmark figures: one file per run, RESULTS.md's tables rendered from them, statuses as
the solver gave them."""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))
harness = importlib.import_module("harness")
tables = importlib.import_module("make_results_tables")


def test_results_md_is_rendered_from_the_run_files():
    text = tables.DOCUMENT.read_text(encoding="utf-8")
    assert tables.rendered_document(text) == text, (
        "RESULTS.md is stale: python benchmarks/make_results_tables.py"
    )
    marked = {m.group("name") for m in tables.BLOCK.finditer(text)}
    folders = {p.name for p in tables.RESULTS.iterdir() if p.is_dir()}
    assert folders <= marked
    for path in tables.RESULTS.glob("*.json"):  # a benchmark that rewrites one file a run
        run = json.loads(path.read_text())
        assert run.get("commit") and run.get("date_utc"), f"{path}: a run without its label"
        assert "cases" not in run, f"{path}: harness cases go to results/NAME/, one file a run"


def test_every_run_file_names_its_date_commit_and_columns():
    for path in tables.RESULTS.glob("*/*.json"):
        run = json.loads(path.read_text())
        assert run["benchmark"] == path.parent.name, path
        assert {"date_utc", "commit", "columns", "machine", "cases"} <= set(run), path
        assert run["cases"] and all("case" in c and "status" in c for c in run["cases"]), path
        names = [c["case"] for c in run["cases"]]
        assert len(names) == len(set(names)), f"{path}: a case twice in one run"


def test_a_run_adds_a_file_and_leaves_earlier_runs_alone(tmp_path, monkeypatch):
    monkeypatch.setattr(harness, "RESULTS", tmp_path)
    earlier = tmp_path / "demo" / "2026-01-01T000000Z_abc.json"
    earlier.parent.mkdir()
    earlier.write_text(
        json.dumps(
            {
                "benchmark": "demo",
                "date_utc": "2026-01-01T00:00:00+00:00",
                "commit": "abc",
                "columns": ["case", "status", "wall_s"],
                "machine": {},
                "cases": [{"case": "a", "status": "Solve_Succeeded", "wall_s": 9.0}],
            }
        )
    )
    before = earlier.read_text()
    rows = [{"case": "a", "status": "fatrop_return_status_0", "iterations": 3, "wall_s": 1.5}]
    path = harness.report("demo", rows, ["case", "status", "iterations", "wall_s"])
    assert earlier.read_text() == before
    assert path.parent == tmp_path / "demo" and path != earlier
    run = json.loads(path.read_text())
    assert [c["case"] for c in run["cases"]] == ["a"]  # this run's cases only
    assert run["cases"][0]["status"] == "fatrop_return_status_0"  # as the solver gave it
    assert run["commit"] == harness.commit() != ""
    rendered = tables.render("demo", tmp_path)
    latest, older = rendered.index("fatrop_return_status_0"), rendered.index("Solve_Succeeded")
    assert latest < older  # newest first, each run under its own heading
    assert rendered.count("commit ") == 2 and "**Latest run**" in rendered


@pytest.mark.parametrize("value, text", [(float("nan"), "–"), (None, "–"), (0.09238, "0.0924")])
def test_cells(value, text):
    assert tables.cell(value) == text

"""Benchmark: a cohort batch of 8 trials on 1 and on 2 local Dask workers (same run).

The cohort: the Plug-in-Gait walk (315 frames, 35 markers) with its static trial, as eight
subjects (symlinks in a temporary folder); every trial runs the steps ``ik,analysis``
(scaling, IK, events, stability analysis with its tables and figures; the reconstruction step,
about a minute per trial, is left out as in the earlier runs of this benchmark). Each case
runs in a fresh process: it starts a local cluster (processes, one thread per worker),
imports humoc in the workers (``startup_s``), then runs the batch through the cluster's
scheduler address (``batch_s``, the speed-up's measure); ``end_to_end_s`` is both together,
as ``humoc batch`` takes.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python benchmarks/batch_speedup.py [--rounds N]

The two cases alternate for N rounds (default 2) and the fastest run of each counts, with the
1-minute load average at its end (the machine may be shared). ``worker_cpu_s`` is the CPU time
the workers spent during the batch, ``cores_used`` that over ``batch_s``: how many cores the
batch actually got (at most the worker count; less when other jobs share the machine);
``concurrency`` the trials' summed wall time over ``batch_s`` (how many ran at once);
``available_cores`` is measured before each round with two spinning processes (2.0 on an idle
2-core machine): a speed-up can only be read against it.
"""

from __future__ import annotations

import json
import logging
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from harness import report, run_cases  # noqa: E402

N_TRIALS = 8
DATA = Path(__file__).parents[2] / "shared" / "data" / "mocap" / "gait_fullbody"
COLUMNS = [
    "case",
    "status",
    "workers",
    "trials",
    "startup_s",
    "batch_s",
    "end_to_end_s",
    "worker_cpu_s",
    "cores_used",
    "concurrency",
]


def _cohort(root: Path) -> Path:
    for k in range(N_TRIALS):
        subject = root / f"S{k + 1:02d}"
        subject.mkdir(parents=True)
        (subject / "walk.c3d").symlink_to(DATA / "btk_PiG_Motion-FlatFoot-Full.c3d")
        (subject / "static.c3d").symlink_to(DATA / "btk_PiG_Calibration-FlatFoot-Full.c3d")
    (root / "cohort.json").write_text(json.dumps({"defaults": {"sex": "female"}}))
    return root


def _warm_up() -> None:
    import humoc.batch.pipeline  # noqa: F401


def _cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _run(workers: int) -> dict:
    from distributed import Client, LocalCluster

    from humoc.batch import discover_cohort, run_cohort, select_steps

    with tempfile.TemporaryDirectory() as folder:
        cohort = _cohort(Path(folder) / "cohort")
        specs = discover_cohort(cohort)
        started = time.perf_counter()
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
        client = Client(cluster)
        client.run(_warm_up)
        startup = time.perf_counter() - started
        try:
            cpu_before = sum(client.run(_cpu_s).values())
            result = run_cohort(
                specs,
                Path(folder) / "out",
                scheduler=cluster.scheduler_address,
                steps=select_steps("ik,analysis"),
            )
            cpu = sum(client.run(_cpu_s).values()) - cpu_before
        finally:
            client.close()
            cluster.close()
    ok = len(result.finished)
    return {
        "status": "ok" if ok == N_TRIALS else f"{N_TRIALS - ok} failed",
        "iterations": 0,
        "workers": workers,
        "trials": N_TRIALS,
        "startup_s": startup,
        "batch_s": result.wall_s,
        "end_to_end_s": startup + result.wall_s,
        "worker_cpu_s": cpu,
        "cores_used": cpu / result.wall_s,
        "concurrency": sum(o["wall_s"] for o in result.outcomes.values()) / result.wall_s,
    }


def one_worker() -> dict:
    return _run(1)


def two_workers() -> dict:
    return _run(2)


def _spin(_=None) -> float:
    started, total = time.perf_counter(), 0
    for i in range(10_000_000):
        total += i
    return time.perf_counter() - started


def available_cores() -> float:
    """Cores two processes get now: 2 x (one spin loop alone) / (two at once, slowest)."""
    import multiprocessing

    alone = _spin()
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        together = max(pool.map(_spin, [0, 1]))
    return 2.0 * alone / together


def main(argv: list[str]) -> None:
    if not DATA.is_dir():
        sys.exit(f"recordings not found: {DATA}")
    rounds = int(argv[argv.index("--rounds") + 1]) if "--rounds" in argv else 2
    cases = ["one_worker", "two_workers"]
    best: dict[str, dict] = {}
    for round_ in range(rounds):  # alternated; the best of each (the machine is shared)
        cores = available_cores()
        print(f"round {round_ + 1} of {rounds}, load {os.getloadavg()[0]:.2f}, {cores:.2f} cores")
        for row in run_cases("batch_speedup", cases, timeout_s=600):
            row["load_average"] = os.getloadavg()[0]
            row["available_cores"] = cores
            kept = best.get(row["case"])
            if "batch_s" in row and (kept is None or row["batch_s"] < kept["batch_s"]):
                best[row["case"]] = row
    rows = [best[case] for case in cases if case in best]
    if len(rows) == 2:
        one, two = rows
        for key in ("batch_s", "end_to_end_s"):
            two[f"speedup_{key}"] = one[key] / two[key]
            print(f"speed-up 2 workers / 1 worker ({key}): {two[f'speedup_{key}']:.2f}x")
    report(
        "batch_speedup",
        rows,
        COLUMNS + ["load_average", "available_cores", "speedup_batch_s", "speedup_end_to_end_s"],
    )


if __name__ == "__main__":
    main(sys.argv[1:])

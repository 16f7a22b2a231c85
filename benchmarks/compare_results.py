"""Compare two humoc result trees: every results.json under BEFORE has a twin under AFTER with
the same keys everywhere and numbers equal to a relative tolerance (default 1e-6).

usage: python benchmarks/compare_results.py BEFORE AFTER [--rtol 1e-6] [--atol 1e-9]

Keys whose values depend on the run rather than on the result (times, versions, memory,
absolute paths of the two trees) are compared by presence only. Exit status 0 when the trees
agree, 1 otherwise; each difference is printed with its file and key path.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

#: Keys compared by presence only: they record the run, not the result.
RUN_KEYS = {
    "created_utc",
    "humoc_version",
    "wall_s",
    "peak_rss_mb",
    "cpu_s",
    "elapsed_s",
    "frames_per_second",
    "solve_wall_s",
    "solve_s",
    "setup_wall_s",
    "build_wall_s",
    "solver_wall_s",
    "codegen_s",
    "compile_s",
}


def _is_number(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _rooted(text: str, root: tuple[str, ...]) -> str:
    """``text`` with the tree's root (resolved or as given) written ROOT."""
    for form in root:
        text = text.replace(form, "ROOT")
    return text


def compare(a, b, where: str, roots: tuple, rtol: float, atol: float, out: list):
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            only_a, only_b = sorted(set(a) - set(b)), sorted(set(b) - set(a))
            out.append(f"{where}: keys only before {only_a}, only after {only_b}")
        for key in sorted(set(a) & set(b)):
            if key in RUN_KEYS or key.endswith("_wall_s"):
                continue
            compare(a[key], b[key], f"{where}.{key}", roots, rtol, atol, out)
        return
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{where}: {len(a)} items before, {len(b)} after")
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            compare(x, y, f"{where}[{i}]", roots, rtol, atol, out)
        return
    if _is_number(a) and _is_number(b):
        if not math.isclose(a, b, rel_tol=rtol, abs_tol=atol):
            out.append(f"{where}: {a!r} before, {b!r} after")
        return
    if isinstance(a, str) and isinstance(b, str):
        if _rooted(a, roots[0]) != _rooted(b, roots[1]):
            out.append(f"{where}: {a!r} before, {b!r} after")
        return
    if a != b:
        out.append(f"{where}: {a!r} before, {b!r} after")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--atol", type=float, default=1e-9)
    args = parser.parse_args(argv)
    before = {p.relative_to(args.before) for p in args.before.rglob("results.json")}
    after = {p.relative_to(args.after) for p in args.after.rglob("results.json")}
    problems = [f"{p}: only before" for p in sorted(before - after)]
    problems += [f"{p}: only after" for p in sorted(after - before)]
    roots = tuple((str(p.resolve()), str(p)) for p in (args.before, args.after))
    for rel in sorted(before & after):
        a = json.loads((args.before / rel).read_text())
        b = json.loads((args.after / rel).read_text())
        compare(a, b, str(rel), roots, args.rtol, args.atol, problems)
    for line in problems:
        print(line)
    print(
        f"{len(before & after)} results.json compared (rtol {args.rtol:g}); "
        f"{len(problems)} difference(s)"
    )
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

"""The layer order of docs/architecture.md, checked on the source: every import of a humoc
module names a module of the same or a lower layer, nothing outside humoc.cli imports
humoc.cli, no import inside a function crosses layers, the module-level imports form no
cycle between packages, and every module imports on its own in a fresh interpreter."""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SOURCE = Path(__file__).resolve().parents[1] / "src" / "humoc"

#: Packages from the bottom up; a package may import its own layer and the ones below.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors", "figures", "options"),  # shared helpers: no humoc imports but each other
    ("anthropometry",),
    ("model",),
    ("dynamics",),
    ("ocp",),
    ("mocap", "stability"),
    ("studies",),
    ("workflows",),
    ("batch", "report"),
    ("cli",),
)
LAYER_OF = {package: rank for rank, packages in enumerate(LAYERS) for package in packages}

#: Imports inside functions that cross layers, each with its reason; keep this empty.
FUNCTION_LEVEL_EXCEPTIONS: set[tuple[str, str]] = set()


def _module_name(path: Path) -> str:
    parts = path.relative_to(SOURCE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _package(module: str) -> str | None:
    """The layer package of ``humoc.<package>...``; None for the ``humoc`` facade itself."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def _imports(tree: ast.Module, module: str, is_package: bool):
    """(imported humoc module, at module level?) for every import statement of ``tree``."""
    top_level = {id(node) for node in tree.body}
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: resolve against this module's package
                anchor = module.split(".")
                anchor = anchor if is_package else anchor[:-1]
                anchor = anchor[: len(anchor) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            names = [base] + [f"{base}.{alias.name}" for alias in node.names]
        for name in names:
            if name == "humoc" or name.startswith("humoc."):
                yield name, id(node) in top_level or _in_guard(tree, node)


def _in_guard(tree: ast.Module, node: ast.AST) -> bool:
    """Whether ``node`` sits in a module-level ``if``/``try`` (still a module-level import)."""
    for statement in tree.body:
        if isinstance(statement, ast.If | ast.Try) and any(
            child is node for child in ast.walk(statement)
        ):
            return True
    return False


def _sources():
    for path in sorted(SOURCE.rglob("*.py")):
        module = _module_name(path)
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        yield path, module, tree


def _known_modules() -> set[str]:
    return {module for _, module, _ in _sources()}


def layer_violations() -> list[str]:
    """Every import against the layer rules, as ``file: message`` lines."""
    known = _known_modules()
    problems = []
    for path, module, tree in _sources():
        package = _package(module)
        if package is None:
            continue  # humoc/__init__.py: the public names, taken from the lower layers
        if package not in LAYER_OF:
            problems.append(f"{path}: package {package!r} is in no layer of LAYERS")
            continue
        for imported, module_level in _imports(tree, module, path.name == "__init__.py"):
            if imported not in known:
                continue  # a name imported from a module, listed with the module itself
            target = _package(imported)
            if target is None or target == package:
                continue
            if target == "cli":
                problems.append(f"{path}: imports {imported} (only humoc.cli may)")
            elif LAYER_OF[target] > LAYER_OF[package]:
                problems.append(
                    f"{path}: imports {imported}, a higher layer ({target} above {package})"
                )
            elif not module_level and (package, imported) not in FUNCTION_LEVEL_EXCEPTIONS:
                problems.append(f"{path}: imports {imported} inside a function")
    return problems


def package_cycles() -> list[list[str]]:
    """Cycles of module-level imports between layer packages (strongly connected groups)."""
    known = _known_modules()
    graph: dict[str, set[str]] = {}
    for path, module, tree in _sources():
        package = _package(module)
        if package is None:
            continue
        for imported, module_level in _imports(tree, module, path.name == "__init__.py"):
            target = _package(imported)
            if module_level and imported in known and target not in (None, package):
                graph.setdefault(package, set()).add(target)
    cycles, index, low, stack, on_stack = [], {}, {}, [], set()

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for successor in graph.get(node, ()):
            if successor not in index:
                visit(successor)
                low[node] = min(low[node], low[successor])
            elif successor in on_stack:
                low[node] = min(low[node], index[successor])
        if low[node] == index[node]:
            group = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                group.append(member)
                if member == node:
                    break
            if len(group) > 1:
                cycles.append(sorted(group))

    for node in list(graph):
        if node not in index:
            visit(node)
    return cycles


def test_every_package_keeps_to_its_layer():
    assert layer_violations() == []


def test_no_import_cycle_between_packages():
    assert package_cycles() == []


@pytest.mark.parametrize(
    ("package", "statement", "expected"),
    [
        ("batch", "from humoc.cli.main import main", "only humoc.cli may"),
        ("workflows", "import humoc.cli.common", "only humoc.cli may"),
        ("workflows", "from humoc.batch.pipeline import PIPELINE", "a higher layer"),
        ("model", "from humoc.ocp import Phase", "a higher layer"),
        ("studies", "def f():\n    from humoc.ocp import Phase\n", "inside a function"),
    ],
)
def test_the_check_finds_an_added_import(tmp_path, monkeypatch, package, statement, expected):
    """A module with a forbidden import, dropped into a copy of the source tree, is found."""
    copy = tmp_path / "humoc"
    shutil.copytree(SOURCE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / package / "added_for_the_test.py").write_text(statement + "\n")
    monkeypatch.setattr(f"{__name__}.SOURCE", copy)
    problems = layer_violations()
    assert any("added_for_the_test" in line and expected in line for line in problems), problems


def test_the_check_finds_a_cycle(tmp_path, monkeypatch):
    copy = tmp_path / "humoc"
    shutil.copytree(SOURCE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "anthropometry" / "added_for_the_test.py").write_text(
        "from humoc.model import HumanModel\n"
    )
    monkeypatch.setattr(f"{__name__}.SOURCE", copy)
    assert ["anthropometry", "model"] in package_cycles()


#: Imports every module named on the command line as a fresh interpreter would, in one
#: process: importing ``humoc.a.b`` always runs the facade ``humoc/__init__.py`` first, so
#: after the facade is imported once, each module is imported with sys.modules (and the
#: facade's modules' attributes) reset to the state the facade left. Prints the failures.
_IMPORT_EACH = """
import importlib, json, sys, traceback
import humoc
ours = lambda name: name == "humoc" or name.startswith("humoc.")
snapshot = {name: module for name, module in sys.modules.items() if ours(name)}
attributes = {name: set(vars(module)) for name, module in snapshot.items()}
failures = {}
for name in sys.argv[1:]:
    for key in [key for key in sys.modules if ours(key) and key not in snapshot]:
        del sys.modules[key]
    for key, module in snapshot.items():
        for attribute in set(vars(module)) - attributes[key]:
            delattr(module, attribute)
    try:
        importlib.import_module(name)
    except Exception as error:
        failures[name] = "".join(traceback.format_exception_only(error)).strip()
print(json.dumps(failures))
"""


def import_failures(source: Path, modules) -> dict[str, str]:
    """The modules of ``modules`` that fail to import on their own (fresh interpreter, the
    package at ``source``), with the error each raises."""
    done = subprocess.run(
        [sys.executable, "-c", _IMPORT_EACH, *modules],
        cwd=source.parent,
        env={**os.environ, "PYTHONPATH": str(source.parent), "MPLBACKEND": "Agg"},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def test_every_module_imports_on_its_own():
    assert import_failures(SOURCE, sorted(_known_modules())) == {}


def test_the_import_check_finds_a_cycle_between_modules(tmp_path):
    copy = tmp_path / "humoc"
    shutil.copytree(SOURCE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "workflows" / "added_a.py").write_text("from humoc.workflows.added_b import B\nA = 1\n")
    (copy / "workflows" / "added_b.py").write_text("from humoc.workflows.added_a import A\nB = 2\n")
    failures = import_failures(copy, ["humoc.workflows.added_a", "humoc.workflows.output"])
    assert list(failures) == ["humoc.workflows.added_a"]
    assert "partially initialized" in failures["humoc.workflows.added_a"]

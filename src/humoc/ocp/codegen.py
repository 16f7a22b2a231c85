"""C code generation of node functions, with a cache keyed by the generated code.

Every node function of a transcription (dynamics, continuity, terms, and their node Hessians
and Jacobians) is a small CasADi SX function. :func:`compiled` writes its C code with
CasADi's code generator, compiles it with the system C compiler into a shared library and
loads it back as an external function. The library's file name is the SHA-256 of the code,
the compiler flags and the CasADi version, so the same structure with the same numbers is
compiled once and every later transcription, in any process, loads it at once. A model with
other segment parameters gives other code and compiles anew.

The cache folder is ``$HUMOC_CACHE`` or ``~/.cache/humoc/codegen``; it may be deleted at any
time. Libraries are written to a temporary name and renamed, so concurrent processes never
load a half-written file.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

from humoc.errors import InputError

FLAGS = ("-O1", "-shared", "-fPIC")

#: Number of libraries compiled by this process (the rest came from the cache).
compilations = 0


def cache_folder() -> Path:
    return Path(os.environ.get("HUMOC_CACHE", Path.home() / ".cache" / "humoc" / "codegen"))


def _compiler() -> str:
    for name in (os.environ.get("CC", ""), "gcc", "cc", "clang"):
        if name and shutil.which(name):
            return name
    raise InputError(
        "codegen", "no C compiler found (gcc, cc or clang)", "install one or solve without codegen"
    )


def _source(function: ca.Function) -> str:
    generator = ca.CodeGenerator(f"{function.name()}.c", {"with_header": False})
    generator.add(function)
    return generator.dump()


def _key(*texts: str) -> str:
    joined = "\n".join([*texts, " ".join(FLAGS), ca.__version__])
    return hashlib.sha256(joined.encode()).hexdigest()[:24]


def _compile(function: ca.Function, library: Path, source: str | None = None) -> None:
    """Compile ``function`` into ``library`` (written under a temporary name, then renamed)."""
    global compilations
    source = source if source is not None else _source(function)
    folder = library.parent
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder) as work:
        c_file = Path(work) / f"{function.name()}.c"
        c_file.write_text(source)
        target = Path(work) / library.name
        run = subprocess.run(
            [_compiler(), *FLAGS, str(c_file), "-o", str(target), "-lm"],
            capture_output=True,
            text=True,
        )
        if run.returncode != 0:
            raise RuntimeError(f"compiling {function.name()} failed: {run.stderr[-2000:]}")
        os.replace(target, library)
    compilations += 1


def compiled(function: ca.Function) -> ca.Function:
    """``function`` as an external function from a compiled (or cached) shared library."""
    source = _source(function)
    library = cache_folder() / f"{function.name()}_{_key(source)}.so"
    if not library.exists():
        _compile(function, library, source)
    return ca.external(function.name(), str(library))


#: Derivative functions loaded in this process, by library path.
_loaded: dict[str, ca.Function] = {}


def compiled_derivative(function: ca.Function, kind: str, build) -> ca.Function:
    """The derivative ``kind`` of ``function`` (a node Hessian, Gauss-Newton Hessian or
    Jacobian), compiled and cached under the SHA-256 of ``function``'s serialized graph.

    ``build(function)`` returns the derivative as a CasADi function named ``<name>_<kind>``;
    it is only called on a cache miss, so a warm cache skips the symbolic differentiation as
    well as the compilation. Serializing a node function takes milliseconds where generating
    the C code of its Hessian takes seconds."""
    name = f"{function.name()}_{kind}"
    library = cache_folder() / f"{name}_{_key(kind, function.serialize())}.so"
    if str(library) in _loaded:
        return _loaded[str(library)]
    if not library.exists():
        derivative = build(function)
        if derivative.name() != name:
            raise ValueError(f"derivative named {derivative.name()!r}, expected {name!r}")
        _compile(derivative, library)
    loaded = ca.external(name, str(library))
    _loaded[str(library)] = loaded
    return loaded

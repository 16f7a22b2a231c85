"""C code generation of node derivatives, with a cache keyed by the functions they differentiate.

The node Hessians and Jacobians of a transcription (:mod:`humoc.ocp.hessian`) are small CasADi
SX functions that IPOPT evaluates at every iteration without differentiating them further.
:func:`compiled_derivative` writes one with CasADi's code generator, compiles it with the
system C compiler into a shared library and loads it back as an external function. The
library's file name is the SHA-256 of the serialized node function it differentiates, the kind
of derivative, the compiler flags and the CasADi version, so the same structure with the same
numbers is differentiated and compiled once and every later transcription, in any process,
loads it at once. A model with other segment parameters gives other functions and compiles
anew. :func:`compile_derivatives` compiles the missing libraries of a whole transcription in
parallel, one compiler process per core.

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
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import casadi as ca

from humoc.errors import InputError

FLAGS = ("-O1", "-shared", "-fPIC")

#: Number of libraries compiled by this process (the rest came from the cache).
compilations = 0
_count_lock = threading.Lock()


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


def _compile(name: str, source: str, library: Path) -> None:
    """Compile C ``source`` into ``library`` (written under a temporary name, then renamed)."""
    global compilations
    folder = library.parent
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder) as work:
        c_file = Path(work) / f"{name}.c"
        c_file.write_text(source)
        target = Path(work) / library.name
        run = subprocess.run(
            [_compiler(), *FLAGS, str(c_file), "-o", str(target), "-lm"],
            capture_output=True,
            text=True,
        )
        if run.returncode != 0:
            raise RuntimeError(f"compiling {name} failed: {run.stderr[-2000:]}")
        os.replace(target, library)
    with _count_lock:
        compilations += 1


def library_path(function: ca.Function, kind: str) -> Path:
    """Where the derivative ``kind`` of ``function`` is cached."""
    name = f"{function.name()}_{kind}"
    return cache_folder() / f"{name}_{_key(kind, function.serialize())}.so"


def _built(function: ca.Function, kind: str, build) -> ca.Function:
    derivative = build(function)
    name = f"{function.name()}_{kind}"
    if derivative.name() != name:
        raise ValueError(f"derivative named {derivative.name()!r}, expected {name!r}")
    return derivative


#: Derivative functions loaded in this process, by library path.
_loaded: dict[str, ca.Function] = {}


def compiled_derivative(function: ca.Function, kind: str, build) -> ca.Function:
    """The derivative ``kind`` of ``function`` (a node Hessian, Gauss-Newton Hessian or
    Jacobian), compiled and cached under the SHA-256 of ``function``'s serialized graph.

    ``build(function)`` returns the derivative as a CasADi function named ``<name>_<kind>``;
    it is only called on a cache miss, so a warm cache skips the symbolic differentiation as
    well as the compilation. Serializing a node function takes milliseconds where generating
    the C code of its Hessian takes seconds."""
    library = library_path(function, kind)
    if str(library) in _loaded:
        return _loaded[str(library)]
    if not library.exists():
        derivative = _built(function, kind, build)
        _compile(derivative.name(), _source(derivative), library)
    loaded = ca.external(f"{function.name()}_{kind}", str(library))
    _loaded[str(library)] = loaded
    return loaded


def compile_derivatives(requests, workers: int | None = None) -> int:
    """Compile every library of ``requests`` ((function, kind, build) as for
    :func:`compiled_derivative`) that the cache lacks, ``workers`` compiler processes at a time
    (default: one per core). The derivatives are built and their C code generated here, in
    turn, while earlier ones compile. Returns the number compiled."""
    missing: dict[str, tuple] = {}
    for function, kind, build in requests:
        library = library_path(function, kind)
        if str(library) not in missing and not library.exists():
            missing[str(library)] = (function, kind, build, library)
    if not missing:
        return 0
    workers = workers or os.cpu_count() or 1
    with ThreadPoolExecutor(max_workers=workers) as pool:
        jobs = []
        for function, kind, build, library in missing.values():
            derivative = _built(function, kind, build)
            jobs.append(pool.submit(_compile, derivative.name(), _source(derivative), library))
        for job in jobs:
            job.result()
    return len(missing)

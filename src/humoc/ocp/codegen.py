"""C code generation of node derivatives, cached by problem structure, not by its numbers.

The node Hessians and Jacobians of a transcription (:mod:`humoc.ocp.hessian`) are small CasADi
SX functions that IPOPT evaluates at every iteration without differentiating them further.
:func:`compiled_derivative` writes one with CasADi's code generator, compiles it with the
system C compiler into a shared library and loads it back as an external function.

What is compiled is the derivative of the node function's *structure*: every numeric constant
of the node function (a subject's segment lengths, masses and marker offsets, a trial's
reference coefficients, an objective's weights) is lifted out of its graph into one input
vector (:func:`lift_constants`), so the library computes the derivative for any values of
them, and the loaded function binds this problem's values. The library's name is the SHA-256
of the graph's operations and wiring without the constants, the kind of derivative, the
compiler flags and the CasADi and humoc versions: every subject and trial of one problem
structure (phases, contacts, formulation, objective terms) loads the same libraries, and only a
new structure compiles. Structure here is the graph CasADi built, so a number that is exactly
0, 1, -1 or 2 for one subject and not for another (CasADi simplifies ``x * 0``, ``x * 1``,
``x * 2`` and the like as it builds) gives another structure; measured body numbers are not such
values, and the worst case is one more compilation, never a wrong number. Rounding residues
are such values too: the inertia of a segment with a rigid joint merged into its parent has
off-diagonal terms that come out as exactly 0 for one subject and as 1e-17 for another, so
before a function is keyed every constant under :data:`ROUNDING_RESIDUE` in magnitude is made
an exact 0 and the graph rebuilt (:func:`lift_constants`), which CasADi then simplifies the
same way for every subject; the values change by that residue.

:func:`compile_derivatives` compiles the missing libraries of a whole transcription in
parallel, one compiler process per core, reporting each library as it is done.

The cache folder is ``$HUMOC_CACHE`` if set, else ``$XDG_CACHE_HOME/humoc/codegen``, else
``~/.cache/humoc/codegen``; it may be deleted at any time. Libraries are written to a
temporary name and renamed, so concurrent processes never load a half-written file.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np

from humoc.errors import InputError

FLAGS = ("-O1", "-shared", "-fPIC")

#: Number of libraries compiled by this process (the rest came from the cache).
compilations = 0
_count_lock = threading.Lock()


def _humoc_version() -> str:
    try:
        return importlib.metadata.version("humoc")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


HUMOC_VERSION = _humoc_version()


def cache_folder() -> Path:
    """``$HUMOC_CACHE``, else ``$XDG_CACHE_HOME/humoc/codegen``, else
    ``~/.cache/humoc/codegen``."""
    if os.environ.get("HUMOC_CACHE"):
        return Path(os.environ["HUMOC_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "humoc" / "codegen"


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


# --- structure without numbers -----------------------------------------------------------


#: Constants smaller than this in magnitude are rounding residues of exact zeros: keyed and
#: compiled as 0. The smallest body number in SI units (a foot's inertia, about 1e-4 kg m^2)
#: is ten orders above it.
ROUNDING_RESIDUE = 1e-13


@dataclass(frozen=True)
class LiftedFunction:
    """A node function split into its structure and its numbers.

    Attributes:
        function: the node function as given (constants inline), with its rounding residues
            made exact zeros (:data:`ROUNDING_RESIDUE`).
        key: SHA-256 (24 hex digits) of its operations and their wiring, its name and its
            inputs' and outputs' sparsity, without the constants' values.
        constants: the value of every constant operand, use after use in the order of the
            function's instructions (a constant node used twice counts twice: CasADi shares
            the nodes of equal values, which one subject may have where another does not).
    """

    function: ca.Function
    key: str
    constants: np.ndarray

    def parametric(self) -> ca.Function:
        """The same graph with the constants as one more (last) input, named ``constants``."""
        return _replayed(self.function, self.constants.size)


def _instructions(function: ca.Function):
    """The function's instructions without its constants: (op, operands, outputs) with each
    operand the index of the instruction (in this list) that computed it, or -1 for a
    constant; and the constants' values, use after use."""
    op_of, inputs_of = function.instruction_id, function.instruction_input
    outputs_of, constant_of = function.instruction_output, function.instruction_constant
    const, source, sink = ca.OP_CONST, ca.OP_INPUT, ca.OP_OUTPUT
    if function.has_free():
        raise ValueError(f"{function.name()} has free variables")
    producer: dict[int, int] = {}  # work slot -> instruction (in the list), -1: a constant
    values: dict[int, float] = {}
    instructions, constants = [], []
    for k in range(function.n_instructions()):
        op = op_of(k)
        if op == const:
            slot = outputs_of(k)[0]
            producer[slot] = -1
            values[slot] = constant_of(k)
            continue
        args = inputs_of(k)
        if op == source:
            producer[outputs_of(k)[0]] = len(instructions)
            instructions.append((op, tuple(args), ()))
            continue
        operands = tuple(producer[a] for a in args)
        if -1 in operands:
            constants += [values[a] for a in args if producer[a] == -1]
        if op == sink:
            instructions.append((op, operands, tuple(outputs_of(k))))
        else:
            producer[outputs_of(k)[0]] = len(instructions)
            instructions.append((op, operands, ()))
    return instructions, np.asarray(constants, dtype=float)


#: The node functions lifted last in this process, by the function's id (an entry keeps its
#: function alive; the oldest go beyond ``_LIFTED_KEPT``, a few transcriptions' worth).
_lifted: OrderedDict[int, tuple[ca.Function, LiftedFunction]] = OrderedDict()
_LIFTED_KEPT = 512


def lift_constants(function: ca.Function) -> LiftedFunction:
    """Split an SX ``function`` into the key of its structure and its constants' values
    (computed once per function object, for the last few hundred functions of a process)."""
    known = _lifted.get(id(function))
    if known is not None and known[0] is function:
        _lifted.move_to_end(id(function))
        return known[1]
    lifted = _lift(function)
    _lifted[id(function)] = (function, lifted)
    while len(_lifted) > _LIFTED_KEPT:
        _lifted.popitem(last=False)
    return lifted


def _lift(function: ca.Function) -> LiftedFunction:
    if not function.is_a("SXFunction"):
        raise ValueError(f"{function.name()}: only SX functions are lifted")
    instructions, constants = _instructions(function)
    residues = (constants != 0.0) & (np.abs(constants) < ROUNDING_RESIDUE)
    if residues.any():
        values = np.where(residues, 0.0, constants)
        function = _replay(function, lambda use: ca.SX(values[use]))
        instructions, constants = _instructions(function)
    digest = hashlib.sha256()
    digest.update(function.name().encode())
    for i in range(function.n_in()):
        digest.update(str(function.sparsity_in(i).get_triplet()).encode())
    for i in range(function.n_out()):
        digest.update(str(function.sparsity_out(i).get_triplet()).encode())
    digest.update(str(instructions).encode())
    return LiftedFunction(function, digest.hexdigest()[:24], constants)


def _replayed(function: ca.Function, n_constants: int) -> ca.Function:
    """``function``'s instructions replayed on symbols, its constants read from an input."""
    constants = ca.SX.sym("constants", n_constants)
    return _replay(function, lambda use: constants[use], constants)


def _replay(function: ca.Function, constant, extra_input=None) -> ca.Function:
    """``function``'s instructions replayed on new symbols, the ``use``-th use of a constant
    replaced by ``constant(use)``; ``extra_input`` (named ``constants``) is appended to the
    inputs if given."""
    inputs = [
        ca.SX.sym(function.name_in(i), function.sparsity_in(i)) for i in range(function.n_in())
    ]
    outputs = [[ca.SX(0)] * function.nnz_out(i) for i in range(function.n_out())]
    instructions, _ = _instructions(function)
    results: list = []
    use = 0

    def operand(index):
        nonlocal use
        if index >= 0:
            return results[index]
        use += 1
        return constant(use - 1)

    for op, operands, result in instructions:
        value = None
        if op == ca.OP_INPUT:
            value = inputs[operands[0]].nz[operands[1]]
        elif op == ca.OP_OUTPUT:
            outputs[result[0]][result[1]] = operand(operands[0])
        elif len(operands) == 1:
            value = ca.SX.unary(op, operand(operands[0]))
        elif len(operands) == 2:
            first = operand(operands[0])
            value = ca.SX.binary(op, first, operand(operands[1]))
        else:
            raise ValueError(f"{function.name()}: operation {op} cannot be replayed")
        results.append(value)
    values = [
        ca.SX(function.sparsity_out(i), ca.vertcat(*column))
        if column
        else ca.SX(function.sparsity_out(i))
        for i, column in enumerate(outputs)
    ]
    extra = [] if extra_input is None else [extra_input]
    return ca.Function(
        function.name(),
        [*inputs, *extra],
        values,
        [*function.name_in(), *(["constants"] if extra else [])],
        function.name_out(),
    )


# --- the cache ---------------------------------------------------------------------------


def _key(*texts: str) -> str:
    joined = "\n".join([*texts, " ".join(FLAGS), ca.__version__, HUMOC_VERSION])
    return hashlib.sha256(joined.encode()).hexdigest()[:24]


def _library(lifted: LiftedFunction, kind: str) -> Path:
    name = f"{lifted.function.name()}_{kind}"
    return cache_folder() / f"{name}_{_key(kind, lifted.key)}.so"


def library_path(function: ca.Function, kind: str) -> Path:
    """Where the derivative ``kind`` of ``function``'s structure is cached."""
    return _library(lift_constants(function), kind)


def _built(lifted: LiftedFunction, kind: str, build) -> ca.Function:
    """The derivative of the lifted function: ``build(parametric, fixed=1)`` differentiates
    every input but the trailing constants, which it passes on as its last input."""
    derivative = build(lifted.parametric(), fixed=1)
    name = f"{lifted.function.name()}_{kind}"
    if derivative.name() != name:
        raise ValueError(f"derivative named {derivative.name()!r}, expected {name!r}")
    return derivative


#: External derivative functions loaded in this process, by library path.
_loaded: dict[str, ca.Function] = {}


def _bound(lifted: LiftedFunction, kind: str, external: ca.Function) -> ca.Function:
    """``external`` with its trailing constants input fixed to ``lifted``'s values."""
    arguments = [
        ca.MX.sym(external.name_in(i), external.sparsity_in(i)) for i in range(external.n_in() - 1)
    ]
    values = external(*arguments, ca.DM(lifted.constants))
    values = values if isinstance(values, list | tuple) else [values]
    return ca.Function(f"{lifted.function.name()}_{kind}", arguments, list(values))


def _load(lifted: LiftedFunction, kind: str, library: Path) -> ca.Function:
    if str(library) not in _loaded:
        _loaded[str(library)] = ca.external(f"{lifted.function.name()}_{kind}", str(library))
    return _bound(lifted, kind, _loaded[str(library)])


def compiled_derivative(function: ca.Function, kind: str, build) -> ca.Function:
    """The derivative ``kind`` of ``function`` (a node Hessian, Gauss-Newton Hessian or
    Jacobian), compiled once per structure and bound to ``function``'s constants.

    ``build(function, fixed=0)`` returns the derivative as a CasADi function named
    ``<name>_<kind>``, differentiating every input but the last ``fixed`` ones, which follow
    its own inputs; it is only called on a cache miss, so a warm cache skips the symbolic
    differentiation as well as the compilation. The result takes the same inputs as
    ``build(function)`` would."""
    lifted = lift_constants(function)
    library = _library(lifted, kind)
    if str(library) not in _loaded and not library.exists():
        derivative = _built(lifted, kind, build)
        _compile(derivative.name(), _source(derivative), library)
    return _load(lifted, kind, library)


#: The ``codegen`` setting that uses compiled node derivatives only where the cache already
#: holds every one a solve needs (none is compiled), CasADi's own derivatives otherwise.
CACHED = "cached"


def all_cached(requests) -> bool:
    """Whether the cache holds the library of every request of ``requests`` ((function,
    kind, build) as for :func:`compiled_derivative`); an empty or missing cache folder is
    answered without lifting the functions' constants."""
    folder = cache_folder()
    if not folder.is_dir() or not any(folder.glob("*.so")):
        return False
    return all(
        str(library) in _loaded or library.exists()
        for library in (library_path(function, kind) for function, kind, _ in requests)
    )


#: A progress report: (libraries done, libraries to compile, the one just done, seconds).
Progress = Callable[[int, int, str, float], None]


def report_to_stderr(done: int, total: int, name: str, seconds: float) -> None:
    """The default progress report: one line per compiled library on standard error."""
    if done == 0:
        print(
            f"humoc: compiling {total} node derivatives for this problem structure, once "
            f"(cache: {cache_folder()})",
            file=sys.stderr,
            flush=True,
        )
        return
    print(f"humoc: [{done}/{total}] {name} ({seconds:.0f} s)", file=sys.stderr, flush=True)


def compile_derivatives(
    requests, workers: int | None = None, progress: Progress | None = report_to_stderr
) -> int:
    """Compile every library of ``requests`` ((function, kind, build) as for
    :func:`compiled_derivative`) that the cache lacks, ``workers`` compiler processes at a time
    (default: one per core). The derivatives are built and their C code generated here, in
    turn, while earlier ones compile; ``progress`` (None: silent) hears of each library.
    Returns the number compiled."""
    missing: dict[str, tuple] = {}
    for function, kind, build in requests:
        lifted = lift_constants(function)
        library = _library(lifted, kind)
        if str(library) not in missing and not library.exists():
            missing[str(library)] = (lifted, kind, build, library)
    if not missing:
        return 0
    total = len(missing)
    report = progress or (lambda *args: None)
    report(0, total, "", 0.0)
    started = time.perf_counter()
    done = 0
    lock = threading.Lock()

    def finished(name):
        def tell(job):
            nonlocal done
            if job.exception() is None:
                with lock:
                    done += 1
                    report(done, total, name, time.perf_counter() - started)

        return tell

    workers = workers or os.cpu_count() or 1
    with ThreadPoolExecutor(max_workers=workers) as pool:
        jobs = []
        for lifted, kind, build, library in missing.values():
            derivative = _built(lifted, kind, build)
            job = pool.submit(_compile, derivative.name(), _source(derivative), library)
            job.add_done_callback(finished(derivative.name()))
            jobs.append(job)
        for job in jobs:
            job.result()
    return total

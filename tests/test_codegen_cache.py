"""The compiled-derivative cache is keyed by a problem's structure, not by its numbers.

Two subjects (other segment lengths, masses and marker offsets) give node functions of one
structure: the first compiles, the second loads the same libraries, and both give the numbers
of the non-compiled path.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from humoc.anthropometry import preset
from humoc.dynamics import ModelFunctions
from humoc.model import build_gait_model
from humoc.ocp import Ipopt, codegen, hessian
from test_contact_ocp import stepping_problem

from ocp_models import planar_biped


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HUMOC_CACHE", str(tmp_path))
    monkeypatch.setattr(codegen, "_loaded", {})
    return tmp_path


def _dynamics_node(functions: ModelFunctions, points) -> ca.Function:
    """An implicit-dynamics node function as the transcription builds one."""
    nq = functions.nq
    q, qd, a = (ca.SX.sym(s, nq) for s in ("q", "qd", "a"))
    lam = ca.SX.sym("lam", 2 * len(points))
    axes = tuple((p, axis) for p in points for axis in ("x", "z"))
    _, jacobian, bias = functions.axis_rows(axes)(q, qd)
    residual = functions.inverse_dynamics(q, qd, a) - ca.mtimes(jacobian.T, lam)
    return ca.Function("dynamics", [q, qd, a, lam], [ca.vertcat(residual, jacobian @ a + bias)])


@pytest.fixture(scope="module")
def two_subjects():
    """The gait model of two presets (other heights, masses, proportions)."""
    return tuple(
        ModelFunctions(build_gait_model(preset(name)))
        for name in ("adult-male-average", "adult-female-prosthetic")
    )


def test_two_subjects_share_the_structure_and_differ_in_numbers(two_subjects):
    points = ("heel_right", "hallux_left")
    first, second = (codegen.lift_constants(_dynamics_node(f, points)) for f in two_subjects)
    assert first.key == second.key
    assert first.constants.shape == second.constants.shape
    assert not np.allclose(first.constants, second.constants)
    # the replayed graph with each subject's constants is each subject's function
    parametric = first.parametric()
    rng = np.random.default_rng(1)
    for lifted in (first, second):
        args = [rng.normal(size=lifted.function.size1_in(i)) for i in range(4)]
        expected = np.asarray(lifted.function(*args))
        replayed = np.asarray(parametric(*args, lifted.constants))
        assert np.abs(replayed - expected).max() <= 1e-12 * (1 + np.abs(expected).max())
    other = codegen.lift_constants(_dynamics_node(two_subjects[0], ("heel_right",)))
    assert other.key != first.key


def test_cache_folder_follows_the_settings(monkeypatch, tmp_path):
    monkeypatch.delenv("HUMOC_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert codegen.cache_folder() == tmp_path / "xdg" / "humoc" / "codegen"
    monkeypatch.setenv("HUMOC_CACHE", str(tmp_path / "mine"))
    assert codegen.cache_folder() == tmp_path / "mine"


def test_second_subject_loads_the_first_ones_library_with_its_own_numbers(cache):
    """A node Hessian and Jacobian compiled for one subject serve another: one library per
    kind, and each subject's compiled derivative equals its symbolic one (1e-10)."""
    subjects = (planar_biped(4.4, 20.5), planar_biped(5.3, 23.7))
    nodes = [_dynamics_node(f, ("foot_left", "foot_right")) for f in subjects]
    before = codegen.compilations
    reports = []
    requests = [(nodes[0], kind, hessian.BUILDERS[kind]) for kind in ("hessian", "jacobian")]
    assert codegen.compile_derivatives(requests, progress=lambda *a: reports.append(a)) == 2
    assert [r[:2] for r in reports] == [(0, 2), (1, 2), (2, 2)]
    rng = np.random.default_rng(2)
    for node in nodes:
        args = [rng.normal(size=node.size1_in(i)) for i in range(node.n_in())]
        mu = rng.normal(size=node.numel_out(0))
        for kind, extra in (("hessian", [mu]), ("jacobian", [])):
            compiled = codegen.compiled_derivative(node, kind, hessian.BUILDERS[kind])
            symbolic = hessian.BUILDERS[kind](node)
            expected = np.asarray(ca.densify(symbolic(*args, *extra)))
            value = np.asarray(ca.densify(compiled(*args, *extra)))
            assert np.abs(value - expected).max() <= 1e-10 * (1 + np.abs(expected).max())
    assert codegen.compilations - before == 2
    assert len(list(cache.glob("*.so"))) == 2


def test_a_new_subject_solves_without_compiling_and_as_without_codegen(cache):
    """The stepping biped of two subjects: the second one's solve with compiled derivatives
    compiles nothing and equals its solve without them (objective and solution, 1e-6)."""
    first = stepping_problem(planar_biped(4.4, 20.5)).solve(Ipopt(), codegen=True)
    assert first.success
    compiled = codegen.compilations
    codegen._loaded.clear()  # as in a new process (the fixture restores the dictionary)
    other = planar_biped(4.6, 22.3)
    second = stepping_problem(other).solve(Ipopt(), codegen=True)
    assert codegen.compilations == compiled
    plain = stepping_problem(other).solve(Ipopt())
    assert second.success and plain.success
    assert second.objective == pytest.approx(plain.objective, rel=1e-6)
    assert np.abs(second.x - plain.x).max() <= 1e-6 * np.abs(plain.x).max()
    assert abs(second.objective - first.objective) > 1e-3 * abs(first.objective)


def test_cached_mode_compiles_nothing_and_uses_a_full_cache(cache):
    """``codegen="cached"``: into an empty cache nothing is compiled and CasADi's own
    derivatives solve; once the cache holds the structure's libraries (another subject's
    solve with ``codegen=True``) they are loaded, with no compilation, and the solution is
    the plain one (1e-6)."""
    from humoc.errors import InputError

    subject = planar_biped(4.6, 22.3)
    before = codegen.compilations
    empty = stepping_problem(subject).solve(Ipopt(), codegen=codegen.CACHED)
    assert codegen.compilations == before and not list(cache.glob("*.so"))
    assert empty.success and "compiled" not in empty.solver
    stepping_problem(planar_biped(4.4, 20.5)).solve(Ipopt(), codegen=True)
    compiled = codegen.compilations
    assert compiled > before
    codegen._loaded.clear()  # as in a new process
    # outside a solve nothing resolves "cached": the Hessian built directly uses CasADi's
    hessian.lagrangian_hessian(stepping_problem(subject).transcribe(codegen=codegen.CACHED))
    assert codegen.compilations == compiled and not codegen._loaded
    cached = stepping_problem(subject).solve(Ipopt(), codegen=codegen.CACHED)
    assert codegen.compilations == compiled
    assert cached.success and "compiled node derivatives" in cached.solver
    assert len(codegen._loaded) > 0
    assert cached.objective == pytest.approx(empty.objective, rel=1e-6)
    assert np.abs(cached.x - empty.x).max() <= 1e-6 * np.abs(empty.x).max()
    with pytest.raises(InputError, match="codegen"):
        stepping_problem(subject).transcribe(codegen="yes")


def test_preparation_settings_check_the_sides():
    from humoc.errors import InputError
    from humoc.mocap import Side
    from humoc.workflows.preparation import PreparationSettings

    assert PreparationSettings(sides=("left",)).sides == (Side.LEFT,)
    with pytest.raises(InputError, match="side"):
        PreparationSettings(sides=("up",))
    with pytest.raises(InputError, match="side"):
        PreparationSettings(sides=())


def test_rounding_residues_key_like_exact_zeros():
    """A constant of 1e-17 where another subject's number is exactly 0 (the inertia of a
    merged rigid segment) keys the same structure and loads the same library; a constant
    that is a real number (1e-6) does not."""
    import casadi as ca

    from humoc.ocp import codegen

    x = ca.SX.sym("x", 2)

    def node(c):
        return ca.Function("node", [x], [ca.sin(x[0]) * c + x[1] * 2.5 + c * x[0] * x[1]])

    exact, residue, real = node(0.0), node(-2.8e-17), node(1e-6)
    assert exact.n_instructions() != residue.n_instructions()  # CasADi folded the exact zero
    key = codegen.lift_constants(exact).key
    assert codegen.lift_constants(residue).key == key
    assert codegen.lift_constants(real).key != key
    assert codegen.library_path(residue, "hessian") == codegen.library_path(exact, "hessian")
    lifted = codegen.lift_constants(residue)
    point = [0.3, -1.2]
    parametric = lifted.parametric()
    value = float(parametric(point, lifted.constants))
    assert value == pytest.approx(float(residue(point)), abs=1e-15)

"""The optimal-control engine against analytic solutions and physical properties."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from humoc.errors import InputError
from humoc.ocp import (
    ConsecutiveNodes,
    Contact,
    FreeDuration,
    FreeJump,
    Hessian,
    Impact,
    Ipopt,
    Lagrange,
    LeastSquares,
    Mayer,
    NodeConstraint,
    OptimalControlProblem,
    PairConstraint,
    PairLeastSquares,
    Phase,
    PhaseSwitch,
    SharedParameter,
    Solution,
    Sqp,
    Transcription,
    guess,
)

from ocp_models import (
    MassAsParameter,
    falling_ball_problem,
    pendulum,
    pendulum_swing_up_problem,
    point_mass_1d,
)

FORMULATIONS = ["implicit", "explicit_rk4"]
CONTROLS = ["piecewise_linear", "piecewise_constant"]


def rest_to_rest(
    model, start, end, duration=1.0, intervals=20, controls="piecewise_linear", name="move"
):
    problem = OptimalControlProblem()
    problem.add_phase(Phase(name, model, intervals=intervals, duration=duration, controls=controls))
    problem.add_objective("effort", Lagrange(lambda n: ca.sumsqr(n.tau)))
    problem.add_constraint(
        "start", NodeConstraint(lambda n: ca.vertcat(n.q - start, n.qdot), name, "start")
    )
    problem.add_constraint(
        "end", NodeConstraint(lambda n: ca.vertcat(n.q - end, n.qdot), name, "end")
    )
    return problem


@pytest.fixture(scope="module")
def mass_1d():
    return point_mass_1d()


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("controls", CONTROLS)
def test_minimum_energy_double_integrator_matches_closed_form(mass_1d, formulation, controls):
    """min int u^2, x(0)=0 -> x(1)=1 at rest: u = 6 - 12 t, cost 12, x = 3t^2 - 2t^3."""
    n = 40
    solution = rest_to_rest(mass_1d, 0.0, 1.0, intervals=n, controls=controls).solve(
        Ipopt(), formulation=formulation
    )
    assert solution.success and solution.max_constraint_violation < 1e-8
    phase = solution.phase("move")
    t = phase.time
    assert np.allclose(phase.q[0], 3 * t**2 - 2 * t**3, atol=2e-3)
    h = 1.0 / n
    if controls == "piecewise_linear":
        # interior nodes follow the closed form; the two end nodes carry half the trapezoidal
        # weight and are pulled toward zero by O(h)
        assert np.allclose(phase.tau[0, 1:-1], (6 - 12 * t)[1:-1], atol=2e-2)
        assert np.allclose(phase.tau[0, [0, -1]], [6, -6], atol=0.15)
        # trapezoidal rule on u^2: bias h^2/12 * int (u^2)'' dt = 24 h^2
        assert solution.objective == pytest.approx(12 + 24 * h**2, rel=1e-3)
    else:
        midpoints = t[:-1] + h / 2
        assert np.allclose(phase.tau[0], 6 - 12 * midpoints, atol=2e-2)
        assert solution.objective == pytest.approx(12, rel=5e-3)


def test_simpson_formulation_is_exact_on_the_double_integrator(mass_1d):
    """The optimal control 6 - 12 t is linear, so continuous piecewise-linear controls hold
    it exactly, and Simpson's rule integrates u^2 exactly: no O(h^2) bias remains, even at
    the end nodes."""
    solution = rest_to_rest(mass_1d, 0.0, 1.0, intervals=10).solve(
        Ipopt(), formulation="implicit_simpson"
    )
    assert solution.success
    phase = solution.phase("move")
    t = phase.time
    assert np.allclose(phase.tau[0], 6 - 12 * t, atol=1e-6)
    assert np.allclose(phase.q[0], 3 * t**2 - 2 * t**3, atol=1e-8)
    assert solution.objective == pytest.approx(12.0, rel=1e-8)


def test_simpson_formulation_refuses_piecewise_constant_controls(mass_1d):
    problem = rest_to_rest(mass_1d, 0.0, 1.0, controls="piecewise_constant")
    with pytest.raises(InputError, match="piecewise-linear"):
        problem.transcribe("implicit_simpson")


@pytest.mark.parametrize("intervals", [10, 20])
def test_simpson_formulation_resimulates_more_accurately_than_the_trapezoidal_one(intervals):
    """Pendulum swing-up on a coarse grid: re-simulating each formulation's optimal torque
    with an accurate integrator lands closer to the target for the fourth-order scheme."""
    misses = {}
    for formulation in ("implicit", "implicit_simpson"):
        model = pendulum(torque_limit=30.0)
        problem = OptimalControlProblem()
        problem.add_phase(Phase("swing", model, intervals=intervals, duration=2.0))
        problem.add_objective("effort", Lagrange(lambda n: ca.sumsqr(n.tau)))
        problem.add_constraint(
            "start", NodeConstraint(lambda n: ca.vertcat(n.q, n.qdot), "swing", "start")
        )
        problem.add_constraint(
            "upright", NodeConstraint(lambda n: ca.vertcat(n.q - np.pi, n.qdot), "swing", "end")
        )
        problem.set_initial_guess("swing", "q", guess.linear([0.0], [np.pi]))
        solution = problem.solve(Ipopt(), formulation=formulation)
        assert solution.success
        phase = solution.phase("swing")

        def rhs(t, x, phase=phase):
            return [x[1], np.interp(t, phase.time, phase.tau[0]) - 9.81 * np.sin(x[0])]

        end = solve_ivp(rhs, (0, 2.0), [0.0, 0.0], rtol=1e-11, atol=1e-11).y[0, -1]
        misses[formulation] = abs(end - np.pi)
    assert misses["implicit_simpson"] < 0.05 * misses["implicit"]
    assert misses["implicit_simpson"] < 5e-3


def test_both_formulations_agree_exactly_on_the_double_integrator(mass_1d):
    a = rest_to_rest(mass_1d, 0.0, 1.0).solve(Ipopt(), formulation="implicit")
    b = rest_to_rest(mass_1d, 0.0, 1.0).solve(Ipopt(), formulation="explicit_rk4")
    assert np.allclose(a.phase("move").tau, b.phase("move").tau, atol=1e-6)


def test_pendulum_swing_up_reaches_the_target_and_the_dynamics_hold():
    problem = pendulum_swing_up_problem()
    solution = problem.solve(Ipopt())
    assert solution.success
    phase = solution.phase("swing")
    assert phase.q[0, -1] == pytest.approx(np.pi, abs=1e-8)
    assert np.all(np.abs(phase.tau) <= 4.0 + 1e-6)
    # A torque below m g l = 9.81 N m cannot lift the pendulum at once: it must pump.
    assert np.min(phase.q[0]) < -0.1

    # Re-simulate the continuous dynamics with the optimal (piecewise-linear) torque.
    def rhs(t, x):
        tau = np.interp(t, phase.time, phase.tau[0])
        return [x[1], (tau - 9.81 * np.sin(x[0])) / 1.0]

    simulated = solve_ivp(rhs, (0, phase.duration), [0.0, 0.0], rtol=1e-10, atol=1e-10)
    assert simulated.y[0, -1] == pytest.approx(np.pi, abs=5e-2)


@pytest.mark.parametrize("restitution", [0.0, 0.5, 1.0])
def test_bouncing_ball_restitution_and_tangential_momentum(restitution):
    """A ball dropped from 1 m with 2 m/s forward speed hits the ground at t = sqrt(2/g)."""
    g = 9.81
    fall = np.sqrt(2 * 1.0 / g)
    solution = falling_ball_problem(restitution).solve(Ipopt())
    assert solution.success and solution.max_constraint_violation < 1e-9
    before = solution.phase("fall").qdot[:, -1]
    after = solution.phase("rise").qdot[:, 0]
    assert before[1] == pytest.approx(-g * fall, rel=1e-9)  # exact for constant acceleration
    assert after[1] == pytest.approx(-restitution * before[1], abs=1e-9)
    assert after[0] == pytest.approx(before[0], abs=1e-12)  # tangential momentum kept
    impulse = solution.impulses["fall->rise"]
    assert impulse[0] == pytest.approx((1 + restitution) * g * fall, rel=1e-9)  # m = 1 kg


def test_charged_impulses_enter_the_objective_as_their_weighted_square():
    """The ball's fall is fixed (no actuation), so charging the impact's impulse changes
    nothing but the objective: (1 + e) m g t_fall again, and the objective is the weight times
    its square; a negative weight is refused."""
    g, weight = 9.81, 2.0
    solution = falling_ball_problem(0.5, impulse_weight=weight).solve(Ipopt())
    assert solution.success
    impulse = solution.impulses["fall->rise"]
    assert impulse[0] == pytest.approx(1.5 * g * np.sqrt(2 / g), rel=1e-9)
    assert solution.objective == pytest.approx(weight * impulse[0] ** 2, rel=1e-9)
    with pytest.raises(InputError, match="impulse_weight"):
        Impact(0.0, impulse_weight=-1.0)


def test_free_switching_time_matches_the_analytic_switch(mass_1d):
    """Rest-to-rest 0 -> 1 in 1 s, switching phases when x = 0.2: at 3t^2 - 2t^3 = 0.2."""
    problem = OptimalControlProblem()
    for name in ("first", "second"):
        problem.add_phase(
            Phase(name, mass_1d, intervals=30, duration=FreeDuration(0.5, 0.05, 0.95))
        )
    problem.add_objective("effort", Lagrange(lambda n: ca.sumsqr(n.tau)))
    problem.add_constraint(
        "start", NodeConstraint(lambda n: ca.vertcat(n.q, n.qdot), "first", "start")
    )
    problem.add_constraint("switch", NodeConstraint(lambda n: n.q - 0.2, "first", "end"))
    problem.add_constraint(
        "end", NodeConstraint(lambda n: ca.vertcat(n.q - 1, n.qdot, n.t - 1), "second", "end")
    )
    solution = problem.solve(Ipopt())
    assert solution.success
    expected = brentq(lambda t: 3 * t**2 - 2 * t**3 - 0.2, 0.0, 0.5)
    assert solution.durations["first"] == pytest.approx(expected, abs=2e-3)
    assert sum(solution.durations.values()) == pytest.approx(1.0, abs=1e-9)


def mass_design_problem():
    """Move 0 -> 1 in 1 s at rest with a mass m that is a design parameter:
    min int u^2 + 12 (m - 2)^2 = 12 m^2 + 12 (m - 2)^2, so m = 1 and u = m (6 - 12 t)."""
    problem = rest_to_rest(MassAsParameter(), 0.0, 1.0, intervals=8)
    problem.phases[0] = Phase(
        "move", problem.phases[0].model, intervals=8, duration=1.0, model_parameter="mass"
    )
    problem.add_parameter(SharedParameter("mass", 1, initial=1.5, lower=0.1, upper=5.0))
    problem.add_objective(
        "target", Mayer(lambda n: (n.parameters["mass"] - 2) ** 2, "move", "start"), 12.0
    )
    return problem


def test_a_model_parameter_reaches_its_analytic_optimum():
    solution = mass_design_problem().solve(Ipopt(), formulation="implicit_simpson")
    assert solution.success
    assert solution.parameters["mass"][0] == pytest.approx(1.0, abs=1e-7)
    phase = solution.phase("move")
    assert np.allclose(phase.tau[0], 6 - 12 * phase.time, atol=1e-6)
    # the trapezoidal rule overcharges the effort by O(h^2), which pulls m below 1 by O(h^2)
    trapezoidal = mass_design_problem().solve(Ipopt(), formulation="implicit")
    h = 1 / 8
    assert 1 - 2 * h**2 < trapezoidal.parameters["mass"][0] < 1 - 0.5 * h**2


@pytest.mark.parametrize("formulation", ["implicit", "implicit_simpson"])
def test_model_parameter_derivatives_equal_casadis_generic_ones(formulation):
    from humoc.ocp.hessian import constraint_jacobian, lagrangian_hessian

    transcription = mass_design_problem().transcribe(formulation)
    nlp = transcription.nlp
    x, g = nlp["x"], nlp["g"]
    lam_f, lam_g = ca.MX.sym("lf"), ca.MX.sym("lg", g.numel())
    generic_h, _ = ca.hessian(lam_f * nlp["f"] + ca.dot(lam_g, g), x)
    generic = ca.Function("h", [x, lam_f, lam_g], [ca.triu(generic_h), ca.jacobian(g, x)])
    rng = np.random.default_rng(3)
    point = nlp["x0"] + 0.1 * rng.normal(size=nlp["x0"].size)
    multipliers = rng.normal(size=g.numel())
    expected_h, expected_j = (np.asarray(ca.densify(m)) for m in generic(point, 0.7, multipliers))
    got_h = np.asarray(ca.densify(lagrangian_hessian(transcription)(point, [], 0.7, multipliers)))
    got_j = np.asarray(ca.densify(constraint_jacobian(transcription)(point, [])[1]))
    assert np.allclose(got_j, expected_j, rtol=1e-10, atol=1e-10)
    assert np.allclose(got_h, expected_h, rtol=1e-10, atol=1e-10)


def test_unknown_model_parameter_is_refused():
    problem = mass_design_problem()
    del problem.parameters["mass"]
    problem.objectives.pop("target")
    with pytest.raises(InputError, match="no shared parameter named 'mass'"):
        problem.transcribe()


def test_shared_parameter_reaches_its_analytic_value(mass_1d):
    """Phase 1 moves 0 -> p in 1 s, phase 2 p -> 2 in 2 s; min effort gives p = 2/9."""
    problem = OptimalControlProblem()
    problem.add_parameter(SharedParameter("via", initial=1.0, lower=-5, upper=5))
    problem.add_phase(Phase("one", mass_1d, intervals=20, duration=1.0))
    problem.add_phase(Phase("two", mass_1d, intervals=20, duration=2.0), transition=FreeJump())
    problem.add_objective("effort", Lagrange(lambda n: ca.sumsqr(n.tau)))

    def rest(target):
        return lambda n: ca.vertcat(n.q - target(n), n.qdot)

    problem.add_constraint("one_start", NodeConstraint(rest(lambda n: 0.0), "one", "start"))
    problem.add_constraint(
        "one_end", NodeConstraint(rest(lambda n: n.parameters["via"]), "one", "end")
    )
    problem.add_constraint(
        "two_start", NodeConstraint(rest(lambda n: n.parameters["via"]), "two", "start")
    )
    problem.add_constraint("two_end", NodeConstraint(rest(lambda n: 2.0), "two", "end"))
    solution = problem.solve(Ipopt())
    assert solution.success
    assert solution.parameters["via"][0] == pytest.approx(2 / 9, abs=1e-8)


@pytest.mark.parametrize("qp_solver", ["qrqp", "ipopt"])
def test_least_squares_tracking_with_gauss_newton_sqp_matches_ipopt(mass_1d, qp_solver):
    def build():
        problem = OptimalControlProblem()
        problem.add_phase(Phase("track", mass_1d, intervals=25, duration=1.0))
        problem.add_objective(
            "position", LeastSquares(lambda n: n.q - 0.5 * ca.sin(2 * ca.pi * n.t), "track")
        )
        problem.add_objective("effort", LeastSquares(lambda n: 0.01 * n.tau, "track"))
        return problem

    gauss_newton = build().solve(Sqp(hessian="gauss-newton", qp_solver=qp_solver))
    interior = build().solve(Ipopt())
    assert gauss_newton.success and interior.success
    assert gauss_newton.objective == pytest.approx(interior.objective, rel=1e-6)
    assert np.allclose(gauss_newton.phase("track").q, interior.phase("track").q, atol=1e-6)
    assert gauss_newton.iterations < 20


def test_gauss_newton_sqp_with_ipopt_qps_tracks_a_pendulum_at_its_torque_limit():
    """Nonlinear dynamics and an active torque bound: the Gauss-Newton SQP, each QP solved by
    IPOPT, reaches IPOPT's solution of the whole NLP."""

    def build():
        problem = OptimalControlProblem()
        problem.add_phase(Phase("swing", pendulum(torque_limit=4.0), intervals=30, duration=2.0))
        target = lambda n: n.q - ca.sin(ca.pi * n.t / 2.0)  # noqa: E731
        problem.add_objective("track", LeastSquares(target, "swing"))
        problem.add_objective("effort", LeastSquares(lambda n: 0.05 * n.tau, "swing"))
        return problem

    sqp = build().solve(Sqp(hessian="gauss-newton", qp_solver="ipopt", max_iterations=50))
    interior = build().solve(Ipopt())
    assert sqp.success and interior.success
    # holding 1 rad needs m g l sin(1) = 8.3 N m: the 4 N m bound is active
    assert np.abs(interior.phase("swing").tau).max() == pytest.approx(4.0, abs=1e-6)
    assert sqp.objective == pytest.approx(interior.objective, rel=1e-8)
    assert np.allclose(sqp.phase("swing").q, interior.phase("swing").q, atol=1e-6)
    assert np.allclose(sqp.phase("swing").tau, interior.phase("swing").tau, atol=1e-5)


def test_non_convergence_is_reported_with_the_last_iterate(mass_1d):
    problem = OptimalControlProblem()
    problem.add_phase(Phase("swing", pendulum(torque_limit=4.0), intervals=40, duration=3.0))
    problem.add_objective("effort", Lagrange(lambda n: ca.sumsqr(n.tau)))
    problem.add_constraint(
        "start", NodeConstraint(lambda n: ca.vertcat(n.q, n.qdot), "swing", "start")
    )
    problem.add_constraint(
        "upright", NodeConstraint(lambda n: ca.vertcat(n.q - np.pi, n.qdot), "swing", "end")
    )
    solution = problem.solve(Ipopt(max_iterations=3))
    assert not solution.success
    assert "Maximum_Iterations" in solution.status
    assert solution.max_constraint_violation > 1e-6
    assert solution.phase("swing").q.shape == (1, 41)


def test_escape_hatch_adds_a_constraint_to_the_transcribed_nlp(mass_1d):
    transcription = rest_to_rest(mass_1d, 0.0, 1.0).transcribe()
    phase = transcription.phases[0]
    transcription.add_constraint("speed_limit", phase.qdot, -1.2, 1.2)
    solution = transcription.solve(Ipopt())
    assert solution.success
    assert np.max(np.abs(solution.phase("move").qdot)) <= 1.2 + 1e-6
    unconstrained = rest_to_rest(mass_1d, 0.0, 1.0).solve(Ipopt())
    assert np.max(np.abs(unconstrained.phase("move").qdot)) > 1.4  # 1.5 analytically


def test_solution_round_trips_through_its_file_format(mass_1d, tmp_path):
    solution = rest_to_rest(mass_1d, 0.0, 1.0).solve(Ipopt())
    path = solution.save(tmp_path / "solution.json")
    loaded = Solution.load(path)
    assert loaded.status == solution.status and loaded.iterations == solution.iterations
    assert np.array_equal(loaded.phase("move").tau, solution.phase("move").tau)
    assert loaded.objective_terms == solution.objective_terms
    # blocks without rows (no contacts, no external forces) keep their node columns
    for name in ("contact_forces", "external_forces", "q", "tau"):
        assert (
            getattr(loaded.phase("move"), name).shape == getattr(solution.phase("move"), name).shape
        )
    assert loaded.phase("move").contact_forces.shape == (0, solution.phase("move").q.shape[1])
    (tmp_path / "other.json").write_text('{"format": "something"}')
    with pytest.raises(ValueError, match="not a humoc solution"):
        Solution.load(tmp_path / "other.json")


def test_declaration_errors_are_caught_early(mass_1d):
    problem = OptimalControlProblem()
    problem.add_phase(Phase("a", mass_1d, intervals=5, duration=1.0))
    with pytest.raises(InputError, match="already exists"):
        problem.add_phase(Phase("a", mass_1d, intervals=5, duration=1.0))
    with pytest.raises(InputError, match="unknown phase"):
        problem.add_constraint("c", NodeConstraint(lambda n: n.q, "b"))
    with pytest.raises(InputError, match="not a point of the model"):
        Phase("c", mass_1d, intervals=5, duration=1.0, contacts=(Contact("nowhere"),))
    with pytest.raises(InputError, match="intervals"):
        Phase("c", mass_1d, intervals=0, duration=1.0)
    with pytest.raises(InputError, match="restitution"):
        Impact(1.5)
    with pytest.raises(InputError, match="lower <= initial <= upper"):
        FreeDuration(2.0, 0.5, 1.0)


def test_threaded_node_evaluation_gives_the_same_solution(mass_1d):
    serial = rest_to_rest(mass_1d, 0.0, 1.0).solve(Ipopt())
    threaded = Transcription(rest_to_rest(mass_1d, 0.0, 1.0), parallel_threads=2).solve(Ipopt())
    assert threaded.success
    assert np.allclose(threaded.phase("move").tau, serial.phase("move").tau, atol=1e-9)


def test_a_previous_solution_is_a_guess_on_a_finer_grid(mass_1d):
    coarse = rest_to_rest(mass_1d, 0.0, 1.0, intervals=10).solve(Ipopt())
    problem = rest_to_rest(mass_1d, 0.0, 1.0, intervals=40)
    for variable in ("q", "qdot", "tau"):
        problem.set_initial_guess(
            "move", variable, guess.from_solution(coarse.phase("move"), variable)
        )
    transcription = problem.transcribe()
    start = transcription.block("move/q").initial[0]
    t = np.linspace(0, 1, 41)
    assert np.allclose(start, 3 * t**2 - 2 * t**3, atol=2e-2)  # the coarse optimum, resampled
    warm = transcription.solve(Ipopt())
    cold = rest_to_rest(mass_1d, 0.0, 1.0, intervals=40).solve(Ipopt())
    assert warm.success and warm.objective == pytest.approx(cold.objective, rel=1e-9)


def test_warm_start_from_a_previous_solution():
    problem = OptimalControlProblem()
    problem.add_phase(Phase("swing", pendulum(torque_limit=20.0), intervals=30, duration=1.5))
    problem.add_objective("effort", Lagrange(lambda n: ca.sumsqr(n.tau)))
    problem.add_constraint(
        "start", NodeConstraint(lambda n: ca.vertcat(n.q - 0.3, n.qdot), "swing", "start")
    )
    problem.add_constraint(
        "up", NodeConstraint(lambda n: ca.vertcat(n.q - np.pi, n.qdot), "swing", "end")
    )
    transcription = problem.transcribe()
    cold = transcription.solve(Ipopt())
    warm = transcription.solve(Ipopt(), initial=cold)  # primal and dual warm start
    assert cold.success and warm.success
    assert warm.iterations < cold.iterations
    assert warm.objective == pytest.approx(cold.objective, rel=1e-8)


def test_code_generation_gives_the_same_solution_and_is_cached(tmp_path, monkeypatch):
    """Node Hessians and Jacobians compiled to C: same iterates, and a second transcription
    of the same structure loads the libraries instead of compiling them again."""
    from humoc.ocp import codegen

    monkeypatch.setenv("HUMOC_CACHE", str(tmp_path))
    reference = mass_design_problem().solve(Ipopt(), formulation="implicit_simpson")
    before = codegen.compilations
    first = mass_design_problem().solve(Ipopt(), formulation="implicit_simpson", codegen=True)
    compiled_now = codegen.compilations - before
    assert compiled_now > 0 and len(list(tmp_path.glob("*.so"))) == compiled_now
    # as in a new process: a warm cache neither compiles nor differentiates symbolically
    from humoc.ocp import hessian

    monkeypatch.setattr(codegen, "_loaded", {})

    def refuse(*args):
        raise AssertionError("a cached derivative was built again")

    monkeypatch.setattr(hessian, "_node_hessian", refuse)
    monkeypatch.setattr(hessian, "_node_jacobian", refuse)
    second = mass_design_problem().solve(Ipopt(), formulation="implicit_simpson", codegen=True)
    assert codegen.compilations - before == compiled_now  # nothing compiled the second time
    for solution in (first, second):
        assert solution.iterations == reference.iterations
        assert np.allclose(solution.x, reference.x, atol=1e-10)


def test_node_derivatives_compile_in_parallel_before_the_solve(tmp_path, monkeypatch):
    """``derivative_requests`` lists every node derivative the Hessian and the Jacobian ask
    for: after ``compile_derivatives`` (two compilers at a time) building both compiles
    nothing more, and a second call finds nothing missing."""
    from humoc.ocp import codegen, hessian

    monkeypatch.setenv("HUMOC_CACHE", str(tmp_path))
    monkeypatch.setattr(codegen, "_loaded", {})
    transcription = mass_design_problem().transcribe("implicit_simpson", codegen=True)
    requests = hessian.derivative_requests(transcription, {"hessian", "jacobian"})
    kinds = {kind for _, kind, _ in requests}
    assert kinds == {"hessian", "jacobian"}
    compiled = codegen.compile_derivatives(requests, workers=2)
    assert compiled == len({str(codegen.library_path(f, k)) for f, k, _ in requests})
    assert len(list(tmp_path.glob("*.so"))) == compiled
    before = codegen.compilations
    hessian.lagrangian_hessian(transcription)
    hessian.constraint_jacobian(transcription)
    assert codegen.compilations == before
    assert codegen.compile_derivatives(requests) == 0


def test_solver_progress_reports_every_iterate(mass_1d):
    seen = []
    solution = rest_to_rest(mass_1d, 0.0, 1.0).solve(Ipopt(), progress=seen.append)
    assert [step.iteration for step in seen] == list(range(solution.iterations + 1))
    assert seen[0].constraint_violation == pytest.approx(1.0)  # the end condition at x0 = 0
    assert seen[-1].constraint_violation < 1e-8
    assert seen[-1].objective == pytest.approx(solution.objective, rel=1e-9)
    assert all(b.elapsed_s >= a.elapsed_s for a, b in zip(seen, seen[1:], strict=False))


# --- cross-node terms -------------------------------------------------------------------------


def _standing_ball_problem():
    """The ball of ``point_mass_2d`` on its foot (x z) in two phases, the first of free
    duration, with a squared force rate within each phase and across the switch, and a
    cross-node constraint on consecutive positions."""
    from ocp_models import point_mass_2d

    model = point_mass_2d()
    problem = OptimalControlProblem()
    contacts = (Contact("foot", "xz"),)
    problem.add_phase(Phase("stand", model, 6, FreeDuration(0.3, 0.2, 0.4), contacts))
    problem.add_phase(Phase("stay", model, 4, 0.2, contacts))

    def rate(pair):
        return (pair.second.contact_forces - pair.first.contact_forces) / ca.sqrt(pair.step)

    problem.add_objective("rate/stand", PairLeastSquares(rate, ConsecutiveNodes("stand")), 0.5)
    problem.add_objective("rate/switch", PairLeastSquares(rate, PhaseSwitch("stand", "stay")))
    problem.add_constraint(
        "step",
        PairConstraint(
            lambda pair: pair.second.q - pair.first.q - pair.step * pair.first.qdot,
            ConsecutiveNodes("stay"),
            lower=-1.0,
            upper=1.0,
        ),
    )
    return problem


def _central_differences(function, point, step=1e-6):
    columns = []
    for i in range(point.size):
        e = np.zeros(point.size)
        e[i] = step
        columns.append((function(point + e) - function(point - e)) / (2 * step))
    return np.column_stack(columns)


def test_cross_node_terms_equal_their_sums_over_the_pairs():
    """The force-rate objective is sum_k |f_{k+1} - f_k|^2 / h within a phase (h = duration /
    intervals) and |f_0' - f_end|^2 / h' across the switch (h' of the phase after it)."""
    transcription = _standing_ball_problem().transcribe()
    nlp = transcription.nlp
    rng = np.random.default_rng(11)
    point = nlp["x0"] + rng.normal(size=nlp["x0"].size)
    values = ca.Function("v", [nlp["x"]], [ca.vertcat(*transcription.objective_terms.values())])
    within, switch = np.asarray(values(point)).ravel()
    evaluate = ca.Function(
        "f",
        [nlp["x"]],
        [v.contact_forces for v in transcription.phases] + [transcription.phases[0].duration],
    )
    f_stand, f_stay, duration = (np.asarray(a) for a in evaluate(point))
    h = duration.item() / 6
    assert np.isclose(within, np.sum(np.diff(f_stand, axis=1) ** 2) / h, rtol=1e-12)
    assert np.isclose(switch, np.sum((f_stay[:, 0] - f_stand[:, -1]) ** 2) / (0.2 / 4), rtol=1e-12)
    objective = ca.Function("J", [nlp["x"]], [nlp["f"]])
    assert np.isclose(float(objective(point)), 0.5 * within + switch, rtol=1e-12)


def test_cross_node_derivatives_match_finite_differences():
    """Gradient of the objective and Jacobian of the cross-node constraint against central
    differences (step 1e-6: truncation about 1e-12 times the third derivative, rounding about
    1e-10 of the values), and the structured Hessian and Jacobian against CasADi's generic
    ones."""
    from humoc.ocp.hessian import constraint_jacobian, lagrangian_hessian

    transcription = _standing_ball_problem().transcribe()
    nlp = transcription.nlp
    x, g = nlp["x"], nlp["g"]
    rng = np.random.default_rng(5)
    point = nlp["x0"] + 0.3 * rng.normal(size=nlp["x0"].size)
    point[transcription.blocks.index(transcription.block("stand/duration"))] = 0.3
    objective = ca.Function("J", [x], [nlp["f"], ca.gradient(nlp["f"], x)])
    numeric = _central_differences(lambda p: np.atleast_1d(float(objective(p)[0])), point)
    assert np.allclose(np.asarray(objective(point)[1]).ravel(), numeric.ravel(), atol=1e-5)
    rows = next(b for b in transcription.constraint_blocks if b.name == "constraint/step")
    constraint = ca.Function("c", [x], [rows.expression, ca.jacobian(rows.expression, x)])
    numeric = _central_differences(lambda p: np.asarray(constraint(p)[0]).ravel(), point)
    assert np.allclose(np.asarray(ca.densify(constraint(point)[1])), numeric, atol=1e-7)
    lam_f, lam_g = ca.MX.sym("lf"), ca.MX.sym("lg", g.numel())
    generic_h, _ = ca.hessian(lam_f * nlp["f"] + ca.dot(lam_g, g), x)
    generic = ca.Function("h", [x, lam_f, lam_g], [ca.triu(generic_h), ca.jacobian(g, x)])
    multipliers = rng.normal(size=g.numel())
    expected_h, expected_j = (np.asarray(ca.densify(m)) for m in generic(point, 0.7, multipliers))
    got_h = np.asarray(ca.densify(lagrangian_hessian(transcription)(point, [], 0.7, multipliers)))
    got_j = np.asarray(ca.densify(constraint_jacobian(transcription)(point, [])[1]))
    assert np.allclose(got_j, expected_j, rtol=1e-10, atol=1e-10)
    assert np.allclose(got_h, expected_h, rtol=1e-10, atol=1e-10)


def test_cross_node_weight_changes_by_name():
    problem = _standing_ball_problem()
    x0 = problem.transcribe().nlp["x0"]
    point = x0 + np.random.default_rng(2).normal(size=x0.size)
    before = problem.transcribe()
    problem.set_weight("rate/stand", 2.0)
    after = problem.transcribe()

    def terms(t):
        f = ca.Function("f", [t.nlp["x"]], [t.nlp["f"], t.objective_terms["rate/stand"]])
        return [float(v) for v in f(point)]

    (total_before, rate), (total_after, _) = terms(before), terms(after)
    assert rate > 0
    assert np.isclose(total_after - total_before, 1.5 * rate, rtol=1e-12)


def test_phase_switch_needs_consecutive_phases():
    problem = _standing_ball_problem()
    problem.add_objective(
        "backwards",
        PairLeastSquares(lambda p: p.second.q - p.first.q, PhaseSwitch("stay", "stand")),
    )
    with pytest.raises(InputError, match="does not follow"):
        problem.transcribe()
    with pytest.raises(InputError, match="unknown phase 'nowhere'"):
        problem.add_constraint(
            "x", PairConstraint(lambda p: p.first.q, ConsecutiveNodes("nowhere"))
        )


def test_unknown_options_are_input_errors_naming_the_option(mass_1d):
    problem = rest_to_rest(mass_1d, 0.0, 1.0)
    with pytest.raises(InputError, match="formulation: unknown 'backward_euler'"):
        problem.transcribe("backward_euler")
    with pytest.raises(InputError, match="hessian: unknown 'newton'"):
        Ipopt(hessian="newton")
    with pytest.raises(InputError, match="qp_solver: unknown 'cplex'"):
        Sqp(qp_solver="cplex")
    with pytest.raises(InputError, match="controls: unknown 'cubic'"):
        Phase("p", mass_1d, 4, 1.0, controls="cubic")
    assert Ipopt(hessian="limited-memory").hessian is Hessian.LIMITED_MEMORY

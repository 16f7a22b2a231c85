"""A multi-phase optimal control problem composed from named parts (thesis §3.1, eq. 3.3).

    problem = OptimalControlProblem()
    problem.add_phase(Phase("stance", model, intervals=20, duration=FreeDuration(0.5, 0.3, 0.8),
                            contacts=(Contact("heel_right"),)))
    problem.add_phase(Phase("double", model, intervals=10, duration=0.2, contacts=...),
                      transition=Impact(restitution=0.0))
    problem.add_objective("effort", Lagrange(lambda n: ca.sumsqr(n.tau)), weight=1e-3)
    problem.add_constraint("start", NodeConstraint(lambda n: n.q - q0, "stance", "start"))
    solution = problem.solve(Ipopt())

Weights can be changed by name (:meth:`set_weight`) and every part can be inspected. The
transcription (:mod:`humoc.ocp.transcription`) turns the declaration into an NLP, which stays
reachable for additions (:meth:`transcribe`, then ``Transcription.add_constraint``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from humoc.errors import InputError
from humoc.ocp.codegen import CACHED
from humoc.ocp.guess import Guess
from humoc.ocp.parameters import SharedParameter
from humoc.ocp.phase import Phase
from humoc.ocp.terms import Constraint, Objective
from humoc.ocp.transcription import Formulation, Transcription
from humoc.ocp.transitions import Continuous, FreeJump, Transition

#: Variables a phase has per node or control node, for bounds and guesses.
PHASE_VARIABLES = ("q", "qdot", "qddot", "tau", "contact_forces", "external_forces")


@dataclass
class _WeightedObjective:
    term: Objective
    weight: float


@dataclass
class _Override:
    phase: str
    variable: str
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    nodes: object = "all"


@dataclass
class OptimalControlProblem:
    """The declaration of a multi-phase problem; see the module docstring."""

    phases: list[Phase] = field(default_factory=list)
    transitions: list[Transition] = field(default_factory=list)
    objectives: dict[str, _WeightedObjective] = field(default_factory=dict)
    constraints: dict[str, Constraint] = field(default_factory=dict)
    parameters: dict[str, SharedParameter] = field(default_factory=dict)
    bounds: list[_Override] = field(default_factory=list)
    guesses: dict[tuple[str, str], Guess] = field(default_factory=dict)
    derived_guesses: set[str] = field(default_factory=set)

    # --- composition ------------------------------------------------------------------------

    def add_phase(self, phase: Phase, transition: Transition | None = None) -> Phase:
        """Append ``phase``; ``transition`` joins it to the previous one (default continuous)."""
        if any(p.name == phase.name for p in self.phases):
            raise InputError("phase", f"a phase named {phase.name!r} already exists")
        if self.phases:
            transition = transition or Continuous()
            previous = self.phases[-1]
            if not isinstance(transition, FreeJump) and previous.model.nq != phase.model.nq:
                raise InputError(
                    f"phase {phase.name}",
                    f"has {phase.model.nq} DoFs, {previous.name} has {previous.model.nq}",
                    "join models of different size with FreeJump()",
                )
            self.transitions.append(transition)
        elif transition is not None:
            raise InputError("transition", "the first phase has no predecessor to join")
        self.phases.append(phase)
        return phase

    def add_objective(self, name: str, term: Objective, weight: float = 1.0) -> None:
        """Add ``weight * term`` to the objective under ``name`` (see :meth:`set_weight`)."""
        if name in self.objectives:
            raise InputError("objective", f"an objective named {name!r} already exists")
        self._check_phase_names(getattr(term, "phases", None) or (), f"objective {name}")
        if hasattr(term, "phase"):
            self._check_phase_names((term.phase,), f"objective {name}")
        self.objectives[name] = _WeightedObjective(term, float(weight))

    def set_weight(self, name: str, weight: float) -> None:
        if name not in self.objectives:
            raise InputError(
                "objective", f"no objective named {name!r}", f"known: {', '.join(self.objectives)}"
            )
        self.objectives[name].weight = float(weight)

    def add_constraint(self, name: str, constraint: Constraint) -> None:
        """Add a :class:`~humoc.ocp.terms.NodeConstraint` or a cross-node
        :class:`~humoc.ocp.terms.PairConstraint` under ``name``."""
        if name in self.constraints:
            raise InputError("constraint", f"a constraint named {name!r} already exists")
        phases = getattr(constraint, "phases", None) or (constraint.phase,)
        self._check_phase_names(phases, f"constraint {name}")
        self.constraints[name] = constraint

    def add_parameter(self, parameter: SharedParameter) -> SharedParameter:
        if parameter.name in self.parameters:
            raise InputError("parameter", f"a parameter named {parameter.name!r} already exists")
        parameter.arrays()  # validates
        self.parameters[parameter.name] = parameter
        return parameter

    def set_bounds(self, phase: str, variable: str, lower=None, upper=None, nodes="all") -> None:
        """Bound ``variable`` (one of PHASE_VARIABLES) of ``phase`` at ``nodes``.

        ``lower``/``upper`` are scalars or vectors of the variable's size; ``None`` keeps the
        default (the model's bounds for q, qdot and tau).
        """
        self._check_phase_names((phase,), "bounds")
        if variable not in PHASE_VARIABLES:
            raise InputError(
                "variable",
                f"unknown variable {variable!r}",
                f"use one of {', '.join(PHASE_VARIABLES)}",
            )

        def as_array(v):
            return None if v is None else np.asarray(v, dtype=float)

        self.bounds.append(_Override(phase, variable, as_array(lower), as_array(upper), nodes))

    def set_initial_guess(self, phase: str, variable: str, guess: Guess) -> None:
        self._check_phase_names((phase,), "initial guess")
        if variable not in PHASE_VARIABLES:
            raise InputError(
                "variable",
                f"unknown variable {variable!r}",
                f"use one of {', '.join(PHASE_VARIABLES)}",
            )
        self.guesses[(phase, variable)] = guess

    def derive_initial_guess(self, phase: str) -> None:
        """Derive the guesses of ``phase`` not given from its position guess (for example
        inverse kinematics): velocities and accelerations by finite differences, contact
        forces balancing the unactuated DoFs and controls by inverse dynamics."""
        self._check_phase_names((phase,), "derived initial guess")
        if (phase, "q") not in self.guesses:
            raise InputError(
                "initial guess",
                f"phase {phase} has no position guess to derive from",
                "call set_initial_guess(phase, 'q', ...) first",
            )
        self.derived_guesses.add(phase)

    def phase(self, name: str) -> Phase:
        for p in self.phases:
            if p.name == name:
                return p
        raise InputError(
            "phase", f"no phase named {name!r}", f"known: {', '.join(p.name for p in self.phases)}"
        )

    def _check_phase_names(self, names, where: str) -> None:
        known = {p.name for p in self.phases}
        for name in names:
            if name not in known:
                raise InputError(
                    where,
                    f"refers to unknown phase {name!r}",
                    f"add the phase first; known: {', '.join(sorted(known))}",
                )

    # --- transcription and solution ---------------------------------------------------------

    def transcribe(self, formulation=None, parallel_threads: int = 1, codegen: bool | str = False):
        """The NLP of this problem (see :class:`humoc.ocp.transcription.Transcription`).

        ``parallel_threads`` evaluates the node functions in that many threads; ``codegen``:
        True compiles their node derivatives to C, cached (:mod:`humoc.ocp.codegen`);
        ``"cached"`` uses the compiled ones only where the cache already holds every one the
        solve needs (``humoc prepare``), CasADi's otherwise, compiling nothing; False never.
        """
        if not self.phases:
            raise InputError("problem", "has no phase", "add at least one Phase")
        if codegen not in (True, False, CACHED):
            raise InputError(
                "codegen", f"must be True, False or {CACHED!r}, got {codegen!r}", "see docs/ocp.md"
            )
        return Transcription(
            self,
            formulation or Formulation.IMPLICIT,
            parallel_threads=parallel_threads,
            codegen=codegen,
        )

    def solve(
        self, solver=None, formulation=None, parallel_threads: int = 1, codegen=False, progress=None
    ):
        """Transcribe and solve; returns a :class:`humoc.ocp.solution.Solution`.

        ``progress`` is called with a :class:`~humoc.ocp.solvers.SolverProgress` (iteration,
        objective, constraint violation, elapsed time) at every iteration."""
        transcription = self.transcribe(formulation, parallel_threads, codegen)
        return transcription.solve(solver, progress=progress)

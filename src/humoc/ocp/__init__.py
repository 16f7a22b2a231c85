"""Multi-phase optimal control: phases, transitions, objectives, constraints, shared
parameters, their direct multiple-shooting transcription, solvers and solutions (thesis Ch. 3)."""

from humoc.ocp import guess
from humoc.ocp.parameters import SharedParameter
from humoc.ocp.phase import Contact, ControlInterpolation, ExternalForce, FreeDuration, Phase
from humoc.ocp.problem import OptimalControlProblem
from humoc.ocp.solution import PhaseSolution, Solution
from humoc.ocp.solvers import Fatrop, Hessian, Ipopt, QpSolver, SolverProgress, Sqp
from humoc.ocp.terms import (
    ConsecutiveNodes,
    Lagrange,
    LeastSquares,
    Mayer,
    NodeConstraint,
    NodePair,
    NodeView,
    PairConstraint,
    PairLeastSquares,
    PhaseSwitch,
    contact_start,
)
from humoc.ocp.transcription import Formulation, Transcription
from humoc.ocp.transitions import Continuous, FreeJump, Impact

__all__ = [
    "ConsecutiveNodes",
    "Contact",
    "Continuous",
    "ControlInterpolation",
    "ExternalForce",
    "Fatrop",
    "Formulation",
    "FreeDuration",
    "FreeJump",
    "Hessian",
    "Impact",
    "Ipopt",
    "Lagrange",
    "LeastSquares",
    "Mayer",
    "NodeConstraint",
    "NodePair",
    "NodeView",
    "OptimalControlProblem",
    "PairConstraint",
    "PairLeastSquares",
    "Phase",
    "PhaseSolution",
    "PhaseSwitch",
    "QpSolver",
    "SharedParameter",
    "SolverProgress",
    "Solution",
    "Sqp",
    "Transcription",
    "contact_start",
    "guess",
]

"""CasADi functions of a human model's kinematics and dynamics; the one layer that calls biorbd."""

from humoc.dynamics.biorbd_functions import ModelFunctions, load_biorbd_model
from humoc.dynamics.parametric import (
    ParameterLayout,
    ParametricModelFunctions,
    parameter_vector,
    structure_text,
)

__all__ = [
    "ModelFunctions",
    "ParameterLayout",
    "ParametricModelFunctions",
    "load_biorbd_model",
    "parameter_vector",
    "structure_text",
]

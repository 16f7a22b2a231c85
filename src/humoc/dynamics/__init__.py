"""CasADi functions of a human model's kinematics and dynamics; the one layer that calls biorbd."""

from humoc.dynamics.biorbd_functions import ModelFunctions, load_biorbd_model

__all__ = ["ModelFunctions", "load_biorbd_model"]

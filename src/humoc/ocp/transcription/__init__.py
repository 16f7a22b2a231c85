"""Direct multiple shooting of a multi-phase problem into one NLP (thesis §3.2); see
:mod:`humoc.ocp.transcription.core` and one module per :class:`Formulation`."""

from humoc.ocp.transcription.core import SCHEMES, Transcription
from humoc.ocp.transcription.variables import Formulation, NodePart, PhaseVariables

__all__ = ["SCHEMES", "Formulation", "NodePart", "PhaseVariables", "Transcription"]

"""Whole-stride dynamic reconstruction of recorded gait (thesis Chapter 5, §5.1-5.3).

The subject-specific 34-DoF model is fitted to the inverse kinematics of one stride (or
several in a row) in the least-squares sense (5.1a), subject to the equations of motion of
each contact configuration (5.1b), rigid impacts (5.1c), bounds (5.1d) and the point
constraints of §5.2.2 (5.1e); the pelvis is unactuated. :class:`GaitReconstruction` builds the
whole problem (:attr:`GaitReconstruction.problem`) and solves it into a
:class:`ReconstructionResult`; :func:`grf_validation` compares it with the force plates. The
stages, the choices the thesis does not state and their effect on the recorded walks are in
``docs/reconstruction.md``.

Modules: :mod:`.stages` (Fig. 5.2's stages and sequences), :mod:`.events` (stride events,
heel off and foot flat), :mod:`.foot_contacts` (contact points and forefoot hinges),
:mod:`.heel_contact` (the heel-strike point), :mod:`.ik_timing` (heel strikes at the IK's
touchdown), :mod:`.foot_slip` (how far the IK moves the points the stages hold still),
:mod:`.reference` (the IK as a function of time), :mod:`.settings` (what the problem is
built with and the default weights), :mod:`.problem` (the study), :mod:`.terms` (its
optional and pairwise objective terms),
:mod:`.result`, :mod:`.validation` (plates, stability measures), :mod:`.files` (the result
folder's files).
"""

from humoc.studies.gait_reconstruction.events import (
    CONTACT_HEIGHT_M,
    EVENT_TOLERANCE_S,
    MIN_PHASE_S,
    consecutive_strides,
    contact_times,
    flat_foot_windows,
    forefoot_windows,
    reconstruction_events,
    stride_events,
)
from humoc.studies.gait_reconstruction.foot_contacts import (
    HINGE_X_RANGE_M,
    HINGE_Z_RANGE_M,
    fit_contact_points,
    fit_forefoot_hinges,
    forefoot_contact_axes,
    hallux_at_metatarsals,
    still_point,
)
from humoc.studies.gait_reconstruction.foot_slip import ContactSpan, contact_slip
from humoc.studies.gait_reconstruction.heel_contact import (
    HEEL_STRIKE_X_RANGE_M,
    HeelContact,
    fit_heel_strike_points,
)
from humoc.studies.gait_reconstruction.ik_timing import HeelStrikeTiming, ik_touchdowns
from humoc.studies.gait_reconstruction.problem import GaitReconstruction
from humoc.studies.gait_reconstruction.reference import (
    REFERENCE_TERMS,
    Reference,
    ReferenceTrend,
)
from humoc.studies.gait_reconstruction.result import ReconstructionResult
from humoc.studies.gait_reconstruction.settings import (
    ACCELERATION_REGULARISATION,
    COM_FORCE_WEIGHT,
    DEFAULT_TORQUE_LIMIT_NM,
    FORCE_RATE_REGULARISATION,
    FORCE_REGULARISATION,
    TORQUE_REGULARISATION,
    TRANSLATION_WEIGHT,
    ReconstructionSettings,
)
from humoc.studies.gait_reconstruction.stages import (
    DURATION_SLACK,
    FOOT_CONTACTS,
    FOOT_POINTS,
    FOREFOOT_CONTACTS,
    HINGE_OF,
    NODE_SPACING_S,
    SEQUENCES,
    STAGES_FLAT,
    STAGES_HALLUX_PUSH_OFF,
    STAGES_THESIS,
    Stage,
    StageSpec,
    build_stages,
)
from humoc.studies.gait_reconstruction.validation import (
    LOADED_N,
    grf_validation,
    stability_analysis,
)

__all__ = [
    "ACCELERATION_REGULARISATION",
    "CONTACT_HEIGHT_M",
    "DEFAULT_TORQUE_LIMIT_NM",
    "DURATION_SLACK",
    "EVENT_TOLERANCE_S",
    "FOOT_CONTACTS",
    "FOOT_POINTS",
    "COM_FORCE_WEIGHT",
    "FORCE_RATE_REGULARISATION",
    "FORCE_REGULARISATION",
    "FOREFOOT_CONTACTS",
    "HEEL_STRIKE_X_RANGE_M",
    "ContactSpan",
    "HeelContact",
    "HeelStrikeTiming",
    "contact_slip",
    "fit_heel_strike_points",
    "ik_touchdowns",
    "HINGE_OF",
    "HINGE_X_RANGE_M",
    "HINGE_Z_RANGE_M",
    "LOADED_N",
    "MIN_PHASE_S",
    "NODE_SPACING_S",
    "REFERENCE_TERMS",
    "SEQUENCES",
    "STAGES_FLAT",
    "STAGES_HALLUX_PUSH_OFF",
    "STAGES_THESIS",
    "TORQUE_REGULARISATION",
    "TRANSLATION_WEIGHT",
    "GaitReconstruction",
    "ReconstructionResult",
    "ReconstructionSettings",
    "Reference",
    "ReferenceTrend",
    "Stage",
    "StageSpec",
    "build_stages",
    "consecutive_strides",
    "contact_times",
    "fit_contact_points",
    "fit_forefoot_hinges",
    "flat_foot_windows",
    "forefoot_contact_axes",
    "forefoot_windows",
    "grf_validation",
    "hallux_at_metatarsals",
    "reconstruction_events",
    "stability_analysis",
    "still_point",
    "stride_events",
]

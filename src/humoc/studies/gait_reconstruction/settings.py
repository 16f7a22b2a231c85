"""The settings of a gait reconstruction (:class:`ReconstructionSettings`) and their default
weights: what the problem is built with, apart from the trial (docs/reconstruction.md)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from humoc.errors import InputError
from humoc.ocp import Formulation, Ipopt
from humoc.options import choice
from humoc.studies.gait_reconstruction.heel_contact import HeelContact
from humoc.studies.gait_reconstruction.ik_timing import HeelStrikeTiming
from humoc.studies.gait_reconstruction.reference import ReferenceTrend
from humoc.studies.gait_reconstruction.stages import (
    NODE_SPACING_S,
    SHARE_DECAY,
    ForefootContact,
    StageSequence,
)

#: Weight of the pelvis translations against the joint angles (rad, weight 1) in the fit,
#: per m.
TRANSLATION_WEIGHT = 40.0
#: Weight of the squared joint torques, per N^2 m^2.
TORQUE_REGULARISATION = 1e-6
#: Weight of the squared contact forces, per body weight squared.
FORCE_REGULARISATION = 1e-3
#: Weight of the accelerations' squared deviation from the reference's, per (rad/s^2)^2
#: (translations with their DoF weights).
ACCELERATION_REGULARISATION = 3e-6
#: Weight of the squared rate of change of each foot's ground force, integrated over the
#: stride, per (body weight per second)^2 s; the rate runs across phase switches, so load
#: passes smoothly from foot to foot in double support (docs/reconstruction.md).
FORCE_RATE_REGULARISATION = 0.1
#: Weight of the IK-implied ground force, per body weight at every node (``com_force.py``):
#: chosen on the two tuning walks, the largest of 0.3-1 that keeps their four feet within
#: r >= 0.9 and 10 % BW, and their lowest mean RMSE (docs/reconstruction.md).
COM_FORCE_WEIGHT = 0.7
DEFAULT_TORQUE_LIMIT_NM = 150.0


class DoubleSupportRate(StrEnum):
    """What the force-rate regularisation smooths where both feet touch
    (``ReconstructionSettings.double_support_force_rate``): ``"feet"`` each foot's ground
    force, as in single support; ``"total"`` the sum of the two feet's (the body's momentum
    rate), leaving the hand-over between the feet to the other terms."""

    FEET = "feet"
    TOTAL = "total"


#: The solver :meth:`GaitReconstruction.solve` uses unless given one.
DEFAULT_SOLVER = Ipopt(max_iterations=500)


@dataclass(frozen=True)
class ReconstructionSettings:
    """What the reconstruction problem is built with (``docs/reconstruction.md``): the
    sequence of stages, bounds [N m], grid spacing [s] and weights. Strings are accepted for
    the options and checked here. How it is solved (solver, threads, code generation) is
    given to :meth:`GaitReconstruction.solve`.

    Raises:
        InputError: an unknown ``sequence``, ``forefoot_contact``, ``heel_contact``,
            ``heel_strike_timing``, ``formulation``, ``double_support_force_rate`` or
            ``reference_trend``; a negative prior, ground-force or impulse weight, a decay or
            a double-support spacing that is not positive.
    """

    sequence: StageSequence = StageSequence.HALLUX_PUSH_OFF
    torque_limit_nm: float = DEFAULT_TORQUE_LIMIT_NM
    node_spacing_s: float = NODE_SPACING_S
    translation_weight: float = TRANSLATION_WEIGHT
    torque_regularisation: float = TORQUE_REGULARISATION
    force_regularisation: float = FORCE_REGULARISATION
    acceleration_regularisation: float = ACCELERATION_REGULARISATION
    force_rate_regularisation: float = FORCE_RATE_REGULARISATION
    double_support_share_weight: float = 0.0  # smooth-transition prior [1/BW^2]
    double_support_share_decay: float = SHARE_DECAY
    double_support_node_spacing_s: float | None = None
    double_support_force_rate: DoubleSupportRate = DoubleSupportRate.FEET
    fixed_stride_duration: bool = True
    marker_weight: float = 0.0  # optional tracking of the measured markers [1/m]
    grf_weight: float = 0.0  # optional tracking of the measured vertical forces [1/BW]
    com_force_weight: float = COM_FORCE_WEIGHT  # the IK's m (a_com + g), ground force [1/BW]
    impulse_regularisation: float = 0.0  # squared impact impulses [1/(BW s)^2]
    formulation: Formulation = Formulation.IMPLICIT
    fit_contact_points: bool = True
    hallux_at_metatarsals: bool = True
    forefoot_contact: ForefootContact = ForefootContact.HINGE  # SOLE: the thesis's
    heel_contact: HeelContact = HeelContact.ANKLE  # FITTED: the heel-strike point
    heel_strike_timing: HeelStrikeTiming = HeelStrikeTiming.IK_CONTACT
    reference_trend: ReferenceTrend = ReferenceTrend.LINEAR  # of the IK's reference

    def __post_init__(self):
        for name, kind in (
            ("sequence", StageSequence),
            ("forefoot_contact", ForefootContact),
            ("heel_contact", HeelContact),
            ("heel_strike_timing", HeelStrikeTiming),
            ("formulation", Formulation),
            ("double_support_force_rate", DoubleSupportRate),
            ("reference_trend", ReferenceTrend),
        ):
            value = choice(kind, getattr(self, name), name.replace("_", " "))
            object.__setattr__(self, name, value)
        spacing = self.double_support_node_spacing_s
        for name, bad, need in (
            ("double_support_share_weight", not self.double_support_share_weight >= 0, ">= 0"),
            ("com_force_weight", not self.com_force_weight >= 0, ">= 0"),
            ("impulse_regularisation", not self.impulse_regularisation >= 0, ">= 0"),
            ("double_support_share_decay", not self.double_support_share_decay > 0, "> 0"),
            ("double_support_node_spacing_s", spacing is not None and not spacing > 0, "> 0"),
        ):
            if bad:
                raise InputError(
                    name.replace("_", " "),
                    f"must be {need}, got {getattr(self, name)!r}",
                    "see docs/reconstruction.md, 'Double support'",
                )

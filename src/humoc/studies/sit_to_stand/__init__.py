"""Optimal sit-to-stand of the planar 8-DoF model (thesis Chapter 6).

Two phases (§6.2.1):

* ``preparation``: the pelvis on the chair (rigid contact ``chair_contact`` along x and z,
  the vertical force unilateral), starting from the straight sitting pose at rest; it ends when
  the vertical chair force vanishes (the switching function of §6.2.1).
* ``transfer``: no chair contact; it ends in the upright standing pose at rest.

Both durations are free. The objective is (6.2a)::

    integral of  sum_j (alpha u_j^2 + beta |u_j qdot_j|) + gamma qdot_head^2
                 + delta sum_k u_ext,k^2  dt

with the weights of Table 6.1 per mobility level. ``qdot_head`` is the absolute angular
velocity of the head in the sagittal plane (the sum of the joint velocities from the ankle to
the cervicale, since every joint of the model turns about the same axis).

The absolute value of the joint power is not differentiable where the power changes sign, which
happens at every reversal of a joint, and IPOPT's Newton steps need second derivatives. It is
replaced by the smooth ``sqrt(p^2 + eps^2) - eps`` with ``eps = POWER_SMOOTHING_W`` = 10 W. It
underestimates ``|p|`` by less than ``eps`` per joint; at ``|p| = x eps`` it falls short by the
fraction ``(1 + x - sqrt(1 + x^2)) / x``, which shrinks as ``x`` grows: 22% at ``4 eps``, under
10% beyond ``10 eps``, under 2.5% only beyond ``39.5 eps`` (395 W). Its curvature is ``1/eps``
at ``p = 0`` (the choice of ``eps`` against the iterations it costs: ``docs/sit-to-stand.md``).

Three choices that the thesis does not state, each needed for a well-posed problem:

* ``DURATION_COST`` per second of motion: standing upright at rest costs nothing in (6.2a),
  and a slower transfer costs a little less, so without it the transfer runs to the upper
  bound of its duration (the value: ``docs/sit-to-stand.md``). :attr:`ProblemVariant.THESIS`
  drops it (the measurements: ``docs/sit-to-stand.md``).
* The grid and the accelerations: the light pelvis between hip and lumbo-sacral joint gives
  the model fast modes, which a coarse grid lets the optimiser exploit with node-to-node
  oscillations of pelvis and trunk; every joint acceleration is bounded
  (``acceleration_limit_rad_s2``), and :meth:`SitToStandResult.interval_errors` checks the
  solution by re-simulating every interval (``docs/sit-to-stand.md``).
* Chair friction: a seat cannot hold the thighs horizontally without limit; the horizontal
  chair force is kept within ``CHAIR_FRICTION`` times the vertical one.

Severely impaired subjects are assisted (§6.4.1) by three external forces, which are controls:
a drag at the mid-trunk origin (vertical part at most half the body weight), a push at the knee
(``-50 N <= f_x <= 0``, ``|f_z| <= 5 N``) and a forearm support 0.2 m from the elbow
(``0 <= f_z <= 100 N``). The forearm is kept 12-15 degrees above the horizontal pointing
forward, the upper arm slightly forward and the wrist below the shoulder, at every node. So
the arms rest on the support from the first node to the last, and the start and end poses of
§6.2.1 fix only the legs, trunk and head (the thesis's zero shoulder and elbow angles at the
start would leave the forearm hanging, against the support constraint). The drag's horizontal
part is limited to one body weight and the forearm's to 50 N (not given in the thesis).
"""

from humoc.studies.sit_to_stand.cases import (
    BODY_JOINTS,
    CHAIR_FRICTION,
    DURATION_COST,
    MODERATELY_IMPAIRED_WEIGHTS,
    POWER_SMOOTHING_W,
    PREPARATION,
    SUPPORT_POINTS,
    TABLE_6_1,
    THESIS_DURATION_BOUNDS_S,
    THESIS_INTERVALS,
    THESIS_TABLE_6_2,
    THESIS_TABLE_6_4,
    TRANSFER,
    Chair,
    CostWeights,
    HandleAssistance,
    MobilityLevel,
    NurseAssistance,
    ProblemVariant,
    chair_for_knee_flexion,
    chair_of_height,
    default_chair,
    sitting_pose_on,
)
from humoc.studies.sit_to_stand.problem import (
    DEFAULT_SOLVER,
    SitToStand,
    SitToStandSettings,
    solve_series,
)
from humoc.studies.sit_to_stand.result import (
    SitToStandResult,
)

__all__ = [
    "BODY_JOINTS",
    "CHAIR_FRICTION",
    "Chair",
    "CostWeights",
    "DEFAULT_SOLVER",
    "DURATION_COST",
    "HandleAssistance",
    "MODERATELY_IMPAIRED_WEIGHTS",
    "MobilityLevel",
    "NurseAssistance",
    "POWER_SMOOTHING_W",
    "ProblemVariant",
    "PREPARATION",
    "SUPPORT_POINTS",
    "SitToStand",
    "SitToStandResult",
    "SitToStandSettings",
    "TABLE_6_1",
    "THESIS_DURATION_BOUNDS_S",
    "THESIS_INTERVALS",
    "THESIS_TABLE_6_2",
    "THESIS_TABLE_6_4",
    "TRANSFER",
    "chair_for_knee_flexion",
    "chair_of_height",
    "default_chair",
    "sitting_pose_on",
    "solve_series",
]

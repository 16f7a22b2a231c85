"""Design optimisation of sit-to-stand assistance devices (thesis §7.1-7.4).

The support trajectories and forces of the six percentile subjects' sit-to-stand solutions
(requirements files of :mod:`humoc.studies.sit_to_stand_files`) are imposed on a device model
(:mod:`humoc.model.devices`) whose design parameters ``p`` are one
:class:`~humoc.ocp.SharedParameter` for all scenarios. The scenarios are stacked in time
(Fig. 7.2): each has its preparation and transfer phase (durations and node counts of the
requirements, continuous between them), and the five jumps between scenarios are
:class:`~humoc.ocp.FreeJump` transitions, where positions, velocities and controls restart
freely: 12 model stages and 5 transition stages, the 17 stages of (7.3) and (7.5).

At every node:

* the support forces act on the device as the reaction of the forces on the subject
  (``-f``, eq. 7.2's ``tau_ext``): external forces fixed by equal bounds at every node;
* the support points coincide with the desired ones (7.4, 7.6). The nurse's knee pad is one
  lever on one joint, so it follows the knee horizontally (the push, §6.4.1) and is kept within
  ``KNEE_PAD_HALF_HEIGHT_M`` of the knee's height (the pad is that tall);
* the devices start and end each scenario at rest (7.3e).

Objectives: the nurse minimises the integrated squared joint torques (7.3a); the rollator
``alpha u^2 + beta r_act^2`` (7.5a), with small terms on the strokes and on the attachment
points' distance from Table 7.3's, and its actuator constraints (force at most 550 N,
``s + 0.170 <= l <= 2 s + 0.170``, transmission angle at least 40 deg) and the base's
unilateral wheel contacts (it does not tip, 7.5f). The middle joints (AS2, MTS2, Joint 2)
are bounded away from the stretched and folded configurations (``SINGULARITY_MARGIN_RAD``),
where the tracking constraint would ask for unbounded velocities, and the branch of each
two-lever chain is fixed (the middle joint on the upper side of the line from the base joint
to the support point).
"""

from enum import StrEnum

from humoc.model.devices import (
    ACTUATOR_FORCE_MAX_N,
    ACTUATOR_HOUSING_M,
    TABLE_7_3_INITIAL,
    RollatorDevice,
)
from humoc.studies.device_design.nurse import NurseDesign, initial_nurse_design, nurse_angles
from humoc.studies.device_design.problem import DEFAULT_SOLVER, DeviceDesign
from humoc.studies.device_design.result import DesignResult
from humoc.studies.device_design.rollator import (
    LEVER_ARM_MIN_M,
    REACH_MARGIN_M,
    ROLLATOR_ALPHA,
    ROLLATOR_BETA,
    ROLLATOR_DELTA,
    ROLLATOR_GAMMA,
    TRANSMISSION_ANGLE_MIN_RAD,
    RollatorDesign,
    RollatorResult,
    actuator_restored_design,
    reach_deficit_m,
    reach_restored_design,
    rollator_angles,
)
from humoc.studies.device_design.scenarios import (
    CLEARANCE_M,
    KNEE_PAD_HALF_HEIGHT_M,
    NURSE_SUPPORTS,
    PARAMETER,
    PHASES,
    ROLLATOR_SUPPORTS,
    SINGULARITY_MARGIN_RAD,
    TRUNK_DEPTH_M,
    Scenario,
    scenario_from_requirements,
    two_lever_angles,
)


class Device(StrEnum):
    """The assistance devices of chapter 7: ``NURSE`` for severely impaired subjects (trunk,
    forearm and knee supports), ``ROLLATOR`` for moderately impaired ones (a handle)."""

    NURSE = "nurse"
    ROLLATOR = "rollator"


#: The device design problems by device.
DEVICES: dict[Device, type[DeviceDesign]] = {
    Device.NURSE: NurseDesign,
    Device.ROLLATOR: RollatorDesign,
}


__all__ = [
    "CLEARANCE_M",
    "DEFAULT_SOLVER",
    "DEVICES",
    "Device",
    "KNEE_PAD_HALF_HEIGHT_M",
    "LEVER_ARM_MIN_M",
    "NURSE_SUPPORTS",
    "PARAMETER",
    "PHASES",
    "REACH_MARGIN_M",
    "ROLLATOR_ALPHA",
    "ROLLATOR_BETA",
    "ROLLATOR_DELTA",
    "ROLLATOR_GAMMA",
    "ROLLATOR_SUPPORTS",
    "SINGULARITY_MARGIN_RAD",
    "TRANSMISSION_ANGLE_MIN_RAD",
    "TRUNK_DEPTH_M",
    "RollatorResult",
    "ACTUATOR_FORCE_MAX_N",
    "ACTUATOR_HOUSING_M",
    "TABLE_7_3_INITIAL",
    "DesignResult",
    "DeviceDesign",
    "NurseDesign",
    "RollatorDesign",
    "RollatorDevice",
    "rollator_angles",
    "reach_deficit_m",
    "reach_restored_design",
    "actuator_restored_design",
    "Scenario",
    "initial_nurse_design",
    "nurse_angles",
    "scenario_from_requirements",
    "two_lever_angles",
]

"""Stability and gait analysis of motions (thesis Chapter 4, §1.2.1, §5.3).

Ground reference points (CoP, ZMP, CMP, gCOM), the capture point and orbital energies of the
linear inverted pendulum, margins of stability, the foot placement estimator, whole-body COM
and centroidal momentum of a model motion, and gait parameters. The pendulum and ground-point
formulas evaluate numpy arrays and CasADi symbols alike.
"""

from humoc.stability.gait import (
    GaitParameters,
    HeelStrikeEnergy,
    PostImpact,
    Step,
    gait_parameters,
    heel_strike_energies,
    steps_from_events,
    support_phase_energy,
)
from humoc.stability.ground_points import (
    centre_of_pressure,
    centroidal_moment_pivot,
    centroidal_moment_pivot_from_zmp,
    zero_moment_point,
)
from humoc.stability.pendulum import (
    GRAVITY,
    capture_point,
    eigenfrequency,
    foot_placement_estimator,
    ground_projection,
    instantaneous_orbital_energy,
    largest_stable_impulse,
    lipm_trajectory,
    orbital_energy,
)
from humoc.stability.support import contains, convex_hull, margin_of_stability
from humoc.stability.whole_body import (
    CentroidalFunctions,
    com_trajectory,
    differentiate,
    segment_com_trajectories,
    weighted_centre_of_mass,
)

__all__ = [
    "GRAVITY",
    "CentroidalFunctions",
    "GaitParameters",
    "HeelStrikeEnergy",
    "PostImpact",
    "Step",
    "capture_point",
    "centre_of_pressure",
    "centroidal_moment_pivot",
    "centroidal_moment_pivot_from_zmp",
    "com_trajectory",
    "contains",
    "convex_hull",
    "differentiate",
    "eigenfrequency",
    "foot_placement_estimator",
    "gait_parameters",
    "ground_projection",
    "heel_strike_energies",
    "instantaneous_orbital_energy",
    "largest_stable_impulse",
    "lipm_trajectory",
    "margin_of_stability",
    "orbital_energy",
    "segment_com_trajectories",
    "steps_from_events",
    "support_phase_energy",
    "weighted_centre_of_mass",
    "zero_moment_point",
]

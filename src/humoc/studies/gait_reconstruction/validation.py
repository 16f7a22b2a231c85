"""A reconstruction against the force plates, and the stability measures of its motion."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.mocap import Side
from humoc.stability.analysis import analyze_motion, motion_from_model
from humoc.stability.contact import assign_plates, foot_loads

if TYPE_CHECKING:
    from humoc.studies.gait_reconstruction.result import ReconstructionResult

#: A foot counts as carried by its plate where the plate reads more than this [N].
LOADED_N = 20.0


def _assign_plates(functions: ModelFunctions, t, q, plates) -> dict[str, Side]:
    """Plate -> foot, by the IK heel-hallux midpoints (:func:`assign_plates`)."""
    points = np.asarray(functions.marker_positions.map(t.size)(q.T)).reshape(3, t.size, -1)

    def mid(side):
        heel = points[:, :, functions.point_index(f"heel_{side}")]
        toe = points[:, :, functions.point_index(f"hallux_{side}")]
        return (0.5 * (heel + toe)).T

    return assign_plates(plates, {s: mid(s) for s in (Side.RIGHT, Side.LEFT)}, t)


def grf_validation(result: ReconstructionResult, plates) -> dict:
    """Reconstructed against measured ground force per foot and axis (on the nodes where the
    foot's plate reads over ``LOADED_N``): correlation, RMSE [N] and [% body weight], the
    time of the vertical peak, and the centre of pressure RMSE [m].

    Returns ``{"available": False, "reason": ...}`` when the trial has no plates or no plate
    carries a foot during the stride.
    """
    if not plates:
        return {"available": False, "reason": "the trial has no force plates"}
    study = result.study
    assignment = _assign_plates(study.functions, study.ik_time_s, study.ik_q, plates)
    t = result.time_s
    loads = foot_loads(plates, assignment, t)
    model_forces = result.foot_forces_n()
    model_cop = result.foot_centre_of_pressure_m()
    tree = result.study.model.tree
    body_weight = tree.gravity_m_s2 * tree.total_mass_kg
    feet = {}
    for side in (Side.RIGHT, Side.LEFT):
        load = loads.get(side)
        if load is None:
            feet[str(side)] = {"available": False, "reason": "no plate carries this foot"}
            continue
        covered = load.force_n[:, 2] > LOADED_N
        if covered.sum() < 5:
            feet[str(side)] = {
                "available": False,
                "reason": f"the plates carry this foot at {int(covered.sum())} nodes only",
                "plates": list(load.plates),
            }
            continue
        entry = {
            "available": True,
            "plates": list(load.plates),
            "nodes": int(covered.sum()),
            "covered_s": [float(t[covered].min()), float(t[covered].max())],
        }
        for i, axis in enumerate("xyz"):
            measured, model = load.force_n[covered, i], model_forces[side][covered, i]
            rmse = float(np.sqrt(np.mean((model - measured) ** 2)))
            r = (
                float(np.corrcoef(model, measured)[0, 1])
                if np.std(model) > 1e-9 and np.std(measured) > 1e-9
                else float("nan")
            )
            entry[axis] = {"r": r, "rmse_n": rmse, "rmse_bw": rmse / body_weight}
        vertical_model = model_forces[side][:, 2]
        vertical_measured = load.force_n[:, 2]
        entry["z"]["peak_model_s"] = float(t[covered][np.argmax(vertical_model[covered])])
        entry["z"]["peak_measured_s"] = float(t[covered][np.argmax(vertical_measured[covered])])
        entry["z"]["peak_model_n"] = float(vertical_model[covered].max())
        entry["z"]["peak_measured_n"] = float(vertical_measured[covered].max())
        both = covered & np.isfinite(model_cop[side][:, 0])
        cop_measured = load.centre_of_pressure_m
        if both.sum():
            error = model_cop[side][both, :2] - cop_measured[both, :2]
            entry["cop_rmse_m"] = {
                "x": float(np.sqrt(np.mean(error[:, 0] ** 2))),
                "y": float(np.sqrt(np.mean(error[:, 1] ** 2))),
            }
        feet[str(side)] = entry
    return {
        "available": any(v.get("available") for v in feet.values()),
        "body_weight_n": body_weight,
        "plate_assignment": {k: str(v) for k, v in assignment.items()},
        "feet": feet,
        "vertical_r": {k: v["z"]["r"] for k, v in feet.items() if v.get("available")},
        "vertical_rmse_bw": {k: v["z"]["rmse_bw"] for k, v in feet.items() if v.get("available")},
    }


def stability_analysis(result: ReconstructionResult, plates=()):
    """Table 5.5 gait parameters and Table 5.6 residual orbital energies
    (:func:`humoc.stability.analyze_motion`) of the reconstructed motion, sampled at 200 Hz
    and not filtered (it is already smooth), with the reconstructed events."""
    clock, q = result.sampled()
    motion = motion_from_model(
        result.study.model,
        q,
        clock,
        events=result.reconstructed_events(),
        force_plates=tuple(plates),
        source="gait reconstruction",
        cutoff_hz=None,
    )
    return analyze_motion(motion, com_cutoff_hz=None), motion

"""A reconstruction against the force plates, and the stability measures of its motion.

A foot counts as covered by the plates only over **clean strikes**
(:mod:`humoc.mocap.plate_geometry`): each loaded stretch of one of its plates overlapping the
stride is checked with the model's contact points of that foot (heel, metatarsal heads,
hallux) at the IK poses, every one of which must stay within
:data:`~humoc.mocap.plate_geometry.CLEAN_STRIKE_MARGIN_M` of the plate's corners throughout,
while no contact point of the other foot touches the plate (a point touches where it is
within :data:`TOUCH_HEIGHT_M` of its lowest height and moves slower than
:data:`TOUCH_SPEED_M_S` horizontally). The nodes of a strike that is not clean are left out
of the comparison; a foot left with fewer than :data:`MIN_NODES` nodes is reported as not
covered, with the reason and the geometry (how far which point lay outside), not dropped.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.mocap import Side
from humoc.mocap.plate_geometry import check_strike
from humoc.stability.analysis import analyze_motion, motion_from_model
from humoc.stability.contact import assign_plates, foot_loads

if TYPE_CHECKING:
    from humoc.studies.gait_reconstruction.result import ReconstructionResult

#: A foot counts as carried by its plate where the plate reads more than this [N].
LOADED_N = 20.0
#: A foot with fewer covered nodes than this is not compared.
MIN_NODES = 5
#: A contact point touches the ground within this height [m] of its lowest over the IK ...
TOUCH_HEIGHT_M = 0.02
#: ... while moving slower than this horizontally [m/s] (a swinging foot passes faster).
TOUCH_SPEED_M_S = 0.5


def _assign_plates(functions: ModelFunctions, t, q, plates) -> dict[str, Side]:
    """Plate -> foot, by the IK heel-hallux midpoints (:func:`assign_plates`)."""
    points = np.asarray(functions.marker_positions.map(t.size)(q.T)).reshape(3, t.size, -1)

    def mid(side):
        heel = points[:, :, functions.point_index(f"heel_{side}")]
        toe = points[:, :, functions.point_index(f"hallux_{side}")]
        return (0.5 * (heel + toe)).T

    return assign_plates(plates, {s: mid(s) for s in (Side.RIGHT, Side.LEFT)}, t)


def _contact_points(functions: ModelFunctions, tree, q) -> dict[Side, dict[str, np.ndarray]]:
    """Each foot's contact points at the IK poses: side -> name -> (n, 3) [m]."""
    points = np.asarray(functions.marker_positions.map(q.shape[0])(q.T)).reshape(3, q.shape[0], -1)
    feet: dict[Side, dict[str, np.ndarray]] = {Side.RIGHT: {}, Side.LEFT: {}}
    for contact in tree.contact_points:
        for side in feet:
            if contact.name.endswith(f"_{side}"):
                feet[side][contact.name] = points[:, :, functions.point_index(contact.name)].T
    return feet


def _touching(points: np.ndarray, time_s: np.ndarray) -> np.ndarray:
    """(n,) where a point touches the ground (module doc)."""
    height = points[:, 2]
    speed = np.linalg.norm(np.gradient(points[:, :2], time_s, axis=0), axis=1)
    return (height < np.nanmin(height) + TOUCH_HEIGHT_M) & (speed < TOUCH_SPEED_M_S)


def _loaded_stretches(plate, start_s: float, end_s: float) -> list[tuple[float, float]]:
    """The plate's loaded stretches [s] that overlap [start_s, end_s]."""
    loaded = np.concatenate([[False], plate.force_n[:, 2] > LOADED_N, [False]])
    edges = np.flatnonzero(np.diff(loaded.astype(int)))
    stretches = []
    for first, stop in zip(edges[::2], edges[1::2], strict=True):
        a, b = float(plate.time_s[first]), float(plate.time_s[stop - 1])
        if b >= start_s and a <= end_s:
            stretches.append((a, b))
    return stretches


def strike_checks(study, plates, assignment: dict[str, Side], start_s: float, end_s: float):
    """The clean-strike check (module doc) of every loaded stretch of an assigned plate that
    overlaps [start_s, end_s]: a list of dicts with ``plate``, ``foot``, ``loaded_s`` and the
    fields of :class:`humoc.mocap.plate_geometry.StrikeCheck`."""
    t, q = study.ik_time_s, study.ik_q
    feet = _contact_points(study.functions, study.model.tree, q)
    checks = []
    for plate in plates:
        side = assignment.get(plate.name)
        if side is None:
            continue
        other = Side.LEFT if side is Side.RIGHT else Side.RIGHT
        for a, b in _loaded_stretches(plate, start_s, end_s):
            frames = (t >= a) & (t <= b)
            if not frames.any():
                continue
            others = {}
            for name, points in feet[other].items():
                touching = _touching(points, t)[frames]
                others[name] = np.where(touching[:, None], points[frames], np.nan)
            unloaded = [
                (p.corners_m, np.interp(t[frames], p.time_s, p.force_n[:, 2]) < LOADED_N)
                for p in plates
                if p.name != plate.name
            ]
            check = check_strike(
                plate.corners_m,
                {name: points[frames] for name, points in feet[side].items()},
                others,
                np.ones(int(frames.sum()), bool),
                plate.name,
                unloaded_plates=unloaded,
            )
            checks.append(
                {"plate": plate.name, "foot": str(side), "loaded_s": [a, b], **check.to_dict()}
            )
    return checks


def grf_validation(result: ReconstructionResult, plates) -> dict:
    """Reconstructed against measured ground force per foot and axis (on the nodes where the
    foot's plate reads over ``LOADED_N``): correlation, RMSE [N] and [% body weight], the
    time of the vertical peak, and the centre of pressure RMSE [m].

    Only the nodes of clean strikes count (module doc); ``strikes`` lists every strike's
    check, and a foot whose strikes are not clean is ``{"available": False, "reason": ...}``
    with ``z_if_counted`` (its vertical r and RMSE over all its loaded nodes, for reference).

    Returns ``{"available": False, "reason": ...}`` when the trial has no plates or no plate
    carries a foot during the stride.
    """
    if not plates:
        return {"available": False, "reason": "the trial has no force plates"}
    study = result.study
    assignment = _assign_plates(study.functions, study.ik_time_s, study.ik_q, plates)
    t = result.time_s
    loads = foot_loads(plates, assignment, t)
    strikes = strike_checks(study, plates, assignment, float(t[0]), float(t[-1]))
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
        loaded = load.force_n[:, 2] > LOADED_N
        own = [s for s in strikes if s["foot"] == str(side)]
        covered = loaded.copy()
        for strike in own:
            if not strike["clean"]:
                a, b = strike["loaded_s"]
                covered &= ~((t >= a) & (t <= b))
        unclean = [s["reason"] for s in own if not s["clean"]]
        if covered.sum() < MIN_NODES:
            reason = (
                "no clean strike: " + "; ".join(unclean)
                if unclean and loaded.sum() >= MIN_NODES
                else f"the plates carry this foot at {int(loaded.sum())} nodes only"
            )
            feet[str(side)] = {
                "available": False,
                "reason": reason,
                "plates": list(load.plates),
                "strikes": own,
            }
            if loaded.sum() >= MIN_NODES:
                feet[str(side)]["z_if_counted"] = _vertical(
                    model_forces[side][loaded, 2], load.force_n[loaded, 2], body_weight
                )
            continue
        entry = {
            "available": True,
            "plates": list(load.plates),
            "nodes": int(covered.sum()),
            "covered_s": [float(t[covered].min()), float(t[covered].max())],
            "strikes": own,
        }
        if unclean:
            entry["left_out"] = f"{int(loaded.sum() - covered.sum())} nodes: " + "; ".join(unclean)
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


def _vertical(model: np.ndarray, measured: np.ndarray, body_weight: float) -> dict:
    rmse = float(np.sqrt(np.mean((model - measured) ** 2)))
    r = float(np.corrcoef(model, measured)[0, 1]) if np.std(model) > 1e-9 else float("nan")
    return {"r": r, "rmse_n": rmse, "rmse_bw": rmse / body_weight}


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

"""A gait reconstruction for OpenSim: its model as ``model.osim`` and its ground forces as
external loads (``external_loads.mot`` and ``external_loads.xml``, see
:mod:`humoc.mocap.external_loads`).

Each foot's load at a node is the resultant of its contact-point forces: the force
``F = sum_i f_i`` on the foot's body, applied at the foot's centre of pressure ``c`` on the
floor (:meth:`ReconstructionResult.foot_centre_of_pressure_m`; where the foot carries under
20 N, the mean of its contact points of the phase projected on the floor), with the torque
``M = sum_i (p_i - c) x f_i`` about ``c`` (the free moment; its horizontal parts vanish
where every point is on the floor). Applied to the foot's body this is the same force system
as the point forces, so OpenSim's inverse dynamics of the motion with these loads reproduces
humoc's joint torques. The rows are the nodes of ``reconstruction.mot`` (at an impact the
node after it; the impact's impulse is not a force and is not exported).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from humoc.mocap import Side
from humoc.mocap.external_loads import AppliedLoad, write_external_loads
from humoc.model.osim import write_osim

MODEL_FILE = "model.osim"
LOADS_STEM = "external_loads"
_LETTER = {Side.RIGHT: "r", Side.LEFT: "l"}


def unique_nodes(result) -> np.ndarray:
    """Indices of the stacked nodes with distinct times (at an impact the node after it), the
    rows of ``reconstruction.mot``."""
    t = result.time_s
    return np.flatnonzero(np.r_[np.diff(t) > 1e-9, True])


def _point_segment(tree, name: str) -> str:
    for point in (*tree.contact_points, *tree.markers):
        if point.name == name:
            return point.segment
    raise KeyError(name)


def foot_loads(result) -> dict[Side, AppliedLoad]:
    """Each foot's force, centre of pressure and free moment at every stacked node (module
    doc), in the ground frame; the body is the segment of the foot's contact points."""
    functions = result.study.functions
    tree = result.study.model.tree
    cops = result.foot_centre_of_pressure_m()
    parts: dict[Side, list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {s: [] for s in Side}
    bodies = {s: f"foot_{s}" for s in Side}
    start = 0
    for phase in result.solution.phases:
        n = phase.q.shape[1]
        points = np.asarray(functions.marker_positions.map(n)(phase.q)).reshape(3, n, -1)
        for side in Side:
            forces: dict[str, np.ndarray] = {}  # contact point -> (n, 3) force on the foot
            for row, (point, axis) in enumerate(phase.contact_axes):
                if point.endswith(f"_{side}"):
                    force = forces.setdefault(point, np.zeros((n, 3)))
                    force[:, "xyz".index(axis)] += phase.contact_forces[row]
                    bodies[side] = _point_segment(tree, point)
            places = {p: points[:, :, functions.point_index(p)].T for p in forces}
            centre = _fallback_points(places, n)
            cop = cops[side][start : start + n]
            loaded = np.all(np.isfinite(cop), axis=1)
            centre[loaded] = cop[loaded]
            total, torque = np.zeros((n, 3)), np.zeros((n, 3))
            for name, force in forces.items():
                total += force
                torque += np.cross(places[name] - centre, force)
            parts[side].append((total, centre, torque))
        start += n
    return {
        side: AppliedLoad(
            bodies[side], *(np.vstack(block) for block in zip(*parts[side], strict=True))
        )
        for side in Side
    }


def _fallback_points(places: dict, n: int) -> np.ndarray:
    """Where a foot carries too little for a centre of pressure: the mean of its contact points
    projected on the floor (any point will do: the torque is taken about it)."""
    if not places:
        return np.zeros((n, 3))
    mean = np.mean(list(places.values()), axis=0)
    mean[:, 2] = 0.0
    return mean


def write_opensim_files(result, folder: str | Path) -> list[Path]:
    """Write ``model.osim`` (the reconstruction's model, with its contact points as markers)
    and the feet's external loads into ``folder``; returns the paths. A failed solve whose
    last iterate is not finite gets the model only (its loads are undefined)."""
    folder = Path(folder)
    model = result.study.model
    osim = write_osim(model.tree, folder / MODEL_FILE, model.name)
    finite = all(
        np.all(np.isfinite(p.q)) and np.all(np.isfinite(p.contact_forces))
        for p in result.solution.phases
    )
    if not finite:
        return [osim]
    keep = unique_nodes(result)
    feet = foot_loads(result)
    loads = {
        _LETTER[side]: AppliedLoad(
            feet[side].body,
            feet[side].force_n[keep],
            feet[side].point_m[keep],
            feet[side].torque_nm[keep],
        )
        for side in (Side.RIGHT, Side.LEFT)
    }
    mot, xml = write_external_loads(folder, result.time_s[keep], loads, LOADS_STEM)
    return [osim, mot, xml]

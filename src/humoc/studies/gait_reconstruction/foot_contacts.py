"""Where the model's feet touch the floor: contact points moved to the floor and the
metatarsal heads, forefoot hinges fitted to the inverse kinematics, the non-redundant
forefoot axes."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.mocap import Side
from humoc.model import ContactPoint, HumanModel
from humoc.studies.gait_reconstruction.stages import HINGE_OF

#: Bounds of a fitted hinge in the foot frame, relative to the sole point it replaces [m]:
#: along the foot (x) and above the sole (z). The metatarsophalangeal joints lie within a few
#: centimetres of the metatarsal heads' sole points (docs/reconstruction.md); a fit outside
#: (a foot rolling on its toe tips, an IK whose foot never rolls) is clipped to these, and the
#: fit says so.
HINGE_X_RANGE_M = (-0.04, 0.05)
HINGE_Z_RANGE_M = (0.0, 0.06)


def fit_contact_points(
    model: HumanModel, q: np.ndarray, time_s: np.ndarray, windows: dict[Side, tuple]
) -> tuple[HumanModel, dict[str, float]]:
    """Move every foot contact point along its foot's z axis by its median height over that
    foot's flat-foot window (a (start, end) time range), so the floor is z = 0.

    Returns the new model and the shift of each point [m] (positive: moved up).
    """
    functions = ModelFunctions(model)
    n = len(time_s)
    positions = np.asarray(functions.marker_positions.map(n)(q.T)).reshape(3, n, -1)
    shifts = {}
    replaced = []
    for point in model.tree.contact_points:
        side = next((s for s in Side if point.name.endswith(f"_{s}")), None)
        window = windows.get(side)
        if window is None:
            replaced.append(point)
            continue
        inside = (time_s >= window[0]) & (time_s <= window[1])
        z = positions[2, inside, functions.point_index(point.name)]
        height = float(np.median(z)) if z.size else 0.0
        shifts[point.name] = -height
        x, y, pz = point.position
        replaced.append(dataclasses.replace(point, position=(x, y, pz - height)))
    tree = dataclasses.replace(model.tree, contact_points=tuple(replaced))
    return dataclasses.replace(model, tree=tree), shifts


def hallux_at_metatarsals(model: HumanModel) -> HumanModel:
    """The model with each hallux contact point moved back to the Meta5 point's distance
    along the foot (the first metatarsal head), keeping its lateral place: the rigid foot then
    rolls about the metatarsal heads as the recorded foot does, not about the toe tip."""
    points = {p.name: p for p in model.tree.contact_points}
    replaced = []
    for point in model.tree.contact_points:
        side = point.name.rsplit("_", 1)[-1]
        if point.name.startswith("hallux_") and f"meta5_{side}" in points:
            x = points[f"meta5_{side}"].position[0]
            point = dataclasses.replace(point, position=(x, *point.position[1:]))
        replaced.append(point)
    tree = dataclasses.replace(model.tree, contact_points=tuple(replaced))
    return dataclasses.replace(model, tree=tree)


def still_point(rotations: np.ndarray, origins: np.ndarray, windows: np.ndarray, y: float):
    """The point p = (x, y, z) of a body, y given, that stays most still in each of several
    windows: least squares of R_k p + o_k - c_w(k) over the frames k, with one place c_w on
    the ground per window w (the body is elsewhere in each).

    Args:
        rotations, origins: the body frame in the ground frame at the frames, (k, 3, 3), (k, 3).
        windows: (k,) integer window index of each frame, 0 .. W-1.
        y: the point's y in the body frame [m].

    Returns:
        x, z [m] and the places c, (W, 3) [m].
    """
    k = rotations.shape[0]
    count = int(windows.max()) + 1
    a = np.zeros((k, 3, 2 + 3 * count))
    a[:, :, :2] = rotations[:, :, [0, 2]]
    for w in range(count):
        a[windows == w, :, 2 + 3 * w : 5 + 3 * w] = -np.eye(3)
    b = -(origins + rotations[:, :, 1] * y)
    solution = np.linalg.lstsq(a.reshape(3 * k, -1), b.reshape(-1), rcond=None)[0]
    return float(solution[0]), float(solution[1]), solution[2:].reshape(count, 3)


def fit_forefoot_hinges(
    model: HumanModel,
    q: np.ndarray,
    time_s: np.ndarray,
    windows: dict[Side, Sequence[tuple[float, float]]],
    flat_windows: dict[Side, tuple[float, float]],
) -> tuple[HumanModel, dict[str, dict]]:
    """Add to each foot the points ``mtp1_{side}`` and ``mtp5_{side}`` about which its
    inverse kinematics turns between heel off and toe off (``windows``: the forefoot
    intervals of that foot, (start, end) [s]).

    Each is the :func:`still_point` of the foot over the frames of its windows, with y at the
    hallux's, resp. Meta5's: the foot's hinge line where it is most nearly still. Its x and z
    are clipped to ``HINGE_X_RANGE_M`` and ``HINGE_Z_RANGE_M`` relative to the sole point.

    Returns the model with the points added and, per point: ``position_m`` (foot frame),
    ``offset_from_sole_m`` (from the sole point it replaces), ``spread_m`` (RMS distance of
    the point from its window's place over the frames), ``ground_height_m`` (its median
    height over ``flat_windows``: where it stands when the foot is flat), ``clipped`` and
    ``frames``.
    """
    functions = ModelFunctions(model)
    segments = [seg.name for seg in model.tree.segments]
    points = {p.name: p for p in model.tree.contact_points}
    n = len(time_s)
    frames = np.asarray(functions.segment_frames.map(n)(q.T)).reshape(len(segments), 4, n, 4)
    added, report = [], {}
    for side in (Side.RIGHT, Side.LEFT):
        if f"heel_{side}" not in points or not windows.get(side):
            continue
        segment = points[f"heel_{side}"].segment
        frame = frames[segments.index(segment)]  # (4, n, 4): rows, frame, columns
        index = np.full(n, -1)
        for w, (start, end) in enumerate(windows[side]):
            index[(time_s >= start) & (time_s <= end)] = w
        inside = index >= 0
        _, index = np.unique(index[inside], return_inverse=True)  # windows with frames
        rotation = np.moveaxis(frame[:3, inside, :3], 1, 0)  # (k, 3, 3)
        origin = frame[:3, inside, 3].T  # (k, 3)
        flat = (time_s >= flat_windows[side][0]) & (time_s <= flat_windows[side][1])
        for sole, hinge in HINGE_OF.items():
            base = np.array(points[f"{sole}_{side}"].position)
            if not inside.any():  # no IK frame in the intervals: the hinge is the sole point
                fitted_x, fitted_z, places = base[0], base[2], np.zeros((0, 3))
            else:
                fitted_x, fitted_z, places = still_point(rotation, origin, index, base[1])
            x = float(np.clip(fitted_x, *(base[0] + np.array(HINGE_X_RANGE_M))))
            z = float(np.clip(fitted_z, *(base[2] + np.array(HINGE_Z_RANGE_M))))
            clipped = abs(x - fitted_x) > 1e-12 or abs(z - fitted_z) > 1e-12
            position = np.array([x, base[1], z])
            world = np.einsum("kij,j->ki", rotation, position) + origin
            if clipped:  # the best places of the clipped point: its mean in each window
                places = np.array([world[index == w].mean(0) for w in range(len(places))])
            spread = (
                float(np.sqrt(np.mean(np.sum((world - places[index]) ** 2, axis=1))))
                if inside.any()
                else float("nan")
            )
            flat_world = (
                np.einsum("ijk,k->ji", frame[:3, flat, :3], position) + frame[:3, flat, 3].T
            )
            name = f"{hinge}_{side}"
            added.append(ContactPoint(name, segment, tuple(position)))
            report[name] = {
                "position_m": position.tolist(),
                "offset_from_sole_m": (position - base).tolist(),
                "spread_m": spread,
                "ground_height_m": float(np.median(flat_world[:, 2])) if flat.any() else 0.0,
                "clipped": bool(clipped),
                "frames": int(rotation.shape[0]),
            }
    tree = dataclasses.replace(
        model.tree, contact_points=tuple(model.tree.contact_points) + tuple(added)
    )
    return dataclasses.replace(model, tree=tree), report


def forefoot_contact_axes(
    functions: ModelFunctions, side: Side, medial: str = "hallux", lateral: str = "meta5"
) -> tuple[tuple[str, str], ...]:
    """The non-redundant forefoot set: the medial point (hallux) x y z and the lateral one
    (Meta5) z plus the horizontal axis that best stops the foot turning about the medial
    point (the one most perpendicular to the line between them at q = 0)."""
    q = np.zeros(functions.nq)
    d = (
        np.asarray(functions.point_position(q, f"{lateral}_{side}")).ravel()
        - np.asarray(functions.point_position(q, f"{medial}_{side}")).ravel()
    )
    axis = "x" if abs(d[1]) > abs(d[0]) else "y"
    return ((medial, "xyz"), (lateral, "".join(sorted(axis + "z"))))

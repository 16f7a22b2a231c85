"""Where the foot touches the floor at heel strike: a heel-strike point behind the heel point,
fitted to the inverse kinematics.

The model's heel point lies on the sole below the ankle. A foot landing dorsiflexed touches
the floor first at the back of the heel and rolls onto the sole; a point below the ankle is
then still above the floor at the plate's heel strike and slides forward while the foot
lowers (docs/reconstruction.md, "Why walks deviate from IK"). With ``heel_contact="fitted"``
the heel stage (heel strike to foot flat) stands on ``heelstrike_{side}`` instead: the point
on the sole line behind the heel point that stays most still over the foot's heel stages; at
foot flat the heel point takes the load over, as the hinges take the sole points' at heel off.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from enum import StrEnum

import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.mocap import GaitEvent, Side
from humoc.model import ContactPoint, HumanModel
from humoc.studies.gait_reconstruction.events import _other

#: Bounds of the heel-strike point along the foot (x), relative to the heel point [m]: from
#: the back of the calcaneus (about 6 cm behind the ankle centre, the heel marker's place on
#: the Plug-in-Gait and Rajagopal models) to the heel point itself.
HEEL_STRIKE_X_RANGE_M = (-0.06, 0.0)

#: The point that takes the heel-strike point's load at foot flat (its force need not vanish
#: there: the foot's load passes on, as a sole point's passes to its hinge at heel off).
TAKES_LOAD_OF_HEEL_STRIKE = {"heelstrike": "heel"}


class HeelContact(StrEnum):
    """How the foot stands between heel strike and foot flat (``ReconstructionSettings.
    heel_contact``): ``"ankle"`` on the heel point below the ankle (the thesis's); ``"fitted"``
    on the heel-strike point of :func:`fit_heel_strike_points`."""

    ANKLE = "ankle"
    FITTED = "fitted"


def heel_windows(
    stride_event_sets: Sequence[dict[str, GaitEvent]], stride_contact_times: Sequence[dict]
) -> dict[Side, list[tuple[float, float]]]:
    """Each foot's intervals from heel strike to foot flat within the strides [s]."""
    out: dict[Side, list[tuple[float, float]]] = {Side.RIGHT: [], Side.LEFT: []}
    for events, times in zip(stride_event_sets, stride_contact_times, strict=True):
        a = events["toe_off_A"].side
        out[a].append((events["heel_strike_A"].time_s, times["foot_flat_A"]))
        out[_other(a)].append((events["heel_strike_B"].time_s, times["foot_flat_B"]))
    return out


def still_point_along(
    rotations: np.ndarray, origins: np.ndarray, windows: np.ndarray, base: np.ndarray
) -> tuple[float, np.ndarray]:
    """The point p = base + x e_x of a body (x along its x axis) that stays most still in each
    of several windows: least squares of R_k p + o_k - c_w(k) over the frames k, one place
    c_w per window.

    Args:
        rotations, origins: the body frame in the ground frame, (k, 3, 3), (k, 3).
        windows: (k,) window index of each frame, 0 .. W-1.
        base: (3,) the line's point in the body frame [m].

    Returns:
        x [m] and the places c, (W, 3) [m].
    """
    k = rotations.shape[0]
    count = int(windows.max()) + 1
    a = np.zeros((k, 3, 1 + 3 * count))
    a[:, :, 0] = rotations[:, :, 0]
    for w in range(count):
        a[windows == w, :, 1 + 3 * w : 4 + 3 * w] = -np.eye(3)
    b = -(np.einsum("kij,j->ki", rotations, base) + origins)
    solution = np.linalg.lstsq(a.reshape(3 * k, -1), b.reshape(-1), rcond=None)[0]
    return float(solution[0]), solution[1:].reshape(count, 3)


def fit_heel_strike_points(
    model: HumanModel,
    q: np.ndarray,
    time_s: np.ndarray,
    windows: dict[Side, Sequence[tuple[float, float]]],
) -> tuple[HumanModel, dict[str, dict]]:
    """Add ``heelstrike_{side}`` to each foot with a heel point and windows: the
    :func:`still_point_along` the foot's x axis through its heel point over the frames of its
    ``windows`` (heel strike to foot flat, (start, end) [s]), x clipped to
    ``HEEL_STRIKE_X_RANGE_M``; without IK frames in the windows, the heel point's place.

    Returns the model with the points added and, per point: ``position_m`` (foot frame),
    ``offset_from_heel_m`` (x), ``height_at_strike_m`` and ``heel_height_at_strike_m`` (the
    point's and the heel point's IK heights at each window's first frame, the worst),
    ``moves_m`` and ``heel_moves_m`` (the largest distance of each from its place at the
    window's first frame), ``clipped`` and ``frames``.
    """
    functions = ModelFunctions(model)
    segments = [seg.name for seg in model.tree.segments]
    points = {p.name: p for p in model.tree.contact_points}
    n = len(time_s)
    frames = np.asarray(functions.segment_frames.map(n)(np.asarray(q).T))
    frames = frames.reshape(len(segments), 4, n, 4)
    added, report = [], {}
    for side in (Side.RIGHT, Side.LEFT):
        heel = points.get(f"heel_{side}")
        if heel is None or not windows.get(side):
            continue
        frame = frames[segments.index(heel.segment)]
        index = np.full(n, -1)
        for w, (start, end) in enumerate(windows[side]):
            index[(time_s >= start) & (time_s <= end)] = w
        inside = index >= 0
        base = np.array(heel.position)
        if inside.any():
            _, index = np.unique(index[inside], return_inverse=True)
            rotation = np.moveaxis(frame[:3, inside, :3], 1, 0)
            origin = frame[:3, inside, 3].T
            fitted, _ = still_point_along(rotation, origin, index, base)
        else:
            fitted = 0.0
        x = float(np.clip(fitted, *HEEL_STRIKE_X_RANGE_M))
        position = base + np.array([x, 0.0, 0.0])
        entry = {
            "position_m": position.tolist(),
            "offset_from_heel_m": x,
            "clipped": bool(abs(x - fitted) > 1e-12),
            "frames": int(inside.sum()),
        }
        if inside.any():
            for key, p in (("", position), ("heel_", base)):
                world = np.einsum("kij,j->ki", rotation, p) + origin
                first = np.array([np.flatnonzero(index == w)[0] for w in range(index.max() + 1)])
                moved = np.linalg.norm(world - world[first][index], axis=1)
                entry[f"{key}height_at_strike_m"] = float(world[first, 2].max())
                entry[f"{key}moves_m"] = float(moved.max())
        name = f"heelstrike_{side}"
        added.append(ContactPoint(name, heel.segment, tuple(position)))
        report[name] = entry
    tree = dataclasses.replace(
        model.tree, contact_points=tuple(model.tree.contact_points) + tuple(added)
    )
    return dataclasses.replace(model, tree=tree), report

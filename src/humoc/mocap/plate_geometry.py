"""Where points lie relative to a force plate's top surface, and whether a plate strike is clean.

A plate's outline is its four ``ForcePlateRecord.corners_m`` (the C3D ``FORCE_PLATFORM:CORNERS``)
projected on the ground: a convex quadrilateral in either winding order. The signed distance of
a ground point to it is the Euclidean distance to its nearest edge, positive outside the
outline and negative inside.

A **clean strike** (the gait-lab rule for counting a plate's force as one foot's) is a stance
in which every contact point of that foot stays within :data:`CLEAN_STRIKE_MARGIN_M` of the
plate's outline throughout the plate's loaded frames, and no point of the other foot, while that
foot is in stance, lies more than the margin inside the outline. The margin allows for the
markers' or the model's contact points' placement on the skin and shoe, not for a foot that
is really partly off. A point beyond the outline that lies on another plate (within the
margin of its outline) while that plate reads less than the contact threshold loses no load
there, so it does not count against the strike (plates laid edge to edge); those frames are
counted in ``StrikeCheck.on_unloaded_plate``.

Units SI; ground z = 0; only x and y of points and corners are used.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: A foot's contact point may lie this far [m] outside a plate's outline in a clean strike.
CLEAN_STRIKE_MARGIN_M = 0.015


def has_outline(corners_m: np.ndarray) -> bool:
    """Whether the plate's four corners are known (a .mot's plates have none)."""
    corners = np.asarray(corners_m, dtype=float)
    return corners.shape == (4, 3) and bool(np.isfinite(corners[:, :2]).all())


def signed_distance_to_plate(points_m: np.ndarray, corners_m: np.ndarray) -> np.ndarray:
    """Signed horizontal distance [m] of points (..., 2 or 3) to the plate outline
    (module doc): positive outside, negative inside; NaN where a point is NaN.

    Raises:
        ValueError: the corners are not four finite points.
    """
    if not has_outline(corners_m):
        raise ValueError("the plate's corners are not four finite points")
    corners = np.asarray(corners_m, dtype=float)[:, :2]
    points = np.asarray(points_m, dtype=float)[..., :2]
    start = corners
    end = np.roll(corners, -1, axis=0)
    edge = end - start  # (4, 2)
    relative = points[..., None, :] - start  # (..., 4, 2)
    along = np.clip(
        np.sum(relative * edge, axis=-1) / np.sum(edge * edge, axis=-1), 0.0, 1.0
    )  # (..., 4)
    nearest = start + along[..., None] * edge
    distance = np.linalg.norm(points[..., None, :] - nearest, axis=-1).min(axis=-1)
    cross = edge[:, 0] * relative[..., 1] - edge[:, 1] * relative[..., 0]  # (..., 4)
    inside = np.all(cross >= 0, axis=-1) | np.all(cross <= 0, axis=-1)
    signed = np.where(inside, -distance, distance)
    return np.where(np.isfinite(points).all(axis=-1), signed, np.nan)


@dataclass(frozen=True)
class StrikeCheck:
    """Whether one foot's stance on one plate is a clean strike (module doc).

    Attributes:
        clean: every check passed (True also where a check could not be made: see ``checked``).
        checked: the plate has corners and the foot's points were seen in the loaded frames.
        farthest_outside_m: the largest signed distance of the foot's points to the outline
            over the loaded frames [m] (negative: all inside by at least that much); NaN
            where not checked.
        farthest_point: the name of that point.
        other_foot_inside_m: the deepest any point of the other foot, in its stance, lay
            inside the outline [m] (positive inside); NaN where the other foot was not in
            stance or not seen.
        reason: why the strike is not clean, else None.
        on_unloaded_plate: point-frames beyond the outline excused because they lay on
            another plate that carried no load then (module doc).
    """

    clean: bool
    checked: bool
    farthest_outside_m: float
    farthest_point: str | None
    other_foot_inside_m: float
    reason: str | None
    on_unloaded_plate: int = 0

    def to_dict(self) -> dict:
        return {
            "clean": self.clean,
            "checked": self.checked,
            "farthest_outside_m": _finite(self.farthest_outside_m),
            "farthest_point": self.farthest_point,
            "other_foot_inside_m": _finite(self.other_foot_inside_m),
            "reason": self.reason,
            "on_unloaded_plate": self.on_unloaded_plate,
        }


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def check_strike(
    corners_m: np.ndarray,
    foot_points_m: dict[str, np.ndarray],
    other_points_m: dict[str, np.ndarray],
    other_in_stance: np.ndarray,
    plate: str = "the plate",
    margin_m: float = CLEAN_STRIKE_MARGIN_M,
    unloaded_plates: Sequence[tuple[np.ndarray, np.ndarray]] = (),
) -> StrikeCheck:
    """The clean-strike check of one stance (module doc).

    Args:
        corners_m: the plate's (4, 3) corners.
        foot_points_m: name -> (n, 3) positions of the loaded foot's contact points at the
            plate's loaded frames (e.g. heel, metatarsal heads and toe).
        other_points_m: the same for the other foot.
        other_in_stance: (n,) whether the other foot is in stance at those frames.
        plate: the plate's name, for the reason.
        unloaded_plates: the other plates as ``(corners_m, unloaded)``, ``unloaded`` (n,)
            whether that plate reads under the contact threshold at those frames.
    """
    if not has_outline(corners_m) or not foot_points_m:
        return StrikeCheck(True, False, np.nan, None, np.nan, None)
    farthest, farthest_point, excused = -np.inf, None, 0
    for name, points in foot_points_m.items():
        distance = signed_distance_to_plate(points, corners_m)
        for corners, unloaded in unloaded_plates:
            if not has_outline(corners):
                continue
            there = (distance > margin_m) & np.asarray(unloaded, bool)
            there &= signed_distance_to_plate(points, corners) <= margin_m
            excused += int(there.sum())
            distance = np.where(there, np.nan, distance)
        if np.isfinite(distance).any() and np.nanmax(distance) > farthest:
            farthest, farthest_point = float(np.nanmax(distance)), name
    if farthest_point is None:
        return StrikeCheck(True, False, np.nan, None, np.nan, None)
    deepest = np.nan
    stance = np.asarray(other_in_stance, dtype=bool)
    if stance.any():
        for points in other_points_m.values():
            distance = signed_distance_to_plate(points[stance], corners_m)
            if np.isfinite(distance).any():
                depth = float(-np.nanmin(distance))
                deepest = depth if not np.isfinite(deepest) else max(deepest, depth)
    reason = None
    if farthest > margin_m:
        reason = (
            f"foot partly off {plate}: its {farthest_point} lay {100 * farthest:.1f} cm outside "
            f"the plate's corners (margin {100 * margin_m:.1f} cm)"
        )
    elif np.isfinite(deepest) and deepest > margin_m:
        reason = (
            f"the other foot was on {plate} during this stance ({100 * deepest:.1f} cm inside "
            "its corners)"
        )
    return StrikeCheck(reason is None, True, farthest, farthest_point, deepest, reason, excused)

"""Point trajectories of a model motion for the report's stick-figure player.

The figure of any :class:`humoc.model.HumanModel` is built from its tree: every segment
origin (the joint centres), an edge from each parent's origin to its child's, the contact
points (edges to their segment's origin and around each foot), and for segments with no
child the farthest landmark (or Plug-in-Gait marker) as the segment's end (the vertex, the
fingers). Positions come from :class:`humoc.dynamics.ModelFunctions` in the ground frame [m].
"""

from __future__ import annotations

import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.model import HumanModel

#: At most this many frames are embedded (longer motions are subsampled).
MAX_FRAMES = 400
_MIN_OFFSET_M = 0.03
_COLOURS = {"left": "#2a9d3a", "right": "#d03030"}
_CENTRE_COLOUR = "#2d3d66"


def _colour(name: str) -> str:
    for side, colour in _COLOURS.items():
        if name.endswith(side) or f"_{side}_" in name:
            return colour
    return _CENTRE_COLOUR


def _figure_points(model: HumanModel):
    """(segment origins, [(point name, segment)] extras, edges as name pairs)."""
    tree = model.tree
    children = {s.name: [c for c in tree.segments if c.parent == s.name] for s in tree.segments}
    edges = [(s.parent, s.name) for s in tree.segments if s.parent is not None]
    extras = []
    by_segment: dict[str, list[str]] = {}
    for contact in tree.contact_points:
        extras.append(contact.name)
        by_segment.setdefault(contact.segment, []).append(contact.name)
        edges.append((contact.segment, contact.name))
    for names in by_segment.values():
        edges += [(a, b) for a, b in zip(names, names[1:] + names[:1], strict=True) if a != b]
    for segment in tree.segments:
        if children[segment.name]:
            continue
        candidates = [m for m in tree.markers if m.segment == segment.name]
        landmarks = [m for m in candidates if m.group == "landmark"] or candidates
        if not landmarks:
            continue
        far = max(landmarks, key=lambda m: np.linalg.norm(m.position))
        if np.linalg.norm(far.position) > _MIN_OFFSET_M and far.name not in extras:
            extras.append(far.name)
            edges.append((segment.name, far.name))
    return [s.name for s in tree.segments], extras, edges


def stick_figure(model: HumanModel, time_s: np.ndarray, q: np.ndarray) -> dict:
    """Player data (``player.js``) of ``q`` (n, nq) at ``time_s`` (n,) [s]."""
    time_s = np.asarray(time_s, dtype=float)
    q = np.asarray(q, dtype=float)
    keep = np.arange(0, time_s.size, max(1, int(np.ceil(time_s.size / MAX_FRAMES))))
    time_s, q = time_s[keep], q[keep]
    valid = np.isfinite(q).all(axis=1)
    functions = ModelFunctions(model)
    segments, extras, edges = _figure_points(model)
    names = segments + extras
    n = time_s.size
    frames = np.full((n, len(names), 3), np.nan)
    if valid.any():
        qv = q[valid]
        origins = np.asarray(functions.segment_frames.map(qv.shape[0])(qv.T))
        origins = origins.reshape(len(segments), 4, qv.shape[0], 4)[:, :3, :, 3]  # (s, 3, n)
        frames[valid, : len(segments)] = np.transpose(origins, (2, 0, 1))
        points = np.asarray(functions.marker_positions.map(qv.shape[0])(qv.T))
        points = points.reshape(3, -1, qv.shape[0], order="F")
        columns = [functions.point_index(name) for name in extras]
        frames[valid, len(segments) :] = np.transpose(points[:, columns, :], (2, 1, 0))
    index = {name: i for i, name in enumerate(names)}
    return {
        "time": time_s.round(4),
        "names": names,
        "frames": frames.reshape(n, -1).round(4),
        "edges": [[index[a], index[b]] for a, b in edges],
        "colours": [_colour(name) for name in names],
        "extra": None,
    }


def with_markers(data: dict, labels, time_s: np.ndarray, positions_m: np.ndarray) -> dict:
    """Add measured markers (n_frames, m, 3) at ``time_s``, matched to the nearest frame."""
    time_s = np.asarray(time_s, dtype=float)
    frames = np.asarray(data["time"], dtype=float)
    nearest = np.clip(np.searchsorted(time_s, frames), 0, time_s.size - 1)
    closer = np.abs(time_s[np.maximum(nearest - 1, 0)] - frames) < np.abs(time_s[nearest] - frames)
    nearest = np.where(closer, np.maximum(nearest - 1, 0), nearest)
    picked = np.asarray(positions_m, dtype=float)[nearest]
    far = np.abs(time_s[nearest] - frames) > 0.02
    picked[far] = np.nan
    return {
        **data,
        "extra": {
            "names": list(labels),
            "frames": picked.reshape(frames.size, -1).round(4),
            "colour": "#e08a00",
        },
    }


def marker_cloud(labels, time_s: np.ndarray, positions_m: np.ndarray) -> dict:
    """Player data of measured markers alone (n_frames, m, 3) [m]: dots, no edges; labels
    starting with L/R (Plug-in-Gait) coloured as left/right."""
    time_s = np.asarray(time_s, dtype=float)
    keep = np.arange(0, time_s.size, max(1, int(np.ceil(time_s.size / MAX_FRAMES))))
    positions = np.asarray(positions_m, dtype=float)[keep]
    colours = [
        _COLOURS["left"]
        if label[:1] == "L"
        else _COLOURS["right"]
        if label[:1] == "R"
        else _CENTRE_COLOUR
        for label in labels
    ]
    return {
        "time": time_s[keep].round(4),
        "names": list(labels),
        "frames": positions.reshape(keep.size, -1).round(4),
        "edges": [],
        "colours": colours,
        "extra": None,
    }

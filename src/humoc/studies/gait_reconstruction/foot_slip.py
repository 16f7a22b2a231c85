"""How far the inverse kinematics' feet move where the reconstruction holds them still.

In every stage a contact point is fixed on the floor along its constrained axes (it keeps
the place it had when it touched down until it leaves). Where the IK moves that point during
the stage (skin on the foot sliding over the bones, few foot markers, a foot scaled without a
static trial, a plate event off the foot's real contact), no rigid-contact motion can follow
the IK there, and the fit bends the ankle and knee instead. :func:`contact_slip` measures
that motion per contact span, before any solve (docs/reconstruction.md, "Why walks deviate
from IK").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.studies.gait_reconstruction.stages import Stage


@dataclass(frozen=True)
class ContactSpan:
    """A foot point in contact over consecutive stages, and how far the IK moves it there.

    Attributes:
        point: the contact point (``heel_r``, ``mtp1_l``, ...).
        stages: the names of the stages it is in contact in.
        start_s, end_s: the span's initial times [s] on the trial's clock.
        axes: the ground axes constrained in at least one of those stages.
        frames: IK frames inside the span.
        excursion_m: per constrained axis, max - min of the IK point's coordinate [m].
        horizontal_m: the largest horizontal distance [m] of the IK point from its place at
            the span's first frame, over the constrained horizontal axes (0 if none).
        vertical_m: the largest |z - z_first| [m] if z is constrained, else 0.
    """

    point: str
    stages: tuple[str, ...]
    start_s: float
    end_s: float
    axes: str
    frames: int
    excursion_m: dict
    horizontal_m: float
    vertical_m: float

    def as_dict(self) -> dict:
        return {
            "point": self.point,
            "stages": list(self.stages),
            "start_s": self.start_s,
            "end_s": self.end_s,
            "axes": self.axes,
            "frames": self.frames,
            "excursion_m": dict(self.excursion_m),
            "horizontal_m": self.horizontal_m,
            "vertical_m": self.vertical_m,
        }


def contact_spans(stages: Sequence[Stage]) -> list[tuple[str, list[Stage], str]]:
    """The runs of consecutive stages in which each point is in contact: (point, stages,
    axes constrained in any of them), in order of their first stage."""
    runs: list[tuple[str, list[Stage], set]] = []
    open_runs: dict[str, tuple[str, list[Stage], set]] = {}
    for stage in stages:
        touching = {c.point: c.axes for c in stage.contacts()}
        for point in list(open_runs):
            if point not in touching:
                del open_runs[point]
        for point, axes in touching.items():
            if point in open_runs:
                open_runs[point][1].append(stage)
                open_runs[point][2].update(axes)
            else:
                run = (point, [stage], set(axes))
                open_runs[point] = run
                runs.append(run)
    return [(p, s, "".join(sorted(a))) for p, s, a in runs]


def contact_slip(
    functions: ModelFunctions, time_s: np.ndarray, q: np.ndarray, stages: Sequence[Stage]
) -> list[ContactSpan]:
    """The IK motion of every contact point over its :func:`contact_spans` (q: (n, nq) at
    ``time_s`` [s]; frames inside [first stage start, last stage end])."""
    time_s = np.asarray(time_s, dtype=float)
    n = time_s.size
    positions = np.asarray(functions.marker_positions.map(n)(np.asarray(q).T)).reshape(3, n, -1)
    out = []
    for point, run, axes in contact_spans(stages):
        start, end = run[0].start_s, run[-1].end_s
        inside = (time_s >= start) & (time_s <= end)
        p = positions[:, inside, functions.point_index(point)]  # (3, k)
        if p.shape[1] == 0:
            excursion, horizontal, vertical = {a: 0.0 for a in axes}, 0.0, 0.0
        else:
            excursion = {a: float(np.ptp(p["xyz".index(a)])) for a in axes}
            rows = [i for i, a in enumerate("xy") if a in axes]
            moved = p - p[:, :1]
            horizontal = float(np.sqrt((moved[rows] ** 2).sum(0)).max()) if rows else 0.0
            vertical = float(np.abs(moved[2]).max()) if "z" in axes else 0.0
        out.append(
            ContactSpan(
                point,
                tuple(s.name for s in run),
                float(start),
                float(end),
                axes,
                int(inside.sum()),
                excursion,
                horizontal,
                vertical,
            )
        )
    return out


def slip_summary(spans: Sequence[ContactSpan]) -> dict:
    """Per foot point kind and side, the largest horizontal and vertical IK motion [m] over
    its spans; ``worst_horizontal_m``/``worst_vertical_m`` over all."""
    points: dict[str, dict] = {}
    for span in spans:
        entry = points.setdefault(span.point, {"horizontal_m": 0.0, "vertical_m": 0.0})
        entry["horizontal_m"] = max(entry["horizontal_m"], span.horizontal_m)
        entry["vertical_m"] = max(entry["vertical_m"], span.vertical_m)
    return {
        "points": points,
        "worst_horizontal_m": max((v["horizontal_m"] for v in points.values()), default=0.0),
        "worst_vertical_m": max((v["vertical_m"] for v in points.values()), default=0.0),
    }


def slip_line(spans: Sequence[ContactSpan]) -> str:
    """One console line: the contact spans with the largest horizontal and vertical IK
    motion [cm], with their points and times."""
    if not spans:
        return "IK feet: no contact span in the stride"
    horizontal = max(spans, key=lambda s: s.horizontal_m)
    vertical = max(spans, key=lambda s: s.vertical_m)
    return (
        "IK feet where the stages hold them still: up to "
        f"{100 * horizontal.horizontal_m:.1f} cm horizontally ({horizontal.point}, "
        f"{horizontal.start_s:.3f}-{horizontal.end_s:.3f} s) and "
        f"{100 * vertical.vertical_m:.1f} cm vertically ({vertical.point}, "
        f"{vertical.start_s:.3f}-{vertical.end_s:.3f} s)"
    )

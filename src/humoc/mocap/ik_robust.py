"""Robust handling of bad markers in inverse kinematics: a robust loss, persistent outliers,
joints held at a bound.

A marker that is mislabelled, swapped or came off sits far from where the model puts it. A
least-squares fit then bends the segments around it to share the error out, and every joint
angle near it is wrong. :class:`RobustSettings` makes :meth:`InverseKinematics.solve
<humoc.mocap.inverse_kinematics.InverseKinematics.solve>` do two things:

1. **A robust loss**, by iteratively reweighted least squares inside the Levenberg-Marquardt
   loop: marker ``i`` of frame ``k`` enters with weight ``w_i * rho'(r_i)`` where ``r_i`` is
   its residual distance, ``rho'`` the weight function of the loss (:func:`robust_weights`)
   at scale ``c``: Cauchy ``1 / (1 + (r/c)^2)`` (the default), Huber ``min(1, c / r)``.
   The weights of frame ``k`` come from the residuals of frame ``k - 1`` (the motion is
   smooth at capture rates); a frame whose own residuals then call for weights far from
   those is solved once more with them, and the first frame is reweighted until its weights
   settle.
2. **A second pass without persistent outliers**: a marker whose residual stays beyond
   ``drop_threshold_m`` in at least ``drop_fraction`` of the frames it is present is dropped
   (weight 0) and the trial solved again, so that it cannot pull the fit at all. A marker is
   not dropped where that would leave the pelvis with fewer than three markers or a leg
   segment with none; it then stays in, down-weighted by the loss, and is reported.

Every dropped or down-weighted marker is named, with its residual, in
:class:`RobustReport`; :func:`bound_warnings` names the DoFs at a bound in more than a
fraction of the frames (a sign of a marker the model cannot follow, or of bounds too tight
for the motion).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from humoc.errors import InputError


class RobustLoss(StrEnum):
    """Loss on each marker's residual distance."""

    #: Plain least squares (every marker weight 1).
    SQUARED = "squared"
    #: Quadratic up to the scale, linear beyond: weight ``min(1, c / r)``.
    HUBER = "huber"
    #: ``log(1 + (r/c)^2)``: weight ``1 / (1 + (r/c)^2)``, far outliers count almost nothing.
    CAUCHY = "cauchy"


@dataclass(frozen=True)
class RobustSettings:
    """How inverse kinematics treats markers far from the model.

    Attributes:
        loss: the robust loss (:class:`RobustLoss`).
        scale_m: its scale ``c`` [m]: residuals well below it count as in least squares.
        drop_threshold_m: a marker beyond this residual [m] ...
        drop_fraction: ... in at least this fraction of its frames is dropped.
        down_weight_report: markers weighted below 0.5 by the loss in more than this fraction
            of their frames are reported as down-weighted.
        max_rounds: passes of dropping and solving again, at most.
    """

    loss: RobustLoss = RobustLoss.CAUCHY
    scale_m: float = 0.03
    drop_threshold_m: float = 0.05
    drop_fraction: float = 0.5
    down_weight_report: float = 0.1
    max_rounds: int = 3

    def __post_init__(self):
        object.__setattr__(self, "loss", _loss(self.loss))
        for name in ("scale_m", "drop_threshold_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise InputError("robust", f"{name} must be positive, got {value}")
        for name in ("drop_fraction", "down_weight_report"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise InputError("robust", f"{name} must lie in (0, 1], got {value}")
        if self.max_rounds < 0:
            raise InputError("robust", f"max_rounds must be >= 0, got {self.max_rounds}")


def _loss(value) -> RobustLoss:
    try:
        return RobustLoss(value)
    except ValueError:
        names = ", ".join(m.value for m in RobustLoss)
        raise InputError("robust loss", f"unknown loss {value!r}", f"use one of {names}") from None


#: The default settings (a Cauchy loss at 3 cm; drop beyond 5 cm in half the frames).
DEFAULT_ROBUST = RobustSettings()


def robust_weights(residuals_m: np.ndarray, settings: RobustSettings) -> np.ndarray:
    """The loss's weight ``rho'(r)`` of each residual distance (NaN -> 1), in (0, 1]."""
    r = np.nan_to_num(np.asarray(residuals_m, dtype=float), nan=0.0)
    c = settings.scale_m
    if settings.loss is RobustLoss.CAUCHY:
        return 1.0 / (1.0 + (r / c) ** 2)
    if settings.loss is RobustLoss.HUBER:
        return np.minimum(1.0, c / np.maximum(r, 1e-300))
    return np.ones_like(r)


@dataclass(frozen=True)
class MarkerVerdict:
    """One marker the robust handling acted on.

    Attributes:
        name: the model marker.
        action: ``"dropped"`` (left out of the final pass) or ``"down-weighted"``.
        median_residual_m: its median residual distance over its frames [m] (for a dropped
            marker, in the pass that found it).
        fraction_beyond: fraction of its frames beyond the drop threshold (dropped) or
            weighted below 0.5 by the loss (down-weighted).
        reason: why, in words.
    """

    name: str
    action: str
    median_residual_m: float
    fraction_beyond: float
    reason: str

    def to_dict(self) -> dict:
        return {
            "marker": self.name,
            "action": self.action,
            "median_residual_m": self.median_residual_m,
            "fraction_of_frames": self.fraction_beyond,
            "reason": self.reason,
        }

    def describe(self) -> str:
        return (
            f"{self.name} {self.action}: median residual {100 * self.median_residual_m:.1f} cm"
            f" ({self.reason})"
        )


@dataclass(frozen=True)
class RobustReport:
    """What the robust handling did: the settings, the markers it acted on, its passes."""

    settings: RobustSettings
    markers: tuple[MarkerVerdict, ...] = ()
    passes: int = 1
    notes: tuple[str, ...] = field(default=())

    @property
    def dropped(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.markers if v.action == "dropped")

    @property
    def down_weighted(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.markers if v.action == "down-weighted")

    def to_dict(self) -> dict:
        return {
            "loss": self.settings.loss.value,
            "scale_m": self.settings.scale_m,
            "drop_threshold_m": self.settings.drop_threshold_m,
            "drop_fraction": self.settings.drop_fraction,
            "passes": self.passes,
            "dropped": [v.to_dict() for v in self.markers if v.action == "dropped"],
            "down_weighted": [v.to_dict() for v in self.markers if v.action == "down-weighted"],
            "notes": list(self.notes),
        }


def persistent_outliers(
    residuals_m: np.ndarray, active: np.ndarray, settings: RobustSettings
) -> list[tuple[int, float, float]]:
    """Columns of ``residuals_m`` (n, m) beyond the drop threshold in at least the drop
    fraction of their present frames, among the ``active`` (m,) ones: (column, median
    residual [m], fraction beyond), worst first."""
    found = []
    for j in np.flatnonzero(active):
        values = residuals_m[:, j]
        values = values[np.isfinite(values)]
        if values.size == 0:
            continue
        beyond = float(np.mean(values > settings.drop_threshold_m))
        if beyond >= settings.drop_fraction:
            found.append((int(j), float(np.median(values)), beyond))
    return sorted(found, key=lambda item: -item[1])


def droppable(
    column: int,
    segments: Sequence[str],
    active: np.ndarray,
    root: str,
    required: Sequence[str],
) -> str | None:
    """Why the marker in ``column`` cannot be dropped (None if it can): the pelvis (``root``)
    keeps three markers and each ``required`` segment one."""
    segment = segments[column]
    others = sum(1 for j in np.flatnonzero(active) if j != column and segments[j] == segment)
    if segment == root and others < 3:
        return f"the {root} would keep only {others} markers"
    if segment in required and others < 1:
        return f"the only marker on {segment}"
    return None


def down_weighted(
    residuals_m: np.ndarray,
    active: np.ndarray,
    settings: RobustSettings,
    names: Sequence[str],
    skip: Sequence[str] = (),
) -> list[MarkerVerdict]:
    """Markers the loss weighted below 0.5 in more than ``down_weight_report`` of their
    frames (loss ``squared``: none)."""
    if settings.loss is RobustLoss.SQUARED:
        return []
    verdicts = []
    for j in np.flatnonzero(active):
        if names[j] in skip:
            continue
        values = residuals_m[:, j]
        values = values[np.isfinite(values)]
        if values.size == 0:
            continue
        low = float(np.mean(robust_weights(values, settings) < 0.5))
        if low > settings.down_weight_report:
            verdicts.append(
                MarkerVerdict(
                    names[j],
                    "down-weighted",
                    float(np.median(values)),
                    low,
                    f"weight below 0.5 in {100 * low:.0f} % of its frames",
                )
            )
    return verdicts


def drop_persistent_outliers(
    run: tuple,
    active: np.ndarray,
    names: Sequence[str],
    segments: Sequence[str],
    root: str,
    required: Sequence[str],
    settings: RobustSettings,
    solve_again: Callable[[np.ndarray, tuple], tuple],
) -> tuple[np.ndarray, tuple, RobustReport]:
    """The second pass of the module doc: from a first ``run`` (``(q, residuals (n, m),
    iterations, locked)``) with the markers ``active`` (m,), drop the persistent outliers that
    :func:`droppable` allows and call ``solve_again(active, run)`` for a new run, for at most
    ``max_rounds`` rounds; then name the down-weighted markers. Returns the final active
    markers, the final run and the report. ``names`` and ``segments`` (m,) are the markers'
    names and segments."""
    active, verdicts, passes = active.copy(), [], 1
    named: set[str] = set()
    for _ in range(settings.max_rounds):
        dropped_now = False
        for j, median, beyond in persistent_outliers(run[1], active, settings):
            reason = (
                f"beyond {100 * settings.drop_threshold_m:.0f} cm in {100 * beyond:.0f} %"
                " of its frames"
            )
            why_not = droppable(j, segments, active, root, required)
            if why_not is None:
                active[j] = False
                dropped_now = True
                verdicts.append(MarkerVerdict(names[j], "dropped", median, beyond, reason))
            elif names[j] not in named:
                verdicts.append(
                    MarkerVerdict(
                        names[j], "down-weighted", median, beyond, f"{reason}; kept: {why_not}"
                    )
                )
            named.add(names[j])
        if not dropped_now:
            break
        run = solve_again(active, run)
        passes += 1
    verdicts += down_weighted(run[1], active, settings, names, skip=named)
    return active, run, RobustReport(settings, tuple(verdicts), passes)


#: A DoF at a bound in more than this fraction of the frames is reported.
BOUND_WARNING_FRACTION = 0.2


def fraction_at_bound(
    q: np.ndarray, bounds: np.ndarray, dof_names: Sequence[str], skip: Sequence[str] = ()
) -> dict[str, float]:
    """Per DoF with a finite bound, the fraction of the frames (finite rows of ``q``) at its
    lower or upper bound (within 1e-6); DoFs in ``skip`` (held ones) and those never at a
    bound are left out."""
    finite = np.isfinite(q).all(axis=1)
    q = q[finite]
    if q.size == 0:
        return {}
    tolerance = 1e-6
    at = (q <= bounds[:, 0] + tolerance) | (q >= bounds[:, 1] - tolerance)
    fractions = at.mean(axis=0)
    return {
        name: float(f)
        for name, f in zip(dof_names, fractions, strict=True)
        if f > 0 and name not in skip
    }


def bound_warnings(
    fractions: Mapping[str, float], threshold: float = BOUND_WARNING_FRACTION
) -> dict[str, float]:
    """The DoFs of ``fractions`` (:func:`fraction_at_bound`) above ``threshold``."""
    return {name: f for name, f in fractions.items() if f > threshold}

"""Inverse kinematics: joint angles that fit a model's virtual markers to measured markers.

For every frame k the generalized coordinates solve (thesis §5.2)

    q_k = argmin_q  sum_i w_ik || p_i(q) - m_ik ||^2    subject to  q_lo <= q <= q_hi,

over the whole kinematic chain, where p_i(q) is the model's virtual marker i, m_ik the measured
marker and w_ik its weight (0 when the marker is missing in that frame). As in the thesis's
IK (PUPPETEER, a Levenberg-Marquardt method), each frame is solved by a bounded
Levenberg-Marquardt iteration with the analytical Jacobian dp/dq of a CasADi SX function,
warm-started from the previous frame. DoFs at a bound whose gradient points outward are held
there for the step (an active set); every step is projected onto the bounds.

The first frame starts from the pelvis pose fitted to the pelvis markers (heading from the
ASIS/PSIS midpoints, then the six pelvis DoFs alone), then all DoFs with more iterations.

DoFs that no present marker depends on (the arms when a lower-body marker set has no arm
markers) are held at their neutral value, 0 clipped into the bounds, and listed in
``InverseKinematicsResult.locked_dofs``.

With ``robust`` settings (:mod:`humoc.mocap.ik_robust`) the marker weights follow a robust
loss of each marker's residual (iteratively reweighted), and markers that stay far from the
model over most of the trial are dropped and the trial solved again; the result names them.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from humoc.errors import InputError
from humoc.mocap.ik_robust import (
    BOUND_WARNING_FRACTION,
    DEFAULT_ROBUST,
    RobustReport,
    RobustSettings,
    bound_warnings,
    drop_persistent_outliers,
    fraction_at_bound,
    robust_weights,
)
from humoc.mocap.marker_kinematics import MarkerKinematics, cholesky_solve
from humoc.mocap.trial import MarkerTrajectories, Trial
from humoc.model import DofKind, HumanModel
from humoc.options import choice


class JointRange(StrEnum):
    """The joint bounds of the inverse kinematics: Table B.1 (``GAIT``) or the wider normal
    active ranges of :data:`ANATOMICAL_RANGES_RAD` (``ANATOMICAL``, e.g. for sit-to-stand)."""

    GAIT = "gait"
    ANATOMICAL = "anatomical"


#: Normal active ranges of motion [rad] used by ``joint_range="anatomical"`` (American Academy
#: of Orthopaedic Surgeons normal values: hip flexion 120 deg, extension 30 deg; knee flexion
#: 135 deg; ankle dorsiflexion 20 deg, plantarflexion 50 deg), with the model's sign
#: conventions (positive rotY: hip extension, knee flexion, ankle plantarflexion, trunk
#: forward tilt). Other DoFs keep Table B.1.
ANATOMICAL_RANGES_RAD: Mapping[str, tuple[float, float]] = {
    **{f"hip_{s}_rotY": (-2.09, 0.52) for s in ("right", "left")},
    **{f"knee_{s}_rotY": (0.0, 2.36) for s in ("right", "left")},
    **{f"ankle_{s}_rotY": (-0.35, 0.87) for s in ("right", "left")},
    "middle_trunk_rotY": (-0.5, 1.0),
}

#: The default weights of the two priors of :meth:`InverseKinematics.solve` [m/rad]: toward
#: the neutral pose, and toward the previous frame.
NEUTRAL_WEIGHT_M_PER_RAD = 0.02
SMOOTHING_M_PER_RAD = 0.03

#: Marker group placed by Plug-in-Gait on the pelvis; used to start the first frame.
_ROOT = "pelvis"


#: Segments whose markers :func:`lower_body_weights` weights out (their DoFs then lock).
UPPER_LIMB_AND_HEAD = ("upper_arm", "forearm", "hand", "head")


def lower_body_weights(model: HumanModel) -> dict[str, float]:
    """Weight 0 for every marker on the arms and the head: for a lower-body marker set, whose
    few arm markers cannot pin the arms' DoFs (they lock at the neutral pose instead)."""
    return {
        m.name: 0.0
        for m in model.tree.markers
        if any(m.segment.startswith(s) for s in UPPER_LIMB_AND_HEAD)
    }


def absent_marker_weights(markers: MarkerTrajectories) -> dict[str, float]:
    """Weight 0 for every label that has no recorded frame (a file may list markers it never
    recorded): their segments' DoFs then lock instead of idling at the neutral pose."""
    recorded = np.isfinite(markers.positions_m).all(axis=2).any(axis=0)
    return {label: 0.0 for label, seen in zip(markers.labels, recorded, strict=True) if not seen}


#: DoFs whose flexion beyond Table B.1 marks a motion other than walking (sitting, rising).
_WIDENING_DOFS = (
    "hip_right_rotY",
    "hip_left_rotY",
    "knee_right_rotY",
    "knee_left_rotY",
    "middle_trunk_rotY",
)


def tight_gait_bounds(
    result: InverseKinematicsResult,
    model: HumanModel,
    threshold: float = BOUND_WARNING_FRACTION,
    margin_rad: float = 0.1,
) -> dict[str, float]:
    """Hip and knee flexions and trunk tilt of a ``joint_range="gait"`` fit held at a Table
    B.1 bound that :data:`ANATOMICAL_RANGES_RAD` widens by more than ``margin_rad``, in more
    than ``threshold`` of the frames (a sit-to-stand's hips and knees): the motion needs
    ``joint_range="anatomical"``. Their fraction of the frames, by DoF."""
    gait = ik_position_bounds(model, "gait")
    wide = ik_position_bounds(model, "anatomical")
    q = result.q[np.isfinite(result.q).all(axis=1)]
    found = {}
    for k, name in enumerate(model.dof_names):
        if name not in _WIDENING_DOFS or name in result.locked_dofs or not len(q):
            continue
        low = (q[:, k] <= gait[k, 0] + 1e-6) & (wide[k, 0] < gait[k, 0] - margin_rad)
        high = (q[:, k] >= gait[k, 1] - 1e-6) & (wide[k, 1] > gait[k, 1] + margin_rad)
        fraction = float(np.mean(low | high))
        if fraction > threshold:
            found[name] = fraction
    return found


def ik_position_bounds(
    model: HumanModel, joint_range: JointRange | str = JointRange.GAIT
) -> np.ndarray:
    """Bounds (nq, 2) for inverse kinematics.

    The pelvis (root) pose is free: its translations unbounded (the laboratory's origin is
    anywhere), its rotations within +-pi. Joints keep Table B.1 (``joint_range="gait"``) or
    widen to :data:`ANATOMICAL_RANGES_RAD` (``"anatomical"``, e.g. for sit-to-stand, where the
    hips flex beyond Table B.1's 0.8 rad).
    """
    joint_range = choice(JointRange, joint_range, "joint_range")
    bounds = []
    for segment in model.tree.segments:
        for dof in segment.dofs:
            if segment.parent is None:
                if dof.kind is DofKind.TRANSLATION:
                    bounds.append((-np.inf, np.inf))
                else:
                    bounds.append((-np.pi, np.pi))
            elif joint_range is JointRange.ANATOMICAL and dof.name in ANATOMICAL_RANGES_RAD:
                bounds.append(ANATOMICAL_RANGES_RAD[dof.name])
            else:
                bounds.append(dof.position_bounds)
    return np.array(bounds, dtype=float)


@dataclass(frozen=True)
class InverseKinematicsResult:
    """Joint angles per frame and how well they fit the markers.

    Attributes:
        time_s: (n,) absolute times [s].
        q: (n, nq) generalized coordinates [m, rad] in ``dof_names`` order.
        dof_names: the model's DoF names.
        marker_names: the fitted markers (model names).
        residuals_m: (n, m) distance between model and measured marker [m]; NaN where missing.
        iterations: (n,) Levenberg-Marquardt iterations per frame.
        locked_dofs: DoFs held at their neutral value (no marker depends on them).
        solve_s: wall time of the frame loop [s] (the first frame's start included; all
            passes).
        excluded_markers: markers left out of the fit (dropped as persistent outliers);
            their residuals to the fitted pose stay in ``residuals_m`` but not in
            :attr:`rms_m` and :attr:`mean_residual_m`.
        robust: what the robust handling did (None: plain least squares).
        fraction_at_bound: per DoF (held ones left out), the fraction of the frames at a
            bound (only DoFs that touch one).
    """

    time_s: np.ndarray
    q: np.ndarray
    dof_names: tuple[str, ...]
    marker_names: tuple[str, ...]
    residuals_m: np.ndarray
    iterations: np.ndarray
    locked_dofs: tuple[str, ...] = ()
    solve_s: float = float("nan")
    excluded_markers: tuple[str, ...] = ()
    robust: RobustReport | None = None
    fraction_at_bound: Mapping[str, float] = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return self.q.shape[0]

    @property
    def fitted_residuals_m(self) -> np.ndarray:
        """(n, m) ``residuals_m`` with the excluded markers' columns NaN."""
        if not self.excluded_markers:
            return self.residuals_m
        keep = np.array([name not in self.excluded_markers for name in self.marker_names])
        return np.where(keep[None, :], self.residuals_m, np.nan)

    def bound_warnings(self, threshold: float = BOUND_WARNING_FRACTION) -> dict[str, float]:
        """DoFs at a bound in more than ``threshold`` of the frames, with that fraction."""
        return bound_warnings(self.fraction_at_bound, threshold)

    @property
    def rms_m(self) -> np.ndarray:
        """(n,) root mean square of the fitted present markers' residuals per frame [m]."""
        residuals = self.fitted_residuals_m
        present = np.isfinite(residuals)
        total = np.where(present, residuals, 0.0) ** 2
        count = present.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, np.sqrt(total.sum(axis=1) / count), np.nan)

    @property
    def mean_residual_m(self) -> float:
        """Mean over frames and fitted present markers of the residual distance [m]."""
        return float(np.nanmean(self.fitted_residuals_m))

    @property
    def frames_per_second(self) -> float:
        return self.n_frames / self.solve_s if self.solve_s > 0 else float("nan")

    def marker_statistics(self) -> dict[str, dict[str, float]]:
        """Per marker: mean, sd and max residual over the frames it was present [m], and the
        fraction of frames present (like Tables 5.1/5.2)."""
        stats = {}
        for j, name in enumerate(self.marker_names):
            values = self.residuals_m[:, j]
            values = values[np.isfinite(values)]
            if values.size == 0:
                stats[name] = {"mean_m": np.nan, "sd_m": np.nan, "max_m": np.nan, "present": 0.0}
                continue
            stats[name] = {
                "mean_m": float(values.mean()),
                "sd_m": float(values.std()),
                "max_m": float(values.max()),
                "present": values.size / self.n_frames,
            }
        return stats

    def angle(self, dof: str) -> np.ndarray:
        return self.q[:, self.dof_names.index(dof)]


class InverseKinematics:
    """A bounded Levenberg-Marquardt IK solver for one model and one set of measured labels.

    Args:
        model: the (scaled) human model; its markers named like the trial's labels (after
            any marker map).
        labels: the trial's marker labels. Markers of the model absent from ``labels`` and
            labels absent from the model are ignored.
        weights: per-marker weights by model marker name (default 1; 0 removes a marker).
        joint_range: ``"gait"`` (Table B.1) or ``"anatomical"``; see :func:`ik_position_bounds`.
        source: the trial's file, named in errors.
        compile: compile the normal equations to C (see :class:`MarkerKinematics`): worth its
            few seconds for a few thousand frames or more.
        check_markers: require three pelvis markers and one per leg segment (off for a
            static fit that has joint-centre targets).

    Raises:
        InputError: if fewer than three pelvis markers, or no marker of a leg segment, are in
            ``labels``.
    """

    def __init__(
        self,
        model: HumanModel,
        labels: Sequence[str],
        *,
        weights: Mapping[str, float] | None = None,
        joint_range: JointRange | str = JointRange.GAIT,
        source: str | None = None,
        compile: bool = False,
        check_markers: bool = True,
    ):
        weights = dict(weights or {})
        tree = model.tree
        label_index = {label: k for k, label in enumerate(labels)}
        used = [m for m in tree.markers if m.name in label_index and weights.get(m.name, 1.0) > 0]
        if check_markers:
            self._check_markers(model, used, source)
        self.model = model
        self.source = source
        self.marker_names = tuple(m.name for m in used)
        self.label_columns = np.array([label_index[m.name] for m in used], dtype=int)
        self.weights = np.array([weights.get(m.name, 1.0) for m in used], dtype=float)
        self.kinematics = MarkerKinematics(model, self.marker_names, compile=compile)
        self.bounds = ik_position_bounds(model, joint_range)
        self._lo, self._hi = self.bounds[:, 0].copy(), self.bounds[:, 1].copy()
        self.nq = model.nq
        observed = self.kinematics.sparsity.any(axis=0)
        self.locked = ~observed
        self.neutral = np.clip(np.zeros(self.nq), self.bounds[:, 0], self.bounds[:, 1])
        self.root_dofs = np.array(
            [k for k, name in enumerate(model.dof_names) if name.startswith(_ROOT + "_")]
        )
        self.root_markers = np.array(
            [j for j, m in enumerate(used) if m.segment == _ROOT], dtype=int
        )

    @staticmethod
    def _check_markers(model: HumanModel, used, source: str | None) -> None:
        on_pelvis = [m.name for m in used if m.segment == _ROOT]
        if len(on_pelvis) < 3:
            candidates = [
                m.name for m in model.tree.markers if m.segment == _ROOT and m.group != "landmark"
            ]
            raise InputError(
                "markers",
                f"only {len(on_pelvis)} pelvis marker(s) found ({', '.join(on_pelvis) or 'none'});"
                f" inverse kinematics needs at least 3 of {', '.join(candidates)}",
                "check the labels, or give a --marker-map that renames them",
                source,
            )
        segments = {m.segment for m in used}
        missing = [
            s.name
            for s in model.tree.segments
            if s.name.split("_")[0] in ("thigh", "shank", "foot") and s.name not in segments
        ]
        if missing:
            raise InputError(
                "markers",
                f"no marker on segment(s) {', '.join(missing)}",
                "check the labels, or give a --marker-map that renames them",
                source,
            )

    # --- one frame --------------------------------------------------------------------------

    def _lm(
        self,
        q,
        target,
        sqrt_w,
        free_mask,
        max_iterations,
        damping,
        tolerance,
        prior=None,
        step_tolerance=1e-7,
    ):
        """Bounded Levenberg-Marquardt from ``q``; returns (q, p - target, its, damping).

        ``prior`` = (q_reference, s2) adds ``sum s2 * (q - q_reference)^2`` to the cost
        (``s2`` a number or one weight per DoF).
        """
        lo, hi = self._lo, self._hi
        normal_equations = self.kinematics.normal_equations
        stride = self.nq + 1  # step between diagonal entries of a flattened nq x nq matrix
        if prior is not None:
            reference, prior_weights = prior

        def evaluate(point):
            cost, gradient, hessian, p = normal_equations(point, target, sqrt_w)
            gradient, hessian = gradient.copy(), hessian.copy()
            if prior is not None:
                offset = point - reference
                weighted = prior_weights * offset
                cost += weighted @ offset
                gradient += weighted
                hessian.reshape(-1)[::stride] += prior_weights
            return cost, gradient, hessian, p - target

        cost, gradient, hessian, raw = evaluate(q)
        iterations = 0
        all_free = free_mask.all()
        decrease = moved = 0.0
        while iterations < max_iterations:
            iterations += 1
            active = ((q <= lo) & (gradient > 0)) | ((q >= hi) & (gradient < 0))
            if all_free and not active.any():
                free = None
                system_base, rhs = hessian, -gradient
            else:
                free = ~active & free_mask
                system_base, rhs = hessian[np.ix_(free, free)], -gradient[free]
            diagonal = system_base.diagonal().copy()
            diagonal += 1e-9 * max(diagonal.max(initial=0.0), 1.0)
            size = len(diagonal) + 1
            while True:
                system = system_base.copy()
                system.reshape(-1)[::size] += damping * diagonal
                step, info = cholesky_solve(system, rhs)
                if info != 0:  # not positive definite: damp more
                    damping *= 10.0
                    continue
                if free is None:
                    trial = q + step
                else:
                    trial = q.copy()
                    trial[free] += step
                np.maximum(trial, lo, out=trial)
                np.minimum(trial, hi, out=trial)
                new_cost, new_gradient, new_hessian, new_raw = evaluate(trial)
                if new_cost <= cost:
                    decrease = cost - new_cost
                    moved = np.abs(trial - q).max()
                    q, cost, gradient, hessian, raw = (
                        trial,
                        new_cost,
                        new_gradient,
                        new_hessian,
                        new_raw,
                    )
                    damping = max(damping / 3.0, 1e-7)
                    break
                damping *= 4.0
                if damping > 1e8:
                    return q, raw, iterations, 1e-3
            if decrease <= tolerance * cost or moved < step_tolerance:
                break
        return q, raw, iterations, damping

    def _initial_pose(self, target, sqrt_w, present) -> np.ndarray:
        """Pelvis heading and position from the pelvis markers, then the pelvis DoFs alone."""
        q = self.neutral.copy()
        names = self.model.dof_names
        points = target.reshape(-1, 3)
        root_present = [j for j in self.root_markers if present[j]]
        centroid = points[root_present].mean(axis=0)
        model_points = self.kinematics.positions(q)
        offset = centroid - model_points[root_present].mean(axis=0)
        for axis, k in zip("XYZ", range(3), strict=True):
            name = f"{_ROOT}_trans{axis}"
            if name in names:
                q[names.index(name)] += offset[k]
        front = [j for j in root_present if "ASI" in self.marker_names[j]]
        back = [j for j in root_present if j not in front]
        if front and back and f"{_ROOT}_rotZ" in names:
            heading = points[front].mean(axis=0) - points[back].mean(axis=0)
            q[names.index(f"{_ROOT}_rotZ")] = np.arctan2(heading[1], heading[0])
        only_root = np.zeros(self.nq, dtype=bool)
        only_root[self.root_dofs] = True
        root_weights = np.zeros_like(sqrt_w)
        for j in root_present:
            root_weights[3 * j : 3 * j + 3] = sqrt_w[3 * j : 3 * j + 3]
        q, _, _, _ = self._lm(q, target, root_weights, only_root, 50, 1e-2, 1e-10)
        return q

    # --- a whole trial ----------------------------------------------------------------------

    def solve(
        self,
        markers: MarkerTrajectories,
        *,
        initial_q: np.ndarray | None = None,
        max_iterations: int = 20,
        first_frame_iterations: int = 200,
        tolerance: float = 1e-2,
        step_tolerance: float = 1e-4,
        smoothing_m_per_rad: float = SMOOTHING_M_PER_RAD,
        neutral_weight_m_per_rad: float = NEUTRAL_WEIGHT_M_PER_RAD,
        static_weight_m_per_rad: float = 0.0,
        robust: RobustSettings | None = None,
    ) -> InverseKinematicsResult:
        """Fit every frame of ``markers`` (positions in the internal frame [m]).

        Args:
            initial_q: start of the first frame instead of the pelvis initialisation.
            max_iterations: Levenberg-Marquardt iterations per frame at most.
            first_frame_iterations: the same for the first frame.
            tolerance: stop when an accepted step lowers the cost by less than this fraction
                of it. Near the solution each Gauss-Newton step shrinks the remaining excess
                by a factor of about 100 here, so the 1 % default leaves an excess of about
                1e-4 of the cost (a change of angles far below the noise's).
            step_tolerance: or when it changes no coordinate by more than this [rad, m]
                (1e-4 rad = 0.006 deg: far below what 1 mm of marker noise does).
            smoothing_m_per_rad: s of a term ``s^2 |q_k - q_(k-1)|^2`` added to each frame's
                cost after the first: a change of 1 rad (or 1 m) from the previous frame costs
                as much as a marker s metres off. It keeps directions the markers hardly see
                (the foot's roll with Plug-in-Gait's two foot markers) from jumping with the
                noise, and changes well-observed angles by far less than the noise does.
            neutral_weight_m_per_rad: s of a term ``s^2 |q_joints - q_neutral|^2`` in every
                frame, pulling the joint angles (not the pelvis pose) toward 0 clipped into
                the bounds. The default is weak (a 0.1 rad angle costs like a marker 2 mm off;
                a joint seen by markers 0.2-0.4 m from it is pulled by under 0.5 % of its
                angle): it keeps directions the markers hardly see (the foot's roll with
                Plug-in-Gait) from drifting to a bound (its effect on a recorded walk:
                docs/mocap.md).
            static_weight_m_per_rad: the same on the first frame, at least as strong; for a
                static trial, in which the subject stands in the neutral pose.
            robust: a robust loss and the dropping of persistent outliers
                (:class:`~humoc.mocap.ik_robust.RobustSettings`); None: plain least squares.
        """
        positions = markers.positions_m[:, self.label_columns, :]
        present = np.isfinite(positions).all(axis=2)
        options = dict(
            initial_q=initial_q,
            max_iterations=max_iterations,
            first_frame_iterations=first_frame_iterations,
            tolerance=tolerance,
            step_tolerance=step_tolerance,
            smoothing_m_per_rad=smoothing_m_per_rad,
            neutral_weight_m_per_rad=neutral_weight_m_per_rad,
            static_weight_m_per_rad=static_weight_m_per_rad,
        )
        active = self.weights > 0
        started = time.perf_counter()
        run = self._run(positions, present, active, robust, options)
        q_out, residuals, iterations, locked = run
        report = None
        if robust is not None:
            segments = [self.model.tree.marker(name).segment for name in self.marker_names]
            required = [
                s.name
                for s in self.model.tree.segments
                if s.name.split("_")[0] in ("thigh", "shank", "foot") and s.name in segments
            ]

            def solve_again(fitted, last):
                # the pass before is close (the outlier hardly weighed): start each frame there
                return self._run(positions, present, fitted, robust, options, warm_q=last[0])

            active, run, report = drop_persistent_outliers(
                run, active, self.marker_names, segments, _ROOT, required, robust, solve_again
            )
            q_out, residuals, iterations, locked = run
        solve_s = time.perf_counter() - started
        locked_names = tuple(str(n) for n in np.array(self.model.dof_names)[locked])
        return InverseKinematicsResult(
            time_s=markers.time_s,
            q=q_out,
            dof_names=self.model.dof_names,
            marker_names=self.marker_names,
            residuals_m=residuals,
            iterations=iterations,
            locked_dofs=locked_names,
            solve_s=solve_s,
            excluded_markers=tuple(
                name for name, on in zip(self.marker_names, active, strict=True) if not on
            ),
            robust=report,
            fraction_at_bound=fraction_at_bound(
                q_out, self.bounds, self.model.dof_names, skip=locked_names
            ),
        )

    def _run(self, positions, present_all, active, robust, options, warm_q=None):
        """One pass over the frames with the markers ``active`` (m,) fitted, each frame
        started from ``warm_q`` (n, nq) where given; returns ``(q, residuals, iterations,
        locked)`` (residuals of every present marker)."""
        initial_q = options["initial_q"]
        max_iterations = options["max_iterations"]
        tolerance, step_tolerance = options["tolerance"], options["step_tolerance"]
        smoothing_m_per_rad = options["smoothing_m_per_rad"]
        neutral_weight_m_per_rad = options["neutral_weight_m_per_rad"]
        static_weight_m_per_rad = options["static_weight_m_per_rad"]
        n_frames, n_markers = positions.shape[:2]
        present = present_all & active[None, :]
        base_weights = np.where(active, self.weights, 0.0)
        weights3 = np.repeat(np.sqrt(base_weights), 3)
        robust_w = np.ones(n_markers)
        q_out = np.full((n_frames, self.nq), np.nan)
        residuals = np.full((n_frames, n_markers), np.nan)
        iterations = np.zeros(n_frames, dtype=int)
        locked = ~self.kinematics.sparsity[np.repeat(active, 3)].any(axis=0)
        free_mask = ~locked
        q = None if initial_q is None else np.clip(initial_q, self.bounds[:, 0], self.bounds[:, 1])
        first = True
        previous, previous_solved = None, -2
        # Quadratic priors: toward the neutral pose (joints only), and from the second frame
        # on toward the previous frame; both in one term with a combined reference.
        neutral_weights = np.full(self.nq, neutral_weight_m_per_rad**2)
        neutral_weights[self.root_dofs] = 0.0
        first_weights = np.full(self.nq, static_weight_m_per_rad**2)
        first_weights[self.root_dofs] = 0.0
        first_weights = np.maximum(first_weights, neutral_weights)
        later_weights = neutral_weights + smoothing_m_per_rad**2
        damping = 1e-3
        smoothing = smoothing_m_per_rad**2
        observed_later = later_weights > 0
        for k in range(n_frames):
            mask3 = np.repeat(present[k], 3)
            root_seen = present[k][self.root_markers].sum() if self.root_markers.size else 0
            if mask3.sum() < 6 * 3 or (q is None and root_seen < 3):
                if q is not None:
                    q_out[k] = q
                continue
            target = np.where(mask3, positions[k].ravel(), 0.0)
            if robust is None:
                sqrt_w = np.where(mask3, weights3, 0.0)
            else:
                sqrt_w = np.where(mask3, weights3 * np.repeat(np.sqrt(robust_w), 3), 0.0)
            budget = max_iterations
            warm = None
            if warm_q is not None and np.isfinite(warm_q[k]).all():
                warm = np.where(locked, self.neutral, warm_q[k])
            if q is None:
                q = (
                    warm
                    if warm is not None
                    else self._initial_pose(target, np.where(mask3, weights3, 0.0), present[k])
                )
            rounds, change = 0, 0.3
            if first:
                budget = options["first_frame_iterations"]
                prior = (self.neutral, first_weights) if first_weights.any() else None
                rounds, change = 10, 0.02
            else:
                reference = q.copy()
                reference[observed_later] = (smoothing * q + neutral_weights * self.neutral)[
                    observed_later
                ] / later_weights[observed_later]
                prior = (reference, later_weights) if later_weights.any() else None
            start = q
            if warm is not None:
                start = warm
            elif k > 0 and previous_solved == k - 1 and previous is not None:
                # constant-velocity prediction from the last two frames
                start = np.minimum(np.maximum(2.0 * q - previous, self._lo), self._hi)
            previous, previous_solved = q, k
            q, raw, iterations[k], damping = self._lm(
                start, target, sqrt_w, free_mask, budget, damping, tolerance, prior, step_tolerance
            )
            distance = np.linalg.norm(raw.reshape(-1, 3), axis=1)
            if robust is not None:
                # Iteratively reweighted: the weights of this frame's residuals; solve again
                # where they differ much from the ones used (and until they settle, first).
                updated = np.where(present_all[k], robust_weights(distance, robust), robust_w)
                for _ in range(1 + rounds):
                    if not np.any(np.abs(updated - robust_w)[present[k]] > change):
                        break
                    robust_w = updated
                    sqrt_w = np.where(mask3, weights3 * np.repeat(np.sqrt(robust_w), 3), 0.0)
                    q, raw, extra, damping = self._lm(
                        q,
                        target,
                        sqrt_w,
                        free_mask,
                        budget,
                        damping,
                        tolerance,
                        prior,
                        step_tolerance,
                    )
                    iterations[k] += extra
                    distance = np.linalg.norm(raw.reshape(-1, 3), axis=1)
                    updated = np.where(present_all[k], robust_weights(distance, robust), robust_w)
                robust_w = updated
            first = False
            q_out[k] = q
            if not active.all():  # the left-out markers' distance to the fitted pose
                left_out = present_all[k] & ~active
                if left_out.any():
                    model_points = self.kinematics.positions(q)
                    measured = positions[k]
                    distance = np.where(
                        left_out, np.linalg.norm(model_points - measured, axis=1), distance
                    )
            residuals[k] = np.where(present_all[k], distance, np.nan)
        if q is None:
            raise InputError(
                "markers",
                "no frame has enough markers (3 on the pelvis and 6 in all)",
                "check the marker labels and the gaps",
                self.source,
            )
        # Frames before the first solvable one take its pose.
        first_solved = int(np.argmax(np.isfinite(q_out[:, 0])))
        q_out[:first_solved] = q_out[first_solved]
        return q_out, residuals, iterations, locked


def inverse_kinematics(
    model: HumanModel,
    trial: Trial | MarkerTrajectories,
    *,
    weights: Mapping[str, float] | None = None,
    joint_range: JointRange | str = JointRange.GAIT,
    frames: slice | None = None,
    compile: bool = False,
    robust: RobustSettings | None = DEFAULT_ROBUST,
    **options,
) -> InverseKinematicsResult:
    """Joint angles of ``model`` fitted to every frame of ``trial``; see :class:`InverseKinematics`.

    ``frames`` selects a window (e.g. ``slice(0, 50)``); ``robust`` (default the robust loss
    and outlier dropping of :class:`~humoc.mocap.ik_robust.RobustSettings`; None for plain
    least squares) and ``options`` go to :meth:`InverseKinematics.solve`.
    """
    markers = trial.markers if isinstance(trial, Trial) else trial
    source = trial.source if isinstance(trial, Trial) else None
    if frames is not None:
        markers = window(markers, frames)
    solver = InverseKinematics(
        model,
        markers.labels,
        weights={**absent_marker_weights(markers), **(weights or {})},
        joint_range=joint_range,
        source=source,
        compile=compile,
    )
    return solver.solve(markers, robust=robust, **options)


def window(markers: MarkerTrajectories, frames: slice) -> MarkerTrajectories:
    """The frames ``frames`` of ``markers`` (a new object; times stay absolute)."""
    start, _, step = frames.indices(markers.n_frames)
    if step != 1:
        raise InputError("frames", "a window must have step 1", "use slice(start, stop)")
    return MarkerTrajectories(
        labels=markers.labels,
        positions_m=markers.positions_m[frames],
        rate_hz=markers.rate_hz,
        first_time_s=markers.first_time_s + start / markers.rate_hz,
    )

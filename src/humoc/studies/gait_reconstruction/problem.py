"""The reconstruction problem of one or more strides (thesis §5.1-5.3): the study that builds
it from a trial and :class:`~.settings.ReconstructionSettings`."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import casadi as ca
import numpy as np

from humoc.dynamics import ModelFunctions
from humoc.errors import InputError
from humoc.mocap import GaitEvent, Side, fill_gaps, low_pass
from humoc.model import HumanModel
from humoc.ocp import (
    FreeDuration,
    Impact,
    LeastSquares,
    NodeConstraint,
    OptimalControlProblem,
    Phase,
    contact_start,
    guess,
)
from humoc.studies.gait_reconstruction import terms
from humoc.studies.gait_reconstruction.com_force import (
    centre_of_mass_reference,
    com_force_residual,
)
from humoc.studies.gait_reconstruction.events import (
    EVENT_TOLERANCE_S,
    consecutive_strides,
    contact_times,
    flat_foot_windows,
    forefoot_windows,
    joined_contact_times,
    reconstruction_events,
)
from humoc.studies.gait_reconstruction.foot_contacts import (
    fit_contact_points,
    fit_forefoot_hinges,
    forefoot_contact_axes,
    hallux_at_metatarsals,
)
from humoc.studies.gait_reconstruction.foot_slip import contact_slip
from humoc.studies.gait_reconstruction.heel_contact import (
    TAKES_LOAD_OF_HEEL_STRIKE,
    HeelContact,
    fit_heel_strike_points,
    heel_windows,
)
from humoc.studies.gait_reconstruction.ik_timing import HeelStrikeTiming, ik_touchdowns
from humoc.studies.gait_reconstruction.reference import (
    REFERENCE_TERMS,
    Reference,
)
from humoc.studies.gait_reconstruction.result import ReconstructionResult
from humoc.studies.gait_reconstruction.settings import (
    DEFAULT_SOLVER,
    ReconstructionSettings,
)
from humoc.studies.gait_reconstruction.stages import (
    HINGE_OF,
    SEQUENCES,
    ForefootContact,
    build_stages,
)
from humoc.studies.result import timed_solve


class GaitReconstruction:
    """The least-squares reconstruction problem of one stride (see the module docstring).

    Args:
        model: the scaled subject model (its torque bound is replaced by the settings').
        ik_time_s, ik_q: inverse kinematics, (n,) and (n, nq), on the trial's clock.
        events: the trial's gait events (plates first).
        settings: :class:`ReconstructionSettings`.
        start_s: the stride's first toe off (nearest event); default: most plate events.
        markers: the trial's (filtered) :class:`~humoc.mocap.MarkerTrajectories`, for the
            optional marker term (``settings.marker_weight`` > 0).
        plates: the trial's force plates, for the optional vertical-force term
            (``settings.grf_weight`` > 0) on the stages where a plate carries the foot.
        source: the trial's file, for error messages.
    """

    def __init__(
        self,
        model: HumanModel,
        ik_time_s,
        ik_q,
        events: Sequence[GaitEvent],
        settings: ReconstructionSettings | None = None,
        start_s: float | None = None,
        markers=None,
        plates=(),
        source: str = "",
        strides: int = 1,
    ):
        self.settings = settings or ReconstructionSettings()
        self.ik_time_s = np.asarray(ik_time_s, dtype=float)
        self.ik_q = np.asarray(ik_q, dtype=float)
        if self.ik_q.shape != (self.ik_time_s.size, model.nq):
            raise InputError(
                "inverse kinematics",
                f"q has shape {self.ik_q.shape}, needs ({self.ik_time_s.size}, {model.nq})",
                source=source,
            )
        self.stride_event_sets = consecutive_strides(events, strides, start_s, source)
        self.events = self.stride_event_sets[0]
        first = self.events["toe_off_A"].time_s
        last = self.stride_event_sets[-1]["toe_off_A_end"].time_s
        self.end_s = last
        if first < self.ik_time_s[0] or last > self.ik_time_s[-1]:
            raise InputError(
                "inverse kinematics",
                f"covers {self.ik_time_s[0]:.3f}-{self.ik_time_s[-1]:.3f} s, the stride "
                f"{first:.3f}-{last:.3f} s",
                "run inverse kinematics over the whole stride",
                source,
            )
        self.contact_shifts_m: dict[str, float] = {}
        if self.settings.hallux_at_metatarsals:
            model = hallux_at_metatarsals(model)
        if self.settings.fit_contact_points:
            model, self.contact_shifts_m = fit_contact_points(
                model, self.ik_q, self.ik_time_s, flat_foot_windows(self.events)
            )
        self.model = _with_torque_limit(model, self.settings.torque_limit_nm)
        self.functions = ModelFunctions(self.model)
        self.heel_strike_moves_s: dict[str, float] = {}
        if self.settings.heel_strike_timing is HeelStrikeTiming.IK_CONTACT:
            events, self.heel_strike_moves_s = ik_touchdowns(
                self.functions, self.ik_q, self.ik_time_s, events
            )
            self.stride_event_sets = consecutive_strides(events, strides, first, source)
            self.events = self.stride_event_sets[0]
        self.stride_contact_times_s = joined_contact_times(
            self.stride_event_sets,
            [
                contact_times(self.functions, self.ik_q, self.ik_time_s, e)
                for e in self.stride_event_sets
            ],
        )
        self.contact_times_s = self.stride_contact_times_s[0]
        self.hinges: dict[str, dict] = {}
        stands_on_forefoot = any(
            kind in ("forefoot", "hallux")
            for spec in SEQUENCES[self.settings.sequence]
            for kind in spec.support.values()
        )
        if self.settings.forefoot_contact is ForefootContact.HINGE and stands_on_forefoot:
            model, self.hinges = fit_forefoot_hinges(
                self.model,
                self.ik_q,
                self.ik_time_s,
                forefoot_windows(self.stride_event_sets, self.stride_contact_times_s),
                flat_foot_windows(self.events),
            )
            self.model = model
            self.functions = ModelFunctions(self.model)
            forefoot = {
                "forefoot": forefoot_contact_axes(self.functions, Side.RIGHT, "mtp1", "mtp5"),
                "hallux": (("mtp1", "xyz"),),
            }
        else:
            forefoot = {"forefoot": forefoot_contact_axes(self.functions, Side.RIGHT)}
        self.heel_strike_points: dict[str, dict] = {}
        if self.settings.heel_contact is HeelContact.FITTED:
            self.model, self.heel_strike_points = fit_heel_strike_points(
                self.model,
                self.ik_q,
                self.ik_time_s,
                heel_windows(self.stride_event_sets, self.stride_contact_times_s),
            )
            self.functions = ModelFunctions(self.model)
            forefoot["heel"] = (("heelstrike", "xyz"),)
        self.stages = ()
        for index, (e, times) in enumerate(
            zip(self.stride_event_sets, self.stride_contact_times_s, strict=True)
        ):
            stages = build_stages(
                e,
                times,
                self.settings.sequence,
                self.settings.node_spacing_s,
                forefoot,
                self.settings.double_support_node_spacing_s,
            )
            if index:  # later strides' stages: name_2, name_3, ...
                stages = tuple(
                    dataclasses.replace(
                        st,
                        spec=dataclasses.replace(st.spec, name=f"{st.name}_{index + 1}"),
                        stride=index,
                    )
                    for st in stages
                )
            self.stages += stages
        self.start_s = first
        #: how far the IK moves each contact point where the stages hold it still
        self.ik_contact_slip = contact_slip(self.functions, self.ik_time_s, self.ik_q, self.stages)
        self.reference = Reference.fit(
            self.ik_time_s,
            self.ik_q,
            first - 0.05,
            last + 0.05,
            REFERENCE_TERMS * len(self.stride_event_sets),
            self.settings.reference_trend,
        )
        #: each stride's window [s] (its toe offs +-50 ms) and the IK's reference on it, which
        #: the stride's stages track: every node evaluates REFERENCE_TERMS cosines, whatever
        #: the number of strides (``reference`` spans them all, for the initial guess)
        self.stride_windows_s = tuple(
            (e["toe_off_A"].time_s - 0.05, e["toe_off_A_end"].time_s + 0.05)
            for e in self.stride_event_sets
        )
        self.stride_references = (
            (self.reference,)
            if len(self.stride_windows_s) == 1
            else tuple(
                Reference.fit(
                    self.ik_time_s, self.ik_q, a, b, REFERENCE_TERMS, self.settings.reference_trend
                )
                for a, b in self.stride_windows_s
            )
        )
        self.markers = markers
        self.plates = tuple(plates)
        self.source = source
        self.problem = self._build()

    @classmethod
    def from_trial(
        cls,
        trial,
        ik,
        settings: ReconstructionSettings | None = None,
        *,
        start_s: float | None = None,
        strides: int = 1,
        model: HumanModel | None = None,
        ik_q=None,
        events=None,
    ) -> GaitReconstruction:
        """The reconstruction of a loaded trial (:func:`humoc.mocap.load_trial`) from its
        inverse kinematics (:func:`humoc.mocap.load_ik_result`): timed by
        :func:`reconstruction_events`, with the trial's plates and, when
        ``settings.marker_weight`` > 0, its gap-filled, filtered markers.

        Args:
            start_s: the first toe off [s] (default: the stride with the most plate events).
            strides: consecutive strides solved as one problem.
            model, ik_q: a variant of the IK's model and its q, (n, model.nq), in place of
                the IK's own (a prosthetic or a reduced model).
            events: the gait events that time the switches, in place of
                :func:`reconstruction_events` (e.g. the kinematic detection alone).
        """
        settings = settings or ReconstructionSettings()
        markers = low_pass(fill_gaps(trial.markers)) if settings.marker_weight > 0 else None
        return cls(
            ik.model if model is None else model,
            ik.result.time_s,
            ik.result.q if ik_q is None else ik_q,
            reconstruction_events(trial) if events is None else tuple(events),
            settings,
            start_s=start_s,
            markers=markers,
            plates=trial.force_plates,
            source=trial.source,
            strides=strides,
        )

    @property
    def body_weight_n(self) -> float:
        """The subject's weight [N] under the model's gravity."""
        return self.model.tree.gravity_m_s2 * self.model.tree.total_mass_kg

    # --- building -----------------------------------------------------------------------

    def _weights(self) -> np.ndarray:
        return np.array(
            [
                self.settings.translation_weight if d.kind == "translation" else 1.0
                for d in self.model.tree.dofs
            ]
        )

    def _build(self) -> OptimalControlProblem:
        s = self.settings
        problem = OptimalControlProblem()
        previous = None
        for stage in self.stages:
            duration = FreeDuration(stage.duration_s, stage.lower_s, stage.upper_s)
            phase = Phase(stage.name, self.functions, stage.intervals, duration, stage.contacts())
            impact = Impact(0.0, impulse_weight=s.impulse_regularisation / self.body_weight_n**2)
            problem.add_phase(phase, impact if stage.spec.impact and previous else None)
            previous = stage
        weights = ca.DM(self._weights())
        t0 = self.start_s
        body_weight = self.body_weight_n
        torque = math.sqrt(s.torque_regularisation)
        force = math.sqrt(s.force_regularisation) / body_weight
        acceleration = math.sqrt(s.acceleration_regularisation)
        ground_force = self._com_force_rows() if s.com_force_weight > 0 else None
        # one stacked least-squares term per phase (each term costs a node Hessian to build):
        # (5.1a) tracking, then the regularisations of the module docstring and the IK-implied
        # ground force (:meth:`_com_force_rows`)
        for stage in self.stages:

            def residual(n, stage=stage, reference=self.stride_references[stage.stride]):
                rows = [
                    weights * (n.q - reference(n.t + t0)),
                    acceleration * weights * (n.qddot - reference.acceleration(n.t + t0)),
                    torque * n.tau,
                ]
                if n.contact_forces.numel():
                    rows.append(force * n.contact_forces)
                    if ground_force is not None:
                        rows.append(ground_force(n, stage))
                return ca.vertcat(*rows)

            problem.add_objective(f"fit/{stage.name}", LeastSquares(residual, stage.name))
        if s.marker_weight > 0 and self.markers is not None:
            self.tracked_markers = terms.add_marker_terms(self, problem)
        if s.grf_weight > 0 and self.plates:
            terms.add_plate_force_terms(self, problem)
        if s.force_rate_regularisation > 0:
            terms.add_force_rate_terms(self, problem)
        if s.double_support_share_weight > 0:
            terms.add_share_terms(self, problem)
        self._constraints(problem)
        self._bounds(problem)
        self._initial_guess(problem)
        return problem

    def _com_force_rows(self):
        """``(n, stage) -> com_force_weight * com_force_residual`` (the IK's implied ground
        force, ``com_force.py``) for the stages with contacts, stacked into each phase's
        ``fit`` term, whose node Hessian then covers it; the IK's centre-of-mass references
        are fitted per stride (``com_references``)."""
        tree = self.model.tree
        #: the IK's centre of mass on each stride's window (``stride_windows_s``)
        self.com_references = tuple(
            centre_of_mass_reference(
                self.functions, self.ik_time_s, self.ik_q, a, b, REFERENCE_TERMS
            )
            for a, b in self.stride_windows_s
        )
        mass, gravity = tree.total_mass_kg, tree.gravity_m_s2
        weight = self.settings.com_force_weight

        def rows(n, stage):
            reference = self.com_references[stage.stride]
            return weight * com_force_residual(n, reference, mass, gravity, self.start_s)

        return rows

    def _height(self, point: str):
        return lambda n: n.point_position(point)[2]

    def _constraints(self, problem: OptimalControlProblem) -> None:
        stages = self.stages
        first = problem.phases[0]
        a = self.events["toe_off_A"].side
        # stage 1: the stance foot on the floor at rest, A's hallux on the floor (with hinged
        # forefeet: A's first metatarsophalangeal joint where it stands on its toes)
        problem.add_constraint("start/contacts", contact_start(first))
        toe = f"mtp1_{a}" if self.hinges else f"hallux_{a}"
        height = self.hinges.get(toe, {}).get("ground_height_m", 0.0)
        problem.add_constraint(
            "start/toe_off",
            NodeConstraint(self._height(toe), first.name, "start", lower=height, upper=height),
        )
        for index, stage in enumerate(stages):
            free = stage.free_points()
            if free:
                heights = [self._height(p) for p in free]
                problem.add_constraint(
                    f"{stage.name}/clearance",
                    NodeConstraint(
                        lambda n, h=heights: ca.vertcat(*[f(n) for f in h]),
                        stage.name,
                        "all" if index else "interior",
                        lower=0.0,
                        upper=np.inf,
                    ),
                )
            rows, lower, upper = self._end_rows(index)
            problem.add_constraint(
                f"{stage.name}/end",
                NodeConstraint(
                    lambda n, r=rows: ca.vertcat(*[f(n) for f in r]),
                    stage.name,
                    "end",
                    lower=np.array(lower),
                    upper=np.array(upper),
                ),
            )

    def _end_rows(self, index: int):
        """The point constraints at the last node of stage ``index``, stacked into one term
        (each term costs a node Hessian to build): the normal force of every contact that ends
        vanishes (heel off, toe off); a point that gains contact by the next impact is on the
        floor and approaching it; the switch lies within ``EVENT_TOLERANCE_S`` of its event;
        the last stage ends at the recorded stride duration."""
        stages = self.stages
        stage = stages[index]
        rows, lower, upper = [], [], []

        def add(function, low, high):
            rows.append(function)
            lower.append(low)
            upper.append(high)

        after = stages[index + 1] if index + 1 < len(stages) else None
        if after is not None:
            kept = {d.point for d in after.contacts()}
        else:  # the stride ends at A's toe off; B stays
            a = self.events["toe_off_A"].side
            kept = {c.point for c in stage.contacts() if not c.point.endswith(f"_{a}")}
        for contact in stage.contacts():
            kind, _, side = contact.point.rpartition("_")
            taker = HINGE_OF.get(kind) or TAKES_LOAD_OF_HEEL_STRIKE.get(kind)
            hinge = f"{taker}_{side}" if taker else None
            if contact.point not in kept and hinge not in kept:  # a hinge takes a sole's load
                add(lambda n, p=contact.point: n.contact_force(p, "z"), 0.0, 0.0)
        if after is not None and after.spec.impact:
            touching = {d.point for d in stage.contacts()}
            for contact in after.contacts():
                if contact.point not in touching:
                    add(lambda n, p=contact.point: n.point_position(p)[2], 0.0, 0.0)
                    add(lambda n, p=contact.point: n.point_velocity(p)[2], -np.inf, 0.0)
        if after is not None:
            event = self.stride_event_sets[after.stride].get(after.spec.start_event)
            source = event.source if event is not None else "ik"
            tolerance = EVENT_TOLERANCE_S.get(source, EVENT_TOLERANCE_S["kinematics"])
            at = after.start_s - self.start_s
            add(lambda n: n.t, at - tolerance, at + tolerance)
        elif self.settings.fixed_stride_duration:
            # the stride is bounded by two recorded toe offs: its duration is the recorded one
            recorded = self.end_s - self.start_s
            add(lambda n: n.t, recorded, recorded)
        return rows, lower, upper

    def _bounds(self, problem: OptimalControlProblem) -> None:
        dofs = self.model.tree.dofs
        lower = np.array([d.position_bounds[0] for d in dofs])
        upper = np.array([d.position_bounds[1] for d in dofs])
        inside = (self.ik_time_s >= self.start_s - 0.05) & (self.ik_time_s <= self.end_s + 0.05)
        q = self.ik_q[inside]
        for i, dof in enumerate(dofs):
            if dof.kind == "translation":
                lower[i], upper[i] = q[:, i].min() - 0.3, q[:, i].max() + 0.3
            else:  # the recording stays inside Table B.1 (IK is bounded by it)
                lower[i] = min(lower[i], q[:, i].min())
                upper[i] = max(upper[i], q[:, i].max())
        self.position_bounds = (lower, upper)
        for stage in self.stages:
            problem.set_bounds(stage.name, "q", lower, upper)

    def _initial_guess(self, problem: OptimalControlProblem) -> None:
        for stage in self.stages:
            times = np.linspace(stage.start_s, stage.end_s, stage.intervals + 1)
            problem.set_initial_guess(
                stage.name, "q", guess.trajectory(times, self.reference(times).T)
            )
            problem.derive_initial_guess(stage.name)

    # --- solving ------------------------------------------------------------------------

    def solve(
        self,
        solver=None,
        progress=None,
        *,
        parallel_threads: int = 1,
        codegen: bool | str = False,
    ) -> ReconstructionResult:
        """Solve :attr:`problem` as it stands (``problem.solve`` with the settings'
        formulation gives the same solution).

        Args:
            solver: default :data:`DEFAULT_SOLVER` (IPOPT, exact Hessian, 500 iterations).
            progress: receives a :class:`~humoc.ocp.SolverProgress` per iteration.
            parallel_threads: threads evaluating the node functions.
            codegen: True compiles the node derivatives to C, cached (:mod:`humoc.ocp.codegen`);
                ``"cached"`` uses them only where the cache holds all the solve needs.
        """
        solution, wall_s = timed_solve(
            self.problem,
            solver or DEFAULT_SOLVER,
            progress,
            formulation=self.settings.formulation,
            parallel_threads=parallel_threads,
            codegen=codegen,
        )
        return ReconstructionResult(self, solution, wall_s)


def _with_torque_limit(model: HumanModel, limit: float) -> HumanModel:
    if not limit > 0:
        raise InputError("torque limit", f"must be positive, got {limit!r}")
    segments = tuple(
        dataclasses.replace(
            segment,
            dofs=tuple(
                dataclasses.replace(d, torque_bounds=(-limit, limit)) if d.torque_bounds else d
                for d in segment.dofs
            ),
        )
        for segment in model.tree.segments
    )
    return dataclasses.replace(model, tree=dataclasses.replace(model.tree, segments=segments))

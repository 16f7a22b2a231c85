"""The sit-to-stand durations of docs/sit-to-stand.md and docs/device-design.md, measured.

Both problems (``ProblemVariant.DEFAULT`` and ``THESIS``) for the three levels of Table 6.2,
then runs that change one element of the default problem at a time (duration cost, phase
cap, acceleration bound, chair friction, power smoothing, power weight), the objective of
(6.2a) along fixed transfer durations (20 ms intervals), the thesis's own phase durations
imposed, and the percentile series of Tables 6.4 (severely impaired) and 7.2 (moderately
impaired) under both problems, and the moderately impaired 50th-percentile male with its
phase cap lifted and with Table 7.2's preparation imposed. One JSON line per run on stdout.

    PYTHONPATH=src .venv/bin/python docs/make_sts_durations.py [STEP ...]

STEP: levels, elements, landscape, series, moderate (default: all).
"""

from __future__ import annotations

import dataclasses
import json
import sys

import casadi as ca

from humoc.anthropometry import PERCENTILE_SUBJECTS, preset
from humoc.model import build_sts_model
from humoc.ocp import Lagrange
from humoc.studies.sit_to_stand import (
    TABLE_6_1,
    THESIS_TABLE_6_2,
    MobilityLevel,
    ProblemVariant,
    SitToStand,
    SitToStandSettings,
    solve_series,
)

LEVELS = ("high-dynamic", "unimpaired", "severely-impaired")
GRID_S = 0.02  # interval length of the landscape runs


def _line(label: str, level: str, result, **extra) -> None:
    d = result.phase_durations_s
    errors = result.interval_errors()
    row = {
        "label": label,
        "level": level,
        "status": result.solution.status,
        "iterations": result.solution.iterations,
        "preparation_s": round(d["preparation"], 3),
        "transfer_s": round(d["transfer"], 3),
        "total_s": round(sum(d.values()), 3),
        "objective": round(result.solution.objective, 1),
        "max_interval_error_rad": round(float(max(e.max() for e in errors.values())), 4),
        **extra,
    }
    print(json.dumps(row), flush=True)


def _model():
    return build_sts_model(preset("elderly-male-p50"))


def _fix(study: SitToStand, phase: int, duration: float) -> None:
    """Fix one phase's duration through the problem (the escape hatch)."""
    phases = study.problem.phases
    phases[phase] = dataclasses.replace(phases[phase], duration=duration)


def _power_1w(study: SitToStand):
    actuated = list(study.functions.actuated)
    return lambda n: ca.sum1(ca.sqrt((n.tau * n.qdot[actuated]) ** 2 + 1.0) - 1.0)


def levels() -> None:
    model = _model()
    for level in LEVELS:
        for problem in ProblemVariant:
            settings = SitToStandSettings.for_problem(problem)
            _line(str(problem), level, SitToStand(model, level, settings=settings).solve())


def elements() -> None:
    """One element of the default problem changed per run."""
    model = _model()
    for level in LEVELS:
        weights = TABLE_6_1[MobilityLevel(level)]
        default = SitToStandSettings()
        runs = {
            "duration cost 0": dict(weights=dataclasses.replace(weights, duration=0.0)),
            "duration cost 100": dict(weights=dataclasses.replace(weights, duration=100.0)),
            "duration cost 1000": dict(weights=dataclasses.replace(weights, duration=1000.0)),
            "phase cap 3 s": dict(
                settings=dataclasses.replace(default, duration_bounds_s=(0.1, 3.0))
            ),
            "acceleration bound 300": dict(
                settings=dataclasses.replace(default, acceleration_limit_rad_s2=300.0)
            ),
            "power weight x0.5": dict(
                weights=dataclasses.replace(weights, power=weights.power / 2)
            ),
            "power weight x1.5": dict(
                weights=dataclasses.replace(weights, power=weights.power * 1.5)
            ),
        }
        for label, arguments in runs.items():
            _line(label, level, SitToStand(model, level, **arguments).solve())
        study = SitToStand(model, level)
        del study.problem.constraints["chair_friction"]
        _line("no chair friction limit", level, study.solve())
        study = SitToStand(model, level)
        study.problem.set_weight("power", 0.0)
        study.problem.add_objective("power_1w", Lagrange(_power_1w(study)), weights.power)
        _line("power smoothing 1 W", level, study.solve())


def landscape() -> None:
    """(6.2a) without a duration term along fixed transfer durations, the preparation free;
    then the thesis's preparation imposed beside the free one at the thesis's transfer."""
    model = _model()
    for level in LEVELS:
        preparation, transfer = THESIS_TABLE_6_2[level]
        for duration in (0.6, transfer, 1.0, 1.5, 2.0, 3.0):
            settings = SitToStandSettings.for_problem(
                "thesis", intervals=(30, round(duration / GRID_S))
            )
            study = SitToStand(model, level, settings=settings)
            _fix(study, 1, duration)
            _line(f"transfer fixed {duration:.2f} s", level, study.solve())
        intervals = (round(preparation / GRID_S), round(transfer / GRID_S))
        settings = SitToStandSettings.for_problem(
            "thesis", intervals=intervals, initial_durations_s=(preparation, transfer)
        )
        study = SitToStand(model, level, settings=settings)
        _fix(study, 1, transfer)
        _line("thesis transfer, preparation free", level, study.solve())
        study = SitToStand(model, level, settings=settings)
        _fix(study, 0, preparation)
        _fix(study, 1, transfer)
        _line("thesis preparation and transfer", level, study.solve())


def series() -> None:
    models = [build_sts_model(preset(name)) for name in PERCENTILE_SUBJECTS]
    for level in (MobilityLevel.SEVERELY_IMPAIRED, MobilityLevel.MODERATELY_IMPAIRED):
        for problem in ProblemVariant:
            settings = SitToStandSettings.for_problem(problem)
            for name, result in zip(
                PERCENTILE_SUBJECTS, solve_series(models, level, settings), strict=True
            ):
                _line(str(problem), str(level), result, subject=name)


#: Table 7.2, male 50th percentile (preparation, transfer) [s].
TABLE_7_2_MALE_50 = (1.35, 1.05)


def moderate() -> None:
    """The moderately impaired 50th-percentile male (Table 7.2): the phase cap lifted, and
    the thesis's preparation imposed beside a free one at the thesis's transfer."""
    model = _model()
    level = MobilityLevel.MODERATELY_IMPAIRED
    settings = dataclasses.replace(SitToStandSettings(), duration_bounds_s=(0.1, 3.0))
    _line("phase cap 3 s", str(level), SitToStand(model, level, settings=settings).solve())
    preparation, transfer = TABLE_7_2_MALE_50
    intervals = (round(preparation / GRID_S), round(transfer / GRID_S))
    settings = SitToStandSettings.for_problem(
        "thesis", intervals=intervals, initial_durations_s=(preparation, transfer)
    )
    study = SitToStand(model, level, settings=settings)
    _fix(study, 1, transfer)
    _line("thesis transfer, preparation free", str(level), study.solve())
    study = SitToStand(model, level, settings=settings)
    _fix(study, 0, preparation)
    _fix(study, 1, transfer)
    _line("thesis preparation and transfer", str(level), study.solve())


if __name__ == "__main__":
    steps = {
        "levels": levels,
        "elements": elements,
        "landscape": landscape,
        "series": series,
        "moderate": moderate,
    }
    for step in sys.argv[1:] or steps:
        steps[step]()

"""The design step: design optimisation of sit-to-stand assistance devices (thesis ch. 7).

Reads every requirements file of a folder (the sit-to-stand step with ``percentiles`` writes
them to ``<out>/requirements``) for the device's mobility level, stacks the scenarios into one
problem with a shared design (Fig. 7.2), solves it from the initial design, solves the initial
design with its parameters fixed on the same trajectories, and writes Table 7.1/7.3
(``parameters.csv``, lengths in m), the joint and actuator motions and Fig. 7.8.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from humoc.errors import InputError
from humoc.options import choice
from humoc.studies import device_design_files as files
from humoc.studies.device_design import DEVICES, Device, scenario_from_requirements
from humoc.studies.sit_to_stand_files import read_requirements
from humoc.workflows.output import Reporter, write_results

NAME = "design"


@dataclass(frozen=True)
class DesignSettings:
    """Which device to design.

    Attributes:
        device: a :class:`~humoc.studies.device_design.Device` or its value: ``nurse``
            (severely impaired subjects: trunk, forearm and knee supports) or ``rollator``
            (moderately impaired subjects: a handle).

    Raises:
        InputError: an unknown device.
    """

    device: Device = Device.NURSE

    def __post_init__(self):
        object.__setattr__(self, "device", choice(Device, self.device, "device"))


def load_scenarios(folder: Path, level: str):
    """The scenarios of the requirements files of ``folder`` of mobility level ``level``.

    Raises:
        InputError: no folder, or none of its files of that level.
    """
    if not folder.is_dir():
        raise InputError("--requirements", f"{folder} is no folder", source=str(folder))
    scenarios = []
    for path in sorted(folder.glob("*.json")):
        data = read_requirements(path)
        if data.get("level") == level:
            scenarios.append(scenario_from_requirements(data, path.stem, str(path)))
    if not scenarios:
        raise InputError(
            "--requirements",
            f"holds no requirements file of level {level}",
            "run humoc sts --percentiles (severely impaired) or --percentiles --level "
            "moderately-impaired first",
            source=str(folder),
        )
    return scenarios


def design_folder(
    requirements: Path,
    out: Path,
    settings: DesignSettings | None = None,
    reporter: Reporter | None = None,
) -> dict:
    """Design the device of ``settings`` for the requirements files of the folder
    ``requirements`` and write its files and ``results.json`` (last) into ``out`` (created
    when missing; only after the requirements were read). Returns the results (without the
    header keys of ``results.json``); ``converged`` says whether both problems converged.

    Raises:
        InputError: as :func:`load_scenarios`.
    """
    settings = settings or DesignSettings()
    reporter = reporter or Reporter(echo=False)
    design_class = DEVICES[settings.device]
    scenarios = load_scenarios(requirements, design_class.level)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    reporter.progress(
        f"{settings.device}: {len(scenarios)} scenarios ({', '.join(s.name for s in scenarios)}), "
        f"{3 * len(scenarios) - 1} stages ..."
    )
    optimised = design_class(scenarios).solve()
    reporter.progress(
        f"optimised design: {'converged' if optimised.converged else 'NOT CONVERGED'} in "
        f"{optimised.solution.iterations} iterations, {optimised.wall_s:.1f} s"
    )
    initial = design_class.fixed_initial(scenarios).solve()
    reporter.progress(
        f"initial design (fixed): {'converged' if initial.converged else 'NOT CONVERGED'} in "
        f"{initial.wall_s:.1f} s"
    )
    files.write_design(optimised, initial, out)
    # Table 7.3's prototype cannot reach every handle position (§7.3.1): the rollator's
    # initial design is the prototype with Joint 1 and the segments restored to reach them
    deficit = optimised.design.reach_deficit_m()
    ratio = optimised.squared_torque_integral / initial.squared_torque_integral
    payload = {
        "device": settings.device,
        "converged": optimised.converged and initial.converged,
        "initial_reach_deficit_m": deficit,
        "wall_s": time.perf_counter() - started,
        "optimised": optimised.summary(),
        "initial": initial.summary(),
        "parameters": optimised.parameters_dict(),
        "initial_parameters": initial.parameters_dict(),
        "max_tracking_error_m": optimised.max_tracking_error_m,
        "squared_torque_ratio": ratio,
        "parameters_table": "parameters.csv",
    }
    if hasattr(optimised.design, "prototype"):
        effort = optimised.design_effort / initial.design_effort
        payload["prototype_parameters"] = optimised.design.device.parameters_dict(
            optimised.design.prototype
        )
        payload["effort_ratio"] = effort
        payload["checks"] = optimised.rollator_checks()
        payload["initial_checks"] = initial.rollator_checks()
    payload.update(optimised.extras)
    path = write_results(out, NAME, payload)
    comparison = f"squared torque optimised / initial = {ratio:.3f}"
    if "effort_ratio" in payload:
        comparison += f", effort (7.5a) optimised / initial = {payload['effort_ratio']:.3f}"
    reporter.result(
        f"{settings.device}: {comparison}, largest tracking deviation "
        f"{optimised.max_tracking_error_m:.1e} m"
    )
    reporter.progress(f"wrote {path}")
    return payload

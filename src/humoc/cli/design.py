"""``humoc design``: design optimisation of sit-to-stand assistance devices (thesis ch. 7).

``humoc design nurse --requirements DIR --out DIR`` reads every requirements file of DIR
(``humoc sts --percentiles`` writes them to ``<out>/requirements``) for the device's mobility
level, stacks the scenarios into one problem with a shared design (Fig. 7.2), solves it from
the initial design, solves the initial design with its parameters fixed on the same
trajectories, and writes Table 7.1/7.3, the joint and actuator motions and Fig. 7.8.
"""

from __future__ import annotations

import time
from pathlib import Path

from humoc.cli.common import EXIT_FAILURE, EXIT_OK, add_common
from humoc.cli.output import Reporter, prepare_output_folder, write_results
from humoc.errors import InputError
from humoc.studies import device_design_files as files
from humoc.studies.device_design import DEVICES, scenario_from_requirements
from humoc.studies.sit_to_stand_files import read_requirements

NAME = "design"


def add_parser(commands) -> None:
    parser = commands.add_parser(
        NAME,
        help="optimal design of sit-to-stand assistance devices (thesis ch. 7)",
        description="Optimise the lever lengths and joint positions of a sit-to-stand "
        "assistance device so that it follows the support trajectories and applies the "
        "support forces of every requirements file with the least squared torque (7.3) or "
        "torque and actuator lever arms (7.5). nurse: severely impaired subjects (trunk, "
        "forearm and knee supports); rollator: moderately impaired subjects (a handle).",
        epilog="examples:\n  humoc sts --percentiles --out out/sts\n"
        "  humoc design nurse --requirements out/sts/requirements --out out/nurse",
    )
    parser.add_argument("device", choices=sorted(DEVICES), help="which device")
    parser.add_argument(
        "--requirements",
        type=Path,
        required=True,
        metavar="DIR",
        help="folder of requirements files (humoc-sts-requirements, one per subject)",
    )
    add_common(parser, needs_out=True)


def _scenarios(folder: Path, level: str):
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


def run(args, reporter: Reporter) -> int:
    design_class = DEVICES[args.device]
    scenarios = _scenarios(args.requirements, design_class.level)
    out = prepare_output_folder(args.out, args.force)
    started = time.perf_counter()
    reporter.progress(
        f"{args.device}: {len(scenarios)} scenarios ({', '.join(s.name for s in scenarios)}), "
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
        "device": args.device,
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
        f"{args.device}: {comparison}, largest tracking deviation "
        f"{optimised.max_tracking_error_m:.1e} m"
    )
    reporter.progress(f"wrote {path}")
    if not payload["converged"]:
        reporter.error("a design problem did not converge: results.json says converged=false")
        return EXIT_FAILURE
    return EXIT_OK

"""Thesis §7.1-7.2, Table 7.1: one nurse-type assistance device for the six elderly percentile
subjects. Their assisted sit-to-stand (§6.4.1) gives the support trajectories and forces; the
17-stage problem with the lever lengths and joint positions shared by all scenarios gives the
design, compared with a design derived from the paths alone.

    python examples/ch7_device_design.py [--smoke]

``--smoke`` uses two subjects instead of six.
"""

from __future__ import annotations

import sys

from humoc.anthropometry import PERCENTILE_SUBJECTS, preset
from humoc.model import build_sts_model
from humoc.studies.device_design import NurseDesign, scenario_from_requirements
from humoc.studies.sit_to_stand import solve_series
from humoc.studies.sit_to_stand_files import requirements


def main(smoke: bool = False) -> None:
    subjects = PERCENTILE_SUBJECTS[3:5] if smoke else PERCENTILE_SUBJECTS
    rises = solve_series([build_sts_model(preset(s)) for s in subjects], "severely-impaired")
    scenarios = [
        scenario_from_requirements(requirements(result), name)
        for name, result in zip(subjects, rises, strict=True)
    ]
    optimised = NurseDesign(scenarios).solve()
    initial = NurseDesign(scenarios, fixed_design=True).solve()
    print(
        f"{len(scenarios)} scenarios: converged {optimised.converged}, "
        f"largest tracking error {optimised.max_tracking_error_m:.1e} m"
    )
    print(f"{'parameter':<12}{'optimised m':>12}{'initial m':>12}")
    for (name, value), start in zip(
        optimised.parameters_dict().items(), initial.parameters_dict().values(), strict=True
    ):
        print(f"{name:<12}{value:12.4f}{start:12.4f}")
    ratio = optimised.squared_torque_integral / initial.squared_torque_integral
    print(f"squared torque, optimised / initial design: {ratio:.3f}")


if __name__ == "__main__":
    main("--smoke" in sys.argv)

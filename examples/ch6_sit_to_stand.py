"""Thesis §6.3-6.4, Table 6.2: optimal sit-to-stand of the 50th-percentile elderly male for the
three mobility levels of Table 6.1, with the phase durations beside the thesis's.

    python examples/ch6_sit_to_stand.py [--smoke]

``--smoke`` solves the unimpaired level only (a check that the example runs).
"""

from __future__ import annotations

import sys

from humoc.anthropometry import preset
from humoc.model import build_sts_model
from humoc.studies.sit_to_stand import THESIS_TABLE_6_2, SitToStand


def main(smoke: bool = False) -> None:
    model = build_sts_model(preset("elderly-male-p50"))
    levels = ["unimpaired"] if smoke else ["high-dynamic", "unimpaired", "severely-impaired"]
    print(f"{'level':<20}{'preparation s':>14}{'transfer s':>12}{'thesis':>14}{'iterations':>12}")
    for level in levels:
        result = SitToStand(model, level).solve()
        d = result.phase_durations_s
        thesis = THESIS_TABLE_6_2[level]
        print(
            f"{level:<20}{d['preparation']:14.3f}{d['transfer']:12.3f}"
            f"{thesis[0]:7.2f}/{thesis[1]:.2f}{result.solution.iterations:12d}"
            + ("" if result.converged else "  NOT CONVERGED")
        )
        knee = result.peak_torques_nm()["knee_rotY"]
        error = max(e.max() for e in result.interval_errors().values())
        print(f"{'':<20}peak knee torque {knee:.0f} N m, largest interval error {error:.1e} rad")


if __name__ == "__main__":
    main("--smoke" in sys.argv)

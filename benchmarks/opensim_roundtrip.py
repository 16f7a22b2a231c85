"""Benchmark: the OpenSim round trip of a gait reconstruction (docs/opensim.md).

Given a ``humoc reconstruct`` folder (with its ``ik/`` folder) and the walk it came from, runs
OpenSim 4.6 in its own process (``tests/opensim_probe.py``; OpenSim's CasADi build cannot share
a process with humoc's) and compares with humoc:

* inverse dynamics at the nodes: ``InverseDynamicsSolver`` at humoc's q, qdot, qddot with the
  exported external loads, against humoc's joint torques (per joint: RMS over the stride of the
  difference, in % of the joint's largest torque) and the pelvis residual forces (% body
  weight);
* ``InverseDynamicsTool`` on ``reconstruction.mot`` (OpenSim fits splines to the nodes and
  differentiates them; no filter), the same figures at the nodes;
* ``InverseKinematicsTool`` on the markers humoc's IK fitted (gaps filled, 6 Hz low-pass, as a
  TRC), every coordinate but the pelvis's clamped to humoc's IK bounds, against ``ik/ik.mot``
  (RMS per rotational DoF over the stride, deg).

    PYTHONPATH=src .venv/bin/python benchmarks/opensim_roundtrip.py RECON_DIR WALK.c3d
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from humoc.mocap.opensim_roundtrip import roundtrip_figures  # noqa: E402

if __name__ == "__main__":
    figures = roundtrip_figures(Path(sys.argv[1]), Path(sys.argv[2]))
    print(json.dumps(figures, indent=1))

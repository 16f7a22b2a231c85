"""Benchmark: the OpenSim round trip of a gait reconstruction (figures in docs/opensim.md).

Given a ``humoc reconstruct`` folder (with its ``ik/`` folder) and the walk it came from, runs
OpenSim 4.6 in its own process (``tests/opensim_probe.py``: OpenSim's CasADi build cannot share
a process with humoc's) and compares with humoc (``tests/opensim_compare.py``):

* ``id_nodes``: ``InverseDynamicsSolver`` at humoc's q, qdot, qddot of every node with the
  exported external loads, against humoc's joint torques (per DoF: RMS over the stride of the
  difference in % of the DoF's largest torque) and the pelvis residual forces (% body weight);
* ``id_tool``: ``InverseDynamicsTool`` on ``reconstruction.mot`` (OpenSim's splines through the
  nodes, differentiated; no filter), the same figures at the nodes;
* ``ik``: ``InverseKinematicsTool`` run from ``ik/ik_setup.xml`` (humoc's effective marker
  weights and neutral-pose prior, ``ik/model.osim`` with the joints clamped to humoc's IK
  bounds, ``ik/markers.trc``) over the trial, against ``ik/ik.mot`` over the reconstructed
  stride (RMS per rotational DoF, deg); also without its coordinate tasks, with unit marker
  weights, against humoc's IK of the setup's own problem, with the setup's cost at OpenSim's
  poses over its minimum;
* ``ik_setup_problem``: OpenSim's IK solver started at humoc's solution of the setup's
  problem at 11 frames of the stride (how far it moves: the two tools' objectives agree).

    humoc reconstruct WALK.c3d --static STATIC.c3d --sex female --out RECON_DIR
    PYTHONPATH=src .venv/bin/python benchmarks/opensim_roundtrip.py RECON_DIR WALK.c3d
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "tests"))

import opensim_compare  # noqa: E402


def main(folder: Path, trial: Path) -> dict:
    results = json.loads((folder / "results.json").read_text())
    stride = tuple(results["stride_s"])
    with tempfile.TemporaryDirectory() as scratch:
        return {
            "id_nodes": opensim_compare.inverse_dynamics_at_nodes(folder),
            "id_tool": opensim_compare.inverse_dynamics_tool(folder, Path(scratch) / "id"),
            "id_tool_on_nodes": opensim_compare.inverse_dynamics_tool_on_nodes(
                folder, Path(scratch) / "id_nodes"
            ),
            "ik": opensim_compare.inverse_kinematics_figures(
                Path(results["ik"]).resolve(), trial, Path(scratch) / "ik", stride
            ),
            "ik_setup_problem": opensim_compare.setup_problem_check(
                Path(results["ik"]).resolve(), stride
            ),
        }


if __name__ == "__main__":
    # absolute paths: OpenSim runs in a scratch folder (where it leaves its opensim.log)
    print(json.dumps(main(Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()), indent=1))

"""OpenSim's side of the round-trip tests, run as its own process.

OpenSim 4.6's Python package ships its own CasADi build, which cannot share a process with the
CasADi that humoc uses (whichever loads first breaks the other's import). The tests therefore
compute humoc's numbers in the test process and run this script, which imports only numpy and
opensim, with ``python opensim_probe.py REQUEST.json RESPONSE.json``. A request is one of:

* ``{"task": "kinematics", "model": PATH, "poses": [[q...], ...]}`` -> the model's mass, its
  coordinate names, and per pose every body origin and every marker in ground [m];
* ``{"task": "inverse_dynamics", "model": PATH, "q", "qdot", "qddot": [[...] per node],
  "time": [...], "external_loads": XML or null}`` -> the generalized forces per node
  (``InverseDynamicsSolver`` at the given states: no splines, no filter), with the external
  loads applied from their file at each node's time;
* ``{"task": "inverse_dynamics_tool", "model", "coordinates": MOT, "external_loads": XML,
  "start", "end", "filter_hz", "out": DIR}`` -> the ``.sto`` written by
  ``InverseDynamicsTool`` (its splines and filter);
* ``{"task": "inverse_kinematics_setup", "setup": XML, "out": MOT,
  "without_coordinate_tasks", "unit_marker_weights"}`` -> the ``.mot`` written by
  ``InverseKinematicsTool`` run from a setup file (humoc's ``ik_setup.xml``), optionally with
  its coordinate tasks off or its marker tasks at weight 1;
* ``{"task": "inverse_kinematics_assemble", "model", "markers": TRC, "time", "start_q",
  "marker_weights", "coordinate_weights", "accuracy"}`` -> per frame the pose that
  ``InverseKinematicsSolver`` assembles from ``start_q`` and its squared marker distances.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import opensim


def _mobility_order(model, state) -> list[int]:
    """Index in the state's U vector of each coordinate of the coordinate set (Simbody orders
    the mobilities by its own tree walk, not by the coordinate set)."""
    coordinates = model.getCoordinateSet()
    n = coordinates.getSize()
    for k in range(n):
        coordinates.get(k).setSpeedValue(state, float(k + 1))
    u = state.getU()
    by_value = {round(u.get(i)): i for i in range(n)}
    return [by_value[k + 1] for k in range(n)]


def kinematics(request: dict) -> dict:
    model = opensim.Model(request["model"])
    state = model.initSystem()
    coordinates = model.getCoordinateSet()
    names = [coordinates.get(k).getName() for k in range(coordinates.getSize())]
    bodies = model.getBodySet()
    markers = model.getMarkerSet()
    poses = []
    for q in request["poses"]:
        for k in range(coordinates.getSize()):
            coordinates.get(k).setValue(state, float(q[k]), False)
        model.realizePosition(state)
        poses.append(
            {
                "bodies": {
                    bodies.get(b).getName(): list(
                        bodies.get(b).getPositionInGround(state).to_numpy()
                    )
                    for b in range(bodies.getSize())
                },
                "markers": {
                    markers.get(m).getName(): list(
                        markers.get(m).getLocationInGround(state).to_numpy()
                    )
                    for m in range(markers.getSize())
                },
                "com": list(model.calcMassCenterPosition(state).to_numpy()),
            }
        )
    return {"mass_kg": model.getTotalMass(state), "coordinates": names, "poses": poses}


def inverse_dynamics(request: dict) -> dict:
    model = opensim.Model(request["model"])
    if request.get("external_loads"):
        # As OpenSim's tools do: the ExternalLoads component reads its data file itself.
        loads = opensim.ExternalLoads(request["external_loads"], True)
        model.addModelComponent(loads)
    state = model.initSystem()
    coordinates = model.getCoordinateSet()
    n = coordinates.getSize()
    solver = opensim.InverseDynamicsSolver(model)
    order = _mobility_order(model, state)
    out = []
    for t, q, qdot, qddot in zip(
        request["time"], request["q"], request["qdot"], request["qddot"], strict=True
    ):
        state.setTime(float(t))
        for k in range(n):
            coordinates.get(k).setValue(state, float(q[k]), False)
            coordinates.get(k).setSpeedValue(state, float(qdot[k]))
        model.realizeDynamics(state)
        udot = opensim.Vector(n, 0.0)
        for k in range(n):
            udot.set(order[k], float(qddot[k]))
        forces = solver.solve(state, udot)
        out.append([forces.get(order[k]) for k in range(n)])
    return {
        "coordinates": [coordinates.get(k).getName() for k in range(n)],
        "forces": out,
        "mass_kg": model.getTotalMass(state),
    }


def inverse_dynamics_tool(request: dict) -> dict:
    tool = opensim.InverseDynamicsTool()
    tool.setModelFileName(request["model"])
    tool.setCoordinatesFileName(request["coordinates"])
    tool.setExternalLoadsFileName(request["external_loads"])
    tool.setStartTime(float(request["start"]))
    tool.setEndTime(float(request["end"]))
    tool.setLowpassCutoffFrequency(float(request.get("filter_hz", -1.0)))
    tool.setResultsDir(request["out"])
    tool.setOutputGenForceFileName("inverse_dynamics.sto")
    model = opensim.Model(request["model"])
    mass = model.getTotalMass(model.initSystem())
    tool.setModel(model)
    if not tool.run():
        raise RuntimeError("InverseDynamicsTool failed")
    return {"file": request["out"] + "/inverse_dynamics.sto", "mass_kg": mass}


def inverse_kinematics_setup(request: dict) -> dict:
    """``InverseKinematicsTool`` run from a setup file (its model and marker file names taken
    relative to its folder), writing its motion to ``out`` instead;
    ``without_coordinate_tasks``: the setup's coordinate tasks off; ``unit_marker_weights``:
    every applied marker task at weight 1."""
    setup = Path(request["setup"]).resolve()
    out = Path(request["out"]).resolve()
    tool = opensim.InverseKinematicsTool(str(setup))
    # the file names relative to the setup's folder, whatever the working folder
    tool.set_model_file(str(setup.parent / tool.get_model_file()))
    tool.setMarkerDataFileName(str(setup.parent / tool.getMarkerDataFileName()))
    tasks = tool.getIKTaskSet()
    for k in range(tasks.getSize()):
        task = tasks.get(k)
        if task.getConcreteClassName() == "IKCoordinateTask":
            if request.get("without_coordinate_tasks"):
                task.setApply(False)
        elif request.get("unit_marker_weights") and task.getApply():
            task.setWeight(1.0)
    tool.setResultsDir(str(out.parent))
    tool.setOutputMotionFileName(str(out))
    tool.set_report_errors(False)
    if not tool.run():
        raise RuntimeError("InverseKinematicsTool failed")
    return {"file": str(out)}


def inverse_kinematics_assemble(request: dict) -> dict:
    """``InverseKinematicsSolver.assemble`` at each of the times ``time``, started from the
    pose ``start_q`` of that frame (coordinates in coordinate-set order, rad or m): marker
    weights ``marker_weights`` ({name: w}), coordinate tasks toward the default values
    ``coordinate_weights`` ({name: w}), the coordinates clamped as the model file says.
    Returns the coordinates per frame and the squared distance of each marker in use [m^2]."""
    model = opensim.Model(request["model"])
    coordinates = model.getCoordinateSet()
    state = model.initSystem()
    weight_set = opensim.SetMarkerWeights()
    for name, weight in request["marker_weights"].items():
        weight_set.cloneAndAppend(opensim.MarkerWeight(name, float(weight)))
    reference = opensim.MarkersReference(request["markers"], weight_set)
    tasks = opensim.SimTKArrayCoordinateReference()
    for name, weight in (request.get("coordinate_weights") or {}).items():
        task = opensim.CoordinateReference(
            name, opensim.Constant(coordinates.get(name).getDefaultValue())
        )
        task.setWeight(float(weight))
        tasks.push_back(task)
    solver = opensim.InverseKinematicsSolver(model, reference, tasks, float("inf"))
    solver.setAccuracy(float(request.get("accuracy") or 1e-5))
    names = [coordinates.get(k).getName() for k in range(coordinates.getSize())]
    poses, errors = [], []
    for t, start in zip(request["time"], request["start_q"], strict=True):
        state.setTime(float(t))
        for k, name in enumerate(names):
            coordinates.get(name).setValue(state, float(start[k]), False)
        solver.assemble(state)
        poses.append([coordinates.get(name).getValue(state) for name in names])
        squared = opensim.SimTKArrayDouble()
        solver.computeCurrentSquaredMarkerErrors(squared)
        errors.append(
            {
                solver.getMarkerNameForIndex(i): squared.getElt(i)
                for i in range(solver.getNumMarkersInUse())
            }
        )
    return {"coordinates": names, "q": poses, "squared_marker_errors": errors}


TASKS = {
    "kinematics": kinematics,
    "inverse_dynamics": inverse_dynamics,
    "inverse_dynamics_tool": inverse_dynamics_tool,
    "inverse_kinematics_setup": inverse_kinematics_setup,
    "inverse_kinematics_assemble": inverse_kinematics_assemble,
}


def main(argv: list[str]) -> int:
    with open(argv[1]) as handle:
        request = json.load(handle)
    response = TASKS[request["task"]](request)
    with open(argv[2], "w") as handle:
        json.dump(response, handle, default=lambda v: np.asarray(v).tolist())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))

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
* ``{"task": "inverse_kinematics", "model", "markers": TRC, "start", "end", "out": MOT,
  "marker_names", "free_joints", "coordinate_weights", "accuracy"}`` -> the ``.mot`` written
  by ``InverseKinematicsTool`` (every model marker among ``marker_names``, weight 1; the
  coordinates of joints not in ``free_joints`` clamped to their ranges; optional coordinate
  tasks toward the default values).
"""

from __future__ import annotations

import json
import sys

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


def inverse_kinematics(request: dict) -> dict:
    model = opensim.Model(request["model"])
    free = set(request.get("free_joints") or [])
    coordinates = model.getCoordinateSet()
    for k in range(coordinates.getSize()):
        coordinate = coordinates.get(k)
        coordinate.setDefaultClamped(coordinate.getJoint().getName() not in free)
    tool = opensim.InverseKinematicsTool()
    tool.setModel(model)
    tool.setMarkerDataFileName(request["markers"])
    tool.setStartTime(float(request["start"]))
    tool.setEndTime(float(request["end"]))
    tool.setOutputMotionFileName(request["out"])
    tasks = tool.getIKTaskSet()
    names = set(request.get("marker_names") or [])
    markers = model.getMarkerSet()
    for k in range(markers.getSize()):
        name = markers.get(k).getName()
        if names and name not in names:
            continue
        task = opensim.IKMarkerTask()
        task.setName(name)
        task.setWeight(1.0)
        task.setApply(True)
        tasks.cloneAndAppend(task)
    # optional coordinate tasks pulling coordinates toward their default values, weight per
    # name (Simbody's marker goal is the weighted *mean* of the squared distances, so a
    # weight w here stands for w * (sum of the marker weights) in a sum of squares)
    for name, weight in (request.get("coordinate_weights") or {}).items():
        task = opensim.IKCoordinateTask()
        task.setName(name)
        task.setWeight(float(weight))
        task.setValueType(opensim.IKCoordinateTask.DefaultValue)
        task.setApply(True)
        tasks.cloneAndAppend(task)
    if request.get("accuracy"):
        tool.set_accuracy(float(request["accuracy"]))
    tool.set_report_errors(False)
    if not tool.run():
        raise RuntimeError("InverseKinematicsTool failed")
    return {"file": request["out"]}


TASKS = {
    "kinematics": kinematics,
    "inverse_dynamics": inverse_dynamics,
    "inverse_dynamics_tool": inverse_dynamics_tool,
    "inverse_kinematics": inverse_kinematics,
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

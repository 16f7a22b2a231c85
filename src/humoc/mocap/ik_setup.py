"""OpenSim's inverse kinematics of humoc's IK problem: the setup file of OpenSim's
``InverseKinematicsTool`` that states, as far as OpenSim's IK can, the problem humoc's IK
solved (:mod:`humoc.mocap.inverse_kinematics`).

humoc's IK minimises, per frame, ``sum_i w_ik |p_i(q) - m_ik|^2 + s^2 |q_joints - q_neutral|^2
+ s_smooth^2 |q - q_(k-1)|^2`` within the joint bounds, with ``w_ik`` the marker's weight times
the robust loss's weight of its residual (:mod:`humoc.mocap.ik_robust`) and the markers it
dropped left out. OpenSim's IK minimises ``sum_i w_i |p_i(q) - m_ik|^2 / sum_i w_i +
sum_c w_c (q_c - v_c)^2`` (Simbody's marker goal is the weighted mean of the squared
distances; both sides carry a factor 1/2) with constant weights and the coordinates clamped
to their ranges. The setup written here therefore holds

* one ``IKMarkerTask`` per marker humoc fitted, weighted by its *effective weight*
  (:func:`effective_marker_weights`: its weight times the mean over its frames of the loss's
  weight at the fitted pose), and ``apply`` off for the model's markers humoc left out;
* one ``IKCoordinateTask`` per joint coordinate toward its default value (humoc's neutral
  pose: 0 moved into the bounds) with weight ``s^2 / sum_i w_i``: humoc's neutral-pose prior in
  OpenSim's normalisation;
* the model file (whose joint coordinates are clamped to humoc's IK bounds:
  :func:`humoc.model.osim.write_osim` with ``clamp``), the marker file and the trial's time
  range.

What a frame-by-frame tool with constant weights cannot state is left out: the smoothing
toward the previous frame, and the loss's weights changing from frame to frame (the
effective weights are their average). docs/opensim.md measures what each costs.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from humoc.errors import InputError
from humoc.mocap.ik_robust import robust_weights
from humoc.mocap.inverse_kinematics import InverseKinematicsResult
from humoc.model.osim import DOCUMENT_VERSION

#: File name of the setup in an IK folder.
SETUP_FILE = "ik_setup.xml"
#: File OpenSim's IK writes its motion to when run from the setup (in the setup's folder).
OPENSIM_MOTION_FILE = "opensim_ik.mot"


def effective_marker_weights(
    result: InverseKinematicsResult, weights: Mapping[str, float] | None = None
) -> dict[str, float]:
    """Per marker the IK fitted (``result.marker_names``), the weight it had in the fit on
    average: its weight in ``weights`` (default 1) times the mean, over the frames it was
    present, of the robust loss's weight ``rho'(r)`` of its residual at the fitted pose
    (1 for plain least squares); 0 for a marker the robust IK dropped or never present."""
    weights = weights or {}
    effective = {}
    for j, name in enumerate(result.marker_names):
        residuals = result.residuals_m[:, j]
        residuals = residuals[np.isfinite(residuals)]
        if name in result.excluded_markers or residuals.size == 0:
            effective[name] = 0.0
            continue
        loss = 1.0 if result.robust is None else robust_weights(residuals, result.robust.settings)
        effective[name] = float(weights.get(name, 1.0) * np.mean(loss))
    return effective


def _child(parent: ElementTree.Element, tag: str, text: str | None = None, **attributes):
    element = ElementTree.SubElement(parent, tag, attributes)
    if text is not None:
        element.text = text
    return element


def ik_setup_text(
    marker_weights: Mapping[str, float],
    joint_coordinates: Sequence[str],
    neutral_weight_m_per_rad: float,
    time_range_s: tuple[float, float],
    *,
    model_file: str = "model.osim",
    marker_file: str = "markers.trc",
    output_motion_file: str = OPENSIM_MOTION_FILE,
    name: str = "humoc",
) -> str:
    """The ``InverseKinematicsTool`` setup (OpenSim 4 XML) of the module doc: marker tasks at
    ``marker_weights`` (0: written with ``apply`` off), coordinate tasks toward the default
    values of ``joint_coordinates`` at weight ``neutral_weight_m_per_rad**2`` divided by the
    sum of the marker weights (none when it is 0), over ``time_range_s`` [s]. File names are
    relative to the setup's folder.

    Raises:
        InputError: no marker with a positive weight, a negative or non-finite weight, a
            time range that ends before it starts (a single frame is start = end).
    """
    values = np.array(list(marker_weights.values()), dtype=float)
    if values.size == 0 or not np.all(np.isfinite(values)) or np.any(values < 0):
        raise InputError("marker weights", f"must be finite and 0 or positive, got {values}")
    total = float(values.sum())
    if total <= 0:
        raise InputError("marker weights", "no marker has a positive weight")
    if not (np.all(np.isfinite(time_range_s)) and time_range_s[1] >= time_range_s[0]):
        raise InputError("time range", f"{time_range_s} ends before it starts")
    if not (np.isfinite(neutral_weight_m_per_rad) and neutral_weight_m_per_rad >= 0):
        raise InputError("neutral weight", f"must be 0 or positive, got {neutral_weight_m_per_rad}")
    document = ElementTree.Element("OpenSimDocument", Version=DOCUMENT_VERSION)
    tool = _child(document, "InverseKinematicsTool", name=name)
    _child(tool, "results_directory", ".")
    _child(tool, "model_file", model_file)
    _child(tool, "constraint_weight", "Inf")
    _child(tool, "accuracy", "1e-05")
    _child(tool, "time_range", f"{time_range_s[0]!r} {time_range_s[1]!r}")
    _child(tool, "output_motion_file", output_motion_file)
    _child(tool, "report_errors", "true")
    tasks = _child(_child(tool, "IKTaskSet"), "objects")
    for marker, weight in marker_weights.items():
        task = _child(tasks, "IKMarkerTask", name=marker)
        _child(task, "apply", "true" if weight > 0 else "false")
        _child(task, "weight", repr(float(weight)))
    coordinate_weight = neutral_weight_m_per_rad**2 / total
    for coordinate in joint_coordinates if coordinate_weight > 0 else ():
        task = _child(tasks, "IKCoordinateTask", name=coordinate)
        _child(task, "apply", "true")
        _child(task, "weight", repr(coordinate_weight))
        _child(task, "value_type", "default_value")
        _child(task, "value", "0")
    _child(tool.find("IKTaskSet"), "groups")
    _child(tool, "marker_file", marker_file)
    _child(tool, "coordinate_file", "Unassigned")
    _child(tool, "report_marker_locations", "false")
    ElementTree.indent(document, space="\t")
    return '<?xml version="1.0" encoding="UTF-8" ?>\n' + ElementTree.tostring(
        document, encoding="unicode"
    )


def write_ik_setup(
    path: str | Path,
    marker_weights: Mapping[str, float],
    joint_coordinates: Sequence[str],
    neutral_weight_m_per_rad: float,
    time_range_s: tuple[float, float],
    *,
    model_file: str = "model.osim",
    marker_file: str = "markers.trc",
) -> Path:
    """Write :func:`ik_setup_text` of the same arguments to ``path``; returns the path."""
    path = Path(path)
    text = ik_setup_text(
        marker_weights,
        joint_coordinates,
        neutral_weight_m_per_rad,
        time_range_s,
        model_file=model_file,
        marker_file=marker_file,
    )
    path.write_text(text + "\n")
    return path

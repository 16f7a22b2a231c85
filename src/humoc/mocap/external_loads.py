"""OpenSim external loads: a ``.mot`` of forces, points and torques plus the ``ExternalLoads``
``.xml`` that applies them to bodies of a model (for OpenSim's inverse dynamics, static
optimisation and analyses).

Each load ``id`` (``r``, ``l``) is one ``ExternalForce`` on its body with the columns

* ``ground_force_<id>_v{x,y,z}``: the force on the body [N], in the ground frame;
* ``ground_force_<id>_p{x,y,z}``: its point of application [m], in the ground frame (the
  centre of pressure for a foot);
* ``ground_torque_<id>_{x,y,z}``: the moment about that point that the point forces add (the
  free moment for a foot) [N m], in the ground frame;

the names of the ground reactions in OpenSim's example files, which
:func:`humoc.mocap.ground_reactions` also reads. The ``.xml`` names the ``.mot`` by its file
name, so the two are moved together.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from humoc.mocap.opensim_files import write_storage

#: Document version of the OpenSim 4.6 XML written.
DOCUMENT_VERSION = "40600"


@dataclass(frozen=True)
class AppliedLoad:
    """A force with its point and torque on one body over time, all in the ground frame.

    Attributes:
        body: the OpenSim body it acts on (a segment name, e.g. ``foot_right``).
        force_n, point_m, torque_nm: (n, 3) [N], [m], [N m].
    """

    body: str
    force_n: np.ndarray
    point_m: np.ndarray
    torque_nm: np.ndarray

    def __post_init__(self):
        for name in ("force_n", "point_m", "torque_nm"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.ndim != 2 or value.shape[1] != 3 or not np.all(np.isfinite(value)):
                raise ValueError(f"{name} of the load on {self.body!r} must be finite, (n, 3)")
            object.__setattr__(self, name, value)


def load_columns(identifier: str) -> dict[str, tuple[str, str, str]]:
    """The column names of load ``identifier``: ``force``, ``point``, ``torque`` triples."""
    return {
        "force": tuple(f"ground_force_{identifier}_v{a}" for a in "xyz"),
        "point": tuple(f"ground_force_{identifier}_p{a}" for a in "xyz"),
        "torque": tuple(f"ground_torque_{identifier}_{a}" for a in "xyz"),
    }


def external_loads_xml(loads: Mapping[str, AppliedLoad], data_file: str) -> str:
    """The ``ExternalLoads`` document applying ``loads`` (id -> load) from ``data_file``."""
    document = ElementTree.Element("OpenSimDocument", Version=DOCUMENT_VERSION)
    root = ElementTree.SubElement(document, "ExternalLoads", name="external_loads")
    objects = ElementTree.SubElement(root, "objects")
    for identifier, load in loads.items():
        force = ElementTree.SubElement(objects, "ExternalForce", name=f"ground_{identifier}")
        for tag, text in (
            ("applied_to_body", load.body),
            ("force_expressed_in_body", "ground"),
            ("point_expressed_in_body", "ground"),
            ("force_identifier", f"ground_force_{identifier}_v"),
            ("point_identifier", f"ground_force_{identifier}_p"),
            ("torque_identifier", f"ground_torque_{identifier}_"),
            ("data_source_name", data_file),
        ):
            ElementTree.SubElement(force, tag).text = text
    ElementTree.SubElement(root, "groups")
    ElementTree.SubElement(root, "datafile").text = data_file
    ElementTree.SubElement(root, "external_loads_model_kinematics_file")
    ElementTree.SubElement(root, "lowpass_cutoff_frequency_for_load_kinematics").text = "-1"
    ElementTree.indent(document, space="\t")
    text = ElementTree.tostring(document, encoding="unicode")
    return '<?xml version="1.0" encoding="UTF-8" ?>\n' + text + "\n"


def write_external_loads(
    folder: str | Path,
    time_s: np.ndarray,
    loads: Mapping[str, AppliedLoad],
    stem: str = "external_loads",
) -> tuple[Path, Path]:
    """Write ``<stem>.mot`` and ``<stem>.xml`` into ``folder``; returns their paths.

    Raises:
        ValueError: a load whose rows do not match ``time_s``, or a time column that does not
            increase (OpenSim's splines need distinct times).
    """
    time_s = np.asarray(time_s, dtype=float)
    if time_s.ndim != 1 or np.any(np.diff(time_s) <= 0):
        raise ValueError("the times of external loads must increase strictly")
    columns: dict[str, np.ndarray] = {}
    for identifier, load in loads.items():
        names = load_columns(identifier)
        for part, values in (
            ("force", load.force_n),
            ("point", load.point_m),
            ("torque", load.torque_nm),
        ):
            if values.shape[0] != time_s.size:
                raise ValueError(
                    f"load {identifier!r}: {values.shape[0]} rows, {time_s.size} times"
                )
            columns.update({name: values[:, i] for i, name in enumerate(names[part])})
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    mot = write_storage(folder / f"{stem}.mot", time_s, columns, False, "external loads")
    xml = folder / f"{stem}.xml"
    xml.write_text(external_loads_xml(loads, mot.name), encoding="utf-8")
    return mot, xml

"""An inverse-kinematics output folder, written by ``humoc ik``, read by :func:`load_ik_result`.

Files (all SI unless stated):

* ``ik.mot``: OpenSim storage (version 1, ``inDegrees=yes``): ``time`` [s] and one column per
  DoF named as the model's DoFs; rotations in degrees, pelvis translations in metres (as
  OpenSim's IK writes them).
* ``ik_marker_residuals.sto``: per frame, the distance of each model marker from its measured
  marker [m] (``inDegrees=no``); NaN where the marker was missing.
* ``ik_residuals.csv``: per marker ``marker,mean_m,sd_m,max_m,present`` over the frames it was
  present (like the thesis's Tables 5.1/5.2), then a row ``all`` over every fitted marker and
  frame (markers the robust IK dropped have their own row, not in ``all``).
* ``model.bioMod``: the scaled model for biorbd; ``model.osim``: the same for OpenSim
  (:mod:`humoc.model.osim`; written by ``humoc ik``, its joint coordinates clamped to the
  IK's bounds); ``model.json``: the same model as data
  (segments, DoFs with bounds, markers, contact points, subject, proportions), which
  :func:`load_ik_result` turns back into a :class:`humoc.model.HumanModel`.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from humoc.anthropometry import SegmentParameters, Subject, segment_table
from humoc.errors import InputError
from humoc.mocap.inverse_kinematics import InverseKinematicsResult
from humoc.mocap.opensim_files import read_storage, write_storage
from humoc.model import (
    Axis,
    BodyProportions,
    ContactPoint,
    DegreeOfFreedom,
    DofKind,
    HumanModel,
    Marker,
    ModelKind,
    Segment,
    SegmentTree,
    write_biomod,
)
from humoc.model.osim import write_osim

MOTION_FILE = "ik.mot"
RESIDUALS_FILE = "ik_marker_residuals.sto"
SUMMARY_FILE = "ik_residuals.csv"
BIOMOD_FILE = "model.bioMod"
OSIM_FILE = "model.osim"
MODEL_FILE = "model.json"


@dataclass(frozen=True)
class InverseKinematicsOutput:
    """An IK result read back from a folder, with its model."""

    result: InverseKinematicsResult
    model: HumanModel
    folder: Path


def _in_file_units(result: InverseKinematicsResult, model: HumanModel) -> dict[str, np.ndarray]:
    columns = {}
    for k, dof in enumerate(model.tree.dofs):
        values = result.q[:, k]
        columns[dof.name] = np.degrees(values) if dof.kind is DofKind.ROTATION else values
    return columns


def write_ik_folder(
    folder: str | Path,
    result: InverseKinematicsResult,
    model: HumanModel,
    *,
    clamp: Mapping[str, tuple[float, float]] | None = None,
):
    """Write ik.mot, ik_marker_residuals.sto, ik_residuals.csv, model.bioMod, model.osim and
    model.json; ``clamp``: the IK's bounds of the joint DoFs, which model.osim's coordinates
    are then clamped to (:func:`humoc.model.osim.osim_text`)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_storage(
        folder / MOTION_FILE,
        result.time_s,
        _in_file_units(result, model),
        in_degrees=True,
        name="humoc inverse kinematics",
    )
    write_storage(
        folder / RESIDUALS_FILE,
        result.time_s,
        {name: result.residuals_m[:, j] for j, name in enumerate(result.marker_names)},
        in_degrees=False,
        name="humoc marker residuals [m]",
    )
    with open(folder / SUMMARY_FILE, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["marker", "mean_m", "sd_m", "max_m", "present"])
        for name, stats in result.marker_statistics().items():
            writer.writerow(
                [name, *(f"{stats[k]:.6g}" for k in ("mean_m", "sd_m", "max_m", "present"))]
            )
        fitted = result.fitted_residuals_m
        values = fitted[np.isfinite(fitted)]
        writer.writerow(
            ["all", f"{values.mean():.6g}", f"{values.std():.6g}", f"{values.max():.6g}", ""]
        )
    write_biomod(model.tree, folder / BIOMOD_FILE, title=model.name)
    write_osim(model.tree, folder / OSIM_FILE, model.name, clamp)
    (folder / MODEL_FILE).write_text(json.dumps(model_to_dict(model), indent=1) + "\n")
    return folder


def load_ik_result(folder: str | Path) -> InverseKinematicsOutput:
    """Read an IK output folder (``humoc ik --out DIR``) back: joint angles in radians and
    metres, per-frame residuals, the model, and from the folder's results.json, where there is
    one, the DoFs the IK held, the markers it dropped and the DoFs' fractions at a bound.

    Raises:
        InputError: naming the missing or inconsistent file.
    """
    folder = Path(folder)
    for name in (MOTION_FILE, MODEL_FILE):
        if not (folder / name).is_file():
            raise InputError(
                "ik folder", f"{name} not found", "give a folder written by humoc ik", str(folder)
            )
    model = model_from_dict(json.loads((folder / MODEL_FILE).read_text()))
    motion = read_storage(folder / MOTION_FILE)
    missing = [d for d in model.dof_names if d not in motion.columns]
    if missing:
        raise InputError(
            "ik.mot",
            f"no column for DoF(s) {', '.join(missing)}",
            "write it with humoc ik",
            str(folder / MOTION_FILE),
        )
    in_degrees = motion.in_degrees is not False
    q = np.column_stack(
        [
            np.radians(motion.columns[d.name])
            if d.kind is DofKind.ROTATION and in_degrees
            else np.asarray(motion.columns[d.name], dtype=float)
            for d in model.tree.dofs
        ]
    )
    marker_names: tuple[str, ...] = ()
    residuals = np.zeros((len(motion.time_s), 0))
    if (folder / RESIDUALS_FILE).is_file():
        stored = read_storage(folder / RESIDUALS_FILE)
        marker_names = tuple(stored.columns)
        residuals = np.column_stack([stored.columns[n] for n in marker_names])
    locked: tuple[str, ...] = ()
    dropped: tuple[str, ...] = ()
    fractions: dict[str, float] = {}
    if (folder / "results.json").is_file():  # humoc ik's summary: held DoFs, dropped markers
        summary = json.loads((folder / "results.json").read_text(encoding="utf-8"))
        locked = tuple(d for d in summary.get("locked_dofs", ()) if d in model.dof_names)
        dropped = tuple(m for m in summary.get("markers_dropped", ()) if m in marker_names)
        fractions = {
            d: float(f)
            for d, f in (summary.get("fraction_at_bound") or {}).items()
            if d in model.dof_names
        }
    result = InverseKinematicsResult(
        time_s=np.asarray(motion.time_s, dtype=float),
        q=q,
        dof_names=model.dof_names,
        marker_names=marker_names,
        residuals_m=residuals,
        iterations=np.zeros(len(motion.time_s), dtype=int),
        locked_dofs=locked,
        excluded_markers=dropped,
        fraction_at_bound=fractions,
    )
    return InverseKinematicsOutput(result=result, model=model, folder=folder)


# --- the model as data ----------------------------------------------------------------------


def model_to_dict(model: HumanModel) -> dict:
    """Everything needed to rebuild ``model``: tree, subject, proportions, segment table."""
    tree = model.tree
    table = model.segment_table
    return {
        "kind": str(model.kind),
        "subject": model.subject.to_dict(),
        "proportions": dataclasses.asdict(model.proportions),
        "segment_table": {
            "foot_height_m": table.foot_height_m,
            "segments": {
                name: {
                    "length_m": p.length_m,
                    "mass_kg": p.mass_kg,
                    "com_m": p.com_m,
                    "radii_of_gyration_m": list(p.radii_of_gyration_m),
                }
                for name, p in table.segments.items()
            },
        },
        "segments": [
            {
                "name": s.name,
                "parent": s.parent,
                "joint_position": list(s.joint_position),
                "dofs": [d.to_dict() for d in s.dofs],
                "mass_kg": s.mass_kg,
                "com": list(s.com),
                "inertia": list(s.inertia),
            }
            for s in tree.segments
        ],
        "markers": [
            {"name": m.name, "segment": m.segment, "position": list(m.position), "group": m.group}
            for m in tree.markers
        ],
        "contact_points": [c.to_dict() for c in tree.contact_points],
        "gravity": list(tree.gravity),
        "notes": list(model.notes),
    }


def _bounds(value) -> tuple[float, float] | None:
    return None if value is None else (float(value[0]), float(value[1]))


def model_from_dict(data: dict) -> HumanModel:
    """The inverse of :func:`model_to_dict`."""
    subject = Subject(**{k: v for k, v in data["subject"].items()})
    segments = tuple(
        Segment(
            name=s["name"],
            parent=s["parent"],
            joint_position=tuple(s["joint_position"]),
            dofs=tuple(
                DegreeOfFreedom(
                    name=d["name"],
                    kind=DofKind(d["kind"]),
                    axis=Axis(d["axis"]),
                    position_bounds=_bounds(d["position_bounds"]),
                    velocity_bounds=_bounds(d["velocity_bounds"]),
                    torque_bounds=_bounds(d["torque_bounds"]),
                    description=d.get("description", ""),
                )
                for d in s["dofs"]
            ),
            mass_kg=s["mass_kg"],
            com=tuple(s["com"]),
            inertia=tuple(s["inertia"]),
        )
        for s in data["segments"]
    )
    tree = SegmentTree(
        segments=segments,
        markers=tuple(
            Marker(m["name"], m["segment"], tuple(m["position"]), m["group"])
            for m in data["markers"]
        ),
        contact_points=tuple(
            ContactPoint(
                c["name"], c["segment"], tuple(c["position_m"]), tuple(map(Axis, c["axes"]))
            )
            for c in data["contact_points"]
        ),
        gravity=tuple(data["gravity"]),
    )
    stored = data["segment_table"]
    table = segment_table(subject).with_overrides(
        {name: SegmentParameters.from_mapping(p) for name, p in stored["segments"].items()}
    )
    table = dataclasses.replace(table, foot_height_m=stored["foot_height_m"])
    return HumanModel(
        kind=ModelKind(data["kind"]),
        subject=subject,
        segment_table=table,
        tree=tree,
        proportions=BodyProportions(**data["proportions"]),
        notes=tuple(data.get("notes", ())),
    )

"""Writes a :class:`SegmentTree` as a bioMod file (version 4) that biorbd and biorbd-casadi load.

Each segment becomes a ``segment`` block with its joint offset (``rt``), translations,
rotations (Cardan sequence), ``rangesQ``/``rangesQdot``, mass, COM and diagonal inertia.
Markers and contact points become ``marker`` blocks so that the optimal-control layer decides
per phase which points are in contact; contact points keep their names, and
``results.json`` of ``humoc model`` lists them with their axes.
"""

from __future__ import annotations

from pathlib import Path

from humoc.model.tree import DofKind, SegmentTree


def _fmt(value: float) -> str:
    text = f"{value:.9g}"
    return "0" if text in ("-0", "0") else text


def _vector(values) -> str:
    return " ".join(_fmt(v) for v in values)


def biomod_text(tree: SegmentTree, title: str = "") -> str:
    """The bioMod source of ``tree``."""
    lines = ["version 4", ""]
    if title:
        lines += [f"// {title}", ""]
    lines += [f"gravity {_vector(tree.gravity)}", ""]
    for segment in tree.segments:
        lines.append(f"segment {segment.name}")
        if segment.parent is not None:
            lines.append(f"    parent {segment.parent}")
        lines.append(f"    rt 0 0 0 xyz {_vector(segment.joint_position)}")
        translations = "".join(str(a) for a in segment.translations)
        rotations = "".join(str(a) for a in segment.rotations)
        if translations:
            lines.append(f"    translations {translations}")
        if rotations:
            lines.append(f"    rotations {rotations}")
        # biorbd expects the ranges of the translations first, then the rotations.
        ordered = [d for d in segment.dofs if d.kind is DofKind.TRANSLATION] + [
            d for d in segment.dofs if d.kind is DofKind.ROTATION
        ]
        if ordered:
            lines.append("    rangesQ")
            lines += [f"        {_vector(d.position_bounds)}" for d in ordered]
            lines.append("    rangesQdot")
            lines += [f"        {_vector(d.velocity_bounds)}" for d in ordered]
        lines.append(f"    mass {_fmt(segment.mass_kg)}")
        lines.append(f"    com {_vector(segment.com)}")
        ixx, iyy, izz = segment.inertia
        lines += [
            "    inertia",
            f"        {_fmt(ixx)} 0 0",
            f"        0 {_fmt(iyy)} 0",
            f"        0 0 {_fmt(izz)}",
            "endsegment",
            "",
        ]
    for point in (*tree.markers, *tree.contact_points):
        lines += [
            f"marker {point.name}",
            f"    parent {point.segment}",
            f"    position {_vector(point.position)}",
            "endmarker",
        ]
    lines.append("")
    return "\n".join(lines)


def write_biomod(tree: SegmentTree, path: str | Path, title: str = "") -> Path:
    """Write ``tree`` to ``path`` (parent folders are created) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(biomod_text(tree, title))
    return path

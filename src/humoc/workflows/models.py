"""The anthropometry and model steps: a subject's segment table, a human model as bioMod.

:func:`anthropometry_folder` writes the segment table of a subject (thesis section 2.4) to
``results.json``; :func:`model_folder` builds a human model and writes ``<kind>.bioMod`` with
``results.json`` (DoF names, bounds, contact points, markers). All quantities are SI: lengths
in m, masses in kg, moments of inertia in kg m^2, torques in N m.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from humoc.anthropometry import PROSTHETIC_SHANKS, SegmentTable, Subject, segment_table
from humoc.errors import InputError
from humoc.model import (
    HumanModel,
    ModelKind,
    build_gait_model,
    build_prosthetic_model,
    build_sts_model,
    write_biomod,
)
from humoc.model.osim import write_osim
from humoc.workflows.output import Reporter, write_results

ANTHROPOMETRY = "anthropometry"
MODEL = "model"


def format_segment_table(table: SegmentTable) -> str:
    """A fixed-width text table of every segment (SI units)."""
    s = table.subject
    lines = [
        f"subject: {s.name or '-'} {s.sex}, {s.age_group}, height {s.height_m:.4g} m, "
        f"mass {s.mass_kg:.4g} kg",
    ]
    if s.age_group == "elderly":
        lines.append(
            f"reconstructed adult height {table.adult_height_m:.4f} m (eq. 2.35), "
            f"adult mass {table.adult_mass_kg:.3f} kg (eq. 2.37)"
        )
    lines.append(
        f"foot height {table.foot_height_m:.4f} m; segment masses sum to "
        f"{table.total_mass_kg:.3f} kg (arms and legs counted twice)"
    )
    header = (
        f"{'segment':<12}{'length m':>10}{'mass kg':>9}{'com m':>8}"
        f"{'r_x m':>8}{'r_y m':>8}{'r_z m':>8}{'I_x kgm2':>10}{'I_y kgm2':>10}{'I_z kgm2':>10}"
    )
    lines += [header, "-" * len(header)]
    for name, p in table.segments.items():
        radii = "".join(f"{r:8.4f}" for r in p.radii_of_gyration_m)
        inertia = "".join(f"{i:10.5f}" for i in p.inertia_kgm2)
        lines.append(f"{name:<12}{p.length_m:10.4f}{p.mass_kg:9.3f}{p.com_m:8.4f}{radii}{inertia}")
    return "\n".join(lines)


def anthropometry_json(table: SegmentTable) -> dict:
    """The segment table as the ``results.json`` of ``humoc anthropometry`` (SI units)."""
    return {
        "subject": table.subject.to_dict(),
        "adult_height_m": table.adult_height_m,
        "adult_mass_kg": table.adult_mass_kg,
        "foot_height_m": table.foot_height_m,
        "total_mass_kg": table.total_mass_kg,
        "segments": {
            name: {
                "length_m": p.length_m,
                "mass_kg": p.mass_kg,
                "com_m": p.com_m,
                "radii_of_gyration_m": list(p.radii_of_gyration_m),
                "inertia_kgm2": list(p.inertia_kgm2),
            }
            for name, p in table.segments.items()
        },
    }


@dataclass(frozen=True)
class AnthropometrySettings:
    """No options: the segment table is a function of the subject alone."""


def anthropometry_folder(
    subject: Subject,
    out: Path,
    settings: AnthropometrySettings | None = None,
    reporter: Reporter | None = None,
) -> dict:
    """Write the segment table of ``subject`` as ``out/results.json`` (``out`` is created when
    missing); return the results (without the header keys of ``results.json``)."""
    reporter = reporter or Reporter(echo=False)
    results = anthropometry_json(segment_table(subject))
    out.mkdir(parents=True, exist_ok=True)
    path = write_results(out, ANTHROPOMETRY, results)
    reporter.progress(f"wrote {path}")
    return results


@dataclass(frozen=True)
class ModelSettings:
    """Which model to build.

    Attributes:
        kind: one of :class:`humoc.model.ModelKind` (its value, e.g. ``"gait3d"``).
        prosthesis: a key of ``PROSTHETIC_SHANKS`` (Table 5.3), for ``prosthetic3d`` only.
        torque_limit_nm: joint torque bound of the 3D models [N m] (Table B.3: 50).
    """

    kind: ModelKind | str = ModelKind.GAIT3D
    prosthesis: str = "transfem-gen1"
    torque_limit_nm: float = 50.0

    def __post_init__(self):
        try:
            object.__setattr__(self, "kind", ModelKind(self.kind))
        except ValueError:
            raise InputError(
                "--kind",
                f"unknown model kind {self.kind!r}",
                "use one of " + ", ".join(str(k) for k in ModelKind),
            ) from None
        if self.prosthesis not in PROSTHETIC_SHANKS:
            raise InputError(
                "--prosthesis",
                f"unknown prosthesis {self.prosthesis!r}",
                "use one of " + ", ".join(sorted(PROSTHETIC_SHANKS)),
            )


def build_model(subject: Subject, settings: ModelSettings | None = None) -> HumanModel:
    """The human model of ``settings.kind`` for ``subject``."""
    settings = settings or ModelSettings()
    if settings.kind is ModelKind.GAIT3D:
        return build_gait_model(subject, torque_limit_nm=settings.torque_limit_nm)
    if settings.kind is ModelKind.PROSTHETIC3D:
        return build_prosthetic_model(
            subject,
            PROSTHETIC_SHANKS[settings.prosthesis],
            torque_limit_nm=settings.torque_limit_nm,
        )
    return build_sts_model(subject)


def write_model(model: HumanModel, out: Path, reporter: Reporter | None = None) -> dict:
    """Write ``out/<kind>.bioMod`` and ``out/<kind>.osim``; return its ``results.json`` entry
    (file name, DoFs, bounds, contact points and markers of :meth:`HumanModel.to_dict`)."""
    reporter = reporter or Reporter(echo=False)
    path = write_biomod(model.tree, out / f"{model.kind}.bioMod", title=model.name)
    write_osim(model.tree, out / f"{model.kind}.osim", model.name)
    reporter.progress(f"wrote {path}")
    return {"biomod": path.name, **model.to_dict()}


def model_folder(
    subject: Subject,
    out: Path,
    settings: ModelSettings | None = None,
    reporter: Reporter | None = None,
) -> dict:
    """Build the model of ``settings`` for ``subject`` and write its bioMod and
    ``results.json`` into ``out`` (created when missing); return the results."""
    reporter = reporter or Reporter(echo=False)
    model = build_model(subject, settings)
    out.mkdir(parents=True, exist_ok=True)
    results = {"model": write_model(model, out, reporter)}
    path = write_results(out, MODEL, results)
    reporter.progress(
        f"{model.kind}: {model.nq} DoFs, {len(model.tree.contact_points)} contact "
        f"points, {len(model.tree.markers)} markers; wrote {path}"
    )
    return results

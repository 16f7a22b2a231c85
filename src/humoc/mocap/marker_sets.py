"""Marker sets as data: the Plug-in-Gait definition, user renaming maps, model outputs.

humoc names markers as Vicon's Plug-in-Gait does (``LASI``, ``RHEE``, ...), the names of the
virtual markers of :func:`humoc.model.build_gait_model`. A recording that uses another set is
renamed by a *marker map*; labels without an entry keep their own name.

Marker-map files (two formats, both ``file_label -> humoc_label``):

* JSON, either flat ``{"R.ASIS": "RASI", "L.ASIS": "LASI"}`` or
  ``{"description": "...", "labels": {"R.ASIS": "RASI", ...}}``;
* CSV with two columns ``file_label,humoc_label``; blank lines, lines starting with ``#`` and a
  header row ``file_label,humoc_label`` are ignored.

Labels are compared by :func:`humoc.mocap.labels.normalise_label`: without a subject prefix
(``"Subject:LASI"`` -> ``"LASI"``), case, blanks, dots, underscores or hyphens.
Marker-set *definitions* (a label, the mean of several labels, clusters on a segment, weights)
are in :mod:`humoc.mocap.marker_definitions`.
Maps for the OpenSim Rajagopal gait set and the nimblephysics sit-to-stand set ship with humoc
(``humoc/mocap/marker_maps/*.json``) and are given by name; :func:`choose_marker_map` picks
the map renaming most labels. The readers use marker-set definitions
(:mod:`humoc.mocap.marker_definitions`), which take these maps as renaming-only sets.

Capture software also stores computed points beside the markers (joint angles, forces,
moments, powers, segment axes such as ``PELO``/``LFEA``, ``CentreOfMass``):
:func:`is_model_output` recognises them so that readers keep them apart from the markers.
"""

from __future__ import annotations

import csv
import json
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from humoc.errors import InputError
from humoc.mocap.labels import normalise_label, strip_prefix
from humoc.model.plug_in_gait import PLUG_IN_GAIT_FULL_BODY

_MAP_FOLDER = Path(__file__).parent / "marker_maps"


@dataclass(frozen=True)
class MarkerSet:
    """A named marker set: its labels and which of them each kind of analysis needs.

    ``lower_body_required`` / ``full_body_required`` list the labels that must be present;
    an entry ``"LPSI|SACR"`` is satisfied by any one of its alternatives.
    """

    name: str
    labels: tuple[str, ...]
    lower_body_required: tuple[str, ...]
    full_body_required: tuple[str, ...]
    description: str

    def missing(self, labels: Iterable[str], full_body: bool = False) -> tuple[str, ...]:
        """The required entries (lower or full body) that ``labels`` do not provide."""
        present = set(labels)
        wanted = self.full_body_required if full_body else self.lower_body_required
        return tuple(entry for entry in wanted if not any(a in present for a in entry.split("|")))


def _sided(names: Iterable[str]) -> tuple[str, ...]:
    return tuple(f"{side}{name}" for side in "LR" for name in names)


_PIG_LOWER = (
    *_sided(("ASI",)),
    "LPSI|SACR",
    "RPSI|SACR",
    *_sided(("THI", "KNE", "TIB", "ANK", "HEE", "TOE")),
)
_PIG_UPPER = (
    *_sided(("FHD", "BHD")),
    "C7",
    "T10",
    "CLAV",
    "STRN",
    *_sided(("SHO", "ELB", "WRA", "WRB", "FIN")),
)

#: Vicon Plug-in-Gait (full body): the labels of :mod:`humoc.model.plug_in_gait` plus SACR,
#: which replaces LPSI/RPSI in some labs. Arm wands (UPA, FRM) and RBAK are optional.
PLUG_IN_GAIT = MarkerSet(
    name="plug-in-gait",
    labels=(*PLUG_IN_GAIT_FULL_BODY, "SACR"),
    lower_body_required=_PIG_LOWER,
    full_body_required=_PIG_LOWER + _PIG_UPPER,
    description=(
        "Vicon Plug-in-Gait: 4 head, 5 trunk, 7 per arm (UPA/FRM wands optional), 2+2 pelvis "
        "(or SACR for the two PSIS), 6 per leg (THI KNE TIB ANK HEE TOE)."
    ),
)

#: humoc labels of medial landmarks (CGM 2 names): medial femoral epicondyle and medial
#: malleolus, paired with the lateral KNE and ANK for joint centres.
MEDIAL_MARKERS = {"knee": "KNM", "ankle": "MED"}

#: Plug-in-Gait labels of the pelvis, heel and toe markers the frame and event code uses.
PELVIS_MARKERS = ("LASI", "RASI", "LPSI", "RPSI", "SACR")
FOOT_MARKERS = ("LHEE", "RHEE", "LTOE", "RTOE", "LANK", "RANK")
#: (left, right) pairs whose difference points to the subject's left.
LEFT_RIGHT_PAIRS = (
    ("LASI", "RASI"),
    ("LPSI", "RPSI"),
    ("LSHO", "RSHO"),
    ("LKNE", "RKNE"),
    ("LANK", "RANK"),
    ("LHEE", "RHEE"),
)


@dataclass(frozen=True)
class MarkerMap:
    """Renaming of file labels to humoc labels (``file_label -> humoc_label``)."""

    name: str
    labels: Mapping[str, str] = field(default_factory=dict)
    description: str = ""

    def rename(self, label: str) -> str:
        """The humoc label of a file label (compared by :func:`normalise_label`)."""
        bare = strip_prefix(label)
        return self._normalised().get(normalise_label(bare), bare)

    def matches(self, labels: Iterable[str]) -> int:
        """How many of ``labels`` this map renames."""
        table = self._normalised()
        return sum(normalise_label(label) in table for label in labels)

    def _normalised(self) -> dict[str, str]:
        return {normalise_label(key): value for key, value in self.labels.items()}


#: No renaming beyond stripping subject prefixes.
IDENTITY_MAP = MarkerMap(name="identity")


def _map_from_mapping(data: Mapping, name: str, source: str | None) -> MarkerMap:
    description = ""
    if "labels" in data and isinstance(data["labels"], Mapping):
        description = str(data.get("description", ""))
        data = data["labels"]
    pairs = {}
    for key, value in data.items():
        if not isinstance(key, str) or not isinstance(value, str) or not value.strip():
            raise InputError(
                "marker map",
                f"entry {key!r}: {value!r} is not a pair of labels",
                'write {"file_label": "humoc_label", ...}',
                source,
            )
        pairs[strip_prefix(key)] = value.strip()
    targets = list(pairs.values())
    duplicates = sorted({t for t in targets if targets.count(t) > 1})
    if duplicates:
        raise InputError(
            "marker map",
            f"several file labels map to {', '.join(duplicates)}",
            "map each humoc label from one file label only",
            source,
        )
    return MarkerMap(name=name, labels=pairs, description=description)


def load_marker_map(path: str | Path) -> MarkerMap:
    """Read a marker map from a JSON or two-column CSV file (format in the module doc)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(
            "marker map", "file not found", "give an existing .json or .csv", str(path)
        )
    text = path.read_text(encoding="utf-8")
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as error:
            raise InputError("marker map", f"not valid JSON ({error})", "", str(path)) from error
        if not isinstance(data, Mapping):
            raise InputError(
                "marker map", "expected a JSON object", '{"file_label": "humoc_label"}', str(path)
            )
        return _map_from_mapping(data, path.stem, str(path))
    if path.suffix.lower() == ".csv":
        pairs = {}
        for number, row in enumerate(csv.reader(text.splitlines()), start=1):
            cells = [cell.strip() for cell in row]
            if not cells or not cells[0] or cells[0].startswith("#"):
                continue
            if [c.lower() for c in cells[:2]] == ["file_label", "humoc_label"]:
                continue
            if len(cells) != 2:
                raise InputError(
                    f"marker map line {number}",
                    f"{len(cells)} columns",
                    "write two columns: file_label,humoc_label",
                    str(path),
                )
            pairs[cells[0]] = cells[1]
        return _map_from_mapping(pairs, path.stem, str(path))
    raise InputError(
        "marker map", f"unknown suffix {path.suffix!r}", "use a .json or .csv file", str(path)
    )


def bundled_marker_maps() -> tuple[MarkerMap, ...]:
    """The marker maps shipped in ``humoc/mocap/marker_maps``."""
    return tuple(load_marker_map(p) for p in sorted(_MAP_FOLDER.glob("*.json")))


def as_marker_map(
    marker_map: MarkerMap | Mapping[str, str] | str | Path | None, labels: Iterable[str]
) -> MarkerMap:
    """Turn what a caller gave into a :class:`MarkerMap`.

    ``None`` chooses automatically (:func:`choose_marker_map`), a mapping is used as is, a
    path is read by :func:`load_marker_map`, and a name picks a bundled map.
    """
    if marker_map is None:
        return choose_marker_map(labels)
    if isinstance(marker_map, MarkerMap):
        return marker_map
    if isinstance(marker_map, Mapping):
        return _map_from_mapping(marker_map, "user", None)
    bundled = {m.name: m for m in bundled_marker_maps()}
    if isinstance(marker_map, str) and marker_map in bundled:
        return bundled[marker_map]
    return load_marker_map(marker_map)


def choose_marker_map(labels: Iterable[str]) -> MarkerMap:
    """The bundled map that renames most of ``labels``, or :data:`IDENTITY_MAP`.

    A bundled map is chosen only when it renames at least 8 labels and the recording has
    fewer than 8 Plug-in-Gait labels already.
    """
    labels = [strip_prefix(label) for label in labels]
    if sum(label in PLUG_IN_GAIT.labels for label in labels) >= 8:
        return IDENTITY_MAP
    best = max(bundled_marker_maps(), key=lambda m: m.matches(labels), default=None)
    if best is not None and best.matches(labels) >= 8:
        return best
    return IDENTITY_MAP


#: Label patterns of points that capture software computes (Vicon Plug-in-Gait, CGM 2,
#: Visual3D-like pipelines): joint kinematics and kinetics, segment axes, centre of mass.
_MODEL_OUTPUT_PATTERNS = tuple(
    re.compile(pattern)
    for pattern in (
        r"(Angles?|Power|Force|Moment|GRF|Projections|Progress|Length)$",
        r"^CentreOfMass",
        r"^CenterOfMass",
        # Plug-in-Gait segment axes: origin/anterior/lateral/proximal of each segment.
        r"^[LR]?(PEL|FE|TI|FO|TO|HN|HU|RA|CL|HED|TRX|trx|HEAD|THO)[OALP]$",
        r"_GOM[OALP]?$",
        r"_CGM_?\d",  # CGM 2.x outputs: PELVIS_CGM_2.4O, LHipAngles_CGM_2.4, ...
        r"^[LR](LongFoot|FemFun|FemPat)[OALP]$",
    )
)
#: Model outputs whose values are positions (converted to metres and the internal frame).
_POSITION_OUTPUT = re.compile(
    r"^(CentreOfMass|CenterOfMass)|^[LR]?(PEL|FE|TI|FO|TO|HN|HU|RA|CL|HED|TRX|trx|HEAD|THO)[OALP]$"
    r"|_GOM[OALP]$|^[LR](LongFoot|FemFun|FemPat)[OALP]$|_CGM_?[\d.]+[OALP]$"
)


def is_model_output(label: str, output_groups: Iterable[str] = ()) -> bool:
    """True for a point the capture software computed rather than a marker.

    ``output_groups`` are labels the file itself declares as outputs (C3D POINT:ANGLES,
    FORCES, MOMENTS, POWERS, SCALARS, REACTIONS, MODELED_MARKERS); names are matched by
    pattern otherwise.
    """
    bare = strip_prefix(label)
    if bare in set(output_groups):
        return True
    return any(p.search(bare) for p in _MODEL_OUTPUT_PATTERNS)


def is_position_output(label: str) -> bool:
    """True for a model output that is a position in the lab (segment axes, centre of mass)."""
    return bool(_POSITION_OUTPUT.search(strip_prefix(label)))

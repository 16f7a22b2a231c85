"""Marker sets as definitions: how a lab's labels become humoc's markers.

A *marker-set definition* says, for each humoc marker (Plug-in-Gait names, plus ``SACR`` and
the medial landmarks ``LKNM``/``RKNM`` and ``LMED``/``RMED`` of
:data:`humoc.mocap.marker_sets.MEDIAL_MARKERS`), where it comes from in a file:

* one file label, or a list of alternatives (the first one present is used);
* the mean of several labels (``{"mean": ["L_FM1", "L_FM5"]}``: a toe between the first and
  fifth metatarsal heads), where all of them are recorded;
* a weight for the inverse kinematics (``{"label": "LTHI", "weight": 0.5}``; default 1);

and which file labels are *clusters*: markers kept under their own names and attached to a
named segment of the model (``"thigh_left"``) when the model is scaled. ``required`` lists the
humoc markers a recording must provide for the set to fit (``"LPSI|RPSI|SACR"``: any one).

File format (JSON; ``{S}`` stands for ``L`` and ``R``, ``{side}`` for ``left``/``right``)::

    {
      "name": "my-lab",
      "description": "what the set is",
      "required": ["LASI", "RASI", "LPSI|RPSI|SACR", "{S}KNE", "{S}ANK", "{S}HEE|{S}TOE"],
      "markers": {
        "{S}ASI": ["{S}ASI", "{S}_IAS"],
        "{S}TOE": {"mean": ["{S}_FM1", "{S}_FM5"]},
        "{S}THI": {"label": "{S}_TH1", "weight": 0.5}
      },
      "clusters": {"thigh_{side}": ["{S}_TH2", "{S}_TH3"]}
    }

Labels are compared by :func:`humoc.mocap.labels.normalise_label` (no prefix, case, blanks,
dots, underscores). File labels the set does not mention are kept under their own names (the
scaling attaches them to the nearest segment) and reported as not in the set.

:func:`choose_marker_set` picks, among the bundled definitions
(``humoc/mocap/marker_set_definitions/*.json``) whose required markers a recording has, the
one that explains most of its labels; :func:`resolve_markers` applies it (or a user's set or
renaming map) to a recording.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from humoc.errors import InputError
from humoc.mocap.labels import merge_duplicates, normalise_label
from humoc.mocap.marker_sets import (
    MarkerMap,
    _map_from_mapping,
    bundled_marker_maps,
    load_marker_map,
)

_FOLDER = Path(__file__).parent / "marker_set_definitions"
_SIDES = (("L", "left"), ("R", "right"))
HOW_TO = (
    "write a marker-set file (JSON: name, required, markers, clusters; see docs/mocap.md, "
    "'Marker sets') and give it with --marker-set FILE, or rename labels with --marker-map"
)


@dataclass(frozen=True)
class MarkerSource:
    """Where one humoc marker comes from: ``labels`` (alternatives, or the labels averaged
    when ``mean``) and its IK weight."""

    labels: tuple[str, ...]
    mean: bool = False
    weight: float = 1.0


@dataclass(frozen=True)
class MarkerSetDefinition:
    """A marker set (module doc): humoc marker -> :class:`MarkerSource`, clusters by segment,
    the required humoc markers."""

    name: str
    markers: Mapping[str, MarkerSource]
    clusters: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    required: tuple[str, ...] = ()
    description: str = ""
    cluster_weight: float = 1.0
    source: str | None = None


@dataclass(frozen=True)
class MarkerSetUse:
    """How a recording's labels became markers.

    Attributes:
        name: the set's name.
        defined: humoc marker -> the file labels it was made of.
        unused: file labels the set does not mention (kept under their own names).
        missing: the set's required entries the recording lacks (empty when chosen).
        weights: IK weights other than 1, by marker.
        attachments: cluster markers -> the segment they are attached to.
        chosen_by: ``"labels"`` (recognised by overlap), ``"given"`` (by the user).
        tried: when recognised, each set tried and its number of explained labels.
    """

    name: str
    defined: Mapping[str, tuple[str, ...]]
    unused: tuple[str, ...] = ()
    missing: tuple[str, ...] = ()
    weights: Mapping[str, float] = field(default_factory=dict)
    attachments: Mapping[str, str] = field(default_factory=dict)
    chosen_by: str = "given"
    tried: Mapping[str, int] = field(default_factory=dict)

    @property
    def explained(self) -> int:
        """How many file labels the set uses."""
        return len({label for labels in self.defined.values() for label in labels}) + len(
            self.attachments
        )

    def describe(self) -> str:
        """One line for the console: the set, how chosen, what it left unused."""
        how = "recognised from the labels" if self.chosen_by == "labels" else "as given"
        text = f"marker set {self.name} ({how}): {len(self.defined)} markers defined"
        if self.attachments:
            text += f", {len(self.attachments)} cluster markers"
        if self.unused:
            text += "; labels not in the set (kept as extra markers): " + ", ".join(self.unused)
        return text

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "chosen_by": self.chosen_by,
            "defined": {k: list(v) for k, v in self.defined.items()},
            "unused_labels": list(self.unused),
            "weights": dict(self.weights),
            "attachments": dict(self.attachments),
            "tried": dict(self.tried),
        }


def _expand(text: str) -> list[tuple[str, str]]:
    """``{S}``/``{side}`` templates -> [(text for L/left, "left"), (R/right, "right")]."""
    if "{S}" not in text and "{side}" not in text:
        return [(text, "")]
    return [(text.replace("{S}", s).replace("{side}", side), side) for s, side in _SIDES]


def _side_of(text: str, side: str) -> str:
    letter = dict((b, a) for a, b in _SIDES).get(side, "")
    return text.replace("{S}", letter).replace("{side}", side) if side else text


def _source(entry, where: str, source: str | None) -> tuple[list[str], bool, float]:
    if isinstance(entry, str):
        return [entry], False, 1.0
    if isinstance(entry, list) and entry and all(isinstance(v, str) for v in entry):
        return list(entry), False, 1.0
    if isinstance(entry, Mapping):
        weight = entry.get("weight", 1.0)
        if not isinstance(weight, int | float) or weight < 0:
            raise InputError(where, f"weight {weight!r} is not a number >= 0", "", source)
        for key, mean in (("mean", True), ("label", False), ("labels", False)):
            if key in entry:
                labels, _, _ = _source(entry[key], where, source)
                if mean and len(labels) < 2:
                    raise InputError(where, "a mean needs 2 or more labels", "", source)
                return labels, mean, float(weight)
    raise InputError(
        where,
        f"{entry!r} is not a label, a list of labels, or an object with 'label' or 'mean'",
        'write "LASI": "L_IAS", or {"mean": ["L_FM1", "L_FM5"], "weight": 1}',
        source,
    )


def marker_set_from_dict(data: Mapping, name: str = "", source: str | None = None):
    """A :class:`MarkerSetDefinition` from the JSON object of the module doc."""
    if not isinstance(data, Mapping) or not isinstance(data.get("markers"), Mapping):
        raise InputError("marker set", 'no "markers" object', HOW_TO, source)
    markers: dict[str, MarkerSource] = {}
    for key, entry in data["markers"].items():
        for target, side in _expand(str(key)):
            labels, mean, weight = _source(entry, f"marker set entry {key!r}", source)
            markers[target] = MarkerSource(tuple(_side_of(t, side) for t in labels), mean, weight)
    clusters: dict[str, tuple[str, ...]] = {}
    cluster_weight = 1.0
    for key, entry in dict(data.get("clusters", {})).items():
        labels, _, weight = _source(entry, f"marker set cluster {key!r}", source)
        cluster_weight = weight
        for segment, side in _expand(str(key)):
            clusters[segment] = tuple(_side_of(t, side) for t in labels)
    required = []
    for entry in data.get("required", ()):
        required += [text for text, _ in _expand(str(entry))]
    return MarkerSetDefinition(
        name=str(data.get("name") or name),
        markers=markers,
        clusters=clusters,
        required=tuple(required),
        description=str(data.get("description", "")),
        cluster_weight=cluster_weight,
        source=source,
    )


def load_marker_set(path: str | Path) -> MarkerSetDefinition:
    """Read a marker-set file (JSON, module doc)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("marker set", "file not found", "give an existing .json file", str(path))
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise InputError("marker set", f"not valid JSON ({error})", HOW_TO, str(path)) from error
    return marker_set_from_dict(data, path.stem, str(path))


@functools.cache
def bundled_marker_sets() -> tuple[MarkerSetDefinition, ...]:
    """The definitions shipped in ``humoc/mocap/marker_set_definitions`` (read once)."""
    return tuple(load_marker_set(p) for p in sorted(_FOLDER.glob("*.json")))


def _from_map(renaming: MarkerMap) -> MarkerSetDefinition:
    markers = {target: MarkerSource((label,)) for label, target in renaming.labels.items()}
    return MarkerSetDefinition(name=renaming.name, markers=markers, description="renaming map")


def as_marker_set(given, source: str | None = None) -> MarkerSetDefinition:
    """A definition from what a caller gave: a definition, a :class:`MarkerMap` or mapping
    (renames), the name of a bundled set or map, or a JSON/CSV file (a set when it has a
    ``"markers"`` object, else a renaming map)."""
    if isinstance(given, MarkerSetDefinition):
        return given
    if isinstance(given, MarkerMap):
        return _from_map(given)
    if isinstance(given, Mapping):
        if isinstance(given.get("markers"), Mapping):
            return marker_set_from_dict(given, "user", source)
        return _from_map(_map_from_mapping(given, "user", None))
    text = str(given)
    sets = {d.name: d for d in bundled_marker_sets()}
    if text in sets:
        return sets[text]
    maps = {m.name: m for m in bundled_marker_maps()}
    if text in maps:
        return _from_map(maps[text])
    path = Path(text)
    if not path.is_file():
        raise InputError(
            "marker set",
            f"{text!r} is neither a file nor a bundled set",
            "give a file, or one of " + ", ".join([*sets, *maps]),
            source,
        )
    if path.suffix.lower() == ".json":
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as error:
            raise InputError("marker set", f"not valid JSON ({error})", HOW_TO, text) from error
        if isinstance(data, Mapping) and isinstance(data.get("markers"), Mapping):
            return marker_set_from_dict(data, path.stem, text)
    return _from_map(load_marker_map(path))


def _satisfied(entry: str, present: set[str]) -> bool:
    return any(option in present for option in entry.split("|"))


def _plan(definition: MarkerSetDefinition, labels: Sequence[str], recorded: np.ndarray):
    """Which columns make each humoc marker: {name: (columns, mean)}, cluster columns."""
    columns: dict[str, list[int]] = {}
    for k, label in enumerate(labels):
        columns.setdefault(normalise_label(label), []).append(k)
    plan: dict[str, tuple[tuple[int, ...], bool]] = {}
    taken: set[int] = set()
    for name, src in definition.markers.items():
        found = [
            columns[normalise_label(t)][0] for t in src.labels if normalise_label(t) in columns
        ]
        if src.mean:
            if len(found) == len(src.labels):
                plan[name] = (tuple(found), True)
            continue
        free = [k for k in found if k not in taken]
        with_data = [k for k in free if recorded[k]]
        if free:
            pick = (with_data or free)[0]
            plan[name] = ((pick,), False)
            taken.add(pick)
    clusters = {}
    for segment, cluster in definition.clusters.items():
        for t in cluster:
            for k in columns.get(normalise_label(t), []):
                if k not in taken:
                    clusters[k] = segment
    return plan, clusters


def fit(definition: MarkerSetDefinition, labels: Sequence[str], recorded=None):
    """(number of labels the set explains, its missing required entries) for ``labels``."""
    recorded = np.ones(len(labels), bool) if recorded is None else recorded
    plan, clusters = _plan(definition, labels, recorded)
    present = set(plan)
    missing = tuple(e for e in definition.required if not _satisfied(e, present))
    used = {k for columns, _ in plan.values() for k in columns} | set(clusters)
    return len(used), missing


#: humoc's own marker names: the set preferred when several explain as many labels.
NATIVE_SET = "plug-in-gait"
#: A set that lacks required markers is still chosen when it explains at least this share
#: of a recording's labels (and 3 of them): the recording then just has few markers.
PARTIAL_SHARE = 0.5


def _mostly(explained: int, n_labels: int) -> bool:
    return explained >= 3 and explained >= PARTIAL_SHARE * n_labels


def choose_marker_set(
    labels: Sequence[str], recorded=None, source: str | None = None
) -> tuple[MarkerSetDefinition, dict[str, int]]:
    """The bundled set that fits ``labels`` (all required markers present) and explains most
    of them (ties go to :data:`NATIVE_SET`, then to the smaller set), with the number of
    labels each set explained. When none fits, the set that
    explains most labels if it explains at least :data:`PARTIAL_SHARE` of them (its
    ``missing`` then lists what it lacks); otherwise InputError naming every set tried and
    what it lacked."""
    scores, lacks, fitting = {}, {}, []
    for definition in bundled_marker_sets():
        explained, missing = fit(definition, labels, recorded)
        scores[definition.name] = explained
        lacks[definition.name] = missing
        if not missing:
            fitting.append(definition)
    best_partial = max(scores, key=scores.get) if scores else None
    if not fitting and best_partial and _mostly(scores[best_partial], len(labels)):
        partial = next(d for d in bundled_marker_sets() if d.name == best_partial)
        return partial, scores
    if not fitting:
        tried = "; ".join(
            f"{name} lacks {', '.join(lacks[name])}"
            for name in sorted(scores, key=scores.get, reverse=True)
        )
        raise InputError(
            "marker labels",
            f"no known marker set fits the labels ({', '.join(labels[:12])}"
            + (", ..." if len(labels) > 12 else "")
            + f"). Tried: {tried}",
            HOW_TO,
            source,
        )
    best = max(fitting, key=lambda d: (scores[d.name], d.name == NATIVE_SET, -len(d.markers)))
    return best, scores


def resolve_markers(
    labels: Sequence[str],
    positions_m: np.ndarray,
    marker_set=None,
    source: str | None = None,
    points: Sequence[int] | None = None,
) -> tuple[list[str], np.ndarray, list[str], MarkerSetUse]:
    """Turn a file's marker columns into humoc's markers.

    Args:
        labels: the file's marker labels (subject prefixes may remain).
        positions_m: (n_frames, n_labels, 3) [m] in the file's axes; NaN gaps.
        marker_set: None (recognise a bundled set), or what :func:`as_marker_set` takes.
        source: the file, named in messages.
        points: the file's point number of each label (1-based), named in messages.
    Returns:
        (labels, positions, notes, use): the markers in file order (a label the set renames
        takes its humoc name; labels it does not mention keep theirs) followed by markers
        defined as means; notes on duplicated labels; the :class:`MarkerSetUse`.
    Raises:
        InputError: conflicting duplicated labels, no known set fits, a given set whose
            required markers are missing, or two labels that become one marker.
    """
    labels, positions_m, notes = merge_duplicates(list(labels), positions_m, source, points)
    recorded = np.isfinite(positions_m).all(axis=2).any(axis=0)
    tried: dict[str, int] = {}
    if marker_set is None:
        definition, tried = choose_marker_set(labels, recorded, source)
        chosen_by = "labels"
    else:
        definition = as_marker_set(marker_set, source)
        chosen_by = "given"
        _, missing = fit(definition, labels, recorded)
        if missing:
            raise InputError(
                "marker set",
                f"the recording lacks markers that set {definition.name} requires: "
                + ", ".join(missing),
                "check the labels, or " + HOW_TO,
                source,
            )
    _, missing = fit(definition, labels, recorded)
    if missing and chosen_by == "labels":
        notes.append(
            f"marker set {definition.name} chosen, although the recording lacks "
            + ", ".join(missing)
        )
    plan, clusters = _plan(definition, labels, recorded)
    renamed = {columns[0]: name for name, (columns, mean) in plan.items() if not mean}
    out_labels = [renamed.get(k, label) for k, label in enumerate(labels)]
    out = [positions_m[:, k, :] for k in range(len(labels))]
    defined = {name: tuple(labels[k] for k in columns) for name, (columns, _) in plan.items()}
    for name, (columns, mean) in plan.items():
        if not mean:
            continue
        if name in out_labels:
            notes.append(f"{name} is in the file: kept it rather than the mean of its definition")
            del defined[name]
            continue
        with np.errstate(all="ignore"):
            out.append(np.mean(positions_m[:, list(columns), :], axis=1))
        out_labels.append(name)
    seen: dict[str, int] = {}
    for k, label in enumerate(out_labels):
        if label in seen:
            raise InputError(
                "marker labels",
                f"{label} would come from two file labels ({labels[seen[label]]} and "
                f"{labels[k] if k < len(labels) else 'a mean'}) with set {definition.name}",
                "map each humoc marker from one file label",
                source,
            )
        seen[label] = k
    used = {k for columns, _ in plan.values() for k in columns} | set(clusters)
    weights = {
        name: definition.markers[name].weight
        for name in defined
        if definition.markers[name].weight != 1.0
    }
    attachments = {labels[k]: segment for k, segment in clusters.items()}
    weights.update(
        {
            label: definition.cluster_weight
            for label in attachments
            if definition.cluster_weight != 1
        }
    )
    use = MarkerSetUse(
        name=definition.name,
        defined=defined,
        unused=tuple(label for k, label in enumerate(labels) if k not in used),
        missing=missing,
        weights=weights,
        attachments=attachments,
        chosen_by=chosen_by,
        tried=tried,
    )
    return out_labels, np.stack(out, axis=1), notes, use

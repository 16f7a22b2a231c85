"""Pieces of a self-contained HTML page: sections, tables, images as base64, embedded JSON.

Nothing here refers to the network: styles and the player script are inlined, figures are
``data:`` URIs, data are ``<script type="application/json">`` blocks.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Iterable, Sequence
from importlib.resources import files
from pathlib import Path

from matplotlib.figure import Figure

from humoc.figures import png_bytes

#: The page's generator tag; ``humoc report`` replaces only files that carry it.
GENERATOR = '<meta name="generator" content="humoc report">'

STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 0;
       color: #1d2230; background: #f4f5f8; }
header { background: #1d2a44; color: #fff; padding: 14px 28px; }
header h1 { margin: 0; font-size: 1.4em; }
header p { margin: 4px 0 0; opacity: 0.8; font-size: 0.9em; }
nav { padding: 8px 28px; background: #e6e9f0; font-size: 0.9em; }
nav a { margin-right: 14px; color: #1d2a44; }
main { padding: 8px 28px 40px; max-width: 1200px; }
section { background: #fff; border-radius: 6px; padding: 10px 20px 16px; margin: 16px 0;
          box-shadow: 0 1px 3px rgba(0,0,0,0.08); }
h2 { font-size: 1.2em; border-bottom: 1px solid #dde; padding-bottom: 4px; }
h3 { font-size: 1.0em; margin-bottom: 4px; }
table { border-collapse: collapse; font-size: 0.85em; margin: 6px 0 10px; }
th, td { border: 1px solid #d8dbe4; padding: 3px 8px; text-align: right; }
th { background: #eef0f5; }
td:first-child, th:first-child { text-align: left; }
.note { color: #6a5300; background: #fff8dc; border-left: 3px solid #e0b400;
        padding: 4px 10px; font-size: 0.9em; margin: 6px 0; }
img.figure { max-width: 100%; height: auto; display: block; margin: 6px 0; }
.player canvas { border: 1px solid #d8dbe4; border-radius: 4px; cursor: grab;
                 max-width: 100%; }
.player .controls { display: flex; gap: 10px; align-items: center; margin: 4px 0; }
.player input[type=range] { flex: 1; }
.small { font-size: 0.8em; color: #667; }
"""

ERROR_TRAP = """
window.humocErrors = [];
window.addEventListener("error", function (e) {
  window.humocErrors.push(String(e.message));
  var box = document.getElementById("script-errors");
  if (box) { box.textContent = window.humocErrors.join("\\n"); box.hidden = false; }
  document.title = "SCRIPT ERROR: " + e.message;
});
"""


def escape(text) -> str:
    return html.escape(str(text), quote=True)


def number(value, digits: int = 4) -> str:
    """A value for a table cell: floats to ``digits`` significant digits, None as a dash."""
    if value is None:
        return "&ndash;"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float | int):
        if isinstance(value, float) and not math.isfinite(value):
            return "&ndash;"
        return f"{value:.{digits}g}" if isinstance(value, float) else str(value)
    return escape(value)


def table(header: Sequence[str], rows: Iterable[Sequence], caption: str = "") -> str:
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{number(v)}</td>" for v in row) + "</tr>" for row in rows)
    cap = f"<caption>{escape(caption)}</caption>" if caption else ""
    return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def note(text: str) -> str:
    return f'<p class="note">{escape(text)}</p>'


def section(anchor: str, title: str, body: str) -> str:
    return f'<section id="{escape(anchor)}"><h2>{escape(title)}</h2>{body}</section>'


def image_data(data: bytes, mime: str, alt: str) -> str:
    encoded = base64.b64encode(data).decode("ascii")
    return f'<img class="figure" alt="{escape(alt)}" src="data:{mime};base64,{encoded}">'


def image_file(path: Path, alt: str) -> str:
    """A PNG file as an inline image."""
    return image_data(Path(path).read_bytes(), "image/png", alt)


def figure_image(figure: Figure, alt: str, dpi: int = 110) -> str:
    """The figure as an inline PNG, cropped to its content."""
    return image_data(png_bytes(figure, dpi), "image/png", alt)


def _json_safe(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if hasattr(value, "tolist"):
        return _json_safe(value.tolist())
    return value


def json_block(element_id: str, data) -> str:
    """Data as an inert JSON script block (NaN as null; ``</`` escaped)."""
    text = json.dumps(_json_safe(data), separators=(",", ":"), allow_nan=False)
    text = text.replace("</", "<\\/")
    return f'<script type="application/json" id="{escape(element_id)}">{text}</script>'


def player(element_id: str, data: dict, caption: str) -> str:
    """A stick-figure player (``player.js``) for ``data`` (see :mod:`humoc.report.animation`)."""
    element_id = f"player-data-{element_id}"
    return (
        f'<div class="player" data-source="{escape(element_id)}" data-frame="0" data-played="0">'
        '<canvas width="900" height="480"></canvas>'
        '<div class="controls"><button type="button">Pause</button>'
        '<input type="range" min="0" max="0" value="0" step="1">'
        '<span class="frame-time"></span>'
        '<span class="small">frame <span class="frame-index">0</span></span></div>'
        f'<p class="small">{escape(caption)} Drag to orbit, wheel to zoom.</p></div>'
        + json_block(element_id, data)
    )


def player_script() -> str:
    return files("humoc.report").joinpath("player.js").read_text()


def page(title: str, subtitle: str, sections: Sequence[tuple[str, str, str]]) -> str:
    """The whole page; ``sections`` are (anchor, title, body html)."""
    links = "".join(f'<a href="#{escape(a)}">{escape(t)}</a>' for a, t, _ in sections)
    body = "".join(section(a, t, b) for a, t, b in sections)
    return (
        "<!DOCTYPE html>\n"
        '<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f"{GENERATOR}"
        f"<title>{escape(title)}</title><style>{STYLE}</style>"
        f"<script>{ERROR_TRAP}</script></head><body>"
        f"<header><h1>{escape(title)}</h1><p>{escape(subtitle)}</p></header>"
        f"<nav>{links}</nav><main>"
        '<pre id="script-errors" class="note" hidden></pre>'
        f"{body}</main><script>{player_script()}</script></body></html>\n"
    )

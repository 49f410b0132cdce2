"""SVG of the cut drawing, in millimetres, for laser software (Inkscape, LightBurn).

The document is ``width``/``height`` in mm with a ``viewBox`` in mm, so one
user unit is one millimetre.  SVG's y axis points down: points are written as
``(x, -y)``.  Layers are Inkscape layer groups ``MARK``, ``LABEL``, ``HOLES``, ``CUT``
(same order, meaning and colours as the DXF: marks blue, tile labels green, holes magenta, cuts
red); cut paths are hairlines, one ``<path>`` per contour, inner contours first.  Parts whose deployed
footprints overlap (snap-ring parts) are drawn laid flat as on their print
plates, like the DXF (see :mod:`auxfab.fab.exporters.drawing`).
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from .drawing import MARK_SIZE, drawing
from .layout import Layout

__all__ = ["write", "MARGIN_MM"]

#: Blank margin around the drawing.
MARGIN_MM = 5.0
_STROKE = 'fill="none" stroke-width="0.1"'


def _num(x: float) -> str:
    return f"{x:.4f}".rstrip("0").rstrip(".") if x != 0 else "0"


def _path(ring: np.ndarray) -> str:
    pts = " L".join(f"{_num(x)},{_num(-y)}" for x, y in ring)
    return f'<path d="M{pts} Z"/>'


def write(lay: Layout, path: Path, *, kerf_mm: float = 0.0, labels: bool = True) -> None:
    """Write the cut drawing of ``lay`` as SVG (see :func:`auxfab.fab.exporters.drawing.drawing`)."""
    d = drawing(lay, kerf_mm=kerf_mm, labels=labels)
    x0, y0, x1, y1 = d.bounds
    if lay.bed is not None:  # a plate drawing shows the whole bed
        x0, y0, x1, y1 = min(x0, 0.0), min(y0, 0.0), max(x1, lay.bed[0]), max(y1, lay.bed[1])
    if lay.flat is not None:  # the note under the flat layout stays on the page
        for _x, y, th, _ in d.texts:
            y0, y1 = min(y0, y - th), max(y1, y + th)
    x0, y0, x1, y1 = x0 - MARGIN_MM, y0 - MARGIN_MM, x1 + MARGIN_MM, y1 + MARGIN_MM
    w, h = x1 - x0, y1 - y0
    out = [
        '<?xml version="1.0" encoding="UTF-8" standalone="no"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" '
        f'version="1.1" width="{_num(w)}mm" height="{_num(h)}mm" viewBox="{_num(x0)} {_num(-y1)} {_num(w)} {_num(h)}">',
        f"<title>{escape(lay.name)}</title>",
        '<g id="MARK" inkscape:groupmode="layer" inkscape:label="MARK" fill="#0000ff" stroke="#0000ff">',
    ]
    for x, y, th, text in d.texts:
        out.append(f'<text x="{_num(x)}" y="{_num(-y)}" font-size="{_num(th)}" font-family="DejaVu Sans" '
                   f'stroke="none" text-anchor="middle" dominant-baseline="central">{escape(text)}</text>')
    for x, y in d.crosses:
        out.append(f'<path {_STROKE} d="M{_num(x - MARK_SIZE)},{_num(-y)} H{_num(x + MARK_SIZE)} '
                   f'M{_num(x)},{_num(-y - MARK_SIZE)} V{_num(-y + MARK_SIZE)}"/>')
    out.append("</g>")
    out.append('<g id="LABEL" inkscape:groupmode="layer" inkscape:label="LABEL" fill="#00ff00" stroke="none">')
    for x, y, th, text in d.labels:
        out.append(f'<text x="{_num(x)}" y="{_num(-y)}" font-size="{_num(th)}" font-family="DejaVu Sans" '
                   f'text-anchor="middle" dominant-baseline="central">{escape(text)}</text>')
    out.append("</g>")
    out.append(f'<g id="HOLES" inkscape:groupmode="layer" inkscape:label="HOLES" stroke="#ff00ff" {_STROKE}>')
    out.extend(f'<circle cx="{_num(x)}" cy="{_num(-y)}" r="{_num(r)}"/>' for x, y, r in d.holes)
    out.append("</g>")
    out.append(f'<g id="CUT" inkscape:groupmode="layer" inkscape:label="CUT" stroke="#ff0000" {_STROKE}>')
    out.extend(_path(r) for r in (*d.inner, *d.outer))
    out.append("</g>")
    out.append("</svg>")
    Path(path).write_text("\n".join(out) + "\n", encoding="utf-8")

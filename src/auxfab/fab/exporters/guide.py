"""``assembly.svg`` and ``assembly.png``: the assembly guide (:mod:`auxfab.fab.guide`) drawn.

Two panels side by side, both the deployed panel at the assembly angle seen
from above: step 1 shows only the T1 parts, step 2 the whole panel; every
tile carries its variant ID.  The numbered steps are printed below.  The SVG
is in millimetres (one user unit is one mm, y down).
"""

from __future__ import annotations

from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np

from ..parts import T_COLORS

__all__ = ["write_svg", "write_png"]

_GAP = 15.0  # mm between the two panels
_LINE = 6.0  # mm per line of steps


def _frame(guide) -> tuple[float, float, float, float]:
    b = np.array([t.outline.bounds for t in guide.tiles])
    return float(b[:, 0].min()), float(b[:, 1].min()), float(b[:, 2].max()), float(b[:, 3].max())


def _hex(kind: int, light: bool = False) -> str:
    r, g, b, _ = T_COLORS[kind]
    if light:
        r, g, b = (int(255 - (255 - c) * 0.35) for c in (r, g, b))
    return f"#{r:02x}{g:02x}{b:02x}"


def _rings(poly) -> list[np.ndarray]:
    return [np.asarray(r.coords) for p in getattr(poly, "geoms", [poly]) for r in (p.exterior, *p.interiors)]


def write_svg(guide, path: Path) -> None:
    """Write the guide as SVG (mm)."""
    x0, y0, x1, y1 = _frame(guide)
    w, h = x1 - x0, y1 - y0
    steps_h = _LINE * (len(guide.steps) + 2)
    width, height = 2 * w + _GAP + 20, h + steps_h + 30
    out = ['<?xml version="1.0" encoding="UTF-8" standalone="no"?>',
           f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{width:.1f}mm" height="{height:.1f}mm" '
           f'viewBox="0 0 {width:.3f} {height:.3f}" font-family="DejaVu Sans">',
           f"<title>assembly guide: {len(guide.tiles)} parts at {guide.angle_deg:g} degrees</title>"]
    for panel, shown in ((0, [t for t in guide.tiles if t.kind == 0]), (1, list(guide.tiles))):
        dx, dy = 10 - x0 + panel * (w + _GAP), 20 + y1  # page = (x + dx, dy - y)
        out.append(f'<g id="step{panel + 1}">')
        out.append(f'<text x="{10 + panel * (w + _GAP):.2f}" y="12" font-size="5">Step {panel + 1}</text>')
        for t in shown:
            d = " ".join("M" + " L".join(f"{x + dx:.3f},{dy - y:.3f}" for x, y in r) + " Z" for r in _rings(t.outline))
            out.append(f'<path d="{d}" fill="{_hex(t.kind)}" fill-rule="evenodd" stroke="#222" stroke-width="0.3" '
                       f'data-part="{t.part}" data-id="{t.id}"/>')
            c = t.outline.representative_point()
            out.append(f'<text x="{c.x + dx:.2f}" y="{dy - c.y:.2f}" font-size="4" text-anchor="middle" '
                       f'dominant-baseline="central" class="id">{escape(t.id)}</text>')
        out.append("</g>")
    top = 20 + h + 12
    out.append('<g id="steps" font-size="4">')
    for i, s in enumerate(guide.steps):
        out.append(f'<text x="10" y="{top + i * _LINE:.2f}">{i + 1}. {escape(s)}</text>')
    counts = ", ".join(f"{i}: {c}" for i, c in guide.counts)
    out.append(f'<text x="10" y="{top + len(guide.steps) * _LINE:.2f}">Parts: {escape(counts)}</text>')
    out += ["</g>", "</svg>", ""]
    Path(path).write_text("\n".join(out), encoding="utf-8")


def write_png(guide, path: Path, *, dpi: int = 120) -> None:
    """Write the guide as PNG (matplotlib, Agg)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import PatchCollection
    from matplotlib.figure import Figure
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MPath

    x0, y0, x1, y1 = _frame(guide)
    fig = Figure(figsize=(12, 7.5))
    FigureCanvasAgg(fig)
    axes = [fig.add_axes((0.02 + 0.49 * i, 0.3, 0.47, 0.62)) for i in range(2)]
    for i, ax in enumerate(axes):
        patches = []
        for t in guide.tiles:
            if i == 0 and t.kind == 1:
                continue
            for p in getattr(t.outline, "geoms", [t.outline]):
                rings = [np.asarray(r.coords) for r in (p.exterior, *p.interiors)]
                codes = [c for r in rings for c in [MPath.MOVETO] + [MPath.LINETO] * (len(r) - 2) + [MPath.CLOSEPOLY]]
                patches.append(PathPatch(MPath(np.concatenate(rings), codes), facecolor=_hex(t.kind),
                                         edgecolor="#222222", linewidth=0.5))
            c = t.outline.representative_point()
            ax.text(c.x, c.y, t.id, ha="center", va="center", fontsize=8, weight="bold")
        # one collection, not a patch each: add_patch updates the data limits patch by patch (set below)
        ax.add_collection(PatchCollection(patches, match_original=True), autolim=False)
        ax.set_xlim(x0 - 2, x1 + 2)
        ax.set_ylim(y0 - 2, y1 + 2)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title(f"Step {i + 1}: " + ("lay out the T1 parts" if i == 0 else "add the T2 parts"), fontsize=11)
    text = "\n".join(f"{i + 1}. {s}" for i, s in enumerate(guide.steps))
    text += "\nParts: " + ", ".join(f"{i}: {c}" for i, c in guide.counts)
    fig.text(0.02, 0.26, text, va="top", fontsize=9, wrap=True)
    from .png import save_png

    save_png(fig, path, dpi=dpi)

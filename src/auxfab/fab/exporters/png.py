"""PNG previews (matplotlib, Agg): the deployed panel or a print plate, seen from above.

Parts are filled with their T1/T2 colours, holes and pin holes left white;
a plate preview also draws the bed.  Axes are in mm.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from .drawing import drawing
from .layout import Layout, placed_outline

__all__ = ["write", "save_png", "COMPRESS_LEVEL"]

#: zlib level of the previews.  Level 1 encodes a 1200-pixel preview about twice as fast as PIL's default 6
#: for files about a quarter larger: previews are looked at, not archived, and a 12 x 12 run writes ten.
COMPRESS_LEVEL = 1


def save_png(fig, path, *, dpi: float) -> None:
    """Write a matplotlib figure as PNG at :data:`COMPRESS_LEVEL`."""
    fig.savefig(path, format="png", dpi=dpi, pil_kwargs={"compress_level": COMPRESS_LEVEL})


def _patch(poly, color):
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MPath

    verts, codes = [], []
    for ring in (poly.exterior, *poly.interiors):
        xy = np.asarray(ring.coords)
        verts.extend(xy)
        codes.extend([MPath.MOVETO] + [MPath.LINETO] * (len(xy) - 2) + [MPath.CLOSEPOLY])
    return PathPatch(MPath(np.asarray(verts), codes), facecolor=color, edgecolor="#222222", linewidth=0.4)


def write(lay: Layout, path: Path, *, dpi: int = 150, title: str | None = None) -> None:
    """Write a preview of ``lay``.

    Parameters
    ----------
    lay : Layout
    path : Path
    dpi : int
        Resolution; the figure is 8 inches on its long side.
    title : str, optional
        Default: the layout's name and part count.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.collections import PatchCollection
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Rectangle

    # the preview shows lay.items (the deployed panel), not the flat cut arrangement of stacked parts
    d = drawing(replace(lay, flat=None), labels=True)
    x0, y0, x1, y1 = d.bounds
    if lay.bed is not None:
        x0, y0, x1, y1 = min(x0, 0.0), min(y0, 0.0), max(x1, lay.bed[0]), max(y1, lay.bed[1])
    w, h = max(x1 - x0, 1.0), max(y1 - y0, 1.0)
    scale = 8.0 / max(w, h)
    fw, fh = max(w * scale, 3.0) + 1.0, max(h * scale, 3.0) + 1.0
    fig = Figure(figsize=(fw, fh))
    FigureCanvasAgg(fig)
    # fixed margins in inches (ticks, the mm label, the title), not tight_layout: that draws the figure
    # once more to measure it, every text included
    ax = fig.add_axes((0.7 / fw, 0.5 / fh, 1 - 0.85 / fw, 1 - 0.85 / fh))
    if lay.bed is not None:
        ax.add_patch(Rectangle((0, 0), *lay.bed, facecolor="#f4f4f4", edgecolor="#888888", linewidth=0.8))
    # collections, not one add_patch per outline: the axes limits are set below, and a 30 x 30 panel has
    # thousands of outlines and holes (add_patch updates the data limits patch by patch)
    patches = []
    for part, m in lay.items:
        geom = placed_outline(part, m)
        color = np.asarray(part.color, float) / 255.0
        patches += [_patch(poly, color) for poly in getattr(geom, "geoms", [geom])]
    ax.add_collection(PatchCollection(patches, match_original=True), autolim=False)
    holes = [Circle((x, y), r) for x, y, r in d.holes]
    ax.add_collection(PatchCollection(holes, facecolor="white", edgecolor="#222222", linewidth=0.3), autolim=False)
    drawn = set()  # deployed, the two parts of a hinge label it alike at one point: draw it once
    for x, y, th, text in d.texts:  # th in mm; the figure shows `scale` inches per mm
        size = th * scale * 72.0 * 0.7
        if size < 2.0 or (round(x, 3), round(y, 3), text) in drawn:  # unreadable at this scale (a wall-sized
            continue  # panel: thousands of texts for nothing), or drawn already
        drawn.add((round(x, 3), round(y, 3), text))
        ax.text(x, y, text, ha="center", va="center", fontsize=float(np.clip(size, 3.0, 10.0)), color="#111111")
    ax.set_xlim(x0 - 2, x1 + 2)
    ax.set_ylim(y0 - 2, y1 + 2)
    ax.set_aspect("equal")
    ax.set_xlabel("mm")
    ax.set_title(title or f"{lay.name}: {len(lay.items)} part(s)" + (" (deployed)" if lay.deployed else ""))
    save_png(fig, path, dpi=dpi)

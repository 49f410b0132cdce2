"""``strain.png``: the finite-element strain field of a bridged sheet's worst neck (matplotlib, Agg).

The picture shows the modelled piece of the sheet (the neck and its two tile
corners) coloured by the largest principal strain at the worse end of the
deployment range, the peak marked, and the allowable in the title.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...core.records import NeckField

__all__ = ["write_strain"]


def write_strain(field: NeckField, path: str | Path, *, dpi: int = 150) -> Path:
    """Write ``field`` as a PNG picture at ``path`` (atomically).

    Parameters
    ----------
    field : NeckField
        From :attr:`auxfab.core.records.FabricationReport.strain_field`.
    path : path
    dpi : int

    Returns
    -------
    Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ...io.atomic import atomic_path
    from .png import save_png

    target = Path(path)
    pts = np.asarray(field.points, float)
    pct = 100.0 * np.asarray(field.strain, float)
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    try:
        art = ax.tripcolor(_triangulation(field, pts), pct, shading="gouraud", cmap="inferno", vmin=0.0,
                           vmax=max(100.0 * field.allowable, float(pct.max())))
        for ring in (field.region.exterior, *field.region.interiors):
            xy = np.asarray(ring.coords)
            ax.plot(xy[:, 0], xy[:, 1], color="#333333", linewidth=0.6)
        ax.plot(*field.at, marker="x", color="#00c0ff", markersize=9, mew=2)
        bar = fig.colorbar(art, ax=ax)
        bar.set_label("largest principal strain (%)")
        bar.ax.axhline(100.0 * field.allowable, color="#00c0ff", linewidth=1.5)
        kind = "bent" if field.bent else "straight"
        ax.set_title(f"worst neck (hinge {field.hinge}, {kind}): peak {100 * field.peak:.2f}% "
                     f"at x, allowable {100 * field.allowable:g}%", fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlabel("mm")
        ax.set_ylabel("mm")
        fig.tight_layout()
        with atomic_path(target) as tmp:
            save_png(fig, tmp, dpi=dpi)
    finally:
        plt.close(fig)
    return target


def _triangulation(field: NeckField, pts: np.ndarray):
    """A Delaunay triangulation of the quadrature points, without the triangles outside the modelled region."""
    import shapely
    from matplotlib.tri import Triangulation

    tri = Triangulation(pts[:, 0], pts[:, 1])
    centre = pts[tri.triangles].mean(axis=1)
    tri.set_mask(~shapely.contains_xy(field.region.buffer(1e-6), centre[:, 0], centre[:, 1]))
    return tri

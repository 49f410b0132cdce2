"""The caliper of the fabrication tests: the thinnest feature of a written mesh or drawing, as a slicer or a
laser sees it (issues 25 and 28).

A feature thinner than a minimum ``w`` is a piece the opening by ``w`` (erode by ``w / 2``, dilate back)
removes that reaches more than half of ``w`` past what it keeps (a strand, whisker pillar, sliver or
island; the rounding of an ordinary corner reaches less), a piece the erosion splits (a neck) or a hole
it opens (a wall).
"""

from __future__ import annotations

import numpy as np
import shapely

from conftest import mesh_section

DUST = 1e-4  # mm²: a piece this small is the section's own rounding, not material


def _polygons(g) -> list:
    return [p for p in shapely.get_parts(g) if p.geom_type == "Polygon" and p.area > DUST]


def _holes(g) -> int:
    return sum(1 for p in _polygons(g) for r in p.interiors if shapely.Polygon(r).area > DUST)


def thin_features(sec, w: float) -> list[tuple[str, object]]:
    """``[(kind, piece)]`` of the section ``sec`` narrower than ``w`` (see the module docstring)."""
    opened = sec.buffer(-w / 2, quad_segs=16).buffer(w / 2, quad_segs=16)
    out = []
    for g in _polygons(sec.difference(opened)):
        far = max(opened.boundary.distance(shapely.Point(c)) for c in g.exterior.coords) if not opened.is_empty \
            else np.inf
        if not g.intersects(opened.buffer(1e-6)) or far > w / 2 + 0.01:
            out.append(("strand", g))
    for p in _polygons(sec):
        eroded = p.buffer(-w / 2, quad_segs=16)
        if len(_polygons(eroded)) > 1:
            out.append(("neck", p))
        if _holes(eroded) < _holes(p):
            out.append(("wall", p))
    return out


def section_heights(mesh, above: float) -> list[float]:
    """Heights just above, between and just below the mesh's vertex heights, over ``above``."""
    z = np.unique(np.round(mesh.vertices[:, 2], 4))
    out = []
    for a, b in zip(z[:-1], z[1:]):
        if b - a >= 1e-3:
            d = min(0.01, (b - a) / 4)
            out += [h for h in (a + d, (a + b) / 2, b - d) if h > above]
    return out


def thinnest_feature(mesh, minimum: float, above: float) -> tuple[float, float, str] | None:
    """``(width, z, kind)`` of the mesh's thinnest feature under ``minimum`` (0.01 mm steps), or None."""
    worst = None
    for z in section_heights(mesh, above):
        sec = mesh_section(mesh, z)
        if sec.is_empty or not thin_features(sec, minimum):
            continue
        lo, hi = 0.0, minimum
        while hi - lo > 0.01:
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if thin_features(sec, mid) else (mid, hi)
        kind = thin_features(sec, hi)[0][0] if thin_features(sec, hi) else "strand"
        worst = min(worst or (np.inf, 0.0, ""), (round(hi, 3), round(float(z), 3), kind))
    return worst




def thinnest_outline_feature(geometry, minimum: float) -> tuple[float, str] | None:
    """``(width, kind)`` of the thinnest feature under ``minimum`` of a flat ``geometry`` (0.01 mm steps)."""
    if not thin_features(geometry, minimum):
        return None
    lo, hi = 0.0, minimum
    while hi - lo > 0.01:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if thin_features(geometry, mid) else (mid, hi)
    found = thin_features(geometry, hi)
    return round(hi, 3), found[0][0] if found else "strand"

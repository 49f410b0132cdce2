"""Text as outlines (mm), for IDs debossed into parts and labels on plates.

The glyphs come from DejaVu Sans Bold as bundled with matplotlib, so the
lettering is the same on every machine, with or without system fonts.
Bold strokes at the sizes used here (3-6 mm cap height) are 0.6-1.2 mm wide:
two or more nozzle widths, so a debossed ID prints legibly.
"""

from __future__ import annotations

import numpy as np

__all__ = ["text_outline", "fit_text"]

#: Cap height of DejaVu Sans as a fraction of the font size.
_CAP = 0.729


def text_outline(text: str, cap_height: float, *, mirror: bool = False):
    """The outline of ``text`` (a shapely geometry, mm), centred on the origin.

    Parameters
    ----------
    text : str
    cap_height : float
        Height of the capitals (mm).
    mirror : bool
        Mirror in ``x``: text on a bed face then reads correctly when the
        part is turned over and seen from below.

    Examples
    --------
    >>> g = text_outline("T1-A", 4.0)
    >>> round(g.bounds[3] - g.bounds[1], 1)
    4.0
    >>> 15 < g.area < 30
    True
    """
    import shapely
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import TextPath

    path = TextPath((0.0, 0.0), text, size=cap_height / _CAP,
                    prop=FontProperties(family="DejaVu Sans", weight="bold"))
    shape = shapely.Polygon()
    # glyph contours nest (outer, counter, ...): the even-odd union of the rings is the text
    for ring in path.to_polygons(closed_only=True):
        xy = np.asarray(ring, float)
        if len(xy) >= 3:
            shape = shape.symmetric_difference(shapely.Polygon(xy).buffer(0))
    x0, y0, x1, y1 = shape.bounds
    from shapely import affinity

    shape = affinity.translate(shape, -(x0 + x1) / 2, -(y0 + y1) / 2)
    return affinity.scale(shape, -1.0, 1.0, origin=(0, 0)) if mirror else shape


def fit_text(text: str, region, *, largest: float = 5.0, smallest: float = 2.5, mirror: bool = False):
    """``(outline, cap height)`` of ``text`` at the largest cap height in ``[smallest, largest]`` that fits
    inside ``region``, or ``None``.

    The text is centred on the region's pole of inaccessibility (the point
    farthest from its boundary) and turned, in steps of 15 degrees, to the
    direction in which it fits largest.

    Parameters
    ----------
    text : str
    region : shapely.Polygon or MultiPolygon
        Where the letters may go (mm).
    largest, smallest : float
        Cap-height bounds (mm).
    """
    import shapely
    from shapely import affinity

    pieces = [g for g in getattr(region, "geoms", [region]) if g.geom_type == "Polygon" and not g.is_empty]
    if not pieces:
        return None
    poly = max(pieces, key=lambda g: g.area)
    base = text_outline(text, 1.0, mirror=mirror)
    best = None
    for centre in _centres(poly):
        for angle in range(0, 180, 15):
            unit = affinity.rotate(base, angle, origin=(0, 0))
            size = _largest_fit(poly, unit, centre, smallest, largest)
            if size is not None and (best is None or size > best[0] + 1e-9):
                best = (size, affinity.translate(affinity.scale(unit, size, size, origin=(0, 0)), centre.x, centre.y))
    if best is None:
        return None
    return (best[1] if best[1].is_valid else shapely.make_valid(best[1])), best[0]


def _centres(poly) -> list:
    """Candidate text centres: the pole of inaccessibility, and the middle of the region's deepest part.

    In an elongated region every point of its spine is about as deep as the
    pole, and the pole may lie at an end; the centroid of the region eroded to
    90 % of the pole's depth is the spine's middle.
    """
    from shapely.ops import polylabel

    pole = polylabel(poly, tolerance=0.05)
    depth = poly.exterior.distance(pole)
    for hole in poly.interiors:
        depth = min(depth, hole.distance(pole))
    core = poly.buffer(-0.9 * depth)
    out = [pole]
    if not core.is_empty:
        middle = max(getattr(core, "geoms", [core]), key=lambda g: g.area).centroid
        if poly.contains(middle):
            out.insert(0, middle)
    return out


def _largest_fit(poly, unit, centre, smallest: float, largest: float) -> float | None:
    """Largest scale of ``unit`` (text of cap height 1 at the origin) inside ``poly`` at ``centre``, by bisection."""
    from shapely import affinity

    def fits(s: float) -> bool:
        return poly.contains(affinity.translate(affinity.scale(unit, s, s, origin=(0, 0)), centre.x, centre.y))

    if not fits(smallest):
        return None
    lo, hi = smallest, largest
    if fits(hi):
        return hi
    while hi - lo > 0.05:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo

"""What every silhouette reader shares: one clean simple contour, and a provisional shape.

Each reader (:mod:`.svg`, :mod:`.image`, :mod:`.glyph`) turns a drawing into
**one closed simple contour**: the largest outer outline, holes ignored,
counter-clockwise, with ``y`` pointing up (SVG and image coordinates are
flipped).  Silhouettes carry no anchors; :mod:`auxfab.design.tessellate` chooses
them, and :func:`provisional_shape` puts anchors at quarter arc lengths when
a silhouette is read as a plain shape.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import InputFormatError
from ..core.geometry import resample_polyline, signed_area
from ..core.model import Shape

__all__ = ["clean_contour", "largest_contour", "provisional_shape", "anchored_shape"]


def clean_contour(points: np.ndarray, source: str, max_points: int = 2000) -> np.ndarray:
    """One simple CCW contour from a (possibly messy) closed polyline.

    Self-intersections are resolved (shapely ``make_valid``), the largest
    piece's exterior is kept, consecutive duplicates dropped and the result
    resampled by arc length to at most ``max_points`` points.

    Parameters
    ----------
    points : (M, 2) float
        Closed polyline, last point may repeat the first.
    source : str
        Used in error messages.

    Returns
    -------
    (K, 2) float, CCW, first point not repeated.
    """
    import shapely
    from shapely.geometry import Polygon

    p = np.asarray(points, float)
    if len(p) >= 2 and np.allclose(p[0], p[-1]):
        p = p[:-1]
    if len(p) < 3:
        raise InputFormatError(f"{source}: the outline has fewer than 3 points; draw a closed shape")
    poly = shapely.make_valid(Polygon(p))
    parts = [g for g in getattr(poly, "geoms", [poly]) if g.geom_type == "Polygon" and g.area > 0]
    if not parts:
        raise InputFormatError(f"{source}: the outline encloses no area; draw a closed shape")
    best = max(parts, key=lambda g: g.area)
    ring = np.asarray(best.exterior.coords)[:-1]
    keep = np.ones(len(ring), bool)
    keep[1:] = np.any(np.diff(ring, axis=0) != 0, axis=1)
    ring = ring[keep]
    if len(ring) > max_points:
        closed = np.vstack([ring, ring[:1]])
        ring = resample_polyline(closed, max_points + 1)[:-1]
    if signed_area(ring) < 0:
        ring = ring[::-1]
    return np.ascontiguousarray(ring)


def largest_contour(contours: list[np.ndarray], source: str, what: str) -> np.ndarray:
    """The cleaned contour of the largest of ``contours``; :class:`InputFormatError` saying ``what`` when none has area.

    Parameters
    ----------
    contours : list of (M_i, 2) float
        Closed polylines.
    source, what : str
        The input's name and what is missing, for the error message.

    Returns
    -------
    (K, 2) float, CCW (see :func:`clean_contour`).
    """
    if not contours:
        raise InputFormatError(f"{source}: {what}")
    areas = [abs(signed_area(c)) if len(c) >= 3 else 0.0 for c in contours]
    i = int(np.argmax(areas))
    if areas[i] <= 0.0:
        raise InputFormatError(f"{source}: {what}")
    return clean_contour(contours[i], source)


def provisional_shape(contour: np.ndarray, name: str = "S", n: int = 200) -> Shape:
    """A :class:`~auxfab.core.model.Shape` of ``n`` points with anchors at quarter arc lengths.

    Used when a silhouette is read as a plain shape; :mod:`auxfab.design.tessellate`
    chooses real anchors.
    """
    closed = np.vstack([contour, contour[:1]])
    pts = resample_polyline(closed, n + 1)[:-1]
    a0, a1, a2, a3 = (int(i) for i in np.arange(4) * n // 4)
    return Shape(pts, (a0, a1, a2, a3), name)



def anchored_shape(contour: np.ndarray, markers: np.ndarray, name: str = "S", spacing: int = 200) -> Shape:
    """A :class:`~auxfab.core.model.Shape` of ``contour`` with its anchors where the ``markers`` sit.

    ``P0`` is the first marker (in document order); ``P1..P3`` follow it
    counter-clockwise along the outline.  Each marker is moved onto the
    outline (its nearest point), which becomes a vertex; every vertex of the
    contour is kept, and each segment is split into equal pieces at most a
    ``spacing``-th of the perimeter long (at least two), so that every edge has
    points between its anchors.

    Parameters
    ----------
    contour : (K, 2) float
        CCW, first point not repeated.
    markers : (4, 2) float
        The anchors' positions, ``P0`` first.

    >>> sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    >>> s = anchored_shape(sq, np.array([[1, 1], [0, 1], [0, 0], [1, 0]], float), spacing=8)
    >>> s.anchor_points.tolist(), s.n
    ([[1.0, 1.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]], 8)
    """
    p = np.asarray(contour, float)
    seg = np.roll(p, -1, axis=0) - p
    length = np.hypot(*seg.T)
    cum = np.concatenate([[0.0], np.cumsum(length)])
    arcs = []
    for m in np.asarray(markers, float):  # the nearest point of each segment, then the nearest of those
        t = np.clip(np.einsum("ij,ij->i", m - p, seg) / np.maximum(length**2, 1e-300), 0.0, 1.0)
        i = int(np.argmin(np.hypot(*(p + t[:, None] * seg - m).T)))
        arcs.append(cum[i] + t[i] * length[i])
    total = cum[-1]
    order = np.argsort(np.mod(np.asarray(arcs) - arcs[0], total), kind="stable")  # P0, then the others CCW
    stops = np.mod(np.asarray(arcs)[order], total)
    h = total / max(spacing, 1)
    knots = np.unique(np.concatenate([cum[:-1], stops]))  # the vertices and the anchors, by arc length
    nxt = np.append(knots[1:], total)
    pieces = np.maximum(2, np.ceil((nxt - knots) / h)).astype(int)
    s = np.concatenate([k + (b - k) * np.arange(n) / n for k, b, n in zip(knots, nxt, pieces)])
    start = np.concatenate([[0], np.cumsum(pieces)[:-1]])
    at = {float(k): int(j) for k, j in zip(knots, start)}
    closed = np.vstack([p, p[:1]])
    xy = np.column_stack([np.interp(s, cum, closed[:, 0]), np.interp(s, cum, closed[:, 1])])
    idx = [at[float(x)] for x in stops]
    return Shape(xy, (idx[0], idx[1], idx[2], idx[3]), name)

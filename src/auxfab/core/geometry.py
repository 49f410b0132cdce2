"""Polygon helpers: signed area, simplicity, resampling (pure numpy/shapely)."""

from __future__ import annotations

import numpy as np

from .errors import InvalidShape

__all__ = [
    "signed_area",
    "is_simple",
    "perimeter",
    "rotation_matrix",
    "turn_about",
    "contour_normals",
    "resample_polyline",
    "polygon_area",
    "ring_area",
    "similarity_transform",
    "allocate",
    "close_cracks",
]


def signed_area(points: np.ndarray) -> float:
    """Signed area of a closed polygon (shoelace); positive when CCW.

    Parameters
    ----------
    points : (N, 2) float
        Polygon vertices, first point not repeated.

    >>> signed_area(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))
    1.0
    """
    p = np.asarray(points, dtype=float)
    # centre first: far from the origin the shoelace terms cancel catastrophically
    p = p - p.mean(axis=0)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


polygon_area = signed_area


def ring_area(ring: np.ndarray) -> float:
    """Unsigned shoelace area of a ring ``(N, 2)`` (first point not repeated), about the origin.

    Unlike :func:`signed_area` it does not centre the points first: it is the
    area the wall measurement's dust threshold (:func:`auxfab.fab.walls.section_topology`)
    and :func:`auxfab.fab.solids.footprint` were set with, on rings of a few mm
    near the origin.

    >>> ring_area(np.array([[0, 0], [0, 1], [1, 1], [1, 0]], float))
    1.0
    """
    x, y = np.asarray(ring, float).T
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def perimeter(points: np.ndarray, closed: bool = True) -> float:
    """Length of a polyline ``(N, 2)``, closed by default."""
    p = np.asarray(points, dtype=float)
    d = np.diff(np.vstack([p, p[:1]]) if closed else p, axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum())


def is_simple(points: np.ndarray) -> bool:
    """True when the closed polygon ``(N, 2)`` has no self-intersection."""
    import shapely

    ring = shapely.LinearRing(np.asarray(points, dtype=float))
    return bool(ring.is_simple) and bool(ring.is_valid)


def rotation_matrix(theta: float) -> np.ndarray:
    """``(2, 2)`` matrix of a CCW rotation by ``theta`` radians."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def turn_about(points: np.ndarray, centre: np.ndarray, angles) -> np.ndarray:
    """``points (m, 2)`` each turned counter-clockwise about ``centre (2,)`` by its own angle (radians, ``(m,)``).

    The one place the edge-end turns (the search's dual wedges, the optimizer's corner constraint) rotate.

    >>> turn_about(np.array([[1.0, 0.0], [2.0, 0.0]]), np.zeros(2), np.array([0.0, np.pi / 2])).round(9).tolist()
    [[1.0, 0.0], [0.0, 2.0]]
    """
    d = np.asarray(points, float) - centre
    cs, sn = np.cos(angles), np.sin(angles)
    return centre + np.stack([cs * d[:, 0] - sn * d[:, 1], sn * d[:, 0] + cs * d[:, 1]], axis=1)


def contour_normals(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(normals (N, 2), spans (N,))`` of the closed contour ``points (N, 2)``: each point's unit outward normal
    (whichever way the contour runs) from the chord between its two neighbours, and that chord's length.

    >>> n, s = contour_normals(np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float))
    >>> n.round(3).tolist()[0], s.round(3).tolist()
    ([-0.707, -0.707], [1.414, 1.414, 1.414, 1.414])
    """
    p = np.asarray(points, float)
    tangent = np.roll(p, -1, axis=0) - np.roll(p, 1, axis=0)
    spans = np.maximum(np.hypot(*tangent.T), 1e-300)
    ccw = np.sign(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
    return ccw * np.stack([tangent[:, 1], -tangent[:, 0]], axis=1) / spans[:, None], spans


def resample_polyline(points: np.ndarray, count: int) -> np.ndarray:
    """Resample an open polyline to ``count`` points equally spaced by arc length.

    Both end points are kept exactly.

    Parameters
    ----------
    points : (M, 2) float
        Polyline vertices, ``M >= 2``.
    count : int
        Number of output points, ``>= 2``.

    Returns
    -------
    (count, 2) float
    """
    p = np.asarray(points, dtype=float)
    seg = np.hypot(*np.diff(p, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    t = np.linspace(0.0, s[-1], count)
    out = np.column_stack([np.interp(t, s, p[:, 0]), np.interp(t, s, p[:, 1])])
    out[0], out[-1] = p[0], p[-1]
    return out


def similarity_transform(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares similarity (rotation, uniform scale, translation) mapping ``src`` to ``dst``.

    The one similarity fit of auxfab (anchor frames, contour alignment,
    candidate pairs); it works on stacks of point sets at once.

    Parameters
    ----------
    src, dst : (..., K, 2) float
        Corresponding points, ``K >= 2``; leading axes broadcast.

    Returns
    -------
    matrix : (..., 2, 2) float
        ``scale * R`` (no reflection); the identity when ``src`` is one point repeated.
    offset : (..., 2) float
        So that ``src @ matrix.T + offset`` is close to ``dst``.

    >>> m, o = similarity_transform(np.array([[0, 0], [1, 0]], float), np.array([[1, 1], [1, 3]], float))
    >>> np.round(np.array([[1, 0]]) @ m.T + o, 12).tolist()
    [[1.0, 3.0]]
    """
    a, b = np.asarray(src, float), np.asarray(dst, float)
    ca, cb = a.mean(axis=-2), b.mean(axis=-2)
    za = ((a - ca[..., None, :]) @ np.array([1.0, 1j]))[..., None, :]  # (..., 1, K)
    zb = ((b - cb[..., None, :]) @ np.array([1.0, 1j]))[..., :, None]  # (..., K, 1)
    # conj(za) . zb as a matrix product: the same rounding as np.vdot, for one pair or a stack
    num = (np.conj(za) @ zb)[..., 0, 0]
    den = (np.conj(za) @ np.swapaxes(za, -1, -2))[..., 0, 0].real
    ok = den > 0
    safe = np.where(ok, den, 1.0)
    wr, wi = np.where(ok, num.real / safe, 1.0), np.where(ok, num.imag / safe, 0.0)
    matrix = np.stack([np.stack([wr, -wi], axis=-1), np.stack([wi, wr], axis=-1)], axis=-2)
    return matrix, cb - (matrix @ ca[..., :, None])[..., 0]


def allocate(lengths: np.ndarray, total: int, minimum: int = 2) -> np.ndarray:
    """Split ``total`` segments over edges in proportion to ``lengths`` (largest remainder).

    Parameters
    ----------
    lengths : (K,) float
        Edge lengths.
    total : int
        Segments in all, at least ``minimum * K``.
    minimum : int
        Segments every edge gets at least.

    Returns
    -------
    (K,) int, summing to ``total``.

    >>> allocate(np.array([1.0, 1.0, 2.0, 0.0]), 16).tolist()
    [4, 4, 6, 2]
    """
    lengths = np.asarray(lengths, float)
    k = len(lengths)
    if total < minimum * k:
        raise InvalidShape(f"{total} points cannot give {k} edges {minimum} segments each; use at least {minimum * k}")
    spare = total - minimum * k
    share = lengths / lengths.sum() * spare
    base = np.floor(share).astype(int)
    order = np.argsort(-(share - base), kind="stable")
    base[order[: spare - base.sum()]] += 1
    return base + minimum


def close_cracks(polygon, eps: float = 1e-3):
    """``polygon`` with its zero-width slits closed: a morphological closing by ``eps`` with mitred joins.

    Boolean operations on outlines that run along each other (fillets meeting
    trim arcs, a neck's side on a tile's edge) can leave a boundary that runs
    into the material and straight back: a slit of no width that GEOS still
    calls valid.  A laser would cut it, and Triangle's refinement runs away at
    it.  Growing by ``eps`` and shrinking back closes every gap narrower than
    ``2 eps`` and leaves the rest of the outline where it was (mitred joins
    keep corners sharp).

    Parameters
    ----------
    polygon : shapely Polygon or MultiPolygon
    eps : float
        Half the widest gap closed, in the polygon's units.

    Examples
    --------
    >>> import shapely
    >>> slit = shapely.Polygon([(0, 0), (4, 0), (4, 2), (2, 2), (2, 1), (2, 2), (0, 2)])
    >>> closed = close_cracks(slit)
    >>> len(slit.exterior.coords), len(closed.exterior.coords), round(closed.area, 9)
    (8, 5, 8.0)
    """
    return polygon.buffer(eps, join_style="mitre").buffer(-eps, join_style="mitre")

"""Polygon helpers: signed area, simplicity, resampling (pure numpy/shapely)."""

from __future__ import annotations

import numpy as np

__all__ = [
    "signed_area",
    "is_simple",
    "perimeter",
    "rotation_matrix",
    "resample_polyline",
    "polygon_area",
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

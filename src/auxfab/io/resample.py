"""Resampling a shape to N points, edge by edge, keeping the anchors exactly."""

from __future__ import annotations

import numpy as np

from ..errors import InvalidShape
from ..geometry import is_simple, perimeter, resample_polyline
from ..model import Shape

__all__ = ["resample", "allocate"]


def allocate(lengths: np.ndarray, total: int, minimum: int = 2) -> np.ndarray:
    """Split ``total`` segments over edges in proportion to ``lengths`` (largest remainder).

    Every edge gets at least ``minimum`` segments.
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


def resample(shape: Shape, n: int = 100) -> Shape:
    """Resample ``shape`` to ``n`` points.

    Each edge is resampled by arc length with a point count in proportion to
    its length; anchors stay exactly where they are and the new ``P0`` is
    point 0.

    Raises
    ------
    InvalidShape
        When ``n < 8`` or when the resampled contour would self-intersect
        (narrow features need more points).
    """
    if int(n) != n or n < 8:
        raise InvalidShape(f"cannot resample shape {shape.name!r} to {n} points; use at least 8")
    edges = shape.edges()
    lengths = np.array([perimeter(e, closed=False) for e in edges])
    counts = allocate(lengths, int(n))
    parts = [resample_polyline(e, c + 1)[:-1] for e, c in zip(edges, counts)]
    pts = np.vstack(parts)
    anchors = tuple(int(a) for a in np.concatenate([[0], np.cumsum(counts)[:-1]]))
    if not is_simple(pts):
        raise InvalidShape(
            f"shape {shape.name!r}: resampling to {n} points makes the contour cross itself; use more points (--points)"
        )
    return Shape(pts, anchors, shape.name)

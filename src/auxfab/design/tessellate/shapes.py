"""Shape helpers of the anchor search: outlines, warps, opened corners, cheap CDD repair, IoU estimates."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ...core.errors import InvalidShape
from ...core.geometry import allocate, is_simple, resample_polyline, signed_area, turn_about
from ...core.model import Shape
from ...core.tiling import swap_edge_curves
from ..similarity import iou, posed_iou, silhouette_iou, valid_polygon

__all__ = ["Outline", "monotone_edges", "best_fit_iou", "silhouette_iou", "posed_iou", "dual_wedges", "open_corners"]


@dataclass(frozen=True, eq=False)
class Outline:
    """A closed silhouette with arc-length evaluation.

    Attributes
    ----------
    name : str
    contour : (K, 2) float
        CCW, first point not repeated.
    """

    name: str
    contour: np.ndarray
    # derived in __post_init__: cumulative arc length (K + 1,) and the closed contour (K + 1, 2)
    _cum: np.ndarray = field(init=False, repr=False)
    _closed: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        c = np.asarray(self.contour, float)
        if signed_area(c) < 0:
            c = c[::-1]
        closed = np.vstack([c, c[:1]])
        seg = np.hypot(*np.diff(closed, axis=0).T)
        object.__setattr__(self, "contour", c)
        object.__setattr__(self, "_cum", np.concatenate([[0.0], np.cumsum(seg)]))
        object.__setattr__(self, "_closed", closed)

    @property
    def length(self) -> float:
        """Perimeter."""
        return float(self._cum[-1])

    @property
    def area(self) -> float:
        return signed_area(self.contour)

    def at(self, s: np.ndarray) -> np.ndarray:
        """Points at arc-length fractions ``s`` (any shape, wraps mod 1) -> ``s.shape + (2,)``."""
        s = np.asarray(s, float)
        t = np.mod(s, 1.0).ravel() * self.length
        x = np.interp(t, self._cum, self._closed[:, 0])
        y = np.interp(t, self._cum, self._closed[:, 1])
        return np.stack([x, y], axis=-1).reshape(s.shape + (2,))

    def shape(self, anchors_s: Sequence[float], counts: Sequence[int], name: str | None = None) -> Shape:
        """A :class:`Shape` with anchors at fractions ``anchors_s`` and ``counts[k]`` segments on edge ``k``."""
        parts = []
        for k in range(4):
            a, b = anchors_s[k], anchors_s[(k + 1) % 4]
            span = (b - a) % 1.0
            parts.append(self.edge_points(a, span, counts[k] + 1)[:-1])
        pts = np.vstack(parts)
        a1, a2, a3 = (int(x) for x in np.cumsum(counts)[:-1])
        return Shape(pts, (0, a1, a2, a3), name or self.name)

    def edge_points(self, start: float, span: float, count: int) -> np.ndarray:
        """``(count, 2)`` points of the outline from fraction ``start`` over ``span``, keeping its corners.

        The original vertices inside the span are kept and the result is
        resampled by arc length, so sharp tips survive.
        """
        t0, t1 = start * self.length, (start + span) * self.length
        cum = self._cum
        n = len(self.contour)
        # vertices strictly inside (t0, t1) on the unwrapped outline
        reps = np.concatenate([cum[:-1] + self.length * r for r in (0, 1, 2)])
        idx = np.flatnonzero((reps > t0) & (reps < t1))
        verts = np.vstack([self.contour[idx % n]]) if len(idx) else np.zeros((0, 2))
        poly = np.vstack([self.at(np.array([start])), verts, self.at(np.array([start + span]))])
        return resample_polyline(poly, count)


def monotone_edges(shape: Shape, turn: str) -> Shape | None:
    """``shape`` with each edge's hinge distance made non-decreasing (isotonic regression).

    Points move along their rays from the hinge; a cheap stand-in for the
    exact CDD repair of :mod:`auxfab.optimize`, used to score candidates.
    None when the moved contour crosses itself.
    """
    from scipy.optimize import isotonic_regression

    pts = shape.points.copy()
    for k in range(4):
        idx = shape.edge_indices(k)
        if turn != "ccw":
            idx = idx[::-1]
        c = pts[idx[0]]
        d = pts[idx[1:]] - c
        r = np.hypot(*d.T)
        w = np.arange(1, len(r) + 1, dtype=float)
        fit = isotonic_regression(r, increasing=True).x
        fit = np.maximum(fit, 1e-9 * w)
        inner = idx[1:-1]
        scale = (fit / np.maximum(r, 1e-300))[:-1]
        pts[inner] = c + d[:-1] * scale[:, None]
    return Shape(pts, shape.anchors, shape.name) if is_simple(pts) else None


def best_fit_iou(source: np.ndarray, target: np.ndarray, iterations: int = 300) -> float:
    """IoU of ``target`` with ``source`` moved by the similarity transform that maximizes it.

    Not :func:`auxfab.design.similarity.anchored_iou` (the paper's omega, aligned by
    point correspondence from the anchors): the shapes here need not have
    corresponding anchors, so the overlap itself is maximized.

    The better of the identity (shapes are compared where they were built)
    and a Nelder-Mead search over rotation, log-scale and translation that
    starts with the centroids matched and the areas equal.
    """
    from scipy.optimize import minimize
    from shapely import affinity

    pa, pb = valid_polygon(source), valid_polygon(target)
    ca, cb = pa.centroid, pb.centroid
    base = affinity.translate(pa, cb.x - ca.x, cb.y - ca.y)
    size = np.sqrt(max(pb.area, 1e-300))

    def moved(x):
        g = affinity.rotate(base, x[0], origin=(cb.x, cb.y), use_radians=True)
        g = affinity.scale(g, np.exp(x[1]), np.exp(x[1]), origin=(cb.x, cb.y))
        return affinity.translate(g, x[2] * size, x[3] * size)

    def neg(x):
        g = moved(x)
        u = g.union(pb).area
        return -(g.intersection(pb).area / u) if u > 0 else 0.0

    s0 = 0.5 * np.log(max(pb.area, 1e-300) / max(pa.area, 1e-300))
    best = max(iou(source, target), 0.0)
    x0 = np.array([0.0, s0, 0.0, 0.0])
    simplex = np.vstack([x0, x0 + np.diag([0.15, 0.05, 0.05, 0.05])])
    r = minimize(neg, x0, method="Nelder-Mead",
                 options={"maxiter": iterations, "xatol": 1e-4, "fatol": 1e-6, "initial_simplex": simplex})
    best = max(best, -float(r.fun))
    return best


def _counts(lengths: np.ndarray, total: int) -> list[int]:
    return [int(c) for c in allocate(np.asarray(lengths, float), int(total), minimum=3)]


def _warp_shape(shape: Shape, targets: np.ndarray) -> Shape:
    """Move the anchors of ``shape`` onto ``targets`` (4, 2), blending along each edge by arc length."""
    pts = shape.points.copy()
    d = targets - shape.anchor_points
    for k in range(4):
        idx = shape.edge_indices(k)
        e = shape.points[idx]
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(e, axis=0).T))])
        t = (s / max(s[-1], 1e-300))[:, None]
        pts[idx[:-1]] = e[:-1] + (1 - t[:-1]) * d[k] + t[:-1] * d[(k + 1) % 4]
    return Shape(pts, shape.anchors, shape.name)


def _end_directions(shape: Shape, reach: float = 0.03) -> tuple[np.ndarray, np.ndarray]:
    """Unit directions (4, 2): along edge ``k`` leaving ``P_k``, and back along it leaving ``P_{k+1}``."""
    start, back = np.zeros((4, 2)), np.zeros((4, 2))
    for k in range(4):
        e = shape.edge(k)
        j = max(1, int(round(reach * (len(e) - 1))))
        a, b = e[j] - e[0], e[-1 - j] - e[-1]
        start[k], back[k] = a / np.hypot(*a), b / np.hypot(*b)
    return start, back


def _ccw(a: np.ndarray, b: np.ndarray) -> float:
    """Angle in ``[0, 2 pi)`` turning CCW from direction ``a`` to ``b``."""
    return float(np.mod(np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b), 2 * np.pi))


#: The dual's corner wedges: T1's P_i meets another T1's P_j; the wedge runs CCW
#: from edge (i - 1) arriving at P_i to edge j leaving P_j.
_WEDGES = ((2, 0), (0, 2), (1, 3), (3, 1))


def dual_wedges(shape: Shape) -> np.ndarray:
    """The corner angles (4,) radians that the edge swap leaves to T2 at the frame corners.

    Each must be positive (and not tiny) for T2 to be a simple polygon with
    room for a hinge; they sum with T1's opposite angles to ``2 pi`` per
    frame corner.
    """
    start, back = _end_directions(shape)
    out = np.array([_ccw(back[(i - 1) % 4], start[j]) for i, j in _WEDGES])
    return np.where(out > 1.5 * np.pi, out - 2 * np.pi, out)  # a crossed wedge is negative


def open_corners(shape: Shape, min_wedge_deg: float = 14.0, reach: float = 0.2, rounds: int = 3) -> Shape:
    """Bend edges near the anchors so that every corner of the dual T2 is at least ``min_wedge_deg``.

    Four tiles meet at each frame corner, and T2's angles there are what
    T1's two opposite corners leave (:func:`dual_wedges`).  Smooth
    silhouettes have angles near 180 deg at most points, so their duals
    pinch to cusps or cross.  The two edge ends bounding a narrow wedge are
    turned about their anchors (fully at the anchor, fading out over
    ``reach`` of the edge's length) to open it.  Anchors do not move.
    """
    target = np.deg2rad(min_wedge_deg)
    cur = shape
    for _ in range(rounds):
        w = dual_wedges(cur)
        deficit = np.maximum(target - w, 0.0) * 1.15
        if not (deficit > 1e-9).any():
            break
        pts = cur.points.copy()
        for (i, j), dfc in zip(_WEDGES, deficit):
            if dfc <= 0:
                continue
            # edge (i - 1) arriving at P_i turns CW about P_i, edge j leaving P_j turns CCW about P_j
            for idx, sign in ((cur.edge_indices(i - 1)[::-1], -1.0), (cur.edge_indices(j), 1.0)):
                m = len(idx) - 1
                t = np.arange(m + 1) / m
                phi = sign * 0.5 * dfc * np.clip(1.0 - t / reach, 0.0, 1.0) ** 2
                pts[idx[1:-1]] = turn_about(pts[idx], pts[idx[0]], phi)[1:-1]
        try:
            cur = Shape(pts, cur.anchors, cur.name)
        except InvalidShape:
            return cur
    return cur


def _swap_points(shape: Shape) -> np.ndarray:
    """The points of the edge swap of ``shape`` (same layout as :func:`auxfab.core.tiling.swap_edges`), unvalidated."""
    p = shape.anchor_points
    edges = swap_edge_curves(shape.edges(), p[1] - p[0], p[3] - p[0])
    return np.vstack([x[:-1] for x in edges])

"""Shape similarity: the paper's ``Sim = phi + omega + Insec`` (Eq. 6) and plain IoU.

* ``phi`` (:func:`tar_similarity`): triangle-area representation (TAR)
  descriptors after Alajlan et al. (PAMI 2008) at ``N/2 - 1`` scales,
  aligned elastically (dynamic programming, :func:`elastic_path`) over every
  starting point;
* ``omega`` (:func:`anchored_iou`): intersection over union after the
  least-squares similarity that aligns the two contours point by point from
  their anchors ``P0``;
* ``Insec`` (:func:`insec`): 1 for a simple contour, at most 0.5 for a
  self-intersecting one, lower the larger the folded area.

Each term is in ``[0, 1]``, so ``Sim`` is in ``[0, 3]``.  :func:`iou` compares
two contours where they are.  :class:`Reference` keeps a contour's
descriptors for many comparisons (the λ search of :mod:`auxfab.design.merge`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.geometry import is_simple, resample_polyline, signed_area, similarity_transform

__all__ = [
    "closed_resample",
    "tar_descriptor",
    "tar_similarity",
    "elastic_path",
    "iou",
    "silhouette_iou",
    "posed_iou",
    "posed_boundary",
    "align",
    "valid_polygon",
    "anchored_iou",
    "insec",
    "Similarity",
    "Reference",
    "similarity",
]


def closed_resample(points: np.ndarray, start: int, count: int) -> np.ndarray:
    """``(count, 2)`` points equally spaced by arc length along a closed contour from ``points[start]``."""
    p = np.roll(np.asarray(points, float), -int(start), axis=0)
    return resample_polyline(np.vstack([p, p[:1]]), count + 1)[:-1]


def tar_descriptor(points: np.ndarray, scales: int | None = None) -> np.ndarray:
    """Multi-scale triangle-area representation of a closed contour (Alajlan et al. 2007, 2008).

    ``TAR[i, s]`` is the signed area of the triangle ``p_{i-s} p_i p_{i+s}``
    (positive where the contour is convex), normalized per scale by its
    largest magnitude.

    Parameters
    ----------
    points : (n, 2) float
        Contour, equally spaced.
    scales : int, optional
        Triangle sides ``s = 1..scales``; default ``n // 2 - 1``, every
        scale Alajlan's TAR uses.

    Returns
    -------
    (n, scales) float in ``[-1, 1]``.
    """
    p = np.asarray(points, float)
    n = len(p)
    scales = scales or max(1, n // 2 - 1)
    s = np.arange(1, scales + 1)
    i = np.arange(n)[:, None]
    a, b, c = p[(i - s) % n], p[i], p[(i + s) % n]
    tar = 0.5 * ((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))
    m = np.abs(tar).max(axis=0)
    return tar / np.where(m > 0, m, 1.0)


def _dtw_rows(cost: np.ndarray) -> np.ndarray:
    """Accumulated cost ``(..., n, m)`` of monotone alignments from ``(0, 0)`` (steps right, down, diagonal).

    Each row is one vectorized step: with ``best[j] = cost[i, j] + min(D[i-1, j-1], D[i-1, j])``,
    ``D[i, j] = min_l<=j (best[l] + cost[i, l+1..j])``, a running minimum over the row's cumulative cost.
    """
    acc = np.empty_like(cost)
    acc[..., 0, :] = np.cumsum(cost[..., 0, :], axis=-1)
    for i in range(1, cost.shape[-2]):
        prev = acc[..., i - 1, :]
        diag = np.concatenate([np.full(prev.shape[:-1] + (1,), np.inf), prev[..., :-1]], axis=-1)
        best = cost[..., i, :] + np.minimum(prev, diag)
        cum = np.cumsum(cost[..., i, :], axis=-1)
        acc[..., i, :] = np.minimum.accumulate(best - cum, axis=-1) + cum
    return acc


def elastic_path(cost: np.ndarray) -> np.ndarray:
    """``(L, 2)`` index pairs of the cheapest monotone alignment of two sequences, cost matrix ``(n, m)``.

    Dynamic time warping (dynamic space warping in Alajlan's TAR matching):
    from ``(0, 0)`` to ``(n - 1, m - 1)``, each step advancing one sequence
    or both, so features of one meet features of the other wherever they
    lie along it.

    >>> elastic_path(np.abs(np.subtract.outer([0., 1, 2, 2], [0., 1, 2]))).tolist()
    [[0, 0], [1, 1], [2, 2], [3, 2]]
    """
    c = np.asarray(cost, float)
    acc = _dtw_rows(c)
    i, j = c.shape[0] - 1, c.shape[1] - 1
    path = [(i, j)]
    while i > 0 or j > 0:
        steps = [(i - 1, j - 1), (i - 1, j), (i, j - 1)]
        i, j = min((s for s in steps if s[0] >= 0 and s[1] >= 0), key=lambda s: acc[s])
        path.append((i, j))
    return np.array(path[::-1])


def _tar_distance(ta: np.ndarray, tb: np.ndarray, starts: int | None = None) -> float:
    """``phi`` from two descriptors ``(n, S)``: elastic alignment over the starting points of ``tb``.

    ``1 - cost / (|ta|_1 + |tb|_1)`` with ``cost`` the cheapest monotone
    alignment of the rows (L1 between the scale vectors) over the cyclic
    starts; the diagonal alignment at a start is one of them, so ``phi``
    stays in ``[0, 1]``.  ``starts=None`` aligns from every starting point;
    an integer ``k`` only from the ``k`` starts whose rigid (diagonal)
    alignment is cheapest, which is where the elastic optimum lies in
    practice and ``n / k`` times faster.
    """
    count = len(ta)
    den = np.abs(ta).sum() + np.abs(tb).sum()
    if den == 0:
        return 1.0
    from scipy.spatial.distance import cdist

    d = cdist(ta, tb, "cityblock")  # (n, n)
    shifts = np.arange(count)
    if starts is not None and starts < count:
        rigid = d[np.arange(count)[None, :], (np.arange(count)[None, :] + shifts[:, None]) % count].sum(axis=1)
        shifts = np.argpartition(rigid, starts)[:starts]
    cols = (np.arange(count)[None, :] + shifts[:, None]) % count  # (K, n): b read from start k
    acc = _dtw_rows(np.ascontiguousarray(d[:, cols].transpose(1, 0, 2)))  # (K, n, n)
    best = float(acc[:, -1, -1].min())
    return float(min(1.0, max(0.0, 1.0 - best / den)))


def tar_similarity(a: np.ndarray, b: np.ndarray, start_a: int = 0, start_b: int = 0, count: int = 64) -> float:
    """``phi`` in ``[0, 1]``: Alajlan's TAR matching of two contours.

    Both contours are resampled to ``count`` points from their start index
    (the anchor ``P0``), described at the ``count // 2 - 1`` scales of
    :func:`tar_descriptor`, and aligned elastically from every starting
    point (:func:`elastic_path`); ``phi = 1 - cost / (|TAR_a|_1 + |TAR_b|_1)``.
    """
    ta = tar_descriptor(closed_resample(a, start_a, count))
    tb = tar_descriptor(closed_resample(b, start_b, count))
    return _tar_distance(ta, tb)


def valid_polygon(points: np.ndarray):
    """The shapely polygon of a closed contour ``(N, 2)``, repaired by :func:`shapely.make_valid` if it crosses.

    >>> valid_polygon(np.array([[0, 0], [2, 2], [2, 0], [0, 2]], float)).area  # a bow tie: two triangles
    2.0
    """
    import shapely

    poly = shapely.Polygon(np.asarray(points, float))
    if not poly.is_valid:
        poly = shapely.make_valid(poly)
    return poly


def iou(a: np.ndarray, b: np.ndarray, *, empty: float = 0.0) -> float:
    """Intersection over union of two closed contours ``(N, 2)``, ``(M, 2)`` as placed.

    Self-intersecting contours are repaired first (:func:`shapely.make_valid`).
    Two empty polygons share nothing to measure; they score ``empty`` (0: a
    degenerate candidate is not similar to anything; a caller that compares
    a shape with an edited copy of itself may ask for 1).

    >>> sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    >>> iou(sq, sq + [1, 0])
    0.3333333333333333
    >>> iou(np.zeros((3, 2)), np.zeros((3, 2))), iou(np.zeros((3, 2)), np.zeros((3, 2)), empty=1.0)
    (0.0, 1.0)
    """
    pa, pb = valid_polygon(a), valid_polygon(b)
    union = pa.union(pb).area
    return float(pa.intersection(pb).area / union) if union > 0 else float(empty)


def silhouette_iou(source: np.ndarray, target: np.ndarray, iterations: int = 200, starts: int = 4) -> float:
    """IoU of a tile ``target`` with the silhouette ``source``, similarity-aligned with the areas equal.

    ``source`` is scaled to ``target``'s area and moved onto its centroid;
    rotation and translation then maximize the overlap (:func:`align` from
    ``starts`` starting rotations, quarter turns apart; 1 when the two are
    posed alike already).  Invariant to the pose and size of either
    shape, so it compares what the user sees: does the tile read as the
    figure it was made from?

    >>> sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    >>> round(silhouette_iou(sq, 3 * sq[:, ::-1] + 7), 6)
    1.0
    """
    pa, pb = valid_polygon(source), valid_polygon(target)
    if pa.area <= 0 or pb.area <= 0:
        return 0.0
    return max(align(source, target, np.array([a0, 0.0, 0.0]), iterations, spread=(0.2, 0.05, 0.05))[2]
               for a0 in np.arange(max(1, int(starts))) * 0.5 * np.pi)


def posed_iou(source: np.ndarray, target: np.ndarray, angles: int = 16) -> float:
    """:func:`~auxfab.design.similarity.silhouette_iou` started from the best of ``angles`` coarse rotations.

    The same measure (similarity-aligned, areas equal), found more
    reliably than with one start and at a quarter of the cost of four: the
    overlap is first evaluated at ``angles`` rotations of ``source`` (about
    the centroids, areas equal, all at once), and the Nelder-Mead search of
    ``silhouette_iou`` starts from the best.  A tile bent by the merge need
    not face its silhouette's way, and one start then finds a poor optimum.

    Parameters
    ----------
    source, target : (N, 2), (M, 2) float
        The silhouette and the tile, closed outlines.

    >>> sq = np.array([[0, 0], [4, 0], [4, 1], [0, 1]], float)
    >>> round(posed_iou(sq, sq[:, ::-1]), 6)
    1.0
    """
    import shapely

    pa, pb = valid_polygon(source), valid_polygon(target)
    if pa.area <= 0 or pb.area <= 0:
        return 0.0
    ca, cb = np.array(pa.centroid.coords[0]), np.array(pb.centroid.coords[0])
    pts = (np.asarray(source, float) - ca) * np.sqrt(pb.area / pa.area)
    phi = np.arange(angles) * (2 * np.pi / angles)
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    turned = np.stack([c * pts[:, 0] - s * pts[:, 1], s * pts[:, 0] + c * pts[:, 1]], axis=-1) + cb
    polys = shapely.make_valid(shapely.polygons(turned))
    overlap = shapely.area(shapely.intersection(polys, pb)) / np.maximum(shapely.area(shapely.union(polys, pb)), 1e-300)
    k = int(np.argmax(overlap))
    return max(float(overlap[k]), silhouette_iou(turned[k], target, starts=1))



def align(source: np.ndarray, target: np.ndarray, start: np.ndarray | None = None, iterations: int = 150,
          spread: tuple[float, float, float] = (0.1, 0.03, 0.03)) -> tuple[np.ndarray, np.ndarray, float]:
    """``source`` posed on ``target`` as :func:`silhouette_iou` poses it: ``(placed, pose, iou)``.

    ``source`` is scaled to ``target``'s area and centred on its centroid,
    then turned and shifted to the best overlap (Nelder-Mead), from
    ``start`` or else from the best of 16 rotations.

    Parameters
    ----------
    source, target : (N, 2), (M, 2) float
        Closed outlines.
    start : (3,) float, optional
        A pose of an earlier call (turn in radians, then the shift in
        units of the square root of ``target``'s area): a search that
        follows a slowly changing target starts where the last one ended.
    iterations : int
        Nelder-Mead iterations at most.
    spread : (3,) float
        The initial simplex's reach in each of the pose's coordinates.

    Returns
    -------
    placed : (N, 2) float
        ``source`` in that pose.
    pose : (3,) float
    iou : float

    >>> sq = np.array([[0, 0], [4, 0], [4, 1], [0, 1]], float)
    >>> round(align(sq, 2 * sq[:, ::-1])[2], 6)
    1.0
    """
    from scipy.optimize import minimize

    pa, pb = valid_polygon(source), valid_polygon(target)
    ca, cb = np.array(pa.centroid.coords[0]), np.array(pb.centroid.coords[0])
    pts = (np.asarray(source, float) - ca) * np.sqrt(pb.area / pa.area)
    size = np.sqrt(pb.area)

    def place(x):
        c, s = np.cos(x[0]), np.sin(x[0])
        return pts @ np.array([[c, s], [-s, c]]) + cb + size * np.asarray(x[1:3])

    def neg(x):
        g = valid_polygon(place(x))
        return -g.intersection(pb).area / g.union(pb).area

    if start is None:
        turns = np.arange(16) * (np.pi / 8)
        start = np.array([turns[int(np.argmin([neg([a, 0.0, 0.0]) for a in turns]))], 0.0, 0.0])
    x0 = np.asarray(start, float)
    simplex = np.vstack([x0, x0 + np.diag(spread)])
    r = minimize(neg, x0, method="Nelder-Mead",
                 options={"maxiter": iterations, "xatol": 1e-4, "fatol": 1e-6, "initial_simplex": simplex})
    return place(r.x), np.asarray(r.x, float), -float(r.fun)


def _best_similarity(ra: np.ndarray, rb: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares similarity mapping ``rb`` onto ``ra`` over cyclic shifts within ``window``.

    ``ra``, ``rb`` are ``(n, 2)``; the shift with the smallest residual wins.
    """
    n = len(rb)
    shifts = np.arange(-window, window + 1)
    rolled = rb[(np.arange(n)[None, :] - shifts[:, None]) % n]  # (K, n, 2)
    m, o = similarity_transform(rolled, ra)
    residual = ((rolled @ np.swapaxes(m, -1, -2) + o[:, None, :] - ra[None]) ** 2).sum(axis=(1, 2))
    k = int(np.argmin(residual))
    return m[k], o[k]


def anchored_iou(a: np.ndarray, b: np.ndarray, start_a: int = 0, start_b: int = 0, count: int = 128) -> float:
    """``omega``: area IoU of ``b`` and ``a`` after the similarity best aligning ``b`` to ``a``.

    The alignment is the least-squares similarity between the two contours
    resampled by arc length from their start points (both start at anchor
    ``P0``, so the correspondence is known), refined over small cyclic
    shifts; IoU is invariant to the common scale.

    Parameters
    ----------
    a, b : (N, 2), (M, 2) float
        Closed contours (need not be simple; self-intersecting ones are
        repaired by :func:`shapely.make_valid`).
    """
    return Reference.of(a, start_a).iou(b, start_b)


def insec(points: np.ndarray) -> float:
    """Self-intersection penalty in ``[0, 1]``: 1 when simple, else ``0.5 (1 - folded / area)``.

    ``folded`` is the gap between the repaired polygon's area and the
    shoelace area: it grows with the area of loops that turn the wrong way
    or cover the plane twice.
    """
    p = np.asarray(points, float)
    if is_simple(p):
        return 1.0
    valid = valid_polygon(p).area
    if valid <= 0:
        return 0.0
    folded = abs(valid - abs(signed_area(p)))
    return float(0.5 * max(0.0, 1.0 - folded / valid))


@dataclass(frozen=True)
class Similarity:
    """``Sim = tar + iou + insec`` (paper Eq. 6), each term in ``[0, 1]``."""

    tar: float
    iou: float
    insec: float

    @property
    def total(self) -> float:
        return self.tar + self.iou + self.insec

    def to_dict(self) -> dict:
        return {"tar": self.tar, "iou": self.iou, "insec": self.insec}


@dataclass(frozen=True, eq=False)
class Reference:
    """A reference contour with its descriptors computed once (for many comparisons).

    Attributes
    ----------
    points : (N, 2) float
    tar : (64, 31) float
        TAR descriptor from the start point.
    samples : (128, 2) float
        Arc-length samples from the start point (for the alignment).
    polygon : shapely geometry
    insec : float
    """

    points: np.ndarray
    tar: np.ndarray
    samples: np.ndarray
    polygon: Any
    insec: float

    TAR_COUNT = 64
    #: Starting points (the best by rigid alignment) that :meth:`compare` aligns elastically.
    TAR_STARTS = 8
    IOU_COUNT = 128

    @classmethod
    def of(cls, points: np.ndarray, start: int = 0) -> Reference:
        p = np.asarray(points, float)
        return cls(p, tar_descriptor(closed_resample(p, start, cls.TAR_COUNT)),
                   closed_resample(p, start, cls.IOU_COUNT), valid_polygon(p), insec(p))

    def iou(self, b: np.ndarray, start_b: int = 0) -> float:
        """``omega`` of contour ``b`` (see :func:`anchored_iou`)."""
        if self.polygon.area == 0:
            return 0.0
        m, o = _best_similarity(self.samples, closed_resample(b, start_b, self.IOU_COUNT), self.IOU_COUNT // 16)
        pb = valid_polygon(np.asarray(b, float) @ m.T + o)
        inter = self.polygon.intersection(pb).area
        uni = self.polygon.area + pb.area - inter
        return float(inter / uni) if uni > 0 else 0.0

    def compare(self, b: np.ndarray, start_b: int = 0) -> Similarity:
        """Sim of contour ``b`` to this reference."""
        tb = tar_descriptor(closed_resample(b, start_b, self.TAR_COUNT))
        return Similarity(_tar_distance(self.tar, tb, self.TAR_STARTS), self.iou(b, start_b),
                          min(self.insec, insec(b)))


def similarity(a: np.ndarray, b: np.ndarray, start_a: int = 0, start_b: int = 0) -> Similarity:
    """Sim of contour ``b`` to reference ``a`` (``Insec`` penalizes either)."""
    return Reference.of(a, start_a).compare(b, start_b)


def posed_boundary(source: np.ndarray, target: np.ndarray) -> float:
    """How far the outlines of a silhouette and its tile lie apart, over the square root of the tile's area.

    The symmetric Hausdorff distance between the tile ``target (M, 2)`` and
    the silhouette ``source (N, 2)`` in its best pose (:func:`align`, areas
    equal).  Area IoU hardly sees a thin limb lost (a leg, a fin, a sail);
    this measure does: the limb's tip is as far from the tile as it is long.

    >>> sq = np.array([[0, 0], [4, 0], [4, 1], [0, 1]], float)
    >>> round(posed_boundary(sq, sq[:, ::-1]), 6)
    0.0
    """
    import shapely

    placed, _, _ = align(source, target)
    a, b = shapely.LinearRing(placed), shapely.LinearRing(np.asarray(target, float))
    size = np.sqrt(valid_polygon(target).area)
    return float(shapely.hausdorff_distance(a, b, densify=0.05) / size)

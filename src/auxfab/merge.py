"""Correspondence of S1 and S2, similarity measures, and the λ merge (paper Eq. 5–8).

* :func:`match_anchors` aligns S2's anchor frame to S1's by a similarity
  transform and picks the cyclic labelling of S2's anchors whose edges best
  match S1's swapped edges (T2 edge ``k`` is T1 edge ``k + 2`` reversed).
* :func:`similarity` is the paper's ``Sim = phi + omega + Insec``:

  - ``phi`` (:func:`tar_similarity`): triangle-area representation (TAR)
    descriptors after Alajlan et al. (PAMI 2008), compared over the best
    cyclic shift;
  - ``omega`` (:func:`aligned_iou`): intersection over union after the best
    similarity alignment;
  - ``Insec`` (:func:`insec`): 1 for a simple contour, at most 0.5 for a
    self-intersecting one, lower the larger the folded area.

  Each term is in ``[0, 1]``, so ``Sim`` is in ``[0, 3]``.
* :func:`merge_edges` and :func:`search_lambda`: ``S1'' = λ S1' + (1-λ) swap(S2')``
  edge by edge after arc-length correspondence, ``S2'' = swap(S1'')``; λ
  maximizes ``E_sim = min(Sim(S1, S1''), Sim(S2, S2''))`` by a coarse then
  fine search.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvalidTessellation
from .geometry import perimeter, resample_polyline, signed_area
from .model import Shape

__all__ = [
    "similarity_transform",
    "relabel",
    "edge_deviation",
    "AnchorMatch",
    "match_anchors",
    "closed_resample",
    "tar_descriptor",
    "tar_similarity",
    "aligned_iou",
    "insec",
    "Similarity",
    "similarity",
    "Reference",
    "swap_edge_arrays",
    "correspond_edges",
    "merge_edges",
    "MergeResult",
    "search_lambda",
    "MATCH_LIMIT",
]

#: Largest accepted edge deviation (RMS, in chord lengths) between S2's edges
#: and S1's swapped edges; beyond it S2 is not taken for S1's dual.
MATCH_LIMIT = 0.12


# -- alignment -----------------------------------------------------------------

def similarity_transform(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares similarity (rotation, uniform scale, translation) mapping ``src`` to ``dst``.

    Parameters
    ----------
    src, dst : (K, 2) float
        Corresponding points, ``K >= 2``.

    Returns
    -------
    matrix : (2, 2) float
        ``scale * R`` (no reflection).
    offset : (2,) float
        So that ``src @ matrix.T + offset`` is close to ``dst``.

    >>> m, o = similarity_transform(np.array([[0, 0], [1, 0]], float), np.array([[1, 1], [1, 3]], float))
    >>> np.round(np.array([[1, 0]]) @ m.T + o, 12).tolist()
    [[1.0, 3.0]]
    """
    a, b = np.asarray(src, float), np.asarray(dst, float)
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    za = (a - ca) @ np.array([1.0, 1j])
    zb = (b - cb) @ np.array([1.0, 1j])
    den = float(np.vdot(za, za).real)
    w = complex(np.vdot(za, zb)) / den if den > 0 else 1.0 + 0j
    m = np.array([[w.real, -w.imag], [w.imag, w.real]])
    return m, cb - m @ ca


def relabel(shape: Shape, shift: int) -> Shape:
    """The same contour with anchors relabelled: new ``P_k`` is old ``P_{k + shift}``."""
    a = shape.anchors
    return Shape(shape.points, tuple(a[(k + shift) % 4] for k in range(4)), shape.name)


def _chord_frame(edge: np.ndarray, count: int) -> np.ndarray:
    """Edge resampled by arc length and mapped so its chord is ``(0, 0) -> (1, 0)``."""
    e = resample_polyline(edge, count)
    d = e[-1] - e[0]
    z = (e - e[0]) @ np.array([1.0, 1j])
    w = complex(d[0], d[1])
    z = z / w
    return np.column_stack([z.real, z.imag])


def edge_deviation(s1: Shape, s2: Shape, count: int = 48) -> np.ndarray:
    """``(4,)`` RMS deviation of S2's edges from S1's swapped edges, in chord lengths.

    T2 edge ``k`` runs along T1 edge ``k + 2`` reversed.  Both are compared
    in their chord frames (chord mapped to the unit segment), so the measure
    ignores position, rotation and scale of each edge and the imperfect
    frames of hand-drawn inputs.
    """
    out = np.empty(4)
    for k in range(4):
        a = _chord_frame(s2.edge(k), count)
        b = _chord_frame(s1.edge((k + 2) % 4)[::-1], count)
        out[k] = np.sqrt(((a - b) ** 2).sum(axis=1).mean())
    return out


@dataclass(frozen=True, eq=False)
class AnchorMatch:
    """How S2 corresponds to S1.

    Attributes
    ----------
    shift : int
        Cyclic relabelling of S2's anchors (new ``P_k`` = old ``P_{k+shift}``).
    deviation : (4,) float
        :func:`edge_deviation` per edge for this labelling.
    costs : (4,) float
        Mean deviation of every labelling (index = shift).
    matrix, offset : (2, 2), (2,) float
        Similarity mapping the relabelled S2's frame onto S1's.
    s2 : Shape
        Relabelled S2, moved by the similarity onto S1's frame.
    """

    shift: int
    deviation: np.ndarray
    costs: np.ndarray
    matrix: np.ndarray
    offset: np.ndarray
    s2: Shape


def match_anchors(s1: Shape, s2: Shape, shift: int | None = None, limit: float = MATCH_LIMIT) -> AnchorMatch:
    """Align S2 to S1 and choose the labelling of S2's anchors.

    Parameters
    ----------
    s1, s2 : Shape
    shift : int, optional
        Force the relabelling (``--s2-anchor-shift``); by default the one with
        the smallest mean :func:`edge_deviation`.
    limit : float
        Largest accepted mean deviation.

    Raises
    ------
    InvalidTessellation
        When no labelling matches (mean deviation above ``limit``).
    """
    costs = np.array([edge_deviation(s1, relabel(s2, k)).mean() for k in range(4)])
    if shift is None:
        best = int(np.argmin(costs))
    else:
        if int(shift) != shift:
            raise InvalidTessellation(f"S2 anchor shift {shift!r} is not an integer; use 0, 1, 2 or 3")
        best = int(shift) % 4
    if not costs[best] <= limit:
        which = "the forced labelling" if shift is not None else "any labelling of its anchors"
        raise InvalidTessellation(
            f"S2 ({s2.name!r}) does not match S1's swapped edges under {which}: mean deviation "
            f"{costs[best]:.2f} chord lengths (limit {limit}); check that S2 is the dual of S1, "
            f"that the anchors are the frame corners, or choose --s2-anchor-shift"
        )
    r2 = relabel(s2, best)
    m, o = similarity_transform(r2.anchor_points, s1.anchor_points)
    return AnchorMatch(best, edge_deviation(s1, r2), costs, m, o, r2.transformed(m, o))


# -- similarity ------------------------------------------------------------------

def closed_resample(points: np.ndarray, start: int, count: int) -> np.ndarray:
    """``(count, 2)`` points equally spaced by arc length along a closed contour from ``points[start]``."""
    p = np.roll(np.asarray(points, float), -int(start), axis=0)
    return resample_polyline(np.vstack([p, p[:1]]), count + 1)[:-1]


def tar_descriptor(points: np.ndarray, scales: int | None = None) -> np.ndarray:
    """Multi-scale triangle-area representation of a closed contour.

    ``TAR[i, s]`` is the signed area of the triangle ``p_{i-s} p_i p_{i+s}``
    (positive where the contour is convex), normalized per scale by its
    largest magnitude (Alajlan et al. 2008).

    Parameters
    ----------
    points : (n, 2) float
        Contour, equally spaced.
    scales : int, optional
        Triangle sides ``s = 1..scales``; default ``n // 4``.

    Returns
    -------
    (n, scales) float in ``[-1, 1]``.
    """
    p = np.asarray(points, float)
    n = len(p)
    scales = scales or max(1, n // 4)
    s = np.arange(1, scales + 1)
    i = np.arange(n)[:, None]
    a, b, c = p[(i - s) % n], p[i], p[(i + s) % n]
    tar = 0.5 * ((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))
    m = np.abs(tar).max(axis=0)
    return tar / np.where(m > 0, m, 1.0)


def _tar_distance(ta: np.ndarray, tb: np.ndarray, window: int) -> float:
    """``phi`` from two descriptors ``(n, S)`` at the best cyclic shift within ``window``."""
    count = len(ta)
    den = np.abs(ta).sum() + np.abs(tb).sum()
    if den == 0:
        return 1.0
    shifts = np.arange(-window, window + 1)
    rolled = tb[(np.arange(count)[None, :] - shifts[:, None]) % count]  # (K, n, S)
    best = float(np.abs(ta[None] - rolled).sum(axis=(1, 2)).min())
    return float(max(0.0, 1.0 - best / den))


def tar_similarity(a: np.ndarray, b: np.ndarray, start_a: int = 0, start_b: int = 0,
                   count: int = 96, window: int | None = None) -> float:
    """``phi`` in ``[0, 1]``: ``1 - |TAR_a - TAR_b|_1 / (|TAR_a|_1 + |TAR_b|_1)`` at the best cyclic shift.

    Both contours are resampled to ``count`` points from their start index
    (the anchor ``P0``); shifts within ``window`` (default ``count // 16``)
    absorb differences in how arc length is distributed.
    """
    ta = tar_descriptor(closed_resample(a, start_a, count))
    tb = tar_descriptor(closed_resample(b, start_b, count))
    return _tar_distance(ta, tb, count // 16 if window is None else window)


def _polygon(points: np.ndarray):
    import shapely

    poly = shapely.Polygon(np.asarray(points, float))
    if not poly.is_valid:
        poly = shapely.make_valid(poly)
    return poly


def _best_similarity(ra: np.ndarray, rb: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares similarity mapping ``rb`` onto ``ra`` over cyclic shifts within ``window``."""
    za = ra @ np.array([1.0, 1j])
    zb = rb @ np.array([1.0, 1j])
    ca, cb = za.mean(), zb.mean()
    za, zb = za - ca, zb - cb
    shifts = np.arange(-window, window + 1)
    zk = zb[(np.arange(len(zb))[None, :] - shifts[:, None]) % len(zb)]  # (K, n)
    num = (np.conj(zk) * za[None]).sum(axis=1)
    den = (np.abs(zk) ** 2).sum(axis=1)
    k = int(np.argmax(np.abs(num) ** 2 / np.where(den > 0, den, np.inf)))  # least residual
    w = num[k] / den[k] if den[k] > 0 else 1.0 + 0j
    m = np.array([[w.real, -w.imag], [w.imag, w.real]])
    off = ca - w * cb
    return m, np.array([off.real, off.imag])


def aligned_iou(a: np.ndarray, b: np.ndarray, start_a: int = 0, start_b: int = 0, count: int = 128) -> float:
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
    from .geometry import is_simple

    p = np.asarray(points, float)
    if is_simple(p):
        return 1.0
    valid = _polygon(p).area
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
    tar : (96, 24) float
        TAR descriptor from the start point.
    samples : (128, 2) float
        Arc-length samples from the start point (for the alignment).
    polygon : shapely geometry
    insec : float
    """

    points: np.ndarray
    tar: np.ndarray
    samples: np.ndarray
    polygon: object
    insec: float

    TAR_COUNT = 96
    IOU_COUNT = 128

    @classmethod
    def of(cls, points: np.ndarray, start: int = 0) -> "Reference":
        p = np.asarray(points, float)
        return cls(p, tar_descriptor(closed_resample(p, start, cls.TAR_COUNT)),
                   closed_resample(p, start, cls.IOU_COUNT), _polygon(p), insec(p))

    def iou(self, b: np.ndarray, start_b: int = 0) -> float:
        """``omega`` of contour ``b`` (see :func:`aligned_iou`)."""
        if self.polygon.area == 0:
            return 0.0
        m, o = _best_similarity(self.samples, closed_resample(b, start_b, self.IOU_COUNT), self.IOU_COUNT // 16)
        pb = _polygon(np.asarray(b, float) @ m.T + o)
        inter = self.polygon.intersection(pb).area
        uni = self.polygon.area + pb.area - inter
        return float(inter / uni) if uni > 0 else 0.0

    def compare(self, b: np.ndarray, start_b: int = 0) -> "Similarity":
        """Sim of contour ``b`` to this reference."""
        tb = tar_descriptor(closed_resample(b, start_b, self.TAR_COUNT))
        return Similarity(_tar_distance(self.tar, tb, self.TAR_COUNT // 16), self.iou(b, start_b),
                          min(self.insec, insec(b)))


def similarity(a: np.ndarray, b: np.ndarray, start_a: int = 0, start_b: int = 0) -> Similarity:
    """Sim of contour ``b`` to reference ``a`` (``Insec`` penalizes either)."""
    return Reference.of(a, start_a).compare(b, start_b)


# -- merge ---------------------------------------------------------------------

def swap_edge_arrays(edges: list[np.ndarray], corners: np.ndarray) -> list[np.ndarray]:
    """T2 edges from T1 edges on the parallelogram frame ``corners (4, 2)`` (CONVENTIONS.md).

    Edge endpoints are set exactly to the frame corners.
    """
    c = np.asarray(corners, float)
    u, v = c[1] - c[0], c[3] - c[0]
    out = [edges[2][::-1] - v, edges[3][::-1] + u, edges[0][::-1] + v, edges[1][::-1] - u]
    res = []
    for k in range(4):
        e = np.array(out[k], float)
        e[0], e[-1] = c[k], c[(k + 1) % 4]
        res.append(e)
    return res


def correspond_edges(a: Shape, b_edges: list[np.ndarray], total: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Point-to-point correspondence of two edge sets on the same frame.

    Each edge pair is resampled by arc length to a common point count; the
    counts add up to ``total`` segments (in proportion to the mean edge
    lengths).

    Returns
    -------
    a_edges, b_edges : list of 4 (M_k, 2) float
    """
    from .io.resample import allocate

    lengths = np.array([0.5 * (perimeter(a.edge(k), closed=False) + perimeter(b_edges[k], closed=False))
                        for k in range(4)])
    counts = allocate(lengths, int(total))
    ea = [resample_polyline(a.edge(k), c + 1) for k, c in enumerate(counts)]
    eb = [resample_polyline(b_edges[k], c + 1) for k, c in enumerate(counts)]
    return ea, eb


def merge_edges(ea: list[np.ndarray], eb: list[np.ndarray], lam: float, corners: np.ndarray) -> list[np.ndarray]:
    """``λ ea + (1 - λ) eb`` per edge, ends exactly on ``corners (4, 2)``."""
    out = []
    for k in range(4):
        e = lam * ea[k] + (1.0 - lam) * eb[k]
        e[0], e[-1] = corners[k], corners[(k + 1) % 4]
        out.append(e)
    return out


def contour_of(edges: list[np.ndarray]) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """Closed contour ``(N, 2)`` and anchor indices from four edges meeting end to start."""
    parts, anchors, i = [], [], 0
    for e in edges:
        anchors.append(i)
        parts.append(e[:-1])
        i += len(e) - 1
    return np.vstack(parts), tuple(anchors)


@dataclass(frozen=True, eq=False)
class MergeResult:
    """The chosen merge.

    Attributes
    ----------
    lam : float
    e_sim : float
        ``min(Sim(S1, S1''), Sim(S2, S2''))``.
    sim1, sim2 : Similarity
    edges : list of 4 (M_k, 2) float
        Edges of S1'' (T1 before the contour step).
    curve : (L, 2) float
        ``(λ, E_sim)`` of every evaluated λ, sorted by λ.
    """

    lam: float
    e_sim: float
    sim1: Similarity
    sim2: Similarity
    edges: list
    curve: np.ndarray


def search_lambda(s1: Shape, s2: Shape, s1p: Shape, s2p: Shape, corners: np.ndarray, total: int,
                  coarse: int = 11, fine_step: float = 0.01) -> MergeResult:
    """Find λ in [0, 1] maximizing ``E_sim`` (paper Eq. 8).

    Parameters
    ----------
    s1, s2 : Shape
        The input shapes (references for the similarity; any pose).
    s1p, s2p : Shape
        ``S1'`` and ``S2'``: both deformed onto the same template frame
        ``corners (4, 2)`` (S2 already relabelled and aligned).
    total : int
        Point count of the merged contour.

    The coarse pass evaluates ``coarse`` equally spaced values; the fine pass
    steps by ``fine_step`` within one coarse step of the best.  Ties go to
    the λ closest to 0.5.
    """
    c = np.asarray(corners, float)
    ea, eb = correspond_edges(s1p, swap_edge_arrays(s2p.edges(), c), total)
    ref1, ref2 = Reference.of(s1.points, s1.anchors[0]), Reference.of(s2.points, s2.anchors[0])
    cache: dict[float, tuple[float, Similarity, Similarity]] = {}

    def score(lam: float) -> float:
        lam = round(float(lam), 10)
        if lam not in cache:
            e1 = merge_edges(ea, eb, lam, c)
            p1, _ = contour_of(e1)
            p2, _ = contour_of(swap_edge_arrays(e1, c))
            m1, m2 = ref1.compare(p1, 0), ref2.compare(p2, 0)
            cache[lam] = (min(m1.total, m2.total), m1, m2)
        return cache[lam][0]

    def best_of(values) -> float:
        return max(values, key=lambda x: (round(score(x), 12), -abs(x - 0.5)))

    grid = np.linspace(0.0, 1.0, coarse)
    lam0 = best_of(grid)
    h = 1.0 / (coarse - 1)
    fine = np.arange(max(0.0, lam0 - h), min(1.0, lam0 + h) + 1e-12, fine_step)
    lam = float(round(best_of(np.concatenate([fine, [lam0]])), 10))
    e, m1, m2 = cache[lam]
    curve = np.array(sorted((k, v[0]) for k, v in cache.items()))
    return MergeResult(lam, e, m1, m2, merge_edges(ea, eb, lam, c), curve)

"""Correspondence of S1 and S2 and the λ merge (paper Eq. 5, 7, 8).

* :func:`match_anchors` aligns S2's anchor frame to S1's by a similarity
  transform and picks the cyclic labelling of S2's anchors whose edges best
  match S1's swapped edges (T2 edge ``k`` is T1 edge ``k + 2`` reversed).
* :func:`merge_edges` and :func:`search_lambda`: ``S1'' = λ S1' + (1-λ) swap(S2')``
  edge by edge after an elastic correspondence (:func:`align_edges`, the
  dynamic-programming alignment of TAR matching), ``S2'' = swap(S1'')``; λ
  maximizes ``E_sim = min(Sim(S1, S1''), Sim(S2, S2''))`` (the similarity of
  :mod:`auxfab.design.similarity`) by a coarse then fine search.  With
  ``merge="edge"``, each edge of T1 gets its own λ (T2 edge ``k`` is T1 edge
  ``k + 2`` reversed, so the pair stays dual), searched edge by edge from the
  scalar best by the same E_sim.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core.errors import InvalidTessellation
from ..core.geometry import allocate, perimeter, resample_polyline, similarity_transform
from ..core.model import Shape
from ..core.tiling import swap_edge_arrays
from .similarity import Reference, Similarity

__all__ = [
    "relabel",
    "edge_deviation",
    "AnchorMatch",
    "match_anchors",
    "frame_misfit",
    "correspond_edges",
    "merge_edges",
    "align_edges",
    "contour_of",
    "MergeResult",
    "LambdaGrid",
    "search_lambda",
    "MERGES",
    "check_merge",
    "MATCH_LIMIT",
]

#: Largest accepted edge deviation (RMS, in chord lengths) between S2's edges
#: and S1's swapped edges; beyond it S2 is not taken for S1's dual.
MATCH_LIMIT = 0.12


# -- alignment -----------------------------------------------------------------

def relabel(shape: Shape, shift: int) -> Shape:
    """The same contour with anchors relabelled: new ``P_k`` is old ``P_{k + shift}``."""
    a = shape.anchors
    return Shape(shape.points, (a[shift % 4], a[(1 + shift) % 4], a[(2 + shift) % 4], a[(3 + shift) % 4]), shape.name)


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


def frame_misfit(s1: Shape, s2: Shape) -> float:
    """RMS distance of S2's anchor frame, similarity-aligned onto S1's, from S1's, over S1's frame perimeter.

    0 for an exact dual (T2's frame is a translate of T1's), and for every
    labelling of a square's; the wrong labellings of any other frame are
    off by the difference of its sides or angles.

    >>> sq = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [1, 1], [0, 1], [0, 0.5], [0, 0.25]], float)
    >>> s = Shape(sq, (0, 2, 4, 5))
    >>> frame_misfit(s, s), round(frame_misfit(s, relabel(s, 1)), 3)
    (0.0, 0.107)
    """
    a, b = s1.anchor_points, s2.anchor_points
    m, o = similarity_transform(b, a)
    return float(np.sqrt(((b @ m.T + o - a) ** 2).sum(axis=1).mean()) / max(perimeter(a), 1e-300))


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
        # the edges alone cannot tell the labellings of straight or smooth edges apart (every edge is the
        # same segment in its chord frame), and then a labelling that maps S1's long sides onto S2's short
        # ones wins by rounding: its frame, aligned onto S1's, is another quadrilateral, and the template
        # and the deformation onto it are far off.  The frames' misfit under each labelling decides those.
        best = int(np.argmin(costs + np.array([frame_misfit(s1, relabel(s2, k)) for k in range(4)])))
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


# -- merge ---------------------------------------------------------------------

def correspond_edges(a: Shape, b_edges: list[np.ndarray], total: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Point-to-point correspondence of two edge sets on the same frame.

    Each edge pair is resampled by arc length to a common point count; the
    counts add up to ``total`` segments (in proportion to the mean edge
    lengths).

    Returns
    -------
    a_edges, b_edges : list of 4 (M_k, 2) float
    """
    lengths = np.array([0.5 * (perimeter(a.edge(k), closed=False) + perimeter(b_edges[k], closed=False))
                        for k in range(4)])
    counts = allocate(lengths, int(total))
    ea = [resample_polyline(a.edge(k), c + 1) for k, c in enumerate(counts)]
    eb = [resample_polyline(b_edges[k], c + 1) for k, c in enumerate(counts)]
    return ea, eb


def _along(edge: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Points of polyline ``edge (M, 2)`` at fractional vertex indices ``index (K,)``."""
    k = np.arange(len(edge))
    return np.column_stack([np.interp(index, k, edge[:, 0]), np.interp(index, k, edge[:, 1])])


def _open_tar(edge: np.ndarray, scales: int) -> np.ndarray:
    """``(M, scales)`` signed triangle areas ``p_{i-s} p_i p_{i+s}`` of an open edge (indices clamped at the ends)."""
    m = len(edge)
    i = np.arange(m)[:, None]
    s = np.arange(1, scales + 1)[None, :]
    a, b, c = edge[np.clip(i - s, 0, m - 1)], edge[i], edge[np.clip(i + s, 0, m - 1)]
    return 0.5 * ((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))


def align_edges(ea: list[np.ndarray], eb: list[np.ndarray], *, shape_weight: float = 1.0,
                regularity: float = 0.1) -> tuple[list, list]:
    """Elastic correspondence of two edge sets on the same frame, so that features meet features.

    For each edge pair (same end points, ``M_k`` points each, e.g. from
    :func:`correspond_edges`), the cheapest monotone alignment
    (:func:`auxfab.design.similarity.elastic_path`, as in TAR matching) pairs a bump
    of one edge with the bump of the other wherever each lies.  The cost of
    pairing two points is ``shape_weight`` times the mean difference of
    their triangle areas at the scales ``1 .. M/2 - 1`` (the open-curve TAR,
    per scale over the larger magnitude of the two edges), plus their
    distance in chord lengths, plus ``regularity`` times their difference
    in arc fraction.  Both edges are then resampled at ``M_k`` equal steps
    along the alignment.  Each output edge is its input curve (end points exact),
    traversed at the pace of the alignment.

    Returns
    -------
    a_edges, b_edges : list of 4 (M_k, 2) float
    """
    from .similarity import elastic_path

    out_a, out_b = [], []
    for a, b in zip(ea, eb):
        chord = max(float(np.hypot(*(a[-1] - a[0]))), 1e-300)
        fa = np.linspace(0.0, 1.0, len(a))
        fb = np.linspace(0.0, 1.0, len(b))
        scales = max(1, min(len(a), len(b)) // 2 - 1)
        ta, tb = _open_tar(a, scales), _open_tar(b, scales)
        norm = np.maximum(np.abs(ta).max(axis=0), np.abs(tb).max(axis=0))
        norm = np.where(norm > 0, norm, 1.0)
        cost = shape_weight * np.abs((ta / norm)[:, None, :] - (tb / norm)[None, :, :]).mean(axis=-1)
        cost += np.hypot(*(a[:, None, :] - b[None, :, :]).transpose(2, 0, 1)) / chord
        cost += regularity * np.abs(fa[:, None] - fb[None, :])
        path = elastic_path(cost)
        u = np.linspace(0.0, len(path) - 1.0, len(a))
        steps = np.arange(len(path))
        ia, ib = np.interp(u, steps, path[:, 0]), np.interp(u, steps, path[:, 1])
        pa, pb = _along(a, ia), _along(b, ib)
        pa[[0, -1]], pb[[0, -1]] = a[[0, -1]], b[[0, -1]]
        out_a.append(pa)
        out_b.append(pb)
    return out_a, out_b


def merge_edges(ea: list[np.ndarray], eb: list[np.ndarray], lam: float | Sequence[float] | np.ndarray,
                corners: np.ndarray) -> list[np.ndarray]:
    """``λ_k ea[k] + (1 - λ_k) eb[k]`` per edge, ends exactly on ``corners (4, 2)``.

    ``lam`` is one λ for every edge or ``(4,)``, one per edge of T1.  Each
    edge of T1 is also an edge of T2 (its swap), so any λ per edge keeps the
    pair dual; the corners are the frame's whatever the λ.

    >>> import numpy as np
    >>> c = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    >>> ea = [np.array([c[k], 0.5 * (c[k] + c[(k + 1) % 4]) + 0.1, c[(k + 1) % 4]]) for k in range(4)]
    >>> eb = [np.array([c[k], 0.5 * (c[k] + c[(k + 1) % 4]), c[(k + 1) % 4]]) for k in range(4)]
    >>> [float(e[1, 0]) for e in merge_edges(ea, eb, [1.0, 0.0, 0.5, 0.5], c)]
    [0.6, 1.0, 0.55, 0.05]
    """
    lams = np.broadcast_to(np.asarray(lam, float), (4,))
    out = []
    for k in range(4):
        e = lams[k] * ea[k] + (1.0 - lams[k]) * eb[k]
        e[0], e[-1] = corners[k], corners[(k + 1) % 4]
        out.append(_without_repeats(e))
    return out


def _without_repeats(edge: np.ndarray) -> np.ndarray:
    """``edge (M, 2)`` with each repeated point moved to the middle of the longest segment; same curve, same M.

    An elastic alignment (:func:`align_edges`) dwells on one curve where a
    stretch of the other matches one of its points, so at λ = 0 or 1 the
    merged edge repeats points (often its anchor, where the two curves'
    corners meet at different paces).  A repeated point is a segment of
    length 0: removing it and splitting the longest segment in two leaves
    the polyline, its ends and its point count as they were, so the anchor
    indices and the dual stay exact and the contour is a valid shape.
    """
    seg = np.hypot(*np.diff(edge, axis=0).T)
    if np.all(seg > 0) or not np.any(seg > 0):
        return edge
    # keep each point that starts a segment of non-zero length, and the end
    pts = list(edge[np.concatenate([seg > 0, [True]])])
    while len(pts) < len(edge):
        p = np.array(pts)
        i = int(np.argmax(np.hypot(*np.diff(p, axis=0).T)))
        pts.insert(i + 1, 0.5 * (p[i] + p[i + 1]))
    return np.array(pts)


def contour_of(edges: list[np.ndarray]) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """Closed contour ``(N, 2)`` and anchor indices from four edges meeting end to start."""
    lengths = [len(e) - 1 for e in edges]
    a1 = lengths[0]
    a2 = a1 + lengths[1]
    return np.vstack([e[:-1] for e in edges]), (0, a1, a2, a2 + lengths[2])


#: The λ merges: one λ for every edge (the paper's, the default), or one per edge of T1.  On the 8 pairs
#: of ``benchmarks/bench_tessellate.py`` the per-edge merge raises E_sim but not the silhouette IoU
#: (median 0.752 against 0.751, worst 0.686 against 0.705): Sim ranks per-edge merges poorly by IoU.
MERGES = ("scalar", "edge")


def check_merge(merge: str) -> None:
    """Refuse a merge name that is not one of :data:`MERGES`.

    >>> check_merge("edge")
    """
    if merge not in MERGES:
        raise InvalidTessellation(f"merge {merge!r} is unknown; use {' or '.join(MERGES)}")


#: How far (in λ) the per-edge search moves each edge's λ from the scalar best.
EDGE_SPAN = 0.2


@dataclass(frozen=True)
class LambdaGrid:
    """The λ values :func:`search_lambda` evaluates.

    Attributes
    ----------
    coarse : int
        Equally spaced values of the scalar pass on [0, 1].
    fine_step : float
        The fine pass's step, within one coarse step of the best.
    edge_span : float
        How far (in λ) the per-edge search may move an edge from the scalar best.
    edge_coarse : int
        Values of each edge's coarse pass.
    edge_fine_step : float
        Each edge's fine step.
    """

    coarse: int = 11
    fine_step: float = 0.01
    edge_span: float = EDGE_SPAN
    edge_coarse: int = 5
    edge_fine_step: float = 0.025


@dataclass(frozen=True, eq=False)
class MergeResult:
    """The chosen merge.

    Attributes
    ----------
    lams : (4,) float
        λ of each edge of T1 (all equal with ``merge="scalar"``).
    e_sim : float
        ``min(Sim(S1, S1''), Sim(S2, S2''))``.
    sim1, sim2 : Similarity
    edges : list of 4 (M_k, 2) float
        Edges of S1'' (T1 before the contour step).
    curve : (L, 2) float
        ``(λ, E_sim)`` of every λ of the scalar search (the same λ on every edge), sorted by λ.
    evaluations : int
        How many merges were scored (each a Sim of S1'' and of S2'').
    """

    lams: np.ndarray
    e_sim: float
    sim1: Similarity
    sim2: Similarity
    edges: list
    curve: np.ndarray
    evaluations: int

    @property
    def lam(self) -> float:
        """The mean of ``lams``: exactly the paper's single λ with ``merge="scalar"``."""
        first = float(self.lams[0])
        return first if np.all(self.lams == first) else float(np.mean(self.lams))


class _Scores:
    """E_sim of the merge for a λ per edge, each λ vector scored once."""

    def __init__(self, s1: Shape, s2: Shape, ea: list, eb: list, corners: np.ndarray):
        self.ref1, self.ref2 = Reference.of(s1.points, s1.anchors[0]), Reference.of(s2.points, s2.anchors[0])
        self.ea, self.eb, self.corners = ea, eb, corners
        self.cache: dict[tuple[float, ...], tuple[float, Similarity, Similarity]] = {}

    def __call__(self, lams: Sequence[float]) -> float:
        key = tuple(round(float(x), 10) for x in lams)
        if key not in self.cache:
            e1 = merge_edges(self.ea, self.eb, key, self.corners)
            p1, _ = contour_of(e1)
            p2, _ = contour_of(swap_edge_arrays(e1, self.corners))
            m1, m2 = self.ref1.compare(p1, 0), self.ref2.compare(p2, 0)
            self.cache[key] = (min(m1.total, m2.total), m1, m2)
        return self.cache[key][0]

    def best(self, candidates: Sequence[Sequence[float]], prefer: Sequence[float]) -> tuple[float, ...]:
        """The best λ vector of ``candidates``; ties go to the one closest to ``prefer``."""
        def key(x):
            return round(self(x), 12), -float(np.abs(np.subtract(x, prefer)).sum())

        return tuple(round(float(v), 10) for v in max(candidates, key=key))


def _scalar_search(score: _Scores, coarse: int, fine_step: float) -> float:
    """The best single λ: ``coarse`` equal steps on [0, 1], then ``fine_step`` steps within one coarse step."""
    grid = np.linspace(0.0, 1.0, coarse)
    lam0 = score.best([[x] * 4 for x in grid], [0.5] * 4)[0]
    h = 1.0 / (coarse - 1)
    fine = np.concatenate([np.arange(max(0.0, lam0 - h), min(1.0, lam0 + h) + 1e-12, fine_step), [lam0]])
    return score.best([[x] * 4 for x in fine], [0.5] * 4)[0]


def _edge_search(score: _Scores, start: Sequence[float], span: float, coarse: int,
                 fine_step: float) -> tuple[float, ...]:
    """Coordinate search of a λ per edge from ``start (4,)``: each edge in turn, the others fixed, over
    ``coarse`` equal steps within ``span`` of its start (clipped to [0, 1]), then ``fine_step`` steps
    within one coarse step of its best.

    The current λ is always a candidate and ties keep it, so E_sim never drops below the start's.
    """
    lams = tuple(start)
    h = 2.0 * span / (coarse - 1)
    for k in range(4):
        c = lams[k]
        grid = np.clip(np.linspace(c - span, c + span, coarse), 0.0, 1.0)
        lams = score.best(_with(lams, k, np.append(grid, c)), lams)
        c = lams[k]
        fine = np.arange(max(0.0, c - h), min(1.0, c + h) + 1e-12, fine_step)
        lams = score.best(_with(lams, k, np.append(fine, c)), lams)
    return lams


def _with(lams: tuple[float, ...], k: int, values: np.ndarray) -> list[tuple[float, ...]]:
    """``lams`` with its ``k``-th λ replaced by each of ``values``."""
    return [lams[:k] + (round(float(v), 10),) + lams[k + 1:] for v in values]


def search_lambda(inputs: tuple[Shape, Shape], deformed: tuple[Shape, Shape], corners: np.ndarray, total: int, *,
                  merge: str = "scalar", elastic: bool = True, grid: LambdaGrid = LambdaGrid()) -> MergeResult:
    """Find the λ in [0, 1] (one, or one per edge) maximizing ``E_sim`` (paper Eq. 8).

    Parameters
    ----------
    inputs : (Shape, Shape)
        ``S1`` and ``S2``, the input shapes (references for the similarity; any pose).
    deformed : (Shape, Shape)
        ``S1'`` and ``S2'``: both deformed onto the same template frame
        ``corners (4, 2)`` (S2 already relabelled and aligned).
    total : int
        Point count of the merged contour.
    merge : {"scalar", "edge"}
        ``scalar``: one λ for the whole contour (the paper's).  ``edge``: a
        λ per edge of T1, so that each shared curve leans towards the figure
        whose feature lies on it; it starts from the scalar search's best
        and searches each edge in turn (:func:`_edge_search`, ``grid.edge_coarse``
        values on [0, 1], then ``grid.edge_fine_step`` steps), so its E_sim is never
        below the scalar one.
    grid : LambdaGrid
        The values evaluated: the scalar pass takes ``grid.coarse`` equally
        spaced values, the fine pass steps by ``grid.fine_step`` within one
        coarse step of the best.  Ties go to
    the λ closest to 0.5 (per edge: to the λ before the step).  ``elastic``: the edges correspond by
    :func:`align_edges` (features meet features), not by equal arc lengths.
    """
    check_merge(merge)
    (s1, s2), (s1p, s2p) = inputs, deformed
    c = np.asarray(corners, float)
    ea, eb = correspond_edges(s1p, swap_edge_arrays(s2p.edges(), c), total)
    if elastic:
        ea, eb = align_edges(ea, eb)
    score = _Scores(s1, s2, ea, eb, c)
    lam = _scalar_search(score, grid.coarse, grid.fine_step)
    curve = np.array(sorted((k[0], v[0]) for k, v in score.cache.items() if len(set(k)) == 1))
    lams = (_edge_search(score, [lam] * 4, grid.edge_span, grid.edge_coarse, grid.edge_fine_step) if merge == "edge"
            else (lam,) * 4)
    e, m1, m2 = score.cache[lams]
    return MergeResult(np.array(lams), e, m1, m2, merge_edges(ea, eb, lams, c), curve,
                       len(score.cache))

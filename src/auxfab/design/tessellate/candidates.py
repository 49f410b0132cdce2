"""The anchor search's candidates: built at full resolution from anchor positions, and scored cheaply.

:func:`tessellate_one` (one outline) and :func:`tessellate_two` (two) rank
anchor quadruples with the batch scores of :mod:`auxfab.design.tessellate.batch`,
then build the best few at full resolution with the helpers of
:mod:`auxfab.design.tessellate.shapes`: the input shapes with their anchors, the
tiles on the template frame (T2 the edge swap of T1), their edges made
radially monotone, and the IoU of each input with its tile (the cheap
estimate).  :mod:`auxfab.design.tessellate.search` chooses among these candidates
by the full optimize.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...core.errors import InvalidShape, OptimizationError
from ...core.model import Shape, Tessellation
from ...core.tiling import swap_edges
from ..similarity import iou
from .batch import (
    GRID,
    LIMITS,
    FrameLimits,
    _apply,
    _corner_excess,
    _cyclic_sort_ok,
    _edge_samples,
    _frames_ok,
    _pair_cost,
    _per_shape,
    _refine,
    _shape_score,
    _single_overlap,
    _template,
    _valid_grid,
)
from .shapes import Outline, _counts, _swap_points, _warp_shape, monotone_edges, open_corners

if TYPE_CHECKING:  # optimize runs on the finalists, imported where it runs
    from ..optimization import OptimizationResult

__all__ = ["tessellate_one", "tessellate_two", "DEFAULT_POINTS"]

#: Finalists closer than this (largest anchor move, in perimeter fractions) count as one.
SPREAD = 0.02
#: B's rotations farther apart than this (degrees) are different poses of the figure.
TURN_DEG = 30.0
#: Default point count of the output shapes.
DEFAULT_POINTS = 160
#: ``metadata`` key of a candidate whose S2 anchors are labelled to match S1 (optimize keeps the labelling).
LABELLED = "labelled"
#: Cheap score of a pair candidate whose cheap blend crosses itself at every lambda tried (kept, ranked last).
FALLBACK = -1.0


@dataclass
class _Candidate:
    sa: np.ndarray  # (4,) anchor fractions on A
    sb: np.ndarray | None  # (4,) on B, already labelled (P0 first)
    sim: tuple[complex, complex] | None
    proxy: float = -np.inf
    iou: tuple[float, ...] = ()  # the cheap estimate
    final_iou: tuple[float, ...] = ()  # of the input silhouettes with the optimized tiles
    tess: Tessellation | None = None
    e_sim: float | None = None
    report: dict | None = None
    raw: Shape | None = None  # the input outline with the anchors
    raw2: Shape | None = None  # B with its anchors, moved by the similarity (pairs)
    result: OptimizationResult | None = None  # the full optimize, for the finalists
    partner: Outline | None = None  # B from the partner library (a single shape paired with it)

    @property
    def built(self) -> tuple[Tessellation, Shape]:
        """``(tess, raw)``, which every candidate that survives scoring has (the search drops the others)."""
        assert self.tess is not None and self.raw is not None, "an unscored candidate"
        return self.tess, self.raw


def _single_build(outline: Outline, sa, n: int, frame: str, name: str = "S1"):
    """S1, T1 (on its template) and T2 = its swap (None when no simple T2 is found), and the family.

    T1 is S1 with its anchors warped onto the template (cheap); where that
    warp crosses itself or leaves a crossing dual, T1 is built as the
    pipeline builds it, by the bounding-box ARAP with boundary recovery
    (:func:`auxfab.design.deform.deform_to_template`), which bends the outline
    less near the anchors.
    """
    from ..deform import deform_to_template

    lengths = np.array([(sa[(k + 1) % 4] - sa[k]) % 1.0 for k in range(4)])
    s1 = outline.shape(sa, _counts(lengths, n), name=outline.name)
    q, fams = _template(s1.anchor_points[None], frame)
    first: Shape | None = None
    for build in (lambda: _warp_shape(s1, q[0]),
                  lambda: Shape(deform_to_template(s1.points, s1.anchors, q[0]).recovered, s1.anchors, s1.name)):
        try:
            t1 = open_corners(build())
        except InvalidShape:
            continue
        first = first or t1
        try:
            return s1, t1, swap_edges(t1, name=f"{outline.name}-dual"), fams[0]
        except InvalidShape:
            continue
    if first is None:
        raise InvalidShape(f"{outline.name!r}: these anchors bend the outline across itself")
    return s1, first, None, fams[0]


def _monotone_pair(t1: Shape, t2: Shape, turn: str) -> tuple[Shape, Shape, float]:
    """T1 with the cheap CDD repair and its swap, with no penalty; the raw pair and a 0.25
    penalty when the cheap repair makes a shape cross (the real one keeps shapes simple,
    but the estimate is trusted less)."""
    m1 = monotone_edges(t1, turn)
    if m1 is not None:
        try:
            return m1, swap_edges(m1), 0.0
        except InvalidShape:
            pass
    return t1, t2, 0.25


def _score_single(outline: Outline, cand: _Candidate, n: int, frame: str, turn: str) -> None:
    try:
        s1, t1, t2, _ = _single_build(outline, cand.sa, n, frame)
    except InvalidShape:
        return
    if t2 is None:
        return
    m1, m2, penalty = _monotone_pair(t1, t2, turn)
    a1 = iou(outline.contour, m1.points)
    # a fat dual is easier to hinge and to print: penalize slivers mildly
    r2 = m2.area / max(m1.area, 1e-300)
    cand.iou = (a1,)
    cand.proxy = a1 - penalty - 0.1 * max(0.0, 0.5 - r2)
    # S1 is the silhouette itself (optimize deforms it onto the template), S2 the swap of its warped copy
    cand.tess = Tessellation(s1.renamed("S1"), t2.renamed("S2"), rotation=turn,
                             metadata={"source": [outline.name], LABELLED: True})
    cand.raw = s1


def _pair_build(A: Outline, B: Outline, sa, sb, sim, n: int):
    la = np.array([(sa[(k + 1) % 4] - sa[k]) % 1.0 for k in range(4)]) * A.length
    lb = np.array([(sb[(k + 1) % 4] - sb[k]) % 1.0 for k in range(4)]) * B.length * abs(sim[0])
    # edge k of A merges with edge k + 2 of B: same point count on both
    pair = 0.5 * (la + np.roll(lb, 2))
    ca = _counts(pair, n)
    cb = list(np.roll(ca, 2))
    s1 = A.shape(sa, ca, name="S1")
    s2 = B.shape(sb, cb, name="S2")
    a, off = sim
    m = np.array([[a.real, -a.imag], [a.imag, a.real]])
    s2 = s2.transformed(m, np.array([off.real, off.imag]))
    return s1, s2


def _merged(s1: Shape, s2: Shape, frame: str, lam: float):
    """A cheap merge (anchor warp + linear blend) of ``s1`` and the swap of ``s2``: T1 or None.

    The swap of ``s2`` alone need not be simple; only the blend must be.
    """
    q, _ = _template(0.5 * (s1.anchor_points + s2.anchor_points)[None], frame)
    w1, w2 = _warp_shape(s1, q[0]), _warp_shape(s2, q[0])
    sw = _swap_points(w2)
    if sw.shape != w1.points.shape or [len(w2.edge(k)) for k in (2, 3, 0, 1)] != [len(w1.edge(k)) for k in range(4)]:
        return None
    pts = lam * w1.points + (1 - lam) * sw
    try:
        return Shape(pts, w1.anchors, "T1")
    except InvalidShape:
        return None


def _score_pair(A: Outline, B: Outline, cand: _Candidate, n: int, frame: str, turn: str) -> None:
    try:
        raw1, raw2 = _pair_build(A, B, cand.sa, cand.sb, cand.sim, n)
    except InvalidShape:
        return
    q, _ = _template(0.5 * (raw1.anchor_points + raw2.anchor_points)[None], frame)
    try:
        # both on the common template, corners opened so that each one's dual has room at the hinges
        s1 = open_corners(_warp_shape(raw1, q[0]))
        s2 = open_corners(_warp_shape(raw2, q[0]))
    except InvalidShape:
        return
    assert cand.sim is not None, "a pair candidate has the similarity of B"
    a_contour = A.contour
    b_contour = _apply(np.array([cand.sim[0]]), np.array([cand.sim[1]]), B.contour[None])[0]
    best: tuple[float, tuple[float, ...], tuple[Shape, Shape] | None] = (-np.inf, (), None)
    for lam in (0.2, 0.35, 0.5, 0.65, 0.8):
        t1 = _merged(s1, s2, frame, lam)
        if t1 is None:
            continue
        t1 = open_corners(t1)
        try:
            t2 = swap_edges(t1)
        except InvalidShape:
            continue
        m1, m2, penalty = _monotone_pair(t1, t2, turn)
        # T2 sits on T1's frame; put it back where B was for the IoU
        shift = s2.anchor_points[0] - m2.anchor_points[0]
        i1, i2 = iou(a_contour, m1.points), iou(b_contour, m2.points + shift)
        if min(i1, i2) - penalty > best[0]:
            best = (min(i1, i2) - penalty, (i1, i2), (t1, t2))
    # no cheap blend is simple: the full pipeline (ARAP, boundary recovery, the exact contour step) may
    # still build the pair, so the candidate is kept, ranked after every one whose cheap blend worked
    cand.proxy, cand.iou = (FALLBACK, ()) if best[0] == -np.inf else (best[0], best[1])
    cand.raw, cand.raw2 = raw1, raw2
    # the inputs themselves, anchors labelled: optimize runs the paper's pipeline on them (bounding-box
    # ARAP with boundary recovery, the merge with lambda chosen by Sim); the cheap merge only ranked them
    cand.tess = Tessellation(raw1, raw2, rotation=turn, metadata={"source": [A.name, B.name], LABELLED: True})


def tessellate_one(outline: Outline, *, frame: str = "auto", rotation: str = "ccw", points: int = DEFAULT_POINTS,
                   keep: int = 12, limits: FrameLimits = LIMITS) -> list[_Candidate]:
    """Ranked single-shape candidates (best first); each ``tess`` is an optimize input."""
    ranked = _per_shape(outline, rotation, frame, limits, max(6 * keep, 48), limits.area_ratio, overlap=True)

    def cost(a):
        a = np.asarray(a)
        ok = _cyclic_sort_ok(a) & _valid_grid(a, limits, 1)
        out = np.full(len(a), np.inf)
        if ok.any():
            e = _edge_samples(outline, (a[ok] % GRID) / GRID)
            fok, area = _frames_ok(e[:, :, 0], limits)
            rho = outline.area / np.maximum(area, 1e-300)
            fok &= (rho >= limits.area_ratio[0]) & (rho <= limits.area_ratio[1])
            sc = _shape_score(e, rotation, frame, np.maximum(area, 1e-300), np.maximum(rho, 1e-300))
            sc = sc + _single_overlap(e, frame) + _corner_excess(outline, (a[ok] % GRID) / GRID)
            out[np.flatnonzero(ok)] = np.where(fok, sc, np.inf)
        return out

    fine = _refine(cost, ranked.anchors[: max(24, 4 * keep)])
    fine = np.unique(fine % GRID, axis=0)
    order = np.argsort(cost(fine))
    cands = [_Candidate(np.sort(fine[i]) / GRID, None, None) for i in order[: max(12, 4 * keep)]]
    for c in cands:
        _score_single(outline, c, points, frame, rotation)
    return _diverse([c for c in cands if c.tess is not None], keep)


def tessellate_two(a: Outline, b: Outline, *, frame: str = "auto", rotation: str = "ccw",
                   points: int = DEFAULT_POINTS, keep: int = 12, per_shape: int = 40,
                   limits: FrameLimits = LIMITS) -> list[_Candidate]:
    """Ranked two-shape candidates (best first); each ``tess`` is an optimize input."""
    loose = (0.3, 1.9)
    ra = _per_shape(a, rotation, frame, limits, per_shape, loose)
    rb = _per_shape(b, rotation, frame, limits, per_shape, loose)
    ea = _edge_samples(a, ra.anchors / GRID)
    eb = _edge_samples(b, rb.anchors / GRID)
    ia, ib, sh = (g.ravel() for g in np.meshgrid(np.arange(len(ea)), np.arange(len(eb)), np.arange(4),
                                                 indexing="ij"))
    roll = (np.arange(4)[None, :] + sh[:, None]) % 4
    ebl = eb[ib[:, None], roll]
    cost, _, _ = _pair_cost(ea[ia], ebl, rotation, frame)
    pre = np.argsort(cost)[:300]
    cost2, _, _ = _pair_cost(ea[ia[pre]], ebl[pre], rotation, frame, overlap=True)
    top = pre[np.argsort(cost2)[: max(16, 3 * keep)]]
    # fine: anchors as (a0..a3, b0..b3) grid indices with B already labelled
    start = np.concatenate([ra.anchors[ia[top]], np.take_along_axis(rb.anchors[ib[top]], roll[top], axis=1)], axis=1)

    def pcost(x):
        x = np.asarray(x)
        ok = _cyclic_sort_ok(x[:, :4]) & _cyclic_sort_ok(x[:, 4:]) & _valid_grid(x, limits, 2)
        out = np.full(len(x), np.inf)
        if ok.any():
            xa = _edge_samples(a, (x[ok, :4] % GRID) / GRID)
            xb = _edge_samples(b, (x[ok, 4:] % GRID) / GRID)
            fa, _ = _frames_ok(xa[:, :, 0], limits)
            fb, _ = _frames_ok(xb[:, :, 0], limits)
            c, _, _ = _pair_cost(xa, xb, rotation, frame, overlap=True)
            out[np.flatnonzero(ok)] = np.where(fa & fb, c, np.inf)
        return out

    fine = _refine(pcost, start) % GRID
    fine = np.unique(fine, axis=0)
    fc = pcost(fine)
    order = [i for i in np.argsort(fc) if np.isfinite(fc[i])][: max(12, 3 * keep)]
    if not order:
        raise OptimizationError(f"{a.name!r} and {b.name!r}: no anchor placement pairs the two shapes; "
                                "try --frame parallelogram or other drawings")
    xa = _edge_samples(a, fine[order, :4] / GRID)
    xb = _edge_samples(b, fine[order, 4:] / GRID)
    _, (sa_, so_), _ = _pair_cost(xa, xb, rotation, frame)
    cands = [_Candidate(fine[i, :4] / GRID, fine[i, 4:] / GRID, (complex(sa_[j]), complex(so_[j])))
             for j, i in enumerate(order)]
    for c in cands:
        _score_pair(a, b, c, points, frame, rotation)
    return _diverse([c for c in cands if c.tess is not None], keep)


def _near(a: _Candidate, b: _Candidate, spread: float) -> bool:
    """``a`` and ``b`` turn alike and no anchor of A (nor of B) lies more than ``spread`` of the perimeter apart."""
    if a.built[0].rotation != b.built[0].rotation or (a.partner is not b.partner):
        return False
    pairs = [(a.sa, b.sa)] + ([(a.sb, b.sb)] if a.sb is not None and b.sb is not None else [])
    for x, y in pairs:
        d = np.abs(np.asarray(x) - np.asarray(y)) % 1.0
        if np.minimum(d, 1.0 - d).max() > spread:
            return False
    return True


def _turn_gap(a: _Candidate, b: _Candidate) -> float:
    """Degrees between B's rotations in two pair candidates (0 for single shapes)."""
    if a.sim is None or b.sim is None:
        return 0.0
    return float(np.degrees(abs(np.angle(a.sim[0] / b.sim[0]))))


def _diverse(cands: list[_Candidate], keep: int, spread: float = SPREAD, turn_deg: float = TURN_DEG
             ) -> list[_Candidate]:
    """The ``keep`` finalists to optimize, in the order the budget reaches them.

    Near twins (:func:`_near`) give near twin tiles, so only the better of
    them is kept.  B's rotation is searched: the best candidate of every
    distinct rotation of B (farther than ``turn_deg`` from those before it)
    comes first, so the full pipeline compares the poses of B before it
    compares variants of one pose; the others follow by cheap score.
    """
    ranked = sorted(cands, key=lambda c: -c.proxy)
    kept: list[_Candidate] = []
    for c in ranked:
        if not any(_near(c, k, spread) for k in kept):
            kept.append(c)
    heads: list[_Candidate] = []
    for c in kept:
        if c.sim is not None and c.proxy > FALLBACK and all(_turn_gap(c, h) > turn_deg for h in heads):
            heads.append(c)
    return (heads + [c for c in kept if all(c is not h for h in heads)])[:keep]

"""The anchor search: candidates built at full resolution, scored, and the winner chosen.

:func:`tessellate_one` and :func:`tessellate_two` rank candidates with the
batch scores of :mod:`auxfab.tessellate.batch` and build the best few with
the helpers of :mod:`auxfab.tessellate.shapes`; :func:`from_outlines` runs
the search on outlines given as arrays, optimizes the finalists and keeps
the one whose tiles look most like the silhouettes, then refines its
placement by the same measure.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import AuxfabError, InputFormatError, InvalidShape, InvalidTessellation, OptimizationError
from ..metric import FAMILIES
from ..model import ROTATIONS, Shape, Tessellation
from ..similarity import closed_resample, iou, similarity
from ..tiling import swap_edges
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
from .shapes import Outline, _counts, _swap_points, _warp_shape, monotone_edges, open_corners, posed_iou

if TYPE_CHECKING:  # optimize runs on the finalists, imported where it runs
    from ..optimization import OptimizationResult

__all__ = ["tessellate_one", "tessellate_two", "from_outlines", "check_options", "Tessellated", "DEFAULT_POINTS"]


#: Default point count of the output shapes.
DEFAULT_POINTS = 160
#: Library partners tried for a single shape (``partner="auto"``).
PARTNERS = 3
#: Finalists that go through the full optimize by default (as many as :data:`BUDGET` allows).
CANDIDATES = 24
#: Full optimizes the search may run on its finalists (more while none has succeeded).  The budget is
#: counted in work, not in seconds, so the same inputs choose the same winner on any machine and under
#: any load; 10 is what 4.5 CPU s reached on one idle core (8-13 on the benchmark's pairs).
BUDGET = 10
#: Full optimizes of the winner's neighbours (its placement refined), with what the finalists left of
#: :data:`BUDGET`; with the cheap search and the winner's fit, a pair takes 10-15 CPU s on one core.
REFINE = 5
#: Grid steps (of :data:`~auxfab.tessellate.batch.GRID` per outline) an anchor moves in the refinement.
NUDGE = 3
#: ``metadata`` key of a candidate whose S2 anchors are labelled to match S1 (optimize keeps the labelling).
LABELLED = "labelled"
#: Cheap score of a pair candidate whose cheap blend crosses itself at every lambda tried (kept, ranked last).
FALLBACK = -1.0
#: Finalists closer than this (largest anchor move, in perimeter fractions) count as one.
SPREAD = 0.02
#: B's rotations farther apart than this (degrees) are different poses of the figure.
TURN_DEG = 30.0
#: Points of the finalists' full optimize (optimize's default, which ``auxfab run`` uses too).
OPTIMIZE_POINTS = 100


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
    (:func:`auxfab.deform.deform_to_template`), which bends the outline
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


@dataclass(frozen=True, eq=False)
class Tessellated:
    """What the anchor search chose.

    Attributes
    ----------
    tessellation : Tessellation
        The winner as an *input* tessellation (S1, S2 with anchors, ready for
        :func:`auxfab.optimization.optimize`); ``metadata["tessellate"]`` records
        the choice (see :func:`from_outlines`).
    optimized : OptimizationResult or None
        The full optimize of the winner, ``optimize_stages(tessellation,
        frame=frame, rotation=tessellation.rotation, points=points, merge=merge)``,
        which ranked it; None when the finalists were ranked by the cheap
        similarity.
    frame : str
        The frame option of the search (and of ``optimized``).
    points : int
        The ``points`` option of ``optimized`` (:data:`OPTIMIZE_POINTS`).
    merge : str
        The ``merge`` option of ``optimized`` (``"scalar"`` or ``"edge"``).
    """

    tessellation: Tessellation
    optimized: OptimizationResult | None
    frame: str
    points: int = OPTIMIZE_POINTS
    merge: str = "scalar"


def from_outlines(outlines: Sequence[tuple[str, np.ndarray]], *, points: int | None = None, frame: str = "auto",
                  rotation: str | None = "ccw", candidates: int = CANDIDATES, optimize: bool = True,
                  partner: str = "auto", merge: str = "scalar") -> Tessellated:
    """A tessellation from one or two silhouette outlines.

    Parameters
    ----------
    outlines : one or two (name, (K, 2) float)
        Closed outlines, first point not repeated, either orientation (read
        them with :func:`auxfab.io.read_outline`).
    points : int, optional
        Points per output shape (default :data:`DEFAULT_POINTS`).
    frame : "auto" or a family
        Template family (``auto``: the most regular within tolerance).
    rotation : "ccw", "cw" or "auto"
        Direction in which T1 turns; ``auto`` tries both.
    candidates : int
        How many of the best candidates go through the full optimize (as
        many as the :data:`BUDGET` of full optimizes allows, at least one; near twins
        dropped, the best of each rotation of B first: :func:`_diverse`).
        A single shape with ``partner="auto"`` keeps ``candidates // PARTNERS``
        finalists out of its :data:`PARTNERS` pair searches, so that it costs
        about what a pair does.
    optimize : bool
        Rank the finalists by what the user sees, the worst IoU of an input
        silhouette with its tile after the full optimize
        (:func:`~auxfab.similarity.posed_iou`), then refine the winner's
        placement the same way (:func:`_refine_placement`, with what the
        finalists left of :data:`BUDGET` + :data:`REFINE` full optimizes, a
        share of it for fewer ``candidates``; not with partners); otherwise by
        the cheap estimate.  Budgets count work, never seconds: the same result
        under any load.
    partner : "auto" or "none"
        For one outline: ``auto`` pairs it with the best figures of the
        partner library (:mod:`auxfab.tessellate.partners`) and keeps the
        pair whose two tiles look most like the two figures; ``none`` keeps
        T2 whatever the edge swap leaves over.
    merge : "scalar" or "edge"
        The λ merge of the full optimize (:func:`auxfab.merge.search_lambda`):
        the paper's single λ, or a λ per edge of T1.

    Returns
    -------
    Tessellated
        The winner; its ``metadata["tessellate"]`` holds the outline names,
        the chosen anchors (indices and arc fractions), the similarity of B,
        the cheap IoU, E_sim and timings; the winner's optimize result.

    Raises
    ------
    InputFormatError, InvalidShape, OptimizationError
        Not one or two outlines, a shape too thin for any anchor frame, or no
        candidate survives.
    """
    t0 = time.perf_counter()
    n = check_options(len(outlines), points, frame, rotation or "ccw", merge)
    shapes = [Outline(name, contour if len(contour) >= 8 else closed_resample(contour, 0, 64))
              for name, contour in outlines]
    if partner not in ("auto", "none"):
        raise InputFormatError(f"partner {partner!r} is unknown; use auto or none")
    with_partners = len(shapes) == 1 and partner == "auto"
    if with_partners:
        # PARTNERS figures tried, each pair search a share of the finalists: a single shape costs what a pair
        # does (and the winner's placement is not refined: its three searches took that time)
        finalists = _partner_search(shapes[0], n, frame, rotation or "ccw", max(candidates // PARTNERS, 1))
    else:
        finalists = _search(shapes, n, frame, rotation or "ccw", max(candidates, 1))
    t_search = time.perf_counter()
    if optimize:
        share = 0.0 if with_partners else min(1.0, candidates / CANDIDATES)  # partners: no refinement
        best, finalists = _choose(finalists, shapes, n, frame, share, merge)
    else:
        best = finalists[0]
    t_end = time.perf_counter()
    t = best.built[0]
    info = _record(best, finalists, shapes, frame)
    info["seconds"] = {"search": t_search - t0, "optimize": t_end - t_search, "total": t_end - t0}
    meta = dict(t.metadata)
    meta["tessellate"] = info
    return Tessellated(t.replace(metadata=meta), best.result, frame, merge=merge)


def check_options(count: int, points: int | None, frame: str, rotation: str, merge: str = "scalar") -> int:
    """Validate the options of :func:`from_outlines` for ``count`` outlines; the point count per shape."""
    from ..merge import check_merge

    if not 1 <= count <= 2:
        raise InputFormatError(f"give one or two shapes to tessellate, not {count}")
    if rotation not in ("ccw", "cw", "auto"):
        raise InvalidTessellation(f"rotation {rotation!r} is unknown; use ccw, cw or auto")
    if frame != "auto" and frame not in FAMILIES:
        raise InvalidTessellation(f"frame family {frame!r} is unknown; use auto or one of {', '.join(FAMILIES)}")
    check_merge(merge)
    n = int(points or DEFAULT_POINTS)
    if n < 16:
        raise InvalidShape(f"{n} points per shape is too few to tessellate a silhouette; use at least 16")
    return n


def _search(outlines: list[Outline], n: int, frame: str, rotation: str, keep: int) -> list[_Candidate]:
    """The ``keep`` best candidates over the turn directions tried, best cheap score first."""
    turns = ("ccw", "cw") if rotation == "auto" else (rotation,)
    cands: list[_Candidate] = []
    for turn in turns:
        if len(outlines) == 1:
            cands += tessellate_one(outlines[0], frame=frame, rotation=turn, points=n, keep=keep)
        else:
            cands += tessellate_two(outlines[0], outlines[1], frame=frame, rotation=turn, points=n, keep=keep)
    if not cands:
        names = " and ".join(repr(o.name) for o in outlines)
        raise OptimizationError(f"{names}: no anchor placement gives a valid tessellation (the dual tile always "
                                f"crosses itself); try {_alternatives(frame, rotation)}")
    return _diverse(cands, keep)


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


def _partner_search(a: Outline, n: int, frame: str, rotation: str, keep: int,
                    partners: int = PARTNERS) -> list[_Candidate]:
    """Candidates pairing the single shape ``a`` with its best library partners (``partner="auto"``).

    The partners are ranked by how alike they are to the dual tile of ``a``'s
    best single-shape candidate (to ``a`` itself when it has none); each of the
    best ``partners`` is paired with ``a`` by :func:`tessellate_two`, and the
    ``keep`` best pair candidates over all of them are returned.  When no
    partner pairs, the single-shape candidates are returned instead.
    """
    from .partners import rank_partners

    try:  # a shape too thin for any anchor frame stays too thin with a partner: InvalidShape goes up
        singles = _search([a], n, frame, rotation, keep)
        dual = singles[0].built[0].t2.points
    except OptimizationError:
        singles, dual = [], a.contour
    pairs: list[_Candidate] = []
    for p in rank_partners(dual, partners, exclude=a.contour):
        b = Outline(p.label, p.points * np.sqrt(abs(a.area)))  # A's size: the anchor limits compare areas
        try:
            found = _search([a, b], n, frame, rotation, max(2, keep))
        except (InvalidShape, OptimizationError):
            continue
        for c in found:
            c.partner = b
        pairs += found
    if not pairs:
        if not singles:
            raise OptimizationError(f"{a.name!r}: no anchor placement gives a valid tessellation, alone or with "
                                    f"a partner from the library; try {_alternatives(frame, rotation)}")
        return singles
    return _diverse(pairs, keep)


def _alternatives(frame: str, rotation: str) -> str:
    """What else to try when no candidate survives: only options every command accepts
    (``--rotation auto`` exists only in ``auxfab tessellate``, so the other direction is named)."""
    tries = [] if frame == "parallelogram" else ["--frame parallelogram"]
    if rotation in ROTATIONS:
        tries.append(f"--rotation {'cw' if rotation == 'ccw' else 'ccw'}")
    return ", ".join(tries) + (" or " if tries else "") + "a simpler drawing"


def _choose(finalists: list[_Candidate], outlines: list[Outline], n: int, frame: str,
            share: float, merge: str = "scalar") -> tuple[_Candidate, list[_Candidate]]:
    """The winner of the finalists (:func:`_best_optimized`), its placement refined with what they left of
    ``share`` of :data:`BUDGET` + :data:`REFINE` full optimizes; and every candidate optimized."""
    best, spent = _best_optimized(finalists, frame, outlines, merge=merge)
    left = round(share * (BUDGET + REFINE)) - spent
    best, nudged = _refine_placement(best, outlines, n, frame, budget=left, merge=merge)
    # ranked as the merge leaves them (a fit for every finalist would cost their budget twice over), the
    # winner is fitted to its inputs (auxfab.fit), as optimize with its default fit="auto" fits it
    if _optimize_one(best, frame, merge, fit="auto") is not None:
        _optimize_one(best, frame, merge)  # pragma: no cover - the fit keeps a valid tiling; the unfitted stands
    return best, finalists + nudged


def _best_optimized(finalists: list[_Candidate], frame: str, outlines: list[Outline],
                    budget: int = BUDGET, merge: str = "scalar") -> tuple[_Candidate, int]:
    """Run the full optimize on the finalists (best cheap score first, ``budget`` of them, more while every
    one has failed) and keep the one whose tiles look most like the input silhouettes: the highest worst
    silhouette IoU; and how many were optimized.

    Each candidate's E_sim against the inputs (paper Eq. 8) and its silhouette IoUs go to its report.
    """
    errors = []
    spent = 0
    for c in finalists:
        done = any(x.e_sim is not None for x in finalists)
        if done and spent >= budget:
            break
        error = _optimize_one(c, frame, merge)
        spent += 1
        if error:
            errors.append(error)
    scored = [c for c in finalists if c.e_sim is not None and np.isfinite(c.e_sim)]
    if not scored:
        raise OptimizationError(f"optimize failed on every candidate ({'; '.join(errors[:2])})")
    return max(scored, key=_rank), spent


def _rank(c: _Candidate) -> tuple[float, float]:
    """What the finalists are ranked by: the worst silhouette IoU, then E_sim."""
    return (min(c.final_iou), float(c.e_sim or 0.0))


def _optimize_one(c: _Candidate, frame: str, merge: str = "scalar", fit: str = "none") -> str | None:
    """The full optimize of ``c``, its E_sim and silhouette IoUs against the inputs recorded on it; the error.

    ``fit="none"`` ranks the candidates as the merge leaves them; the winner is fitted (``"auto"``).
    """
    from shapely.errors import GEOSException

    from ..optimization import optimize_stages

    tess, raw = c.built
    try:
        c.result = optimize_stages(tess, frame=frame, rotation=tess.rotation, points=OPTIMIZE_POINTS, merge=merge,
                                   fit=fit)
    except (AuxfabError, np.linalg.LinAlgError, GEOSException) as exc:  # this candidate cannot be built
        # (a bad placement, a singular ARAP fit, a GEOS topology error); any other exception is a bug
        # and goes up, not a silently different winner
        return f"{type(exc).__name__}: {exc}"
    out = c.result.tessellation
    rep = dict(out.metadata.get("report", {}))
    # E_sim against the inputs themselves (paper Eq. 8): Sim(A, T1) and, for two shapes, Sim(B, T2)
    sims = [similarity(raw.points, out.t1.points, raw.anchors[0], out.t1.anchors[0])]
    if c.raw2 is not None:
        sims.append(similarity(c.raw2.points, out.t2.points, c.raw2.anchors[0], out.t2.anchors[0]))
    c.e_sim = float(min(x.total for x in sims))
    rep["sim_inputs"] = [x.to_dict() for x in sims]
    tiles = (out.t1.points, out.t2.points)
    # silhouette_iou from the best coarse rotation: the merge may turn a tile from its silhouette's pose
    inputs = [raw.points] + ([c.raw2.points] if c.raw2 is not None else [])
    rep["iou_inputs"] = [posed_iou(sil, tile) for sil, tile in zip(inputs, tiles)]
    c.final_iou = tuple(rep["iou_inputs"])
    c.report = rep
    return None


def _nudged(best: _Candidate, outlines: list[Outline], n: int, frame: str,
            limits: FrameLimits = LIMITS) -> list[_Candidate]:
    """The winner's neighbours, one anchor moved by :data:`NUDGE` grid steps either way, best cheap score first.

    B's similarity is fitted again to the moved anchors, as the pair search fits it.
    """
    a = outlines[0]
    b = best.partner if best.partner is not None else (outlines[1] if len(outlines) == 2 else None)
    turn = best.built[0].rotation
    moves = []
    for col in range(4 if best.sb is None else 8):
        for step in (-NUDGE, NUDGE):
            x = np.concatenate([best.sa, best.sb if best.sb is not None else []])
            x[col] = (x[col] + step / GRID) % 1.0
            groups = [x[4 * g: 4 * g + 4] for g in range(len(x) // 4)]
            gaps = [np.diff(np.concatenate([g, g[:1] + 1.0])) % 1.0 for g in groups]
            if all((gp >= limits.min_edge_fraction).all() for gp in gaps):
                moves.append(groups)
    out = []
    for groups in moves:
        c = _Candidate(groups[0], groups[1] if b is not None else None, None, partner=best.partner)
        if b is None:
            _score_single(a, c, n, frame, turn)
        else:
            _, (za, zo), _ = _pair_cost(_edge_samples(a, groups[0][None]), _edge_samples(b, groups[1][None]),
                                        turn, frame)
            c.sim = (complex(za[0]), complex(zo[0]))
            _score_pair(a, b, c, n, frame, turn)
        if c.tess is not None:
            out.append(c)
    return sorted(out, key=lambda c: -c.proxy)


def _refine_placement(best: _Candidate, outlines: list[Outline], n: int, frame: str,
                      budget: int = REFINE, merge: str = "scalar") -> tuple[_Candidate, list[_Candidate]]:
    """Search the winner's placement by what the user sees: its neighbours (:func:`_nudged`) through the
    full optimize, best cheap score first, ``budget`` of them; the best of them and the winner, and the
    neighbours optimized."""
    near = _nudged(best, outlines, n, frame)[:budget] if budget > 0 else []
    tried: list[_Candidate] = []
    for c in near:
        _optimize_one(c, frame, merge)
        tried.append(c)
    scored = [c for c in [best] + tried if c.e_sim is not None and np.isfinite(c.e_sim)]
    return max(scored, key=_rank), tried


def _record(best: _Candidate, finalists: list[_Candidate], outlines: list[Outline], frame: str) -> dict:
    """``metadata["tessellate"]`` of the chosen candidate (without the timings)."""
    t = best.built[0]
    fractions = [[float(x) for x in best.sa]] + ([[float(x) for x in best.sb]] if best.sb is not None else [])
    sim_b = None
    if best.sim is not None:
        sim_b = {"scale": abs(best.sim[0]), "angle_deg": float(np.degrees(np.angle(best.sim[0]))),
                 "offset": [best.sim[1].real, best.sim[1].imag]}
    names = [o.name for o in outlines] + ([best.partner.name] if best.partner is not None else [])
    return {
        "names": names,
        "partner": best.partner.name if best.partner is not None else None,
        "rotation": t.rotation,
        "frame": frame,
        "anchors": [list(t.t1.anchors), list(t.t2.anchors)],
        "anchor_fractions": fractions,
        "similarity_b": sim_b,
        "iou_estimate": list(best.iou),
        "iou": (best.report or {}).get("iou_inputs"),
        "e_sim": best.e_sim,
        "optimized": best.e_sim is not None,
        "sim_inputs": (best.report or {}).get("sim_inputs"),
        LABELLED: bool(t.metadata.get(LABELLED, False)),
        "candidates": [{"proxy": c.proxy, "e_sim": c.e_sim, "iou": list(c.final_iou) or None}
                       for c in finalists],
    }

"""The anchor search: the finalists of the candidates optimized, and the winner chosen.

:func:`from_outlines` runs the candidate search of
:mod:`auxfab.design.tessellate.candidates` (:func:`~auxfab.design.tessellate.candidates.tessellate_one`,
:func:`~auxfab.design.tessellate.candidates.tessellate_two`; for a single shape also
paired with library partners) on outlines given as arrays, optimizes the
finalists and keeps the one whose tiles look most like the silhouettes, then
refines its placement by the same measure.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...core.errors import AuxfabError, InputFormatError, InvalidShape, InvalidTessellation, OptimizationError
from ...core.model import ROTATIONS, Tessellation
from ...core.records import OptimizeOptions, SearchOptions
from ..metric import FAMILIES
from ..similarity import closed_resample, similarity
from .batch import GRID, LIMITS, FrameLimits, _edge_samples, _pair_cost
from .candidates import (
    DEFAULT_POINTS,
    LABELLED,
    _Candidate,
    _diverse,
    _score_pair,
    _score_single,
    tessellate_one,
    tessellate_two,
)
from .shapes import Outline, posed_iou

if TYPE_CHECKING:  # optimize runs on the finalists, imported where it runs
    from ..optimization import OptimizationResult

__all__ = ["from_outlines", "check_options", "Tessellated"]


#: Library partners tried for a single shape (``partner="auto"``).
PARTNERS = 3
#: Finalists that go through the full optimize by default (as many as :data:`BUDGET` allows).
CANDIDATES = SearchOptions.candidates
#: Full optimizes the search may run on its finalists (more while none has succeeded).  The budget is
#: counted in work, not in seconds, so the same inputs choose the same winner on any machine and under
#: any load; 10 is what 4.5 CPU s reached on one idle core (8-13 on the benchmark's pairs).
BUDGET = 10
#: Full optimizes of the winner's neighbours (its placement refined), with what the finalists left of
#: :data:`BUDGET`; with the cheap search and the winner's fit, a pair takes 10-15 CPU s on one core.
REFINE = 5
#: Grid steps (of :data:`~auxfab.design.tessellate.batch.GRID` per outline) an anchor moves in the refinement.
NUDGE = 3
#: Points of the finalists' full optimize (optimize's default, which ``auxfab run`` uses too).
OPTIMIZE_POINTS = 100


@dataclass(frozen=True, eq=False)
class Tessellated:
    """What the anchor search chose.

    Attributes
    ----------
    tessellation : Tessellation
        The winner as an *input* tessellation (S1, S2 with anchors, ready for
        :func:`auxfab.design.optimization.optimize`); ``metadata["tessellate"]`` records
        the choice (see :func:`from_outlines`).
    optimized : OptimizationResult or None
        The full optimize of the winner, ``optimize_stages(tessellation,
        OptimizeOptions(frame=frame, rotation=tessellation.rotation, points=points, merge=merge))``,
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


def from_outlines(outlines: Sequence[tuple[str, np.ndarray]], options: SearchOptions = SearchOptions()) -> Tessellated:
    """A tessellation from one or two silhouette outlines.

    Parameters
    ----------
    outlines : one or two (name, (K, 2) float)
        Closed outlines, first point not repeated, either orientation (read
        them with :func:`auxfab.io.read_outline`).
    options : SearchOptions
        The search's options (:class:`~auxfab.core.records.SearchOptions`):
    options.points, options.frame, options.rotation
        Points per output shape, template family, the direction T1 turns (``auto``: both tried).
    options.candidates : int
        How many of the best candidates go through the full optimize (as
        many as the :data:`BUDGET` of full optimizes allows, at least one; near twins
        dropped, the best of each rotation of B first: :func:`~auxfab.design.tessellate.candidates._diverse`).
        A single shape with ``partner="auto"`` keeps ``candidates // PARTNERS``
        finalists out of its :data:`PARTNERS` pair searches, so that it costs
        about what a pair does.
    options.optimize : bool
        Rank the finalists by what the user sees, the worst IoU of an input
        silhouette with its tile after the full optimize
        (:func:`~auxfab.design.similarity.posed_iou`), then refine the winner's
        placement the same way (:func:`_refine_placement`, with what the
        finalists left of :data:`BUDGET` + :data:`REFINE` full optimizes, a
        share of it for fewer ``candidates``; not with partners); otherwise by
        the cheap estimate.  Budgets count work, never seconds: the same result
        under any load.
    options.partner : "auto" or "none"
        For one outline: ``auto`` pairs it with the best figures of the
        partner library (:mod:`auxfab.design.tessellate.partners`) and keeps the
        pair whose two tiles look most like the two figures; ``none`` keeps
        T2 whatever the edge swap leaves over.
    options.merge : "scalar" or "edge"
        The λ merge of the full optimize (:func:`auxfab.design.merge.search_lambda`):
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
    points, frame, rotation, candidates, partner, merge = (options.points, options.frame, options.rotation,
                                                           options.candidates, options.partner, options.merge)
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
    if options.optimize:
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
    # winner is fitted to its inputs (auxfab.design.fit), as optimize with its default fit="auto" fits it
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
    if c.partner is not None:  # the fit weighs a library partner below the user's figure
        tess = tess.replace(metadata={**tess.metadata, "partner": c.partner.name})
    try:
        options = OptimizeOptions(frame=frame, rotation=tess.rotation, points=OPTIMIZE_POINTS, merge=merge, fit=fit)
        c.result = optimize_stages(tess, options)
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

"""The optimization stage (paper §4.2): from an imperfect S1/S2 to an exact, deployable T1/T2.

Steps, each a pure function:

1. correspondence (:func:`auxfab.design.merge.match_anchors`): S2 relabelled and
   moved by a similarity onto S1's anchor frame;
2. frame template (:func:`template_frame`): the family (auto or forced) and
   one common frame of that family for both shapes;
3. bounding-box ARAP and boundary recovery (:mod:`auxfab.design.deform`);
4. merge with λ (:func:`auxfab.design.merge.search_lambda`);
5. contour deployability: the paper's iterative pair rotation
   (:func:`auxfab.design.deployable.contour_heuristic`), then an exact enforcement
   (:func:`auxfab.design.deployable.enforce_deployable`) that makes the distance to the hinge strictly
   increasing along every edge with the least radial change, keeping T1 and
   T2 simple and the closed tiling free of overlaps;
6. fit (:func:`auxfab.design.fit.fit_to_inputs`, ``fit="auto"`` when the figures are
   known, :func:`silhouettes`: ``tessellate``'s pairs and single figures, from their files too):
   T1's contour moved up the gradient of the two tiles'
   silhouette IoUs with the figures, where the merge cut into both;
   then step 5 again.  Not in the paper: its λ blend leaves the pairs of
   ``benchmarks/bench_tessellate.py`` at a median IoU of 0.751, the fit at 0.80.

Only T1's curves are edited; T2 is always ``swap_edges(T1)``, so the two
stay exact duals.  T1 edge ``k`` is hinged at one end; seen from T2 (which
turns the other way) the same curve is hinged at the same physical point, so
making it radially monotone from that point makes both CDDs exactly 0.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.errors import InternalError, InvalidTessellation, OptimizationError, internal
from ..core.geometry import is_simple, perimeter, signed_area
from ..core.model import FAMILIES, Frame, Shape, Tessellation
from ..core.records import OptimizeOptions, OptimizeReport
from ..core.tiling import swap_edges, t2_contour, tiling_is_valid
from .deployable import contour_heuristic, enforce_deployable
from .fabricable import open_corners, tile_minima
from .metric import cdd, choose_family, choose_rotation, fdd, nearest_frame, opposite

__all__ = [
    "optimize",
    "optimize_stages",
    "OptimizationResult",
    "template_frame",
    "check_frame",
    "contour_heuristic",
    "enforce_deployable",
    "tiling_is_valid",
]


# -- frame ---------------------------------------------------------------------

def check_frame(corners: np.ndarray, name: str) -> None:
    """Raise :class:`InvalidTessellation` for a degenerate or self-intersecting anchor frame.

    Parameters
    ----------
    corners : (4, 2) float
        ``P0..P3``.
    """
    p = np.asarray(corners, float)
    per = perimeter(p)
    area = signed_area(p)
    if not per > 0:
        raise InvalidTessellation(f"shape {name!r}: its anchor frame is degenerate (all anchors at one point)")

    def crosses(a, b, c, d) -> bool:
        def orient(x, y, z):
            return np.sign((y[0] - x[0]) * (z[1] - x[1]) - (y[1] - x[1]) * (z[0] - x[0]))
        return orient(a, b, c) * orient(a, b, d) < 0 and orient(c, d, a) * orient(c, d, b) < 0

    if crosses(p[0], p[1], p[2], p[3]) or crosses(p[1], p[2], p[3], p[0]):
        raise InvalidTessellation(
            f"shape {name!r}: its anchor frame P0 P1 P2 P3 intersects itself; "
            f"the anchors must be the frame corners in counter-clockwise order"
        )
    # a square has area (perimeter / 4)^2; far below that the frame is a sliver
    if abs(area) < 0.02 * (per / 4.0) ** 2:
        raise InvalidTessellation(
            f"shape {name!r}: its anchor frame is degenerate (area {abs(area):.3g} for perimeter {per:.3g}); "
            f"the shape is too thin or three anchors are nearly collinear; give a fuller shape or move the "
            f"anchors to the frame corners"
        )
    if area < 0:
        raise InvalidTessellation(
            f"shape {name!r}: its anchor frame turns clockwise while the contour turns counter-clockwise; "
            f"the anchors must be the frame corners in counter-clockwise order"
        )


def template_frame(frames: np.ndarray, family: str) -> np.ndarray:
    """One exact frame of ``family`` for several aligned anchor frames.

    The nearest frame of the family to the mean of the frames, written as
    ``P0, P0 + u, P0 + u + v, P0 + v`` so it is an exact parallelogram.

    Parameters
    ----------
    frames : (K, 4, 2) float
        Anchor frames in a common pose.

    Returns
    -------
    (4, 2) float
    """
    q = nearest_frame(np.asarray(frames, float).mean(axis=0), family)
    u, v = q[1] - q[0], q[3] - q[0]
    return np.array([q[0], q[0] + u, q[0] + u + v, q[0] + v])


# -- the stage ---------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class OptimizationResult:
    """The optimized tessellation and every intermediate stage (for plots).

    Attributes
    ----------
    tessellation : Tessellation
        T1/T2 on the template frame, report in ``metadata["report"]``.
    s1, s2 : Shape
        Inputs after resampling; ``s2`` relabelled and aligned onto S1's frame.
    corners : (4, 2) float
        Template frame.
    arap : tuple of 2 (N, 2) float
        S1 and S2 after bounding-box ARAP alone.
    deformed : tuple of 2 (N, 2) float
        ``S1'`` and ``S2'`` (ARAP and boundary recovery).
    merged : (N, 2) float
        ``S1''`` (T1 after the merge).
    merged_anchors : (4,) int
        Its anchors (T1's differ after a fit, which resamples the contour).
    heuristic : (N, 2) float
        T1 after the paper's iterative contour step.
    blend : (4,) float
        Per-edge blend kept by :func:`enforce_deployable`.
    s2_anchor_shift : int
    report : OptimizeReport
        Also in ``tessellation.metadata["report"]`` as plain values.
    """

    tessellation: Tessellation
    s1: Shape
    s2: Shape
    corners: np.ndarray
    arap: tuple
    deformed: tuple
    merged: np.ndarray
    merged_anchors: tuple[int, int, int, int]
    heuristic: np.ndarray
    blend: np.ndarray
    s2_anchor_shift: int
    report: OptimizeReport


def optimize_stages(tess: Tessellation, options: OptimizeOptions = OptimizeOptions(), *, w_margin: float = 0.15,
                    alpha0: float = 0.5, max_iterations: int = 30, tolerance: float = 0.01) -> OptimizationResult:
    """Run the optimization with ``options`` and keep the intermediate stages.  See :func:`optimize`."""
    from ..core.model import resample
    from .deform import deform_to_template
    from .merge import contour_of, match_anchors, search_lambda

    frame, points, merge, fit = options.frame, options.points, options.merge, options.fit
    t_start = time.perf_counter()
    _check_options(options)
    rotation, depdis_by_rotation = _resolve_rotation(tess, options.rotation, frame, tolerance)
    s1, s2 = tess.t1, tess.t2
    if points is not None:
        s1, s2 = resample(s1, int(points)), resample(s2, int(points))
    total = s1.n
    check_frame(s1.anchor_points, s1.name)
    check_frame(s2.anchor_points, s2.name)

    # 1. correspondence and alignment (the anchor search labelled its candidates' anchors already:
    # their edges may differ much more than a drawn dual's, which is what the merge is for)
    if options.s2_anchor_shift is None and _labelled(tess.metadata):
        match = match_anchors(s1, s2, 0, limit=np.inf)
    else:
        match = match_anchors(s1, s2, options.s2_anchor_shift)
    s2a = match.s2
    figures, fitting = _figures(fit, tess, s1, s2a)

    # 2. template frame
    f1, f2 = fdd(s1), fdd(s2a)
    worst = {fam: max(f1[fam], f2[fam]) for fam in FAMILIES}
    family, corners = _choose_template(np.stack([s1.anchor_points, s2a.anchor_points]), worst, frame, tolerance,
                                       rotation, options.prefer)
    check_frame(corners, f"{family} template")

    # 3. bounding-box ARAP and boundary recovery
    d1 = deform_to_template(s1.points, s1.anchors, corners, w_margin=w_margin)
    d2 = deform_to_template(s2a.points, s2a.anchors, corners, w_margin=w_margin)
    s1p = _shape_or_error(d1.recovered, s1.anchors, s1.name, "after the frame deformation")
    s2p = _shape_or_error(d2.recovered, s2a.anchors, s2a.name, "after the frame deformation")
    t_frame = time.perf_counter()

    # 4. merge
    blended = search_lambda((s1, s2a), (s1p, s2p), corners, total, merge=merge)
    merged, merged_anchors = contour_of(blended.edges)
    t_merge = time.perf_counter()

    # 5. contour deployability (the paper's heuristic, then exact enforcement); 6. the fit, then step 5 again
    # 7. the corner constraint: no needle at an anchor, room for a ring seat or a bridge root there
    heur, iterations, final, blend, anchors, blended, opened, span, (dt_contour, dt_fit, dt_corners) = \
        _contour_and_fit(merged, merged_anchors, (rotation, corners, alpha0, max_iterations), fitting, blended, options)
    with internal("T1 or T2 after the contour step"):
        t1 = Shape(final, anchors, s1.name)
        t2 = swap_edges(t1, name=s2.name)

    iou, boundary = _likeness(figures, (t1, t2), fitting is not None)
    cdd_after = [cdd(t1, rotation), cdd(t2, opposite(rotation))]
    if max(cdd_after) != 0.0:  # pragma: no cover - enforce_deployable guarantees it
        raise InternalError(f"CDD after optimization is {cdd_after}, expected 0")
    report = OptimizeReport(
        frame=family, fdd_before=(f1[family], f2[family]), fdd_after=(fdd(t1, family), fdd(t2, family)),
        lam=blended.lam, e_sim=blended.e_sim, sim={"S1": blended.sim1.to_dict(), "S2": blended.sim2.to_dict()},
        # measured on the input as given (CDD is similarity- and labelling-invariant; resampling is not)
        cdd_before=(cdd(tess.t1, rotation), cdd(tess.t2, opposite(rotation))),
        cdd_after=(cdd_after[0], cdd_after[1]), iterations=iterations,
        seconds={"frame": t_frame - t_start, "merge": t_merge - t_frame, "contour": dt_contour, "fit": dt_fit,
                 "corners": dt_corners, "total": time.perf_counter() - t_start}, iou=iou, rotation=rotation,
        depdis_by_rotation=depdis_by_rotation, lam_edges=tuple(float(x) for x in blended.lams), merge=merge,
        fit="inputs" if fitting else "none", corners=opened.to_dict(), fit_range=span, boundary=boundary)
    ap = t1.anchor_points
    out = Tessellation(t1, t2, rotation=rotation, frame=Frame(family, ap[1] - ap[0], ap[3] - ap[0]),
                       metadata=_provenance(tess.metadata), units=tess.units)
    if options.target_angle is not None:
        out = _repair(out, float(options.target_angle), (s1, s2a))
    # measured on the tiles written (after the repair, which moves edges too)
    report = dataclasses.replace(report, minima=tile_minima(out.shapes))
    out = out.replace(metadata={**out.metadata, "report": report.to_dict()})
    return OptimizationResult(out, s1, s2a, corners, (d1.arap, d2.arap), (d1.recovered, d2.recovered),
                              merged, merged_anchors, heur, blend, match.shift, report)


def _likeness(figures: tuple, tiles: tuple[Shape, Shape], fitted: bool) -> tuple[tuple, tuple | None]:
    """The IoU of each figure with its tile and, after a fit, their outlines' distance (Hausdorff)."""
    from .similarity import posed_boundary, posed_iou

    # the merge can turn a tile away from its input's pose: the alignment starts from the best coarse rotation
    iou = (posed_iou(figures[0], tiles[0].points), posed_iou(figures[1], tiles[1].points))
    if not fitted:  # (the anchor search ranks its finalists unfitted, by IoU: the distance would cost it time)
        return iou, None
    return iou, (posed_boundary(figures[0], tiles[0].points), posed_boundary(figures[1], tiles[1].points))


def _check_options(options: OptimizeOptions) -> None:
    from .merge import check_merge

    if options.frame not in ("auto",) + FAMILIES:
        raise InvalidTessellation(f"frame {options.frame!r} is unknown; use auto or one of {', '.join(FAMILIES)}")
    check_merge(options.merge)


def _auxetic_end(corners: np.ndarray, rotation: str) -> float:
    """Where the lattice of a frame ``corners (4, 2)`` stops being auxetic (degrees per tile)."""
    from ..core.tiling import dual_tessellation
    from ..mechanism.kinematics import auxetic_range

    c = np.asarray(corners, float)
    ring = np.vstack([np.array([c[k], 0.5 * (c[k] + c[(k + 1) % 4])]) for k in range(4)])
    return auxetic_range(dual_tessellation(Shape(ring, (0, 2, 4, 6)), rotation=rotation)).end_deg


def _choose_template(frames: np.ndarray, worst: dict[str, float], frame: str, tolerance: float, rotation: str,
                     prefer: str) -> tuple[str, np.ndarray]:
    """The template family and its exact frame for the aligned anchor frames ``(2, 4, 2)``.

    ``prefer="regular"``: the most regular family within ``tolerance``
    (:func:`auxfab.design.metric.choose_family`); ``"auxetic"`` (with ``frame="auto"``):
    among the families within ``tolerance`` of the parallelogram's FDD, the one
    whose lattice stays auxetic longest (:func:`auxfab.mechanism.kinematics.auxetic_range`).
    """
    if prefer not in ("regular", "auxetic"):
        raise InvalidTessellation(f"prefer {prefer!r} is unknown; use regular or auxetic")
    if prefer == "auxetic" and frame == "auto":
        fams = [f for f in FAMILIES if worst[f] - worst["parallelogram"] <= tolerance]
        reach = {f: _auxetic_end(template_frame(frames, f), rotation) for f in fams}
        family = max(fams, key=lambda f: (round(reach[f], 6), -FAMILIES.index(f)))
    else:
        family = choose_family(worst, tolerance, frame)
    return family, template_frame(frames, family)


def _resolve_rotation(tess: Tessellation, rotation: str | None, frame: str,
                      tolerance: float) -> tuple[str, dict[str, float] | None]:
    """The turn direction asked for (default the input's) and, for ``auto``, the DepDis of each direction."""
    rotation = rotation or tess.rotation
    if rotation == "auto":  # the direction with the lower DepDis of the input as given
        return choose_rotation(tess, frame, tolerance)
    if rotation not in ("ccw", "cw"):
        raise InvalidTessellation(f"rotation {rotation!r} is unknown; use ccw, cw or auto")
    return rotation, None


def _deployable(points: np.ndarray, anchors, rotation: str, corners: np.ndarray, alpha0: float,
                max_iterations: int) -> tuple[np.ndarray, Any, np.ndarray, np.ndarray]:
    """Step 5: ``(heuristic, its iterations, final, blend)`` of the contour ``points (N, 2)``."""
    heur, iterations = contour_heuristic(points, anchors, rotation, corners, alpha0=alpha0,
                                         max_iterations=max_iterations)
    final, blend = enforce_deployable(heur, anchors, rotation, corners)
    return heur, iterations, final, blend


def _contour_and_fit(merged: np.ndarray, anchors, contour: tuple, inputs: tuple | None, blended,
                     options: OptimizeOptions) -> tuple:
    """Steps 5 to 7: ``(heuristic, iterations, final, blend, anchors, merge result, corner report,
    range record or None, (seconds, seconds, seconds))``.

    With ``inputs`` (S1, S2 and the figures ``((M1, 2), (M2, 2))`` they should
    read as), T1's contour moves towards the figures from the deployable
    contour (a valid tiling, which the merged contour need not be), and
    step 5 runs again for the edges the fit moved; E_sim is then the fitted
    contour's (against S1 and S2).  Step 7 opens the corners short of
    the options' ``limits`` (:func:`auxfab.design.fabricable.open_corners`);
    after a fit, :func:`_keep_range` holds the collision-free range.
    """
    from .fit import fit_to_inputs

    t0 = time.perf_counter()
    heur, iterations, final, blend = _deployable(merged, anchors, *contour)
    t1 = time.perf_counter()
    unfitted = None
    if inputs is not None:
        corners = contour[1]
        unfitted = (final, anchors)
        count = FIT_POINTS_FACTOR * len(merged)
        figures = inputs[2]
        second = figures[1] if figures[1] is not None else t2_contour(final, anchors, corners)  # a single's dual
        moved = fit_to_inputs(final, anchors, corners, figures[0], second, count=count, terms=inputs[3])
        anchors = moved.anchors
        blended = _rescored(blended, inputs[0], inputs[1], moved.points, anchors, corners)
        heur, iterations, final, blend = _deployable(moved.points, anchors, *contour)
    t2 = time.perf_counter()
    span = None
    if unfitted is None:
        final, opened = open_corners(final, anchors, contour[1], contour[0], options.limits)
    else:
        final, opened, span = _keep_range(unfitted, final, anchors, contour, options)
    return (heur, iterations, final, blend, anchors, blended, opened, span,
            (t1 - t0, t2 - t1, time.perf_counter() - t2))


#: The collision-free range is measured on a 4 x 4 patch up to this per-tile angle (degrees), as the
#: deploy check does by default; the fit's weight is bisected this many times when it costs range.
RANGE_DEG = 45.0
RANGE_BISECTIONS = 4


def _free_range(points: np.ndarray, anchors, rotation: str) -> float:
    """The collision-free per-tile range (degrees) of the closed 4 x 4 patch of T1 ``points (N, 2)``."""
    from ..core.tiling import dual_tessellation
    from ..mechanism.kinematics import max_free_angle

    with internal("T1 while its range is measured"):
        tess = dual_tessellation(Shape(points, anchors), rotation=rotation)
    return float(np.degrees(max_free_angle(tess, 4, 4, RANGE_DEG).angle))


def _keep_range(unfitted: tuple, fitted: np.ndarray, anchors, contour: tuple,
                options: OptimizeOptions) -> tuple[np.ndarray, Any, dict]:
    """Step 7 after a fit, with the collision-free range held to ``options.fit_keep_range`` of the
    unfitted contour's: ``(T1's contour, corner report, range record)``.

    When the fitted contour (its corners opened) keeps less, the fit's weight
    ``t`` (the contour ``(1 - t) * unfitted + t * fitted``, made deployable and
    its corners opened again) is bisected for the largest that keeps it.
    """
    from ..core.model import resample

    rotation, corners, limits, keep = contour[0], contour[1], options.limits, options.fit_keep_range
    with internal("T1 before the fit"):
        base = resample(Shape(*unfitted), len(fitted))
    before = _free_range(unfitted[0], unfitted[1], rotation)

    def at(t: float) -> tuple[np.ndarray, Any, float]:
        p = fitted if t == 1.0 else _deployable((1.0 - t) * base.points + t * fitted, anchors, *contour)[2]
        p, opened = open_corners(p, anchors, corners, rotation, limits)
        return p, opened, _free_range(p, anchors, rotation)

    best, weight = at(1.0), 1.0
    if keep > 0.0 and best[2] < keep * before - 1e-9 and tuple(base.anchors) == tuple(anchors):
        lo, hi, best, weight = 0.0, 1.0, at(0.0), 0.0
        for _ in range(RANGE_BISECTIONS):
            mid = 0.5 * (lo + hi)
            trial = at(mid)
            lo, hi = (mid, hi) if trial[2] >= keep * before - 1e-9 else (lo, mid)
            if lo == mid:
                best, weight = trial, mid
    record = {"unfitted_deg": round(before, 3), "fitted_deg": round(best[2], 3), "fit_weight": weight,
              "keep": keep}
    return best[0], best[1], record


#: The fit works on this many times the merge's points: an input's features need finer points than the
#: merge's comparison of edges (with 1, the bench's pair median is 0.787 rather than 0.80).
FIT_POINTS_FACTOR = 2


def _figures(fit: str, tess: Tessellation, s1: Shape, s2: Shape) -> tuple[tuple[np.ndarray, np.ndarray], tuple | None]:
    """The figures T1 and T2 are measured against (the silhouettes when known, a single figure's dual
    ``s2``, else the shapes ``s1``, ``s2`` given), and what the fit takes, ``(s1, s2, figures,
    FitTerms)`` (a single figure's second figure None: T2 is held near its unfitted self), when optimize
    fits (``fit="auto"``: when the figures are known), else None."""
    from .fit import FitTerms, check_fit

    check_fit(fit)  # before the deformation, the merge and the fit (the steps that take the time)
    known = silhouettes(tess)
    target: tuple[np.ndarray, np.ndarray | None]
    if known is None:
        figures, target, terms = (s1.points, s2.points), (s1.points, s2.points), FitTerms()
    elif known[1] is None:  # a single figure: its dual is only the swap of its outline
        figures, target, terms = (known[0], s2.points), known, FitTerms.single()
    else:  # a library partner counts below the user's figure
        figures = target = (known[0], known[1])
        terms = FitTerms.partnered() if _partnered(tess.metadata) else FitTerms()
    fitted = fit == "inputs" or (fit == "auto" and known is not None)
    return figures, ((s1, s2, target, terms) if fitted else None)


def silhouettes(tess: Tessellation) -> tuple[np.ndarray, np.ndarray | None] | None:
    """The figures ``tess`` should read as, when known; ``fit="auto"`` fits to them.

    Recorded by ``tessellate`` (``metadata["silhouettes"]``, also read from
    a tessellation file), or an anchor-search candidate's own shapes (the
    silhouettes, anchors labelled).  A single figure's second is None: its
    S2 is only the swap of its outline, not a figure.  None for a drawn
    tessellation.
    """
    recorded = _provenance(tess.metadata).get("silhouettes")
    if recorded is not None and len(recorded) in (1, 2):
        first = np.asarray(recorded[0], float)
        return first, (np.asarray(recorded[1], float) if len(recorded) == 2 else None)
    figures = tess.metadata.get("source")
    if _labelled(tess.metadata) and isinstance(figures, list) and len(figures) in (1, 2):
        return tess.t1.points, (tess.t2.points if len(figures) == 2 else None)
    return None


def _partnered(metadata) -> bool:
    """True when T2's figure is a library partner (``tessellate``'s single figure paired), not the user's."""
    info = _provenance(metadata).get("tessellate") or {}
    return bool(metadata.get("partner") or info.get("partner"))


def _rescored(blended, s1: Shape, s2: Shape, points: np.ndarray, anchors, corners: np.ndarray):
    """``blended`` with E_sim and its terms measured on the fitted contour ``points`` (anchor 0 at index 0)."""
    from .similarity import Reference

    m1 = Reference.of(s1.points, s1.anchors[0]).compare(points, 0)
    m2 = Reference.of(s2.points, s2.anchors[0]).compare(t2_contour(points, anchors, corners), 0)
    return dataclasses.replace(blended, e_sim=min(m1.total, m2.total), sim1=m1, sim2=m2)


def _labelled(metadata) -> bool:
    """True for a candidate of the anchor search (S2's anchors labelled to match S1's), also read from a file."""
    info = _provenance(metadata).get("tessellate") or {}
    return bool(metadata.get("labelled")) or bool(info.get("labelled"))


def _provenance(metadata) -> dict:
    """What earlier stages recorded (``"tessellate"``, ``"repair"``), without the input's old report.

    A tessellation file keeps that provenance inside its ``report`` (see
    :func:`auxfab.io.jsonfmt.to_document`); it is lifted back out here.
    """
    meta = {k: v for k, v in metadata.items() if k != "report"}
    previous = metadata.get("report") or {}
    return {**{k: previous[k] for k in ("tessellate", "repair") if k in previous}, **meta}


def _repair(out: Tessellation, target_angle: float, reference: tuple[Shape, Shape]) -> Tessellation:
    """Non-adjacent edge repair (paper §4.3) up to ``target_angle`` degrees, by :mod:`auxfab.design.repair`."""
    from .repair import repair

    repaired, info = repair(out, target_angle, reference=reference)
    t1 = repaired.t1
    with internal("T2 after the collision repair"):
        t2 = swap_edges(t1, name=out.t2.name)
    if cdd(t1, out.rotation) != 0.0 or cdd(t2, opposite(out.rotation)) != 0.0:  # pragma: no cover
        raise InternalError("the collision repair broke contour deployability")
    meta = dict(out.metadata)
    meta["repair"] = info.to_dict()
    return out.replace(t1=t1, t2=t2, metadata=meta)


def _shape_or_error(points: np.ndarray, anchors, name: str, when: str) -> Shape:
    if not is_simple(points):
        raise OptimizationError(
            f"shape {name!r} intersects itself {when}: its anchor frame is too far from a template frame "
            f"for this contour; force another --frame or fix the anchors"
        )
    with internal(f"contour {when}"):  # simple, so only a point the deformation repeated is refused
        return Shape(points, anchors, name)


def optimize(tess: Tessellation, *, frame: str = "auto", rotation: str | None = None, points: int | None = 100,
             s2_anchor_shift: int | None = None, **options: Any) -> Tessellation:
    """Turn an imperfect S1/S2 into an exact, deployable T1/T2 (paper §4.2).

    Parameters
    ----------
    tess : Tessellation
        S1 (``t1``) and S2 (``t2``); S2 may sit anywhere, at any rotation and
        scale, with its anchors labelled from any corner.
    frame : {"auto", "square", "rectangle", "rhombus", "parallelogram"}
        Template family; ``auto`` takes the most regular family whose FDD
        (the larger of the two shapes') is within ``tolerance`` of the
        parallelogram's.
    rotation : {"ccw", "cw", "auto"}, optional
        How T1 turns when deploying (default: the input's); ``auto``: the
        direction with the lower DepDis of the input
        (:func:`auxfab.design.metric.choose_rotation`), reported as ``rotation``
        with both DepDis as ``rotation_auto``.
    points : int or None
        Resample both shapes to this many points first (None: keep S1's).
    s2_anchor_shift : int, optional
        Force the labelling of S2's anchors (new ``P_k`` = old ``P_{k+shift}``).
    **options
        ``w_margin`` (ARAP box margin, 0.15), ``alpha0`` (0.5),
        ``max_iterations`` (30), ``tolerance`` (0.01), ``prefer``
        (``"regular"``, or ``"auxetic"``: with ``frame="auto"``, the family
        within the tolerance whose lattice stays auxetic longest), ``merge``
        (``"scalar"``: the paper's single λ, or ``"edge"``: a λ per edge of
        T1; :func:`auxfab.design.merge.search_lambda`), ``fit`` (``"auto"``: fit
        T1 to the figures after the merge, :mod:`auxfab.design.fit`, when they are
        known, :func:`silhouettes`, and leave a drawn tessellation as the
        merge made it; ``"inputs"``: always, to the shapes given when no
        figures are known; ``"none"``: never, the paper's pipeline), and ``target_angle``
        (degrees, default None): when given, the non-adjacent edge repair
        of :func:`auxfab.design.repair.repair` runs last so the closed patch
        deploys freely up to that per-tile angle; its report goes to
        ``metadata["repair"]``.

    Returns
    -------
    Tessellation
        ``t1`` on an exact frame of the family, ``t2 == swap_edges(t1)``,
        ``frame = Frame(family, u, v)``, CDD exactly 0 for both shapes (T1
        turning ``rotation``, T2 the other way), and ``metadata["report"]``
        with ``frame, fdd_before, fdd_after, lambda, lambda_edges, merge, fit, e_sim,
        sim, cdd_before, cdd_after, iterations, seconds, iou`` (``e_sim`` measured
        against the inputs as given; ``iou`` against the figures when known,
        else the inputs).

    Raises
    ------
    InvalidTessellation
        Degenerate or self-intersecting anchor frames, or an S2 whose edges
        do not match S1's swapped edges.
    OptimizationError
        A shape cannot be deformed onto the template without self-intersection.
    """
    fields = {f.name for f in dataclasses.fields(OptimizeOptions)}
    record = OptimizeOptions(frame=frame, rotation=rotation, points=points, s2_anchor_shift=s2_anchor_shift,
                             **{k: v for k, v in options.items() if k in fields})
    return optimize_stages(tess, record, **{k: v for k, v in options.items() if k not in fields}).tessellation

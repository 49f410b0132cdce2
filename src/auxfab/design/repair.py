"""The repair stage: edit T1/T2 until the patch deploys freely (paper §4.3, non-adjacent collisions).

:func:`repair` moves colliding edge points (and a smooth neighbourhood) away
from the collision while keeping T1/T2 exact duals and CDD = 0.  It is the
only stage after the optimizer that changes shapes; the analysis it relies
on (deployed polygons, collisions, the free angle) is :mod:`auxfab.mechanism.kinematics`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..core.errors import InvalidShape, NotDeployable
from ..core.geometry import rotation_matrix
from ..core.model import Shape, Tessellation
from ..core.records import RepairReport
from ..core.tiling import dual_error, swap_edges
from ..mechanism.kinematics import REL_AREA, DeployedPolygons, FreeAngle, max_free_angle, require_exact_dual
from .similarity import iou

__all__ = ["repair", "RepairOptions"]


# -- moving edge points ---------------------------------------------------------

def _edge_lookup(shape: Shape) -> list[tuple[int, int] | None]:
    """For every contour index: (edge, position in the edge), None at anchors."""
    out: list[tuple[int, int] | None] = [None] * shape.n
    for k in range(4):
        idx = shape.edge_indices(k)
        for pos, j in enumerate(idx[1:-1], start=1):
            out[int(j)] = (k, pos)
    return out


def _smooth_field(m: int, index: np.ndarray, disp: np.ndarray, width: float) -> np.ndarray:
    """A smooth displacement ``(m, 2)`` of an edge that is 0 at both ends and close to ``disp`` at ``index``.

    Least squares: data term on the moved points plus a bending penalty whose
    decay length is about ``width`` points.
    """
    w = np.zeros(m)
    d = np.zeros((m, 2))
    np.add.at(w, index, 1.0)
    np.add.at(d, index, disp)
    alpha = max(width, 1.0) ** 4 / 8.0
    d2 = np.diff(np.eye(m), 2, axis=0)  # (m-2, m) second differences
    a = np.diag(w) + alpha * d2.T @ d2
    inner = np.arange(1, m - 1)
    sol = np.zeros((m, 2))
    sol[inner] = np.linalg.solve(a[np.ix_(inner, inner)], d[inner])
    return sol


def _radially_monotone(edge: np.ndarray, eps: float = 1e-4) -> np.ndarray:
    """Move points of an edge (walked from its hinge) outward so the distance to the hinge grows along it.

    Not only at the points (which makes CDD exactly 0) but along every
    segment: ``(p_{j+1} - p_j) . (p_j - c) > 0``, i.e. ``r_{j+1} cos(dphi) > r_j``,
    so that no chord dips back toward the hinge.  Angles about the hinge are
    kept and both ends stay; near the far end the radii are capped below the
    end's, which can leave a violation for the caller's checks to reject.
    """
    c = edge[0]
    rel = edge - c
    r = np.hypot(*rel.T)
    m = len(edge)
    length = r[-1]
    phi = np.arctan2(rel[:, 1], rel[:, 0])
    steps = rel[1:] - rel[:-1]
    if np.all(np.einsum("ij,ij->i", steps[1:], rel[1:-1]) > 0) and np.all(np.diff(r) > 0):
        return edge
    delta = eps * length / m
    new = r.copy()
    for j in range(2, m - 1):
        cos = math.cos(phi[j] - phi[j - 1])
        need = new[j - 1] / cos if cos > 1e-3 else new[j - 1]
        new[j] = max(new[j], need + delta)
    new = np.minimum(new, length - (m - 1 - np.arange(m)) * delta)
    new[0], new[-1] = 0.0, length
    out = c + np.column_stack([new * np.cos(phi), new * np.sin(phi)])
    out[0], out[-1] = edge[0], edge[-1]
    return out


def _overlap_measure(tess: Tessellation, rows: int, cols: int, angles: Sequence[float] | np.ndarray,
                     rel_area: float) -> float:
    total = 0.0
    for t in angles:
        g = DeployedPolygons(tess, rows, cols, float(t))
        total += float(np.sum(g.overlapping_pairs(rel_area)[2])) / g.min_area
    return total


def _desired_moves(tess: Tessellation, rows: int, cols: int, theta: float, share: float, margin: float,
                   rel_area: float) -> list[list[tuple[int, np.ndarray]]]:
    """Per T1 edge, ``(position, displacement in T1 coordinates)`` of the points inside other tiles."""
    import shapely

    g = DeployedPolygons(tess, rows, cols, theta)
    i, j, _, _ = g.overlapping_pairs(rel_area)
    looks = (_edge_lookup(tess.t1), _edge_lookup(tess.t2))
    moves: list[list[tuple[int, np.ndarray]]] = [[] for _ in range(4)]
    scale = max(float(np.hypot(*tess.u)), float(np.hypot(*tess.v)))
    for a, b in zip(i, j):
        for s, o in ((int(a), int(b)), (int(b), int(a))):
            pts = g.coords[s]
            inside = shapely.contains_xy(g.polys[o], pts[:, 0], pts[:, 1])
            if not inside.any():
                continue
            ring = g.polys[o].exterior
            pl = g.pls[s]
            rinv = rotation_matrix(pl.angle).T
            for idx in np.flatnonzero(inside):
                where = looks[pl.kind][idx]
                if where is None:
                    continue
                p = pts[idx]
                q = np.asarray(ring.interpolate(ring.project(shapely.Point(p))).coords[0])
                d = q - p
                dist = float(np.hypot(*d))
                if dist <= 0:
                    continue
                d = d * (share + margin * scale / dist)
                local = rinv @ d
                k, pos = where
                if pl.kind == 1:  # T2 edge k is T1 edge k+2 reversed (a translate)
                    m = len(tess.t2.edge_indices(k))
                    k, pos = (k + 2) % 4, m - 1 - pos
                moves[k].append((pos, local))
    return moves


def _smooth_edge_moves(m: int, moves, width_frac: float, scale: float) -> np.ndarray:
    """The smooth ``(m, 2)`` displacement of one edge from its point wishes (averaged per point)."""
    pos = np.array([p for p, _ in moves])
    disp = np.array([d for _, d in moves]) * scale
    uniq, inv = np.unique(pos, return_inverse=True)
    mean = np.zeros((len(uniq), 2))
    np.add.at(mean, inv, disp)
    mean /= np.bincount(inv)[:, None]
    return _smooth_field(m, uniq, mean, max(2.0, width_frac * m))


def _apply_moves(tess: Tessellation, moves, width_frac: float, scale: float) -> Tessellation:
    """New exact-dual tessellation with T1's edges moved (smoothly, CDD kept 0)."""
    edges = [tess.t1.edge(k).copy() for k in range(4)]
    hinged_start = tess.rotation == "ccw"  # T1 edges are hinged at their start when T1 turns CCW
    for k in range(4):
        if moves[k]:
            edges[k] = edges[k] + _smooth_edge_moves(len(edges[k]), moves[k], width_frac, scale)
        walk = edges[k] if hinged_start else edges[k][::-1]
        walk = _radially_monotone(walk)
        edges[k] = walk if hinged_start else walk[::-1]
    t1 = Shape.from_edges(edges, tess.t1.name)
    t2 = swap_edges(t1, name=tess.t2.name)
    shift = tess.t2.anchor_points[0] - t2.anchor_points[0]
    t2 = t2.transformed(np.eye(2), shift)
    return tess.replace(t1=t1, t2=t2)


# -- the stage ------------------------------------------------------------------

@dataclass(frozen=True)
class RepairOptions:
    """The tuning of :func:`repair`.

    Attributes
    ----------
    rows, cols : int
        Patch checked.
    max_iter : int
        Rounds before giving up.
    width : float
        Neighbourhood size, as a fraction of the edge's point count.
    margin : float
        Extra clearance of each push, as a fraction of the frame size.
    rel_area : float
        An overlap counts when its area exceeds this fraction of a tile's area
        (:data:`auxfab.mechanism.kinematics.REL_AREA`).
    """

    rows: int = 4
    cols: int = 4
    max_iter: int = 40
    width: float = 0.08
    margin: float = 2e-3
    rel_area: float = REL_AREA


def repair(tess: Tessellation, target_angle_deg: float = 30.0, options: RepairOptions = RepairOptions(), *,
           reference: tuple[Shape, Shape] | None = None) -> tuple[Tessellation, RepairReport]:
    """Move colliding edge points until the patch deploys freely up to ``target_angle_deg``.

    Each round deploys the patch just past the current limit (and at the
    target), finds the contour points of each tile that lie inside another
    tile, and moves them (in T1's coordinates) toward the other tile's
    boundary, sharing the push between the two.  The moves are spread over a
    smooth neighbourhood along T1's edge (a bending-regularized least-squares
    field that vanishes at the anchors), each edge is made strictly radially
    monotone from its hinge (CDD = 0), and T2 is rebuilt as T1's edge swap,
    so the pair stays an exact dual.  A step is kept only when it keeps both
    shapes simple and raises the free angle or lowers the total overlap over
    the remaining range; otherwise it is halved.

    Parameters
    ----------
    tess : Tessellation
        An exact dual pair (see :func:`require_exact_dual`).
    target_angle_deg : float
        Per-tile angle up to which the patch must deploy freely.
    options : RepairOptions
        The patch checked, the rounds, the neighbourhood and the push.
    reference : (Shape, Shape), optional
        Shapes (in T1/T2 coordinates) whose IoU with T1/T2 is reported before
        and after, e.g. the inputs S1/S2 of the optimizer.

    Returns
    -------
    (Tessellation, RepairReport)
        The repaired tessellation (the input when nothing was needed; else
        with the report, less its limits, in ``metadata["repair"]``) and the
        report: ``status`` (``"already-free"``, ``"reached"``, ``"stalled"``:
        no step gains anything more, ``"max-iterations"``), the free angle
        before and after, iterations, points moved, the largest move and the
        IoU of each shape before/after (to the input, and to ``reference``).
    """
    require_exact_dual(tess)
    if not 0.0 < target_angle_deg <= 90.0:
        raise NotDeployable(f"target angle {target_angle_deg:g} is out of range; use (0, 90] degrees per tile")
    # search a little past the target so the result keeps a margin
    o = options
    cfg = _Settings(o.rows, o.cols, min(target_angle_deg + 0.5, 90.0), o.rel_area, o.width, o.margin)
    start = max_free_angle(tess, o.rows, o.cols, cfg.search_deg, rel_area=o.rel_area)
    cur, res, it, step = tess, start, 0, 1.0
    status = "already-free" if start.angle_deg >= target_angle_deg else None
    while status is None:
        if it >= o.max_iter:
            status = "max-iterations"
            break
        it += 1
        found = _round(cur, res, step, math.radians(target_angle_deg), cfg)
        if found is None:
            status = "stalled"
            continue
        cur, res, step = found
        if res.angle_deg >= target_angle_deg:
            status = "reached"
    return _finish(tess, cur, _Outcome(float(target_angle_deg), start, res, status, it), reference)


@dataclass(frozen=True)
class _Outcome:
    """How the rounds of :func:`repair` ended: the target, the free angle before and after, the status, rounds."""

    target_angle_deg: float
    start: FreeAngle
    res: FreeAngle
    status: str
    iterations: int


@dataclass(frozen=True)
class _Settings:
    """What every round of :func:`repair` checks: the patch, the angle searched, the push."""

    rows: int
    cols: int
    search_deg: float
    rel_area: float
    width: float
    margin: float


def _round(cur: Tessellation, res: FreeAngle, step: float, top: float,
           cfg: _Settings) -> tuple[Tessellation, FreeAngle, float] | None:
    """One round: the accepted ``(tessellation, free angle, next step)``, or None when no step gains.

    The moves are taken just past the current limit first, then at the
    target angle ``top`` (radians); each is tried with halving steps.
    """
    probe_angles = np.linspace(res.angle, top, 4)[1:]
    before = _overlap_measure(cur, cfg.rows, cfg.cols, probe_angles, cfg.rel_area)
    for theta_eval in (min(res.angle + math.radians(1.0), top), top):
        moves = _desired_moves(cur, cfg.rows, cfg.cols, theta_eval, 0.5, cfg.margin, cfg.rel_area)
        if not any(moves):
            continue
        found = _halving_step(cur, res, moves, step, probe_angles, before, cfg)
        if found is not None:
            return found
    return None


def _halving_step(cur: Tessellation, res: FreeAngle, moves, step: float, probe_angles: np.ndarray,
                  before: float, cfg: _Settings) -> tuple[Tessellation, FreeAngle, float] | None:
    """Apply ``moves`` scaled by ``step``, halving down to 1/16 until the result is kept.

    A candidate is kept when both shapes stay simple with CDD = 0 and it
    raises the free angle, or keeps it and lowers the overlap at
    ``probe_angles`` below ``before``.  Returns the candidate, its free
    angle and the next round's step (doubled, at most 1).
    """
    from .metric import cdd, opposite

    s = step
    while s >= 1.0 / 16:
        try:
            cand = _apply_moves(cur, moves, cfg.width, s)
        except InvalidShape:
            s /= 2
            continue
        if cdd(cand.t1, cand.rotation) > 0 or cdd(cand.t2, opposite(cand.rotation)) > 0:
            s /= 2
            continue
        cres = max_free_angle(cand, cfg.rows, cfg.cols, cfg.search_deg, rel_area=cfg.rel_area)
        after = _overlap_measure(cand, cfg.rows, cfg.cols, probe_angles, cfg.rel_area)
        if cres.angle > res.angle + 1e-6 or (cres.angle >= res.angle - 1e-9 and after < before * 0.999):
            return cand, cres, min(1.0, s * 2)
        s /= 2
    return None


def _finish(tess: Tessellation, cur: Tessellation, done: _Outcome,
            reference: tuple[Shape, Shape] | None) -> tuple[Tessellation, RepairReport]:
    """The report (moves, IoU, dual error, CDD), also recorded in ``cur.metadata["repair"]``."""
    from .metric import cdd, opposite

    scale = max(float(np.hypot(*tess.u)), float(np.hypot(*tess.v)))
    moved = np.hypot(*(cur.t1.points - tess.t1.points).T)
    iou_reference = None
    if reference is not None:
        iou_reference = {
            when: {"T1": iou(reference[0].points, t.t1.points, empty=1.0),
                   "T2": iou(reference[1].points, t.t2.points, empty=1.0)}
            for when, t in (("before", tess), ("after", cur))
        }
    start, res = done.start, done.res
    report = RepairReport(
        target_angle_deg=done.target_angle_deg, free_angle_before_deg=round(start.angle_deg, 4),
        status=done.status, free_angle_after_deg=round(res.angle_deg, 4),
        reached=res.angle_deg >= done.target_angle_deg, iterations=done.iterations,
        points_moved=int(np.sum(moved > 1e-12 * scale)), max_move=float(moved.max()),
        max_move_rel=float(moved.max() / scale),
        # a shape compared with an edited copy of itself: equal when both are empty
        iou={"T1": iou(tess.t1.points, cur.t1.points, empty=1.0), "T2": iou(tess.t2.points, cur.t2.points, empty=1.0)},
        dual_error=float(dual_error(cur.t1, cur.t2)),
        cdd={"T1": cdd(cur.t1, cur.rotation), "T2": cdd(cur.t2, opposite(cur.rotation))},
        limit_before=None if start.limit is None else start.limit.to_dict(),
        limit_after=None if res.limit is None else res.limit.to_dict(),
        iou_reference=iou_reference)
    if cur is not tess:
        md = dict(cur.metadata)
        # its provenance: the report without the collisions before and after
        md["repair"] = {k: v for k, v in report.to_dict().items() if k not in ("limit_before", "limit_after")}
        cur = cur.replace(metadata=md)
    return cur, report

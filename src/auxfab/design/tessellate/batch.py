"""Batch scores of the anchor search: thousands of anchor quadruples ranked at once.

Every function takes stacks of candidates (``B`` first) sampled at
:data:`EDGE_SAMPLES` points per edge, so a whole grid of anchor choices is
scored with numpy and shapely's vectorized operations.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from ...core.errors import InvalidShape
from ...core.geometry import similarity_transform
from ...core.tiling import swap_edge_curves
from ..metric import FAMILIES, choose_family, depdis_batch, fdd_batch, nearest_frame
from .shapes import Outline

__all__ = ["GRID", "COARSE_STEP", "EDGE_SAMPLES", "FrameLimits", "LIMITS"]


#: Anchor positions per outline (arc-length grid).
GRID = 240


#: Grid step of the coarse search.
COARSE_STEP = 10


#: Samples per edge in the batch scores.
EDGE_SAMPLES = 16


@dataclass(frozen=True)
class FrameLimits:
    """What makes an anchor frame usable for a rotating-unit sheet.

    Attributes
    ----------
    min_angle_deg : float
        Smallest interior angle of the parallelogram frame.
    max_aspect : float
        Largest ratio of its side lengths.
    area_ratio : (float, float)
        Range of ``area(shape) / area(frame)``; outside it the outline hangs
        far over its frame (or fills little of it) and the dual T2 is a sliver.
    min_edge_fraction : float
        Smallest share of the perimeter one edge may have.
    """

    min_angle_deg: float = 25.0
    max_aspect: float = 5.0
    area_ratio: tuple[float, float] = (0.45, 1.6)
    min_edge_fraction: float = 0.07


LIMITS = FrameLimits()


def _quads(grid: int, step: int, min_gap: int) -> np.ndarray:
    """``(Q, 4)`` sorted grid indices, every cyclic gap ``>= min_gap``."""
    pos = np.arange(0, grid, step)
    q = np.array(list(itertools.combinations(pos, 4)), dtype=np.int64)
    gaps = np.diff(np.concatenate([q, q[:, :1] + grid], axis=1), axis=1)
    return q[(gaps >= min_gap).all(axis=1)]


def _edge_samples(outline: Outline, anchors_s: np.ndarray, m: int = EDGE_SAMPLES) -> np.ndarray:
    """``(B, 4, m, 2)`` points of each edge, uniform in arc length, ends at the anchors."""
    a = np.asarray(anchors_s, float)
    span = (np.roll(a, -1, axis=1) - a) % 1.0
    t = np.linspace(0.0, 1.0, m)
    return outline.at(a[..., None] + span[..., None] * t)


def _frames_ok(p: np.ndarray, limits: FrameLimits) -> tuple[np.ndarray, np.ndarray]:
    """Validity and area of the nearest parallelograms of frames ``(B, 4, 2)``."""
    q = nearest_frame(p, "parallelogram")
    u, v = q[:, 1] - q[:, 0], q[:, 3] - q[:, 0]
    lu, lv = np.hypot(*u.T), np.hypot(*v.T)
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    sin = cross / np.maximum(lu * lv, 1e-300)
    ok = (sin >= np.sin(np.deg2rad(limits.min_angle_deg)))
    ok &= np.maximum(lu, lv) <= limits.max_aspect * np.minimum(lu, lv)
    return ok, cross


def _corner_angles(outline: Outline, anchors_s: np.ndarray, eps: float = 0.006) -> np.ndarray:
    """Interior angles (radians, in (0, 2 pi)) of the outline at anchor fractions (B, 4) -> (B, 4)."""
    s = np.asarray(anchors_s, float)
    p, a, b = outline.at(s), outline.at(s - eps), outline.at(s + eps)
    d1, d2 = b - p, a - p  # CCW outline: interior from the next direction round to the previous one
    ang = np.arctan2(d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0], (d1 * d2).sum(-1))
    return np.mod(ang, 2 * np.pi)


def _corner_excess(outline: Outline, anchors_s: np.ndarray, margin_deg: float = 24.0) -> np.ndarray:
    """How much opposite corners of a single tile must be opened for its dual (radians, B,).

    See :func:`.shapes.open_corners`; the cost grows with the wedge to cut.
    """
    ang = _corner_angles(outline, anchors_s)
    lim = 2 * np.pi - np.deg2rad(margin_deg)
    return 0.3 * (np.maximum(ang[:, 0] + ang[:, 2] - lim, 0) + np.maximum(ang[:, 1] + ang[:, 3] - lim, 0))


def _template(p: np.ndarray, frame: str, tolerance: float = 0.01) -> tuple[np.ndarray, list[str]]:
    """Template corners ``(B, 4, 2)`` nearest to ``p`` and the family of each."""
    f = fdd_batch(p)
    if frame == "auto":
        fams = [choose_family({k: float(f[k][i]) for k in FAMILIES}, tolerance) for i in range(len(p))]
    else:
        choose_family({k: 0.0 for k in FAMILIES}, tolerance, frame)  # validates the name
        fams = [frame] * len(p)
    q = np.empty_like(p)
    for fam in set(fams):
        sel = np.array([x == fam for x in fams])
        q[sel] = nearest_frame(p[sel], fam)
    return q, fams


def _warp_edges(edges: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Move each edge's ends onto ``targets`` (B, 4, 2), blending along it (B, 4, m, 2)."""
    d = targets - edges[:, :, 0]
    m = edges.shape[2]
    t = np.linspace(0.0, 1.0, m)[None, None, :, None]
    return edges + (1 - t) * d[:, :, None, :] + t * np.roll(d, -1, axis=1)[:, :, None, :]


def _swap_edges_batch(edges: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Edges of the edge swap of tiles on frames ``q`` (B, 4, 2): (B, 4, m, 2)."""
    out = swap_edge_curves([edges[:, k] for k in range(4)], q[:, 1] - q[:, 0], q[:, 3] - q[:, 0])
    return np.stack(out, axis=1)


def _mono_cost(edges: np.ndarray, turn: str) -> np.ndarray:
    """How far each edge is from radially monotone about its hinge: (B,) per unit length.

    For every point, half the gap between the running maximum of the hinge
    distance before it and the running minimum after it; zero exactly when
    the distance never decreases.
    """
    e = edges if turn == "ccw" else edges[:, :, ::-1]
    r = np.hypot(*(e - e[:, :, :1]).transpose(3, 0, 1, 2))
    up = np.maximum.accumulate(r, axis=2)
    down = np.minimum.accumulate(r[:, :, ::-1], axis=2)[:, :, ::-1]
    return 0.5 * (up - down).mean(axis=(1, 2))


def _overlap(edges: np.ndarray, q: np.ndarray) -> np.ndarray:
    """How badly tiles (B, 4, m, 2) on frames ``q`` fail to tile with their edge swap (B,).

    The tile's translates by ``u + v``, ``u - v``, ``2u`` and ``2v`` must not
    overlap it, and its dual T2 (the gap between four T1) must be a simple
    polygon.  Returns the overlap area per tile area, plus 1 when the tile
    or its dual crosses itself.
    """
    import shapely

    b, _, m, _ = edges.shape
    ring = edges[:, :, :-1].reshape(b, 4 * (m - 1), 2)
    dual = _swap_edges_batch(edges, q)[:, :, :-1].reshape(b, 4 * (m - 1), 2)
    u = q[:, 1] - q[:, 0]
    v = q[:, 3] - q[:, 0]
    polys = shapely.polygons(ring)
    valid = shapely.is_valid(polys) & shapely.is_valid(shapely.polygons(dual))
    area = np.maximum(shapely.area(polys), 1e-300)
    out = np.ones(b)
    if valid.any():
        vi = np.flatnonzero(valid)
        total = np.zeros(len(vi))
        for t in (u + v, u - v, 2 * u, 2 * v):
            moved = shapely.polygons(ring[vi] + t[vi, None, :])
            total += shapely.area(shapely.intersection(polys[vi], moved))
        out[vi] = total / area[vi]
    return out


def _depdis_edges(edges: np.ndarray, turn: str, frame: str) -> np.ndarray:
    """Batch DepDis (FDD of the chosen family + paper CDD) of tiles given as edges (B, 4, m, 2)."""
    b, _, m, _ = edges.shape
    pts = edges[:, :, :-1].reshape(b, 4 * (m - 1), 2)
    anchors = np.tile(np.arange(4) * (m - 1), (b, 1))
    return depdis_batch(pts, anchors, turn, frame)


@dataclass(frozen=True)
class _Ranked:
    anchors: np.ndarray  # (K, 4) grid indices
    score: np.ndarray  # (K,)


def _per_shape(outline: Outline, turn: str, frame: str, limits: FrameLimits, keep: int,
               area_ratio: tuple[float, float], overlap: bool = False, pool: int = 400) -> _Ranked:
    min_gap = max(1, int(np.ceil(limits.min_edge_fraction * GRID)))
    q = _quads(GRID, COARSE_STEP, min_gap)
    s = q / GRID
    edges = _edge_samples(outline, s)
    p = edges[:, :, 0]
    ok, area_frame = _frames_ok(p, limits)
    rho = outline.area / np.maximum(area_frame, 1e-300)
    ok &= (rho >= area_ratio[0]) & (rho <= area_ratio[1])
    if not ok.any():
        raise InvalidShape(
            f"shape {outline.name!r} is too thin: no four points on its outline form a usable anchor frame "
            f"(angles >= {limits.min_angle_deg:g} deg, sides within 1:{limits.max_aspect:g}, frame area close "
            "to the shape's); use a fuller drawing")
    q, edges, area_frame, rho = q[ok], edges[ok], area_frame[ok], rho[ok]
    score = _shape_score(edges, turn, frame, area_frame, rho)
    if overlap:
        score = score + _corner_excess(outline, q / GRID)
        pre = np.argsort(score)[:pool]
        q, edges, area_frame, rho, score = q[pre], edges[pre], area_frame[pre], rho[pre], score[pre]
        score = score + _single_overlap(edges, frame)
    order = np.argsort(score)[: keep]
    return _Ranked(q[order], score[order])


def _single_overlap(edges: np.ndarray, frame: str) -> np.ndarray:
    """Penalty for a single tile whose lattice translates overlap (its dual would cross itself)."""
    tq, _ = _template(edges[:, :, 0], frame)
    ov = _overlap(_warp_edges(edges, tq), tq)
    return 8.0 * ov + 4.0 * (ov > 1e-3)


def _shape_score(edges, turn, frame, area_frame, rho):
    scale = np.sqrt(area_frame)
    tq, _ = _template(edges[:, :, 0], frame)
    moved = np.sqrt(((tq - edges[:, :, 0]) ** 2).sum(-1).mean(-1)) / scale
    warped = _warp_edges(edges, tq)
    return (_depdis_edges(edges, turn, frame) + 2.0 * moved
            + 3.0 * _mono_cost(warped, turn) / scale + 0.5 * np.abs(np.log(rho)))


def _similarity(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The similarity mapping corners ``src`` onto ``dst`` (B, 4, 2) as complex ``a`` and ``offset`` (B,).

    :func:`auxfab.core.geometry.similarity_transform` in complex form: ``z -> a z + offset``.
    """
    m, o = similarity_transform(src, dst)
    return m[:, 0, 0] + 1j * m[:, 1, 0], o[:, 0] + 1j * o[:, 1]


def _apply(a: np.ndarray, off: np.ndarray, pts: np.ndarray) -> np.ndarray:
    z = pts[..., 0] + 1j * pts[..., 1]
    shape = (-1,) + (1,) * (z.ndim - 1)
    w = a.reshape(shape) * z + off.reshape(shape)
    return np.stack([w.real, w.imag], axis=-1)


def _pair_cost(ea: np.ndarray, eb: np.ndarray, turn: str, frame: str, lam: float = 0.5, overlap: bool = False):
    """Cost of pairing tiles with edges ``ea`` and ``eb`` (B, 4, m, 2); ``eb`` already labelled.

    Returns cost (B,), similarity ``(a, off)`` of B, template corners (B, 4, 2).
    """
    a, off = _similarity(eb[:, :, 0], ea[:, :, 0])
    eb2 = _apply(a, off, eb)
    pa, pb = ea[:, :, 0], eb2[:, :, 0]
    q, _ = _template(0.5 * (pa + pb), frame)
    cross = np.abs((q[:, 1] - q[:, 0])[:, 0] * (q[:, 3] - q[:, 0])[:, 1]
                   - (q[:, 1] - q[:, 0])[:, 1] * (q[:, 3] - q[:, 0])[:, 0])
    scale = np.sqrt(np.maximum(cross, 1e-300))
    wa, wb = _warp_edges(ea, q), _warp_edges(eb2, q)
    sb = _swap_edges_batch(wb, q)
    dist = np.hypot(*(wa - sb).transpose(3, 0, 1, 2)).mean(axis=(1, 2)) / scale
    moved = (np.sqrt(((q - pa) ** 2).sum(-1).mean(-1)) + np.sqrt(((q - pb) ** 2).sum(-1).mean(-1))) / scale
    merged = lam * wa + (1 - lam) * sb
    cost = 1.5 * dist + moved + 3.0 * _mono_cost(merged, turn) / scale
    if overlap:
        ov = _overlap(merged, q)
        cost = cost + 8.0 * ov + 4.0 * (ov > 1e-3)
    return cost, (a, off), q


def _refine(cost_fn, anchors: np.ndarray, rounds: int = 4, steps=(-4, -2, -1, 1, 2, 4)) -> np.ndarray:
    """Coordinate descent on grid anchors ``(C, J)`` (J anchor columns), minimizing ``cost_fn((B, J))``."""
    cur = anchors.copy()
    best = cost_fn(cur)
    c, j = cur.shape
    moves = np.array([(col, st) for col in range(j) for st in steps])
    for _ in range(rounds):
        trial = np.repeat(cur[:, None, :], len(moves), axis=1)
        trial[:, np.arange(len(moves)), moves[:, 0]] += moves[:, 1]
        trial = trial.reshape(-1, j)
        cost = cost_fn(trial).reshape(c, len(moves))
        k = np.argmin(cost, axis=1)
        better = cost[np.arange(c), k] < best - 1e-12
        if not better.any():
            break
        cur[better] = trial.reshape(c, len(moves), j)[better, k[better]]
        best = np.where(better, cost[np.arange(c), k], best)
    return cur


def _valid_grid(anchors: np.ndarray, limits: FrameLimits, groups: int) -> np.ndarray:
    """Anchors (B, 4 * groups) stay in cyclic order with edges of at least the minimum share."""
    ok = np.ones(len(anchors), bool)
    min_gap = limits.min_edge_fraction * GRID
    for g in range(groups):
        a = anchors[:, 4 * g: 4 * g + 4]
        gaps = np.diff(np.concatenate([a, a[:, :1]], axis=1), axis=1) % GRID
        ok &= (gaps >= min_gap).all(axis=1)
    return ok


def _cyclic_sort_ok(a: np.ndarray) -> np.ndarray:
    rel = (a - a[:, :1]) % GRID
    return (np.diff(rel, axis=1) > 0).all(axis=1)

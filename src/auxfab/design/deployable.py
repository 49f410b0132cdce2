"""Contour deployability (paper Fig. 8): T1's edges made radially monotone from their hinges.

Step 5 of the optimization stage (:mod:`auxfab.design.optimization`).  Along every
edge of T1, walked from its hinge, the distance to the hinge must increase
for the edge to open without colliding with its twin (CDD = 0):

* :func:`contour_heuristic` is the paper's iterative rotation of obstructing
  point pairs;
* :func:`enforce_deployable` then makes CDD exactly 0 with the least radial
  change (:func:`_outward_radii`); where that makes T1 or T2 self-intersect
  or the closed tiling overlap, each edge's angles about the hinge are
  blended toward its chord, as far as stays valid (:func:`_largest_blend`).

Both take T1's points ``(N, 2)``, its anchors and its frame ``corners``
``(4, 2)``, and return new points; T2 is rebuilt as T1's edge swap by the
caller, so the pair stays an exact dual.
"""

from __future__ import annotations

from typing import cast

import numpy as np

from ..core.geometry import is_simple
from ..core.tiling import hinge_corner, t2_contour, tiling_is_valid

__all__ = ["contour_heuristic", "enforce_deployable"]


# -- edges walked from the hinge -------------------------------------------------

def _walk(anchors, n: int, k: int, sign: int) -> np.ndarray:
    a, b = anchors[k], anchors[(k + 1) % 4]
    idx = np.arange(a, a + (b - a) % n + 1) % n
    return idx if sign > 0 else idx[::-1]


def _sign(rotation: str) -> int:
    return 1 if hinge_corner(0, 0, rotation) == 0 else -1


# -- contour heuristic (paper Fig. 8) ------------------------------------------

def _rotate_about(p: np.ndarray, centre: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    d = p - centre
    return centre + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])


def contour_heuristic(points: np.ndarray, anchors, rotation: str, corners: np.ndarray, *,
                      alpha0: float = 0.5, t_max: int | None = None, max_iterations: int = 30
                      ) -> tuple[np.ndarray, int]:
    """The paper's iterative rotation of obstructing point pairs.

    On every edge of T1, walked from its hinge ``c``, each consecutive pair
    ``(p_i, p_{i+1})`` whose distance to ``c`` does not increase is rotated
    about its midpoint by ``alpha0 * theta`` toward the tangent of the
    circle about ``c`` (``theta`` is the angle between the pair and the
    tangent at ``p_i``); the neighbouring pairs ``(p_{i-t}, p_{i+1+t})``,
    ``t <= t_max``, turn by ``alpha0 / (t + 1)^2 * theta`` about their own
    midpoints.  Each point's rotation is damped by ``Δindex / n_e``, its
    index distance to the nearer anchor over the edge's segment count, so the
    anchors never move.  Iterations stop when no pair obstructs, at
    ``max_iterations``, or before a step that would make T1 or T2
    self-intersect (that step is undone).

    Parameters
    ----------
    points : (N, 2) float
        T1 contour with its anchors on the template ``corners (4, 2)``.
    rotation : {"ccw", "cw"}
        How T1 turns.

    Returns
    -------
    points : (N, 2) float
    iterations : int
        Completed iterations.
    """
    p = np.array(points, float, copy=True)
    n = len(p)
    if t_max is None:
        t_max = max(1, int(round(0.05 * n)))
    sign = _sign(rotation)
    walks = [_walk(anchors, n, k, sign) for k in range(4)]
    done = 0
    for _ in range(max_iterations):
        prev = p.copy()
        found = False
        for idx in walks:
            w = p[idx]
            c = w[0]
            m = len(w) - 1
            r = np.hypot(*(w - c).T)
            obst = np.flatnonzero(r[2:] <= r[1:-1]) + 1
            if len(obst) == 0:
                continue
            found = True
            coef = np.minimum(np.arange(m + 1), m - np.arange(m + 1)) / m
            for i in obst:
                d = w[i + 1] - w[i]
                rel = w[i] - c
                tau = np.array([-rel[1], rel[0]])
                if d @ tau < 0:
                    tau = -tau
                cross = d[0] * tau[1] - d[1] * tau[0]
                theta = np.arctan2(abs(cross), d @ tau)
                turn = np.sign(cross) * theta
                for t in range(t_max + 1):
                    lo, hi = i - t, i + 1 + t
                    if lo < 0 or hi > m:
                        break
                    mid = 0.5 * (w[lo] + w[hi])
                    a = alpha0 / (t + 1) ** 2 * turn
                    w[lo] = _rotate_about(w[lo], mid, coef[lo] * a)
                    w[hi] = _rotate_about(w[hi], mid, coef[hi] * a)
            p[idx[1:-1]] = w[1:-1]
        if not found:
            break
        if not (is_simple(p) and is_simple(t2_contour(p, anchors, corners))):
            p = prev
            break
        done += 1
    return p, done


# -- exact enforcement -------------------------------------------------------------

def _outward_radii(r: np.ndarray, angles: np.ndarray, margin: float) -> np.ndarray | None:
    """Radii ``rho (m+1,)`` nearest to ``r`` that make every segment of the edge move away from the hinge.

    The edge has its hinge at ``rho_0 = 0`` and point ``j >= 1`` at polar
    angle ``angles[j - 1]``.  The segment from point ``j`` to ``j + 1``
    gets farther from the hinge all along (not only at its ends) exactly
    when ``rho_{j+1} cos(a_{j+1} - a_j) > rho_j``; with ``margin`` that is
    ``log rho_{j+1} - log rho_j >= -log cos(a_{j+1} - a_j) + log(1 + margin)``.
    The last radius (the far anchor) is fixed.  Solved as a weighted
    isotonic regression of ``log r`` (weights ``r^2``, so close to least
    squares in ``r``), clipped below the far anchor.  None when a segment
    turns by 90 degrees or more about the hinge (no radii can fix it).
    """
    from scipy.optimize import isotonic_regression

    m = len(r) - 1
    rho = np.array(r, float)
    rho[0] = 0.0
    if m < 2:
        return rho
    cosd = np.cos(np.diff(angles))
    if np.any(cosd <= 1e-6):
        return None
    g = np.log1p(margin) - np.log(cosd)  # (m - 1,)
    big_g = np.concatenate([[0.0], np.cumsum(g)])  # (m,) offsets of points 1..m
    tiny = 1e-300
    # a point on the hinge itself has no radius to keep (log 0, weight 0): it takes the radius of the next
    # point off the hinge (the far anchor is one), so the fit puts it just inside that point, never back on
    # the hinge as a repeated point
    off = r[1:] > 0
    nxt = np.minimum.accumulate(np.where(off, np.arange(m), m - 1)[::-1])[::-1]
    z0 = np.log(np.where(off, r[1:], 1.0))[nxt] - big_g
    # the squared radius is floored: it underflows to 0 (an invalid isotonic weight) below 1e-150
    iso = isotonic_regression(z0[:-1], weights=np.maximum(r[1:m] ** 2, tiny)).x
    iso = np.minimum(iso, z0[-1])
    rho[1:m] = np.exp(iso + big_g[:-1])
    return rho


def enforce_deployable(points: np.ndarray, anchors, rotation: str, corners: np.ndarray, *,
                       margin: float = 1e-6, bisections: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Make CDD exactly 0 with the least change, keeping the tiling valid.

    Along every edge of T1, walked from its hinge ``c``, the distances
    ``r_j = |p_j - c|`` are replaced by the nearest radii (weighted least
    squares in ``log r``, :func:`_outward_radii`) for which every segment of
    the polyline moves away from ``c`` along its whole length, by a relative
    ``margin`` at least; the far anchor is fixed.  Each point moves along its
    ray from ``c``, the smallest move that gives it a new radius.  This is
    stronger than CDD = 0 (which looks at the points only): it also keeps
    the two tiles sharing the edge from touching between the points at
    small deployed angles.

    If the result makes T1 or T2 self-intersect, or the closed tiling
    overlap, or a segment turns too far about ``c``, the edge's angular
    coordinates about ``c`` are blended toward its chord by a factor ``s``
    in ``[0, 1]`` and the radii recomputed (``s = 0`` is the straight chord;
    all chords give the anchor frame itself, which is always valid).  ``s``
    is found by bisection, first for all edges together, then raised edge by
    edge.

    Parameters
    ----------
    points : (N, 2) float
        T1 contour, anchors on the template ``corners (4, 2)``.
    rotation : {"ccw", "cw"}

    Returns
    -------
    points : (N, 2) float
        T1 with strictly increasing distance to the hinge along every edge.
    s : (4,) float
        The blend kept per edge (1: pure radial projection).
    """
    p = np.asarray(points, float)
    parts = _edge_polar(p, anchors, rotation)

    def build(s: np.ndarray) -> np.ndarray | None:
        q = p.copy()
        for (idx, c, r, base, psi), sk in zip(parts, s):
            a = sk * psi
            rho = _outward_radii(r, a, margin)
            if rho is None:
                return None
            a = base + a[:-1]
            q[idx[1:-1]] = c + rho[1:-1, None] * np.column_stack([np.cos(a), np.sin(a)])
        return q

    def ok(s: np.ndarray) -> bool:
        q = build(s)
        return q is not None and tiling_is_valid(q, anchors, corners)

    s = _largest_blend(ok, bisections)
    # ok(s) held, so build(s) is an array (s = 0, the frame itself, always builds)
    return cast(np.ndarray, build(s)), s


def _edge_polar(p: np.ndarray, anchors, rotation: str) -> list[tuple]:
    """Per edge walked from its hinge ``c``: ``(indices, c, radii, chord angle, angles about c)``.

    The angles are relative to the chord and unwrapped backwards from the
    far anchor (angle 0), so that blending them toward 0 is continuous.
    """
    n = len(p)
    sign = _sign(rotation)
    parts = []
    for k in range(4):
        idx = _walk(anchors, n, k, sign)
        w = p[idx]
        c = w[0]
        rel = w - c
        r = np.hypot(rel[:, 0], rel[:, 1])
        base = np.arctan2(rel[-1, 1], rel[-1, 0])
        ang = np.angle(np.exp(1j * (np.arctan2(rel[1:, 1], rel[1:, 0]) - base)))
        psi = np.unwrap(ang[::-1])[::-1]
        psi = psi - psi[-1]
        parts.append((idx, c, r, base, psi))
    return parts


def _largest_blend(ok, bisections: int) -> np.ndarray:
    """The blend ``s`` (4,) to keep: 1 when ``ok(1)``, else bisected for all edges, then raised edge by edge."""
    s = np.ones(4)
    if ok(s):
        return s
    lo, hi = 0.0, 1.0
    for _ in range(bisections):
        mid = 0.5 * (lo + hi)
        if ok(np.full(4, mid)):
            lo = mid
        else:
            hi = mid
    s = np.full(4, lo)
    for k in range(4):
        trial = s.copy()
        trial[k] = 1.0
        if ok(trial):
            s = trial
            continue
        lo_k, hi_k = s[k], 1.0
        for _ in range(bisections):
            trial = s.copy()
            trial[k] = 0.5 * (lo_k + hi_k)
            if ok(trial):
                lo_k = trial[k]
            else:
                hi_k = trial[k]
        s[k] = lo_k
    if not ok(s):  # pragma: no cover - s = 0 is the frame itself
        s = np.zeros(4)
    return s

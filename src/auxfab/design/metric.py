"""Deployability metric: FDD, CDD and DepDis (paper §4.1, ``docs/geometry.md``).

Everything here is vectorized over a batch axis ``B`` so that thousands of
candidate shapes or anchor placements can be ranked per second.

FDD of every family is solved in closed form.  For fixed template rotation
the fit is linear least squares; the best rotation maximizes a quadratic form
on the unit circle, i.e. it is the principal eigenvector of a ``2 x 2``
matrix.  The residual is then measured directly (not as a difference of
sums), so exact templates give 0 to rounding.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import overload

import numpy as np

from ..core.errors import InvalidShape
from ..core.model import FAMILIES, Shape, Tessellation

__all__ = [
    "choose_rotation",
    "EXACT_TOL",
    "is_exact",
    "lower",
    "metric_by_rotation",
    "pick_rotation",
    "snap",
    "FAMILIES",
    "fdd",
    "fdd_batch",
    "nearest_frame",
    "choose_family",
    "cdd_edges",
    "cdd_edges_batch",
    "cdd",
    "edge_walk",
    "point_weights",
    "CDD_POINTS",
    "ShapeMetric",
    "TessellationMetric",
    "shape_metric",
    "evaluate",
    "depdis_batch",
    "rank",
    "opposite",
]

# Template corner signs: rectangle/square corners (-,-), (+,-), (+,+), (-,+);
# rhombus corners on the axes.
_RECT = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
_RHOMB = np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
_PAR = np.array([1.0, -1.0, 1.0, -1.0])

#: The one tolerance of "exact" (docs/geometry.md). An FDD or CDD value at most this is
#: rounding, not geometry: it is reported as 0, so an exact tessellation has DepDis 0 on every
#: machine (one OpenBLAS kernel gives 0, another 3e-17). Two DepDis that differ by at most this
#: are a tie (:func:`choose_rotation`). The values are relative (FDD is divided by the
#: perimeter, CDD is a sum of angles over pi), so 1e-12 is some 10,000 rounding steps above
#: the noise of one evaluation and far below any shape change that matters.
EXACT_TOL = 1e-12


def snap(values: np.ndarray) -> np.ndarray:
    """``values`` with every entry within :data:`EXACT_TOL` of 0 set to exactly 0.

    >>> snap(np.array([3.2e-17, -1e-13, 0.25])).tolist()
    [0.0, 0.0, 0.25]
    """
    v = np.asarray(values, dtype=float)
    return np.where(np.abs(v) <= EXACT_TOL, 0.0, v)


def is_exact(value: float) -> bool:
    """Whether a DepDis, FDD or CDD value is 0 up to :data:`EXACT_TOL`.

    >>> is_exact(3.2e-17), is_exact(1e-6)
    (True, False)
    """
    return abs(float(value)) <= EXACT_TOL


def lower(a: float, b: float) -> bool:
    """Whether DepDis ``a`` is lower than ``b`` by more than :data:`EXACT_TOL` (else a tie or higher).

    >>> lower(0.0, 3.2e-17), lower(0.1, 0.2)
    (False, True)
    """
    return float(a) < float(b) - EXACT_TOL


def opposite(turn: str) -> str:
    """``"cw"`` for ``"ccw"`` and back."""
    return "cw" if turn == "ccw" else "ccw"


def _as_batch(anchor_points: np.ndarray) -> tuple[np.ndarray, bool]:
    p = np.asarray(anchor_points, dtype=float)
    single = p.ndim == 2
    if single:
        p = p[None]
    if p.shape[1:] != (4, 2):
        raise InvalidShape(f"anchor points must have shape (B, 4, 2), got {p.shape}")
    return p, single


def _principal_direction(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unit ``w (B, 2)`` maximizing ``(a.w)^2 + (b'.w)^2`` with ``b' = (b_y, -b_x)``."""
    bp = np.stack([b[:, 1], -b[:, 0]], axis=1)
    mxx = a[:, 0] ** 2 + bp[:, 0] ** 2
    myy = a[:, 1] ** 2 + bp[:, 1] ** 2
    mxy = a[:, 0] * a[:, 1] + bp[:, 0] * bp[:, 1]
    phi = 0.5 * np.arctan2(2.0 * mxy, mxx - myy)
    return np.stack([np.cos(phi), np.sin(phi)], axis=1)


def nearest_frame(anchor_points: np.ndarray, family: str) -> np.ndarray:
    """The frame of ``family`` nearest (least squares) to the given corners.

    Parameters
    ----------
    anchor_points : (4, 2) or (B, 4, 2) float
        Corners ``P0..P3``; corner ``k`` maps to template corner ``k``.
    family : {"square", "rectangle", "rhombus", "parallelogram"}

    Returns
    -------
    Array of the same shape: the template corners.

    >>> q = nearest_frame(np.array([[0, 0], [2, 0], [2.2, 1], [0, 1]], float), "rectangle")
    >>> bool(abs(np.linalg.norm(q[2] - q[0]) - np.linalg.norm(q[3] - q[1])) < 1e-12)
    True
    """
    p, single = _as_batch(anchor_points)
    c = p.mean(axis=1, keepdims=True)
    d = p - c
    if family == "parallelogram":
        r = np.einsum("k,bkj->bj", _PAR, d)  # the _PAR signs sum to 0: d is p, without cancellation
        q = p - _PAR[None, :, None] * r[:, None, :] / 4.0
    elif family == "square":
        z = d[..., 0] + 1j * d[..., 1]
        s = _RECT[:, 0] + 1j * _RECT[:, 1]
        coef = (np.conj(s)[None] * z).sum(axis=1) / 8.0
        w = coef[:, None] * s[None]
        q = c + np.stack([w.real, w.imag], axis=-1)
    elif family in ("rectangle", "rhombus"):
        t = _RECT if family == "rectangle" else _RHOMB
        norm = (t**2).sum(axis=0)  # (2,)
        a = np.einsum("k,bkj->bj", t[:, 0], d)
        b = np.einsum("k,bkj->bj", t[:, 1], d)
        w = _principal_direction(a, b)
        wp = np.stack([-w[:, 1], w[:, 0]], axis=1)
        sa = (a * w).sum(axis=1) / norm[0]
        sb = (b * wp).sum(axis=1) / norm[1]
        q = c + (t[None, :, 0:1] * (sa[:, None, None] * w[:, None, :])
                 + t[None, :, 1:2] * (sb[:, None, None] * wp[:, None, :]))
    else:
        raise InvalidShape(f"frame family {family!r} is unknown; use one of {', '.join(FAMILIES)}")
    return q[0] if single else q


def _frame_perimeter(p: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.roll(p, -1, axis=1) - p, axis=2).sum(axis=1)


def fdd_batch(anchor_points: np.ndarray, families: Sequence[str] = FAMILIES) -> dict[str, np.ndarray]:
    """FDD of each family for a batch of anchor frames.

    Parameters
    ----------
    anchor_points : (B, 4, 2) float

    Returns
    -------
    dict family -> (B,) float: ``sqrt(sum |P_k - Q_k|^2) / perimeter(P)``,
    0 within :data:`EXACT_TOL`.
    """
    p, _ = _as_batch(anchor_points)
    # FDD is translation-invariant: centre first, or a small frame far from the origin loses
    # its digits in the fits (the families stop being nested)
    p = p - p.mean(axis=1, keepdims=True)
    per = _frame_perimeter(p)
    out = {}
    for fam in families:
        q = nearest_frame(p, fam)
        out[fam] = snap(np.sqrt(((p - q) ** 2).sum(axis=(1, 2))) / per)
    return out


@overload
def fdd(shape: Shape | np.ndarray, family: None = None) -> dict[str, float]: ...


@overload
def fdd(shape: Shape | np.ndarray, family: str) -> float: ...


def fdd(shape: Shape | np.ndarray, family: str | None = None) -> dict[str, float] | float:
    """FDD of one shape (or ``(4, 2)`` anchor frame): one family, or all as a dict."""
    p = shape.anchor_points if isinstance(shape, Shape) else np.asarray(shape, float)
    if family is not None:
        return float(fdd_batch(p[None], (family,))[family][0])
    return {k: float(v[0]) for k, v in fdd_batch(p[None]).items()}


def choose_family(fdds: dict[str, float], tolerance: float = 0.01, forced: str | None = None) -> str:
    """The most regular family whose FDD is within ``tolerance`` of the parallelogram's.

    Square first, then the better of rectangle and rhombus, then parallelogram.
    ``forced`` (a family name, or ``"auto"``/None) overrides the rule.
    """
    if forced not in (None, "auto"):
        if forced not in FAMILIES:
            raise InvalidShape(f"frame family {forced!r} is unknown; use auto or one of {', '.join(FAMILIES)}")
        return forced
    base = fdds["parallelogram"]
    if fdds["square"] - base <= tolerance:
        return "square"
    mid = min(("rectangle", "rhombus"), key=lambda f: fdds[f])
    if fdds[mid] - base <= tolerance:
        return mid
    return "parallelogram"


# -- CDD ----------------------------------------------------------------------

#: The paper's point count (§4.1: "N is 100"). CDD is the paper's sum over points, each point
#: weighted by its share of the contour length times ``CDD_POINTS``: on ``CDD_POINTS`` evenly
#: spaced points every weight is 1 and the value is the paper's; on any other sampling of the
#: same curve it estimates the same value (the sum is a Riemann sum of a line integral).
CDD_POINTS = 100

#: Entries of the pairwise obstruction table of one block of ``cdd_edges_batch``. It bounds the
#: memory (under 100 bytes per obstructed pair of a block, so about 100 MB at worst) whatever
#: the contour's length, and a block still holds a hundred or more 100-point shapes.
_BLOCK = 1 << 20


def _turn_sign(turn: np.ndarray | str, bsz: int) -> np.ndarray:
    """``(B,)`` +1 (CCW) / -1 (CW) from ``"ccw"``, ``"cw"`` or a per-shape array."""
    if isinstance(turn, str):
        return np.full(bsz, 1 if turn == "ccw" else -1)
    return np.asarray(turn).reshape(bsz)


def _walk_indices(anchors: np.ndarray, n: int, sign: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(B, 4, M)`` point indices of each edge from its hinge end (padded with the last) and validity."""
    start, end = anchors, np.roll(anchors, -1, axis=1)
    length = (end - start) % n + 1  # (B, 4)
    m = int(length.max())
    j = np.arange(m)[None, None, :]
    valid = j < length[..., None]
    jj = np.minimum(j, length[..., None] - 1)
    fwd = (start[..., None] + jj) % n
    bwd = (end[..., None] - jj) % n
    return np.where((sign > 0)[:, None, None], fwd, bwd), valid


def edge_walk(points: np.ndarray, anchors: np.ndarray, turn: np.ndarray | str) -> tuple[np.ndarray, np.ndarray]:
    """Edges of a batch of shapes, each walked from its hinge end.

    Parameters
    ----------
    points : (B, N, 2) float
    anchors : (B, 4) int
    turn : "ccw", "cw" or (B,) array of +1 (CCW) / -1 (CW)
        How each shape turns; a CCW-turning tile is hinged at the start of
        each edge, a CW-turning one at the end.

    Returns
    -------
    walk : (B, 4, M, 2) float, padded with the last point
    valid : (B, 4, M) bool

    >>> sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    >>> walk, valid = edge_walk(sq[None], np.array([[0, 1, 2, 3]]), "cw")
    >>> walk[0, 0].tolist(), bool(valid.all())
    ([[1.0, 0.0], [0.0, 0.0]], True)
    """
    pts = np.asarray(points, float)
    anc = np.asarray(anchors, dtype=np.int64)
    idx, valid = _walk_indices(anc, pts.shape[1], _turn_sign(turn, len(pts)))
    walk = np.take_along_axis(pts[:, None, :, :], idx[..., None], axis=2)
    return walk, valid


def point_weights(points: np.ndarray) -> np.ndarray:
    """Weight of each contour point in CDD: ``CDD_POINTS`` times its share of the perimeter.

    A point's share is half of each of its two segments, so evenly spaced
    points all weigh ``CDD_POINTS / N``.

    Parameters
    ----------
    points : (B, N, 2) float

    Returns
    -------
    (B, N) float, summing to ``CDD_POINTS`` per shape.

    >>> sq = np.array([[[0, 0], [1, 0], [1, 1], [0, 1]]], float)
    >>> point_weights(sq).tolist()
    [[25.0, 25.0, 25.0, 25.0]]
    """
    p = np.asarray(points, float)
    seg = np.linalg.norm(np.roll(p, -1, axis=1) - p, axis=-1)  # seg[j]: p_j -> p_j+1
    share = 0.5 * (seg + np.roll(seg, 1, axis=1))
    return CDD_POINTS * share / seg.sum(axis=1, keepdims=True)


def cdd_edges_batch(points: np.ndarray, anchors: np.ndarray, turn: np.ndarray | str, chunk: int = 256) -> np.ndarray:
    """CDD of every edge of a batch of shapes.

    The pairs of points are visited in blocks of at most ``2**20`` pairs,
    so memory stays bounded for any contour length (a 10,000-point shape
    takes about a second and some 10 MB above the input, see
    ``benchmarks/bench_metric.py``); ``chunk`` caps the shapes per block.

    Parameters
    ----------
    points : (B, N, 2) float
    anchors : (B, 4) int
    turn : "ccw", "cw" or (B,) of +1 / -1

    Returns
    -------
    (B, 4) float: per edge, the sum over its obstructed points of
    ``weight_i * (weighted mean of theta_k) / pi`` (docs/geometry.md), 0
    within :data:`EXACT_TOL`.

    >>> sq = np.array([[[0, 0], [1, 0], [1, 1], [0, 1]]], float)
    >>> cdd_edges_batch(sq, np.array([[0, 1, 2, 3]]), "ccw").tolist()
    [[0.0, 0.0, 0.0, 0.0]]
    """
    pts = np.asarray(points, float)
    bsz, n = pts.shape[:2]
    sign = _turn_sign(turn, bsz)
    anc = np.asarray(anchors, dtype=np.int64)
    out = np.zeros((bsz, 4))
    if bsz == 0:
        return out
    wts = point_weights(pts)
    m = int(((np.roll(anc, -1, axis=1) - anc) % n + 1).max())
    chunk = max(1, min(int(chunk), _BLOCK // (4 * m * m)))
    for s in range(0, bsz, chunk):
        sl = slice(s, s + chunk)
        idx, valid = _walk_indices(anc[sl], n, sign[sl])
        walk = np.take_along_axis(pts[sl, None, :, :], idx[..., None], axis=2)
        w = np.take_along_axis(wts[sl, None, :], idx, axis=2)
        out[sl] = _cdd_walk(walk, valid, w)
    return snap(out)


def _cdd_walk(walk: np.ndarray, valid: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """``(b, 4)`` CDD of walked edges ``(b, 4, m, 2)``, a block of rows ``i`` at a time."""
    b, _, m, _ = walk.shape
    rel = (walk - walk[:, :, :1, :]).reshape(-1, m, 2)  # from the hinge
    r2 = (rel**2).sum(-1)
    valid = valid.reshape(-1, m)
    # padding never obstructs (+inf) nor is obstructed (-inf)
    r2_k = np.where(valid, r2, np.inf)
    r2_i = np.where(valid, r2, -np.inf)
    rx, ry, w = rel[..., 0].ravel(), rel[..., 1].ravel(), weight.reshape(-1)
    n_edges = len(r2)
    res = np.zeros(n_edges)
    # row 0 is the hinge (never obstructed); row i only looks at the columns k > i
    rows = max(1, _BLOCK // (n_edges * m))
    for i0 in range(1, m - 1, rows):
        i1 = min(i0 + rows, m - 1)
        res += _cdd_rows(r2_i[:, i0:i1], r2_k[:, i0 + 1:], i0, m, rx, ry, w)
    return res.reshape(b, 4)


def _cdd_rows(r2_i: np.ndarray, r2_k: np.ndarray, i0: int, m: int,
              rx: np.ndarray, ry: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``(E,)`` CDD of rows ``i0 .. i0 + R - 1`` of ``E`` edges against their columns ``k > i0``."""
    n_edges, nr = r2_i.shape
    later = np.arange(i0 + 1, m)[None, :] > np.arange(i0, i0 + nr)[:, None]
    obst = later & (r2_k[:, None, :] < r2_i[:, :, None])  # (E, R, W)
    counts = obst.sum(axis=2).ravel()
    out = np.zeros(n_edges)
    has = counts > 0
    if not has.any():
        return out
    e, r, c = np.nonzero(obst)  # row-major: the pairs of one row i are consecutive
    del obst
    e *= m
    e += i0
    pi, pk = e + r, e + 1 + c  # flat indices e * m + i and e * m + k
    del e, r, c
    ax, ay = rx[pi], ry[pi]
    dx, dy = rx[pk] - ax, ry[pk] - ay
    # the tangent of the circle about the hinge is rel turned by 90 degrees: (-ay, ax)
    theta = np.arctan2(np.abs(dx * ax + dy * ay), np.abs(dy * ax - dx * ay))  # in [0, pi/2]
    del ax, ay, dx, dy, pi
    wk = w[pk]
    starts = (np.cumsum(counts) - counts)[has]
    mass = np.add.reduceat(wk, starts)
    theta *= wk
    sums = np.add.reduceat(theta, starts)
    # a point's mean angle over its obstructions, weighted by their length shares
    mean = np.divide(sums, np.pi * mass, out=np.zeros_like(sums), where=mass > 0)
    w_i = w.reshape(n_edges, m)[:, i0:i0 + nr].ravel()[has]
    edge = np.flatnonzero(has) // nr
    return np.bincount(edge, weights=mean * w_i, minlength=n_edges)


def cdd_edges(shape: Shape, turn: str = "ccw") -> np.ndarray:
    """``(4,)`` CDD of the edges of one shape turning ``turn``."""
    return cdd_edges_batch(shape.points[None], np.asarray(shape.anchors)[None], turn)[0]


def cdd(shape: Shape, turn: str = "ccw") -> float:
    """CDD of one shape: the sum over its four edges."""
    return float(cdd_edges(shape, turn).sum())


# -- DepDis -----------------------------------------------------------------

@dataclass(frozen=True)
class ShapeMetric:
    """Metric values of one shape."""

    name: str
    turn: str
    fdd: dict[str, float]
    frame: str
    fdd_frame: float
    cdd_edges: tuple[float, float, float, float]
    cdd: float
    depdis: float

    def to_dict(self) -> dict:
        return {
            "name": self.name, "turn": self.turn, "fdd": dict(self.fdd), "frame": self.frame,
            "fdd_frame": self.fdd_frame, "cdd": self.cdd, "cdd_edges": list(self.cdd_edges),
            "depdis": self.depdis,
        }


@dataclass(frozen=True)
class TessellationMetric:
    """Metric values of a tessellation: both shapes and the larger DepDis."""

    rotation: str
    shapes: tuple[ShapeMetric, ShapeMetric]
    depdis: float
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"rotation": self.rotation, "depdis": self.depdis, "shapes": [s.to_dict() for s in self.shapes]}


def shape_metric(shape: Shape, turn: str = "ccw", frame: str = "auto", tolerance: float = 0.01) -> ShapeMetric:
    """FDD of all families, the chosen family, CDD per edge and DepDis of one shape."""
    f = fdd(shape)
    fam = choose_family(f, tolerance, frame)
    e = cdd_edges(shape, turn)
    c = float(e.sum())
    e0, e1, e2, e3 = (float(x) for x in e)
    return ShapeMetric(shape.name, turn, f, fam, f[fam], (e0, e1, e2, e3), c, f[fam] + c)


def evaluate(tess: Tessellation, frame: str = "auto", tolerance: float = 0.01) -> TessellationMetric:
    """Metric of both shapes (T1 turns ``tess.rotation``, T2 the other way)."""
    m1 = shape_metric(tess.t1, tess.rotation, frame, tolerance)
    m2 = shape_metric(tess.t2, opposite(tess.rotation), frame, tolerance)
    return TessellationMetric(tess.rotation, (m1, m2), max(m1.depdis, m2.depdis))


def depdis_batch(points: np.ndarray, anchors: np.ndarray, turn: np.ndarray | str = "ccw",
                 frame: str = "auto", tolerance: float = 0.01) -> np.ndarray:
    """DepDis of a batch of shapes or anchor placements.

    Parameters
    ----------
    points : (B, N, 2) float
        Contours (all with the same N; pad by resampling).
    anchors : (B, 4) int
        Anchor indices, CCW cyclic order.
    turn : "ccw", "cw" or (B,) of +1 / -1
    frame : "auto" or a family
        ``auto`` picks the family per shape by :func:`choose_family`.

    Returns
    -------
    (B,) float
    """
    pts = np.asarray(points, float)
    anc = np.asarray(anchors, dtype=np.int64)
    ap = np.take_along_axis(pts, anc[..., None], axis=1)
    f = fdd_batch(ap)
    if frame == "auto":
        base = f["parallelogram"]
        mid = np.minimum(f["rectangle"], f["rhombus"])
        chosen = np.where(f["square"] - base <= tolerance, f["square"],
                          np.where(mid - base <= tolerance, mid, base))
    elif frame in FAMILIES:
        chosen = f[frame]
    else:
        raise InvalidShape(f"frame family {frame!r} is unknown")
    return chosen + cdd_edges_batch(pts, anc, turn).sum(axis=1)


def metric_by_rotation(tess: Tessellation, frame: str = "auto",
                       tolerance: float = 0.01) -> dict[str, TessellationMetric]:
    """:func:`evaluate` with T1 turning each way: ``{"ccw": ..., "cw": ...}``."""
    from ..core.model import ROTATIONS

    return {r: evaluate(tess.replace(rotation=r), frame, tolerance) for r in ROTATIONS}


def pick_rotation(scores: dict[str, float], own: str = "ccw") -> str:
    """The direction with the lower DepDis; a tie within :data:`EXACT_TOL` keeps ``own``.

    >>> pick_rotation({"ccw": 3.2e-17, "cw": 0.0}, own="ccw")
    'ccw'
    >>> pick_rotation({"ccw": 0.5, "cw": 0.2}, own="ccw")
    'cw'
    """
    other = opposite(own)
    return other if lower(scores[other], scores[own]) else own


def choose_rotation(tess: Tessellation, frame: str = "auto", tolerance: float = 0.01) -> tuple[str, dict[str, float]]:
    """The turn direction of T1 (``--rotation auto``): the one with the lower DepDis.

    Returns the direction and the DepDis of each; a tie (within
    :data:`EXACT_TOL`) keeps the tessellation's own.

    >>> from auxfab.core.examples import example
    >>> turn, scores = choose_rotation(example())
    >>> turn, scores["cw"] < scores["ccw"]
    ('cw', True)
    """
    scores = {r: m.depdis for r, m in metric_by_rotation(tess, frame, tolerance).items()}
    return pick_rotation(scores, tess.rotation), scores


def rank(items: Iterable[tuple[str, Tessellation]], frame: str = "auto",
         tolerance: float = 0.01) -> list[tuple[str, TessellationMetric]]:
    """Evaluate labelled tessellations and sort them by DepDis, best first.

    The sort is stable: exact tessellations (DepDis 0) keep their input order.
    """
    scored = [(label, evaluate(t, frame, tolerance)) for label, t in items]
    return sorted(scored, key=lambda x: x[1].depdis)

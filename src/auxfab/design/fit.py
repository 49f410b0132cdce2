"""Fit: T1's merged contour moved towards the two inputs, by the IoU each tile has with its input.

The λ merge (:mod:`auxfab.design.merge`) blends each edge of S1' with the swapped
edge of S2'.  Where the two figures disagree the blend cuts into both: on
the eight pairs of ``benchmarks/bench_tessellate.py`` each figure deformed
alone onto the frame keeps an IoU of 0.85-0.95 with its silhouette, the
blend 0.70-0.80.  This stage moves each point of T1's contour along its
normal, up the gradient of

    F = w1 IoU(S1, T1) + w2 IoU(S2, T2) - balance * |IoU(S1, T1) - IoU(S2, T2)|

(weights 1 for two figures; :data:`DUAL_WEIGHT` and :data:`PARTNER_WEIGHT` for a single figure)
with each IoU similarity-aligned and the areas equal, as
:func:`auxfab.design.similarity.silhouette_iou` measures it.  T2 is T1's edge swap,
so a point of T1 moved outward is the same point of T2 moved inward: one
step serves both tiles, and the dual stays exact.  The anchors never move,
so FDD is unchanged; the contour step that makes every edge clear its hinge
(CDD 0) runs after this one.

Moving a point outward by ``δ`` over its share ``ds`` of the boundary
changes a tile's IoU ``I / U`` by ``ds δ / U`` where the point lies inside
the posed input (the intersection grows) and by ``-ds δ I / U²`` outside it
(the union grows).  Inside and outside are smoothed over a fraction of the
point spacing, so that the points settle on the inputs' outlines.  A step
is kept only if F rises and the tiling stays valid
(:func:`auxfab.core.tiling.tiling_is_valid`); else it is halved.  Where a step
would fold the contour (a spike, whose normal is ill-defined), the points
there are held still.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..core.errors import InvalidTessellation, internal
from ..core.geometry import contour_normals, is_simple, resample_polyline
from ..core.tiling import swap_offsets, t2_contour, tiling_is_valid
from .similarity import align, valid_polygon

__all__ = ["FitResult", "FitTerms", "fit_to_inputs", "FITS", "check_fit"]

#: ``fit`` options of :func:`auxfab.design.optimization.optimize`: ``auto`` fits when the figures are known (the pairs
#: that ``tessellate`` built, which record them, :func:`auxfab.design.optimization.silhouettes`), and leaves a drawn
#: tessellation as the merge made it; ``inputs`` fits always.
FITS = ("auto", "inputs", "none")


def check_fit(fit: str) -> None:
    """Refuse a ``fit`` that is not one of :data:`FITS`.

    >>> check_fit("none")
    """
    if fit not in FITS:
        raise InvalidTessellation(f"fit {fit!r} is unknown; use one of {', '.join(FITS)}")

#: Weight of the gap between the two IoUs: 0 maximizes their sum, which may sacrifice one figure.
#: On the bench's pairs 0.25 keeps the worse figure within 0.03 of where the merge left it.
BALANCE = 0.25
#: A single figure's fit (no second figure: T2 is what the edge swap leaves) holds T2 near its unfitted
#: shape by this weight beside T1's 1, so that the dual tile stays a tile rather than the leftover of T1's
#: fit; on the bench's 8 singles T1's IoU median goes from 0.87 (unfitted) to 0.95, T2 keeps 0.85 or more.
DUAL_WEIGHT = 0.3
#: A single figure paired with a library partner: the partner counts this much beside the user's figure
#: (1), with no balance term: on the bench's 8 singles the user's figure reads at an IoU median of 0.90
#: (0.80 with 1 and the balance) and the partner at 0.70 (0.78).
PARTNER_WEIGHT = 0.4


@dataclass(frozen=True)
class FitTerms:
    """How the two IoUs count in F (see the module).

    Attributes
    ----------
    weights : (float, float)
        Of T1's IoU and T2's: ``(1, 1)`` for two figures, ``(1, DUAL_WEIGHT)``
        for a single figure, ``(1, PARTNER_WEIGHT)`` beside a library partner.
    balance : float
        Weight of the gap between them (0 maximizes the weighted sum).

    Examples
    --------
    >>> FitTerms.single().weights, FitTerms.partnered().balance
    ((1.0, 0.3), 0.0)
    """

    weights: tuple[float, float] = (1.0, 1.0)
    balance: float = BALANCE

    @classmethod
    def single(cls) -> FitTerms:
        """A single figure: T2 held near its unfitted dual."""
        return cls((1.0, DUAL_WEIGHT), 0.0)

    @classmethod
    def partnered(cls) -> FitTerms:
        """The user's figure and a library partner."""
        return cls((1.0, PARTNER_WEIGHT), 0.0)


#: Steps tried at most; the fit stops earlier once a step has been halved below STEP_FLOOR.
STEPS = 200
STEP_FLOOR = 0.004
#: Re-pose the inputs on the tiles every REFIT evaluations (in between, the poses are held).
REFIT = 8
#: Even out the spacing along each edge every REDISTRIBUTE kept steps.
REDISTRIBUTE = 10


@dataclass(frozen=True)
class FitResult:
    """The fitted contour.

    Attributes
    ----------
    points : (N, 2) float
        T1's contour, on the same frame, anchors where they were.
    anchors : (4,) int
        Its anchor indices.
    iou_before, iou_after : (float, float)
        IoU of S1 with T1 and of S2 with T2 before and after (posed).
    steps : int
        Steps kept.
    """

    points: np.ndarray
    anchors: tuple[int, int, int, int]
    iou_before: tuple[float, float]
    iou_after: tuple[float, float]
    steps: int


class _Poses:
    """The inputs posed on the current tiles, re-posed every :data:`REFIT` evaluations."""

    def __init__(self, s1: np.ndarray, s2: np.ndarray, anchors, corners: np.ndarray):
        self.inputs, self.anchors, self.corners = (s1, s2), anchors, corners
        self.poses: list = [None, None]
        self.placed: list = [None, None]
        self.count = 0

    def measure(self, p: np.ndarray, refit: bool = False) -> tuple[tuple, tuple]:
        """``((tile, posed input, iou, union area) for T1, the same for T2)`` of T1's contour ``p (N, 2)``."""
        contours = (p, t2_contour(p, self.anchors, self.corners))
        self.count += 1
        if refit or self.placed[0] is None or self.count % REFIT == 0:
            for k in range(2):
                placed, self.poses[k], _ = align(self.inputs[k], contours[k], self.poses[k])
                self.placed[k] = valid_polygon(placed)
        out = []
        for contour, posed in zip(contours, self.placed):
            tile = valid_polygon(contour)
            union = tile.union(posed).area
            out.append((tile, posed, tile.intersection(posed).area / union if union > 0 else 0.0, union))
        return out[0], out[1]


def _objective(m: tuple, terms: FitTerms) -> float:
    i1, i2 = m[0][2], m[1][2]
    return terms.weights[0] * i1 + terms.weights[1] * i2 - terms.balance * abs(i1 - i2)


def _inside(posed, q: np.ndarray, width: float) -> np.ndarray:
    """How far inside ``posed`` each point of ``q (N, 2)`` lies, smoothed to (0, 1) over ``width``."""
    import shapely

    d = shapely.distance(posed.boundary, shapely.points(q))
    signed = np.where(shapely.contains_xy(posed, q[:, 0], q[:, 1]), d, -d)
    return 0.5 * (1.0 + np.tanh(signed / (2.0 * width)))


def _gradient(p: np.ndarray, m: tuple, image: np.ndarray, width: float,
              terms: FitTerms) -> tuple[np.ndarray, np.ndarray]:
    """``(dF/dδ (N,), outward normals (N, 2))`` of T1's contour ``p (N, 2)`` (``m``: :meth:`_Poses.measure`).

    ``image (N, 2)``: each point of T1 as a point of T2 (T1 outward is T2 inward there).
    """
    normal, span = contour_normals(p)
    ds = 0.5 * span
    g = np.zeros(len(p))
    for k, (_, posed, value, union) in enumerate(m):
        inside = _inside(posed, p if k == 0 else image, width)
        weight = terms.weights[k] + terms.balance * np.sign(m[1 - k][2] - value)  # the worse figure counts more
        dvalue = ds * (inside / union - (1.0 - inside) * value / union)
        g += weight * (dvalue if k == 0 else -dvalue)
    return g, normal


def _hold_fold(trial: np.ndarray, image: np.ndarray, t2: np.ndarray, hold: np.ndarray) -> bool:
    """Hold still the points of T1 where ``trial`` or its T2 ``t2`` crosses itself; False if none found.

    ``image (N, 2)`` is ``trial`` as points of T2.
    """
    import shapely
    from shapely.validation import explain_validity

    for contour, where in ((trial, trial), (t2, image)):
        if is_simple(contour):
            continue
        found = re.search(r"\[([-+0-9.eE]+)[ ,]+([-+0-9.eE]+)\]", explain_validity(shapely.Polygon(contour)))
        if found is None:
            return False
        xy = np.array([float(found.group(1)), float(found.group(2))])
        n = len(trial)
        for j in np.argsort(np.hypot(*(where - xy).T))[:2]:
            hold[(j + np.arange(-2, 3)) % n] = 0.0
        return True
    return False


def _redistribute(p: np.ndarray, anchors) -> np.ndarray:
    """``p`` with the points of each edge evenly spaced by arc length (the anchors stay)."""
    n = len(p)
    out = p.copy()
    for k in range(4):
        a, b = anchors[k], anchors[(k + 1) % 4]
        idx = np.arange(a, a + (b - a) % n + 1) % n
        out[idx] = resample_polyline(p[idx], len(idx))
    return out


def _taper(anchors, n: int) -> np.ndarray:
    """``(N,)`` weights: 0 at the anchors, rising to 1 over 3 % of the points (the hinges stay put)."""
    reach = max(2, n // 33)
    w = np.ones(n)
    for a in anchors:
        for j in range(-reach, reach + 1):
            w[(a + j) % n] = min(w[(a + j) % n], abs(j) / (reach + 1))
    return w


def _smoothed(d: np.ndarray, hold: np.ndarray, passes: int = 3) -> np.ndarray:
    """``d (N,)`` averaged with its neighbours ``passes`` times, zero wherever ``hold`` is."""
    for _ in range(passes):
        d = 0.25 * np.roll(d, 1) + 0.5 * d + 0.25 * np.roll(d, -1)
        d = np.where(hold > 0, d, 0.0)
    return d * hold


def fit_to_inputs(points: np.ndarray, anchors, corners: np.ndarray, s1: np.ndarray, s2: np.ndarray, *,
                  count: int | None = None, terms: FitTerms | None = None, steps: int | None = None) -> FitResult:
    """Move T1's contour towards the inputs until F (see the module) stops rising.

    Parameters
    ----------
    points : (N, 2) float
        T1's contour (the merge's), on the frame ``corners (4, 2)``, with
        ``anchors`` (4 indices).
    s1, s2 : (M1, 2), (M2, 2) float
        The inputs T1 and T2 should read as, in any pose and size.
    count : int, optional
        Resample T1 to this many points first (each edge in proportion to
        its length): an input's features need finer points than the
        merge's comparison of edges does.
    terms : FitTerms, optional
        How the two IoUs count in F (default: equally, less :data:`BALANCE`
        times their gap).
    steps : int, optional
        Steps tried at most (default :data:`STEPS`).

    Examples
    --------
    A square T1 on a square frame (so T2 is the same square), asked to read
    as a square and as a domino: T2 leans towards the domino.

    >>> t = np.linspace(0.0, 1.0, 11)[:-1]
    >>> sq = np.vstack([np.c_[t, 0 * t], np.c_[1 + 0 * t, t], np.c_[1 - t, 1 + 0 * t], np.c_[0 * t, 1 - t]])
    >>> domino = np.array([[0, 0], [2, 0], [2, 1], [0, 1]], float)
    >>> r = fit_to_inputs(sq, (0, 10, 20, 30), sq[[0, 10, 20, 30]], sq, domino)
    >>> r.iou_after[1] > r.iou_before[1], r.anchors
    (True, (0, 10, 20, 30))
    """
    p, anchors = _start(points, anchors, count)
    terms = FitTerms() if terms is None else terms
    steps = STEPS if steps is None else int(steps)
    corners = np.asarray(corners, float)
    poses = _Poses(np.asarray(s1, float), np.asarray(s2, float), anchors, corners)
    m = poses.measure(p, refit=True)
    before = (m[0][2], m[1][2])
    offsets = swap_offsets(anchors, corners, len(p))
    base = _taper(anchors, len(p))
    hold = base.copy()
    h = np.sqrt(abs(m[0][0].area)) / 40.0  # the largest step: a fortieth of the tile's size
    eta, kept, holds = 1.0, 0, 0
    for _ in range(steps):
        if eta < STEP_FLOOR:
            break
        g, normal = _gradient(p, m, p + offsets, 0.3 * h, terms)
        d = _smoothed(g / max(float(np.max(np.abs(g))), 1e-300), hold)
        trial = p + (eta * h) * d[:, None] * normal
        if holds < 60 and _hold_fold(trial, trial + offsets, t2_contour(trial, anchors, corners), hold):
            holds += 1  # the same step again, without the points that folded
            continue
        mt = poses.measure(trial) if tiling_is_valid(trial, anchors, corners) else None
        if mt is None or _objective(mt, terms) <= _objective(m, terms):
            eta *= 0.5
            continue
        p, m, eta, kept = trial, mt, min(1.3 * eta, 4.0), kept + 1
        if kept % REDISTRIBUTE == 0:
            even = _redistribute(p, anchors)
            if tiling_is_valid(even, anchors, corners):
                p, m, hold = even, poses.measure(even), base.copy()
    final = poses.measure(p, refit=True)
    return FitResult(p, anchors, before, (final[0][2], final[1][2]), kept)


def _start(points: np.ndarray, anchors, count: int | None) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """T1's contour and anchors, resampled to ``count`` points when given."""
    from ..core.model import Shape, resample

    p = np.asarray(points, float)
    if count is None or count == len(p):
        return p.copy(), tuple(int(a) for a in anchors)  # type: ignore[return-value]
    with internal("T1 before the fit"):  # the contour step's output, resampled: auxfab's points, not the user's
        shape = resample(Shape(p, tuple(anchors)), int(count))
    return np.array(shape.points), tuple(int(a) for a in shape.anchors)  # type: ignore[return-value]

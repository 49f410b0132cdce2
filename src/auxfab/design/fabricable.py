"""Fabricability of a tile pair: the measures a maker needs, and the corner constraint of optimize.

A tile is built as a solid: a ring seat or a bridge root sits at each anchor, so
the tile needs room there, and a strand thinner than the nozzle or the kerf
cannot be made.  Three measures, each relative to ``sqrt(A)`` (``A`` the tile's
area) so they hold at any cell size:

- **corner angle** (:func:`corner_angles`): the interior angle of the tile at
  each anchor, between the rays to the contour a short arc
  (:data:`RAY_ARC` ``* sqrt(A)``) along each of its two edges;
- **hinge neighbourhood** (:func:`hinge_radius`): the radius of the widest
  disc inside the tile whose centre lies within :data:`HINGE_REACH`
  ``* sqrt(A)`` of the anchor;
- **strand width** (:func:`split_erosion`): the least erosion that splits the
  tile into pieces (a strand or an isthmus is twice as wide).

:func:`open_corners` is the constraint step of optimize: it turns the ends of
the edges about their anchors until every corner of T1 and of T2 meets a least
angle and a least hinge neighbourhood.  The four corners at a lattice vertex
share four rays (edge ends), so opening one corner narrows its neighbours; the
rays are turned by the smallest turns that give every corner its least angle
(:func:`spread_rays`).  Turning an edge end about its own anchor keeps every
distance to that anchor, so an end at its hinge stays deployable; the other
ends go through :func:`auxfab.design.deployable.enforce_deployable` again.
T2 stays the edge swap of T1, so the pair stays exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.geometry import contour_normals, turn_about
from ..core.options import CornerLimits

__all__ = [
    "RAY_ARC",
    "HINGE_REACH",
    "TileMinima",
    "CornerLimits",
    "corner_angles",
    "hinge_radius",
    "hinge_disc",
    "thinnest_place",
    "split_erosion",
    "measure",
    "spread_rays",
    "open_corners",
]

#: The arc (times sqrt(A)) along each edge to the point the corner's ray goes through: about a
#: millimetre on a 40 mm tile, the scale at which a maker sees a corner as sharp.
RAY_ARC = 0.03
#: The hinge neighbourhood: disc centres within this distance (times sqrt(A)) of the anchor.
HINGE_REACH = 0.15
#: The four rays at the two kinds of lattice vertex, in counter-clockwise order, as (edge, end) with
#: end 0 its start and 1 its end; the gap after ray i is the corner CORNERS[vertex][i] = (tile, corner).
RAYS = (((0, 0), (3, 1), (2, 0), (1, 1)), ((1, 0), (0, 1), (3, 0), (2, 1)))
CORNERS = (((1, 0), (2, 1), (1, 2), (2, 3)), ((1, 1), (2, 2), (1, 3), (2, 0)))


@dataclass(frozen=True)
class TileMinima:
    """The fabricability measures of one tile, each relative to ``sqrt(A)`` but the angles.

    Attributes
    ----------
    corner_angle : (4,) float
        Interior angle at each anchor ``P0..P3``, degrees.
    hinge_radius : (4,) float
        Widest disc inside the tile near each anchor, over ``sqrt(A)``.
    split_erosion : float
        Least erosion that splits the tile, over ``sqrt(A)`` (capped at 0.25).
    sqrt_area : float
        ``sqrt(A)`` in the tile's units.
    """

    corner_angle: tuple[float, float, float, float]
    hinge_radius: tuple[float, float, float, float]
    split_erosion: float
    sqrt_area: float

    def to_dict(self) -> dict:
        """Plain values for the report and the manifest."""
        return {"corner_angle_deg": [round(x, 3) for x in self.corner_angle],
                "hinge_radius": [round(x, 5) for x in self.hinge_radius],
                "split_erosion": round(self.split_erosion, 5), "sqrt_area": self.sqrt_area}


def _arc(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length along a polyline ``(m, 2)`` -> ``(m,)``."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])


def _ray(edge: np.ndarray, arc: float) -> float:
    """Direction (radians) from ``edge[0]`` to the point ``arc`` along the polyline ``edge (m, 2)``."""
    s = _arc(edge)
    t = min(arc, s[-1])
    p = np.array([np.interp(t, s, edge[:, 0]), np.interp(t, s, edge[:, 1])])
    d = p - edge[0]
    return float(np.arctan2(d[1], d[0]))


def _edges(points: np.ndarray, anchors) -> list[np.ndarray]:
    n = len(points)
    return [points[np.arange(anchors[k], anchors[k] + (anchors[(k + 1) % 4] - anchors[k]) % n + 1) % n]
            for k in range(4)]


def ray_angles(points: np.ndarray, anchors, arc: float) -> np.ndarray:
    """Ray directions ``(4, 2)`` (radians) of each edge's start (column 0) and end (column 1)."""
    edges = _edges(np.asarray(points, float), anchors)
    return np.array([[_ray(e, arc), _ray(e[::-1], arc)] for e in edges])


def corner_angles(points: np.ndarray, anchors, arc: float | None = None) -> np.ndarray:
    """Interior angles (degrees) of the CCW tile ``points (N, 2)`` at its four ``anchors`` -> ``(4,)``.

    >>> sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    >>> corner_angles(sq, (0, 1, 2, 3)).round(6).tolist()
    [90.0, 90.0, 90.0, 90.0]
    """
    from ..core.geometry import signed_area

    p = np.asarray(points, float)
    arc = RAY_ARC * np.sqrt(abs(signed_area(p))) if arc is None else arc
    rays = ray_angles(p, anchors, arc)
    # corner k: from the ray of edge k's start, counter-clockwise, to the ray of edge k-1's end
    return np.degrees(np.mod([rays[(k - 1) % 4, 1] - rays[k, 0] for k in range(4)], 2 * np.pi))


def hinge_radius(points: np.ndarray, anchor: np.ndarray, reach: float) -> float:
    """Radius of the widest disc inside ``points (N, 2)`` centred within ``reach`` of ``anchor (2,)``."""
    return hinge_disc(points, anchor, reach)[1]


def thinnest_place(points: np.ndarray, anchors) -> tuple[np.ndarray, float, int]:
    """``(centre (2,), radius, k)``: the hinge neighbourhood disc of the tile's thinnest corner ``P_k``
    (what a preview marks)."""
    from ..core.geometry import signed_area

    p = np.asarray(points, float)
    reach = HINGE_REACH * float(np.sqrt(abs(signed_area(p))))
    discs = [hinge_disc(p, p[a], reach) for a in anchors]
    k = int(np.argmin([r for _, r in discs]))
    return discs[k][0], discs[k][1], k


def hinge_disc(points: np.ndarray, anchor: np.ndarray, reach: float, rings: int = 16,
               spokes: int = 64) -> tuple[np.ndarray, float]:
    """``(centre (2,), radius)`` of the widest disc inside ``points (N, 2)`` centred within ``reach`` of
    ``anchor (2,)``.

    Centres are tried on a polar grid about the anchor (``rings * spokes`` of
    them), then the best is refined on a finer grid about it.
    """
    import shapely

    poly = shapely.Polygon(np.asarray(points, float))
    boundary = poly.exterior
    a = np.asarray(anchor, float)

    def best(centre: np.ndarray, span: float) -> tuple[float, np.ndarray]:
        r = np.linspace(0.0, span, rings + 1)[1:, None]
        t = np.linspace(0.0, 2 * np.pi, spokes, endpoint=False)[None, :]
        c = (centre + np.stack([r * np.cos(t), r * np.sin(t)], axis=-1)).reshape(-1, 2)
        c = c[np.linalg.norm(c - a, axis=1) <= reach]
        pts = shapely.points(c)
        inside = shapely.contains(poly, pts)
        if not inside.any():
            return 0.0, centre
        d = shapely.distance(pts[inside], boundary)
        i = int(np.argmax(d))
        return float(d[i]), c[inside][i]

    r0, c0 = best(a, reach)
    r1, c1 = best(c0, 2 * reach / rings)
    return (c1, r1) if r1 > r0 else (c0, r0)


def split_erosion(points: np.ndarray, cap: float, steps: int = 14) -> float:
    """Least erosion (in the contour's units, at most ``cap``) that splits the polygon ``(N, 2)``.

    Bisection on :meth:`shapely.Polygon.buffer` with a negative distance;
    pieces smaller than ``1e-6`` of the area are crumbs, not pieces.
    """
    import shapely

    poly = shapely.Polygon(np.asarray(points, float))
    crumb = 1e-6 * poly.area

    def pieces(d: float) -> int:
        g = poly.buffer(-d, quad_segs=8)
        return sum(1 for part in getattr(g, "geoms", [g]) if part.area > crumb)

    if pieces(cap) <= 1:
        return cap
    lo, hi = 0.0, cap
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if pieces(mid) <= 1 else (lo, mid)
    return lo


def measure(points: np.ndarray, anchors) -> TileMinima:
    """The :class:`TileMinima` of the tile ``points (N, 2)`` with ``anchors``."""
    from ..core.geometry import signed_area

    p = np.asarray(points, float)
    root = float(np.sqrt(abs(signed_area(p))))
    angles, radii = _corners(p, anchors, root)
    return TileMinima(tuple(float(x) for x in angles), tuple(float(x) for x in radii),  # type: ignore[arg-type]
                      split_erosion(p, 0.25 * root) / root, root)


def _corners(p: np.ndarray, anchors, root: float) -> tuple[np.ndarray, list[float]]:
    """The corner angles (degrees) and hinge neighbourhoods (times ``root``) of the tile ``p (N, 2)``."""
    return corner_angles(p, anchors, RAY_ARC * root), [hinge_radius(p, p[a], HINGE_REACH * root) / root
                                                       for a in anchors]


def spread_rays(angles: np.ndarray, least: np.ndarray, mobility: np.ndarray | None = None,
                sweeps: int = 400) -> np.ndarray:
    """Turns ``(4,)`` (radians) of four rays so every gap between them is at least ``least (4,)``.

    ``angles (4,)`` are the rays in counter-clockwise order; gap ``i`` runs
    from ray ``i`` to ray ``i + 1`` (cyclic, the gaps sum to ``2 pi``).  A gap
    short of its least pushes its two rays apart by the shortfall, shared in
    proportion to their ``mobility (4,)`` (default equal), sweep after sweep
    (a fixed number of sweeps: the same turns on any machine); with
    ``sum(least) < 2 pi`` this converges to turns near the smallest.

    >>> t = spread_rays(np.radians([0, 10, 180, 270]), np.radians([20, 20, 20, 20]))
    >>> np.degrees(t).round(3).tolist()
    [-5.0, 5.0, 0.0, 0.0]
    """
    a = np.asarray(angles, float)
    # unwrapped, so a ray pushed past its neighbour shows as a negative gap, not as a full turn
    a = a[0] + np.concatenate([[0.0], np.cumsum(np.mod(np.diff(a), 2 * np.pi))])
    m = np.ones(4) if mobility is None else np.asarray(mobility, float)
    turns = np.zeros(4)
    for _ in range(sweeps):
        moved = False
        for i in range(4):
            j = (i + 1) % 4
            gap = a[j] + turns[j] - a[i] - turns[i] + (2 * np.pi if j == 0 else 0.0)
            short = least[i] - gap
            if short > 1e-12:
                share = m[i] / (m[i] + m[j])
                turns[i] -= share * short + 1e-12
                turns[j] += (1.0 - share) * short + 1e-12
                moved = True
        if not moved:
            break
    return turns


def _weights(s: np.ndarray, flat: float, reach: float) -> np.ndarray:
    """1 up to arc ``flat``, then a smooth fall to 0 at arc ``reach`` (``s (m,)`` arcs from the anchor)."""
    x = np.clip((s - flat) / max(reach - flat, 1e-300), 0.0, 1.0)
    return np.where(s <= flat, 1.0, np.where(x >= 1.0, 0.0, np.cos(0.5 * np.pi * x) ** 2))


def turn_ends(points: np.ndarray, anchors, turns: np.ndarray, arc: float, region: float) -> np.ndarray:
    """``points (N, 2)`` with each edge end turned about its anchor by ``turns (4, 2)`` radians.

    The points within ``arc`` of the anchor (and the first beyond, which sets
    the corner's ray) turn rigidly; the turn then fades to 0 at ``region``
    along the edge (at most 0.45 of the edge, so the two ends of an edge
    never overlap).
    """
    p = np.array(points, float)
    n = len(p)
    for k in range(4):
        idx = np.arange(anchors[k], anchors[k] + (anchors[(k + 1) % 4] - anchors[k]) % n + 1) % n
        s = _arc(p[idx])
        length = s[-1]
        for end, (centre, along) in enumerate(((p[idx[0]], s), (p[idx[-1]], length - s))):
            if turns[k, end] == 0.0:
                continue
            flat = float(along[along >= min(arc, length)].min())
            reach = min(0.45 * length, max(3.0 * flat, region))
            w = _weights(along, min(flat, 0.5 * reach), reach) * turns[k, end]
            moved = turn_about(p[idx], centre, w)
            keep = w != 0.0
            p[idx[keep]] = moved[keep]
    p[list(anchors)] = np.asarray(points, float)[list(anchors)]  # the frame stays exact
    return p


#: How far along an edge (times sqrt(A)) the turn of its end fades out.
TURN_REGION = 0.3
#: Each round raises the least angle of a corner still short of its limits by this many degrees.
ANGLE_STEP = 8.0
ROUNDS = 8


@dataclass(frozen=True)
class CornerReport:
    """What :func:`open_corners` did.

    Attributes
    ----------
    turned : float
        The largest turn of an edge end, degrees (0: every corner met its limits as it was).
    met : bool
        Every corner of T1 and T2 meets the limits.
    short : tuple of str
        The corners that do not (``"T1 P0"``, ...), when ``met`` is False.
    """

    turned: float
    met: bool
    short: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        return {"turned_deg": round(self.turned, 3), "met": self.met, "short": list(self.short)}


def shortfalls(points: np.ndarray, anchors, corners: np.ndarray,
               limits: CornerLimits) -> tuple[dict[tuple[int, int], tuple[float, float]], float]:
    """The corners ``(tile, k)`` (tile 1 or 2) of T1 ``points (N, 2)`` and its swap short of ``limits``, each
    with its angle (degrees) and hinge neighbourhood (times sqrt(A)), and how far short they are in all
    (the relative shortfalls of angle and radius, summed)."""
    from ..core.geometry import signed_area
    from ..core.tiling import t2_contour

    t2 = t2_contour(points, anchors, corners)
    t2_anchors = _t2_anchors(anchors, len(points))  # t2_contour starts at P0
    short, score = {}, 0.0
    for tile, (p, a) in enumerate(((np.asarray(points, float), anchors), (t2, t2_anchors)), start=1):
        # the corners only: the splitting erosion (a dozen buffers) is no limit of this step
        angles, radii = _corners(p, a, float(np.sqrt(abs(signed_area(p)))))
        for k in range(4):
            angle, radius = float(angles[k]), radii[k]
            gap = (max(0.0, 1.0 - angle / limits.angle) if limits.angle > 0 else 0.0) + \
                  (max(0.0, 1.0 - radius / limits.radius) if limits.radius > 0 else 0.0)
            if gap > 1e-9:
                short[(tile, k)] = (angle, radius)
                score += gap
    return short, score


def swell_ends(points: np.ndarray, anchors, swells: np.ndarray, root: float) -> np.ndarray:
    """``points (N, 2)`` with each edge end moved along T1's outward normal by ``swells (4, 2)`` (distances).

    The move rises from 0 beyond the corner's ray (:data:`SWELL_START`
    ``* root`` along the edge, so the corner angles stay) to its full size
    at :data:`SWELL_INNER` ``* root``, holds to
    :data:`HINGE_REACH` ``* root`` and fades out by twice that (at most 0.45
    of the edge): a stalk at an anchor widens where the hinge neighbourhood
    is measured.
    """
    p = np.array(points, float)
    n = len(p)
    for k in range(4):
        if not swells[k].any():
            continue
        idx = np.arange(anchors[k], anchors[k] + (anchors[(k + 1) % 4] - anchors[k]) % n + 1) % n
        e = p[idx]
        tangent = np.gradient(e, axis=0)
        normal = np.stack([tangent[:, 1], -tangent[:, 0]], axis=1)  # the right of a CCW walk: outward
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
        s = _arc(e)
        length = s[-1]
        move = np.zeros(len(e))
        for end, along in enumerate((s, length - s)):
            reach = min(HINGE_REACH * root, 0.225 * length)
            # past the point that sets the corner's ray, so the ray stays
            ray_point = float(along[along >= min(RAY_ARC * root, length)].min())
            start = max(min(SWELL_START * root, 0.25 * reach), ray_point)
            inner = max(min(SWELL_INNER * root, 0.5 * reach), 1.5 * start)
            rise = np.sin(0.5 * np.pi * np.clip((along - start) / (inner - start), 0.0, 1.0)) ** 2
            move += swells[k, end] * rise * _weights(along, reach, 2.0 * reach)
        p[idx] = e + move[:, None] * normal
    p[list(anchors)] = np.asarray(points, float)[list(anchors)]
    return p


#: Where the swell of an edge end starts (beyond the corner's ray, RAY_ARC) and reaches its full size
#: (times sqrt(A)).
SWELL_START = 1.5 * RAY_ARC
SWELL_INNER = 0.09


def thicken(points: np.ndarray, anchors, corners: np.ndarray, bulges: list[tuple[int, np.ndarray, float]],
            root: float) -> np.ndarray:
    """T1 ``points (N, 2)`` pushed out about each bulge's disc centre (T2's pushed out: T1's pulled in).

    ``bulges``: ``(tile, centre (2,), amount)``, the centre in that tile's
    coordinates.  Every point of the tile within :data:`HINGE_REACH` ``* root``
    of the centre moves along its outward normal by ``amount``, fading out over
    as much again; points near an anchor move less (none at the anchor, all
    beyond :data:`SWELL_START` ``* root`` from it), so the anchors stay and
    the corner's rays turn a little (its angle is measured again).
    Where :func:`swell_ends` moves the ends of the corner's own edges, this
    widens an arm whose far side lies further along an edge (a beak with the
    anchor at its tip), the two sides of it apart.
    """
    from ..core.tiling import swap_offsets

    p = np.asarray(points, float)
    normal, _ = contour_normals(p)
    offsets = swap_offsets(anchors, corners, len(p))
    near = np.min(np.linalg.norm(p[:, None, :] - p[list(anchors)][None, :, :], axis=2), axis=1)
    taper = np.clip(near / (SWELL_START * root), 0.0, 1.0) ** 2
    reach = HINGE_REACH * root
    move = np.zeros(len(p))
    for tile, centre, amount in bulges:
        d = np.linalg.norm((p if tile == 1 else p + offsets) - centre, axis=1)
        fade = np.sin(0.5 * np.pi * np.clip((2.0 * reach - d) / reach, 0.0, 1.0)) ** 2
        move += (amount if tile == 1 else -amount) * fade
    out = p + (move * taper)[:, None] * normal
    out[list(anchors)] = p[list(anchors)]
    return out


def open_corners(points: np.ndarray, anchors, corners: np.ndarray, rotation: str,
                 limits: CornerLimits = CornerLimits()) -> tuple[np.ndarray, CornerReport]:
    """T1 ``points (N, 2)`` with every corner of T1 and T2 at least ``limits``, still exact and deployable.

    Rounds of :func:`spread_rays` at both lattice vertices, :func:`turn_ends`,
    :func:`swell_ends` and :func:`auxfab.design.deployable.enforce_deployable`:
    a corner short of its angle asks for :data:`ANGLE_STEP` more degrees in
    the next round, one short of its hinge neighbourhood (a stalk at the
    anchor, which a wider angle does not widen) for its sides to move apart
    by the shortfall (and, once a round's swell did not widen it, for the tile
    to be pushed out about its hinge disc, :func:`thicken`).  A round whose
    result is not a valid tiling is tried
    with half the changes, then dropped; the round closest to the limits is kept.

    Returns
    -------
    points : (N, 2) float
        T1's contour (``points`` itself when every corner met the limits).
    report : CornerReport
    """
    from ..core.geometry import signed_area

    p0 = np.asarray(points, float)
    short, score = shortfalls(p0, anchors, corners, limits) if limits.active else ({}, 0.0)
    if not short:
        return p0, CornerReport(0.0, True)
    root = float(np.sqrt(abs(signed_area(p0))))
    arc = RAY_ARC * root
    least = {(t, k): np.radians(limits.angle + 1.0) for t in (1, 2) for k in range(4)}
    swell = {(t, k): 0.0 for t in (1, 2) for k in range(4)}
    best, best_short, best_score, turned = p0, short, score, 0.0
    # the corners a swell of their edge ends did not widen (a beak): thickened about their disc as well, and
    # only they, since moving a tile near its hinge narrows the gap its neighbour passes when the patch opens
    stuck: set = set()
    bulge: dict = {}
    centres: dict = {}  # each stuck corner's hinge disc on p0, which every round starts from
    seen = {key: radius for key, (_, radius) in short.items()}
    for _ in range(ROUNDS):
        for key, (angle, radius) in short.items():
            if angle < limits.angle or angle < 45.0:
                least[key] = min(least[key] + np.radians(ANGLE_STEP), np.radians(80.0))
            # a stalk (a wide angle, a thin neighbourhood) is swelled; a needle is opened first (a swell beyond
            # its tip would hang a bulb on it, and a bridge's neck root sits at the tip)
            if radius < limits.radius and angle >= limits.angle + ANGLE_STEP:
                before = seen.get(key, radius)
                if swell[key] > 0.0 and radius - before < STUCK * (limits.radius - before):
                    stuck.add(key)
                swell[key] += SWELL_GAIN * (limits.radius - radius) * root
                if key in stuck:
                    bulge[key] = bulge.get(key, 0.0) + SWELL_GAIN * (limits.radius - radius) * root
            seen[key] = radius
        turns = _turns(ray_angles(p0, anchors, arc), least, rotation)
        centres.update(_disc_centres(p0, anchors, corners, set(bulge) - set(centres), root))
        bulges = [(key[0], centres[key], amount) for key, amount in bulge.items()]
        p = _round(p0, anchors, corners, rotation, (turns, _swells(swell, rotation), bulges, arc, root))
        if p is None:
            seen = {}  # nothing was measured: the next round does not judge the swell
            continue
        short, score = shortfalls(p, anchors, corners, limits)
        if score < best_score:
            best, best_short, best_score, turned = p, short, score, float(np.degrees(np.abs(turns).max()))
        if not short:
            break
    names = tuple(f"T{t} P{k}" for t, k in best_short)
    return best, CornerReport(turned, not best_short, names)


#: How much of a hinge neighbourhood's shortfall each round moves a stalk's sides apart by.
SWELL_GAIN = 1.25
#: A swell that closed less than this share of a corner's shortfall in a round did not widen it: the corner
#: is thickened about its hinge disc from the next round on (:func:`thicken`).
STUCK = 0.25


def _disc_centres(p: np.ndarray, anchors, corners: np.ndarray, keys: set, root: float) -> dict:
    """``{(tile, k): centre (2,)}``: the centre of each corner's hinge neighbourhood (:func:`hinge_disc`) on T1
    ``p (N, 2)`` or its swap, in that tile's coordinates (what :func:`thicken` pushes the tile out about)."""
    from ..core.tiling import t2_contour

    if not keys:
        return {}
    t2 = t2_contour(p, anchors, corners)
    t2_anchors = _t2_anchors(anchors, len(p))
    out = {}
    for tile, k in sorted(keys):
        q, a = (p, anchors) if tile == 1 else (t2, t2_anchors)
        out[(tile, k)] = hinge_disc(q, q[a[k]], HINGE_REACH * root)[0]
    return out


def _t2_anchors(anchors, n: int) -> np.ndarray:
    """T2's anchor indices on :func:`auxfab.core.tiling.t2_contour` of T1 (``n`` points, ``anchors``): where
    the swapped edges meet (T2 edge k is T1 edge k + 2)."""
    lengths = [(anchors[(k + 1) % 4] - anchors[k]) % n for k in range(4)]
    return np.concatenate([[0], np.cumsum([lengths[(k + 2) % 4] for k in range(3)])]).astype(int) % n


def _round(p0: np.ndarray, anchors, corners: np.ndarray, rotation: str, change: tuple) -> np.ndarray | None:
    """One round of :func:`open_corners`: ``p0`` turned and swelled by ``change``, deployable; None when
    neither the change nor half of it gives a valid tiling."""
    from ..core.tiling import tiling_is_valid
    from .deployable import enforce_deployable

    turns, swells, bulges, arc, root = change
    for scale in (1.0, 0.5):
        p = turn_ends(p0, anchors, scale * turns, arc, TURN_REGION * root)
        p = swell_ends(p, anchors, scale * swells, root)
        p = thicken(p, anchors, corners, [(t, c, scale * a) for t, c, a in bulges], root)
        p = enforce_deployable(p, anchors, rotation, corners)[0]
        if tiling_is_valid(p, anchors, corners):
            return p
    return None


#: How readily a ray at its edge's hinge turns, against 1 for the other ray of a corner.  An edge turned
#: about its hinge by a turn that fades along it winds about the hinge, and its two tiles then pass close
#: by each other when the patch opens (a bridged sheet's gaps close); every corner has one ray of each.
HINGED_MOBILITY = 0.1


def _hinged(rotation: str) -> int:
    """Which end of T1's edges is at their hinge: the start (0) turning ccw, the end (1) turning cw."""
    return 0 if rotation == "ccw" else 1


def _swells(swell: dict, rotation: str) -> np.ndarray:
    """Moves ``(4, 2)`` of the edge ends along T1's outward normal for each corner's ``swell``: the corner's
    ray away from its hinge moves out of it by twice the swell (the hinged side stays, for the reason of
    :data:`HINGED_MOBILITY`; T2's corners run along T1's edges the other way)."""
    out = np.zeros((4, 2))
    for vertex in (0, 1):
        for i, corner in enumerate(CORNERS[vertex]):
            amount = swell[corner] * (1.0 if corner[0] == 1 else -1.0)
            for e, end in (RAYS[vertex][i], RAYS[vertex][(i + 1) % 4]):
                if end != _hinged(rotation):
                    out[e, end] += 2.0 * amount
    return out


def _turns(rays: np.ndarray, least: dict, rotation: str) -> np.ndarray:
    """Turns ``(4, 2)`` of the edge ends for the rays ``(4, 2)`` so each corner gets its ``least`` angle,
    mostly by the rays away from their hinges (:data:`HINGED_MOBILITY`)."""
    turns = np.zeros((4, 2))
    for vertex in (0, 1):
        a = np.array([rays[e, end] for e, end in RAYS[vertex]])
        mobility = np.array([HINGED_MOBILITY if end == _hinged(rotation) else 1.0 for _, end in RAYS[vertex]])
        t = spread_rays(a, np.array([least[c] for c in CORNERS[vertex]]), mobility)
        for (e, end), x in zip(RAYS[vertex], t):
            turns[e, end] = x
    return turns


def tile_minima(shapes) -> dict[str, dict]:
    """``{name: TileMinima.to_dict()}`` of each :class:`~auxfab.core.model.Shape` in ``shapes``."""
    return {s.name: measure(s.points, s.anchors).to_dict() for s in shapes}


#: A tile that an erosion by this much (times sqrt(A)) splits carries a strand: 0.8 mm on a 40 mm cell.
STRAND = 0.02


def limit_warnings(minima: dict, limits: CornerLimits) -> list[str]:
    """One line per tile corner of ``minima`` (from :func:`tile_minima`) short of ``limits``, and one per
    tile with a strand (split by an erosion under :data:`STRAND`)."""
    lines = []
    for name, m in minima.items():
        if m["split_erosion"] < STRAND:
            lines.append(f"tile {name} has a strand or isthmus: an erosion by {m['split_erosion']:.3f} sqrt(A) "
                         f"splits it (under {STRAND:g} sqrt(A), {2 * STRAND * 40:.1f} mm wide on a 40 mm cell); "
                         f"the parts may break there")
        for k, (angle, radius) in enumerate(zip(m["corner_angle_deg"], m["hinge_radius"])):
            if angle < limits.angle - 1e-6 or radius < limits.radius - 1e-9:
                lines.append(f"tile {name} at anchor P{k}: interior angle {angle:.1f} deg, hinge neighbourhood "
                             f"{radius:.3f} sqrt(A), short of the least {limits.angle:g} deg and {limits.radius:g} "
                             f"sqrt(A) (a ring seat or bridge root there may be thin; the optimizer could not open "
                             f"it further without breaking the tiling)")
    return lines

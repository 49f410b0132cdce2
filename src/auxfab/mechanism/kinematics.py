"""Deployment kinematics: deployed patches, exact collisions, the free angle.

A tessellation deploys as a rotating-unit mechanism (``docs/geometry.md``): T1
turns by ``+theta`` and T2 by ``-theta`` (for rotation ``"ccw"``) about the
hinges at the corners of their anchor frames.  This module checks the motion
exactly, with polygon booleans:

* :func:`deployed_patch` places every tile of an ``R x C`` patch;
* :func:`collisions` intersects every pair of tiles whose bounding boxes meet
  (shapely's STRtree, so the cost grows linearly with the patch) and keeps the
  overlaps larger than ``1e-6`` of a tile's area;
* :func:`max_free_angle` finds the largest ``theta`` up to which nothing
  collides (sweep, then bisection) and the limiting pair of tiles, with the
  kind of the collision after the paper's Figure 9;
* :func:`paper_inequality` is the paper's fast test
  ``len(C1 p1) + len(C3 p2) < |C1 C3|`` along the diagonals of every hole;

The stage that edits shapes when they collide is :func:`auxfab.design.repair.repair`.

Collision kinds (paper Fig. 9).  Every hole of the deployed patch is bounded
by four edges of four tiles and has a hinge at each corner.

``"adjacent"``
    the two copies of one shared edge, turning about their common hinge
    (what CDD measures);
``"non-adjacent"``
    two hinged neighbours collide with edges other than their shared one
    (the "other side of neighbouring edges");
``"opposite"``
    two tiles that share no hinge (diagonal cells: opposite sides of a hole);
``"distant"``
    tiles further apart (only huge protrusions reach there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.errors import NotDeployable
from ..core.geometry import rotation_matrix
from ..core.model import Tessellation
from ..core.tiling import (
    Hinge,
    Placement,
    dual_error,
    hinges,
    neighbour,
    placements,
)

# the auxetic range is a property of the lattice's strain rate (auxfab.mechanism.poisson); importable from here too
from .poisson import AuxeticRange, area_ratio, auxetic_range, poisson_ratio

if TYPE_CHECKING:
    from ..core.records import DeploySummary

__all__ = [
    "REL_AREA",
    "Patch",
    "Collision",
    "FreeAngle",
    "deployed_patch",
    "hinge_gap",
    "collisions",
    "collides",
    "max_free_angle",
    "collision_kind",
    "paper_inequality",
    "inequality_free_angle",
    "require_exact_dual",
    "DeployedPolygons",
    "deploy_summary",
    "AuxeticRange",
    "auxetic_range",
]

#: An overlap counts when its area exceeds this fraction of a tile's area.
REL_AREA = 1e-6
#: Relative tolerance of :func:`require_exact_dual`.
DUAL_TOL = 1e-6


# -- the deployed patch -------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Patch:
    """An ``rows x cols`` patch deployed at per-tile angle ``theta``.

    Attributes
    ----------
    theta : float
        Per-tile rotation in radians (neighbours differ by ``2 theta``).
    rotation : {"ccw", "cw"}
        Direction in which T1 turns.
    placements : tuple of Placement
        Row-major, see :func:`auxfab.core.tiling.placements`.
    polygons : (T, N_k, 2) list of float arrays
        Placed contours, one per tile, in the order of ``placements``.
    """

    rows: int
    cols: int
    theta: float
    rotation: str
    placements: tuple[Placement, ...]
    polygons: tuple[np.ndarray, ...]

    def index(self, cell: tuple[int, int]) -> int:
        """Position of ``cell = (row, col)`` in :attr:`placements`."""
        r, c = cell
        return r * self.cols + c


def deployed_patch(tess: Tessellation, rows: int, cols: int, theta: float, rotation: str | None = None) -> Patch:
    """Place every tile of an ``rows x cols`` patch at per-tile angle ``theta`` (radians).

    ``rotation`` overrides the tessellation's direction (``"ccw"``: T1 turns
    CCW, T2 CW; ``"cw"``: the reverse).  Every hinge stays connected, see
    :func:`hinge_gap`.
    """
    if rotation is not None and rotation != tess.rotation:
        tess = tess.replace(rotation=rotation)
    pls = placements(tess, rows, cols, theta)
    shapes = (tess.t1.points, tess.t2.points)
    polys = tuple(p.apply(shapes[p.kind]) for p in pls)
    return Patch(rows, cols, float(theta), tess.rotation, tuple(pls), polys)


def hinge_gap(tess: Tessellation, rows: int, cols: int, theta: float, rotation: str | None = None) -> float:
    """Largest distance between the two images of a hinge point in the deployed patch.

    0 (to rounding) when every hinge stays connected.
    """
    if rotation is not None and rotation != tess.rotation:
        tess = tess.replace(rotation=rotation)
    pl = {(p.row, p.col): p for p in placements(tess, rows, cols, theta)}
    worst = 0.0
    for h in hinges(tess, rows, cols):
        xa, xb = _hinge_image(tess, pl[h.a], h.point), _hinge_image(tess, pl[h.b], h.point)
        worst = max(worst, float(np.hypot(*(xa - xb))))
    return worst


def _cell_corner(tess: Tessellation, r: int, c: int) -> np.ndarray:
    return tess.t1.anchor_points[0] + c * np.asarray(tess.u) + r * np.asarray(tess.v)


def _hinge_image(tess: Tessellation, pl: Placement, point) -> np.ndarray:
    """``(2,)`` where tile ``pl`` carries the hinge at closed position ``point`` in the deployed patch."""
    # the hinge in the tile's own coordinates: closed position minus the cell corner, plus the tile's P0
    local = np.asarray(point) - _cell_corner(tess, pl.row, pl.col) + np.asarray(pl.origin)
    return pl.apply(local[None])[0]


# -- exact collisions ---------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Collision:
    """Two tiles of a deployed patch that overlap.

    Attributes
    ----------
    cells : ((row, col), (row, col))
    edges : (int, int)
        The edge of each tile that lies most inside the other tile.
    kind : {"adjacent", "non-adjacent", "opposite", "distant"}
    area : float
        Overlap area.
    theta : float
        Per-tile angle (radians) at which it was found.
    region : shapely geometry
        The overlap, in patch coordinates.
    """

    cells: tuple[tuple[int, int], tuple[int, int]]
    edges: tuple[int, int]
    kind: str
    area: float
    theta: float
    region: Any = field(repr=False, default=None)

    def to_dict(self) -> dict:
        return {"cells": [list(self.cells[0]), list(self.cells[1])], "edges": list(self.edges),
                "kind": self.kind, "angle_deg": round(math.degrees(self.theta), 4), "area": self.area}


def collision_kind(a: tuple[int, int], b: tuple[int, int], edge_a: int, edge_b: int) -> str:
    """Kind of a collision between cells ``a`` and ``b`` through edges ``edge_a``/``edge_b``.

    >>> collision_kind((0, 0), (0, 1), 1, 3), collision_kind((0, 0), (1, 0), 1, 1)
    ('adjacent', 'non-adjacent')
    >>> collision_kind((0, 0), (1, 1), 1, 3)
    'opposite'
    """
    dr, dc = b[0] - a[0], b[1] - a[1]
    if abs(dr) + abs(dc) == 1:
        k = next(k for k in range(4) if neighbour(*a, k) == tuple(b))
        return "adjacent" if (edge_a == k and edge_b == (k + 2) % 4) else "non-adjacent"
    if abs(dr) == 1 and abs(dc) == 1:
        return "opposite"
    return "distant"


class DeployedPolygons:
    """The tiles of an ``rows x cols`` patch deployed to ``theta``, as shapely polygons.

    Built fast: all tiles of a kind share a rotation.  Not to be confused with
    :class:`auxfab.fab.joints.patch.PatchGeometry`, the closed patch in mm with its
    hinges that the joint builders use.

    Attributes
    ----------
    pls : list of Placement
        Placement of every tile.
    polys : (R*C,) object
        shapely Polygons, deployed.
    coords : list of (N, 2) float
        Their vertices.
    min_area : float
        The smaller tile area.
    """

    def __init__(self, tess: Tessellation, rows: int, cols: int, theta: float):
        import shapely

        self.tess, self.rows, self.cols, self.theta = tess, rows, cols, theta
        self.pls = placements(tess, rows, cols, theta)
        shapes = (tess.t1.points, tess.t2.points)
        polys = np.empty(len(self.pls), dtype=object)
        self.coords: list[np.ndarray] = [None] * len(self.pls)  # type: ignore[list-item]
        for kind in (0, 1):
            idx = [i for i, p in enumerate(self.pls) if p.kind == kind]
            if not idx:
                continue
            p0 = self.pls[idx[0]]
            local = (shapes[kind] - np.asarray(p0.origin)) @ rotation_matrix(p0.angle).T
            offs = np.array([self.pls[i].offset for i in idx])
            xy = local[None] + offs[:, None, :]
            polys[idx] = shapely.polygons(xy)
            for j, i in enumerate(idx):
                self.coords[i] = xy[j]
        self.polys = polys
        self.min_area = min(tess.t1.area, tess.t2.area)

    def overlapping_pairs(self, rel_area: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Index pairs ``(i, j)`` (i < j) whose overlap exceeds ``rel_area`` of a tile's area."""
        import shapely

        tree = shapely.STRtree(self.polys)
        i, j = tree.query(self.polys)
        keep = i < j
        i, j = i[keep], j[keep]
        if len(i) == 0:
            empty = np.zeros(0, int)
            return empty, empty, np.zeros(0), np.zeros(0, dtype=object)
        inter = shapely.intersection(self.polys[i], self.polys[j])
        area = shapely.area(inter)
        hit = area > rel_area * self.min_area
        return i[hit], j[hit], area[hit], inter[hit]

    def edge_inside(self, i: int, j: int) -> int:
        """The edge of tile ``i`` with the longest part inside tile ``j``."""
        import shapely

        shape = self.tess.shapes[self.pls[i].kind]
        lines = [shapely.LineString(self.coords[i][shape.edge_indices(k)]) for k in range(4)]
        lengths = shapely.length(shapely.intersection(np.array(lines, dtype=object), self.polys[j]))
        return int(np.argmax(lengths))

    def collision(self, i: int, j: int, area: float, region) -> Collision:
        a, b = self.pls[i], self.pls[j]
        ea, eb = self.edge_inside(i, j), self.edge_inside(j, i)
        ca, cb = (a.row, a.col), (b.row, b.col)
        return Collision((ca, cb), (ea, eb), collision_kind(ca, cb, ea, eb), float(area), self.theta, region)


def collisions(tess: Tessellation, rows: int = 4, cols: int = 4, theta: float = 0.0, *,
               rel_area: float = REL_AREA) -> list[Collision]:
    """Every overlapping pair of tiles of the deployed patch, largest overlap first.

    Parameters
    ----------
    tess : Tessellation
    rows, cols : int
        Patch size.
    theta : float
        Per-tile angle in radians.
    rel_area : float
        An overlap counts when its area exceeds ``rel_area`` times the smaller
        tile's area.

    Returns
    -------
    list of Collision
    """
    g = DeployedPolygons(tess, rows, cols, theta)
    i, j, area, inter = g.overlapping_pairs(rel_area)
    out = [g.collision(int(a), int(b), float(s), r) for a, b, s, r in zip(i, j, area, inter)]
    return sorted(out, key=lambda c: (-c.area, c.cells))


def collides(tess: Tessellation, rows: int = 4, cols: int = 4, theta: float = 0.0, *,
             rel_area: float = REL_AREA) -> bool:
    """True when any two tiles of the patch deployed at ``theta`` overlap."""
    return len(DeployedPolygons(tess, rows, cols, theta).overlapping_pairs(rel_area)[0]) > 0


def _limit(tess: Tessellation, rows: int, cols: int, theta: float, rel_area: float) -> Collision:
    g = DeployedPolygons(tess, rows, cols, theta)
    i, j, area, inter = g.overlapping_pairs(rel_area)
    # periodic copies overlap equally: among the largest, report the lowest cells
    big = np.flatnonzero(area >= 0.5 * area.max())
    k = min(big, key=lambda t: (g.pls[i[t]].row, g.pls[i[t]].col, g.pls[j[t]].row, g.pls[j[t]].col))
    return g.collision(int(i[k]), int(j[k]), float(area[k]), inter[k])


@dataclass(frozen=True, eq=False)
class FreeAngle:
    """Result of :func:`max_free_angle`.

    Attributes
    ----------
    angle : float
        Largest per-tile angle (radians) up to which no tiles collide;
        ``max_angle`` when nothing collides.
    max_angle : float
        The searched range ``[0, max_angle]``.
    limit : Collision or None
        The first collision (just above ``angle``), None when free.
    evaluations : int
        Number of patch collision checks made.
    """

    angle: float
    max_angle: float
    limit: Collision | None
    evaluations: int

    @property
    def angle_deg(self) -> float:
        return math.degrees(self.angle)

    @property
    def free(self) -> bool:
        """True when nothing collides in the whole range."""
        return self.limit is None


def max_free_angle(tess: Tessellation, rows: int = 4, cols: int = 4, max_angle_deg: float = 45.0, *,
                   step_deg: float = 0.5, tol_deg: float = 0.05, rel_area: float = REL_AREA) -> FreeAngle:
    """Largest collision-free per-tile angle over ``[0, max_angle_deg]``.

    A sweep with ``step_deg`` finds the first colliding sample; bisection then
    narrows the free/colliding boundary to ``tol_deg``.  The returned angle is
    the last collision-free one (conservative by at most ``tol_deg``).

    Parameters
    ----------
    tess : Tessellation
    rows, cols : int
        Patch size (4 x 4 holds every kind of tile pair).
    max_angle_deg : float
        End of the searched range, degrees.
    step_deg, tol_deg : float
        Sweep step and bisection tolerance, degrees.
    rel_area : float
        See :func:`collisions`.

    Returns
    -------
    FreeAngle
    """
    if not (0.0 < max_angle_deg <= 180.0):
        raise NotDeployable(f"--max-angle {max_angle_deg:g} is out of range; use a per-tile angle in (0, 180] degrees")
    top = math.radians(max_angle_deg)
    n = max(1, int(math.ceil(max_angle_deg / step_deg)))
    samples = np.linspace(0.0, top, n + 1)
    evals = 0
    lo = hi = None
    for k, t in enumerate(samples):
        evals += 1
        if collides(tess, rows, cols, float(t), rel_area=rel_area):
            hi = float(t)
            lo = float(samples[k - 1]) if k > 0 else None
            break
    if hi is None:
        return FreeAngle(top, top, None, evals)
    if lo is None:  # overlapping already when closed
        return FreeAngle(0.0, top, _limit(tess, rows, cols, 0.0, rel_area), evals)
    tol = math.radians(tol_deg)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        evals += 1
        if collides(tess, rows, cols, mid, rel_area=rel_area):
            hi = mid
        else:
            lo = mid
    return FreeAngle(lo, top, _limit(tess, rows, cols, hi, rel_area), evals)


# -- the paper's inequality ---------------------------------------------------

def _holes(tess: Tessellation, rows: int, cols: int) -> list[tuple[Hinge, Hinge]]:
    """The two diagonals of every hole: pairs of hinges at opposite hole corners.

    The hole at the shared corner of cells ``(r, c), (r, c+1), (r+1, c),
    (r+1, c+1)`` has a hinge on each of the four shared edges between them;
    the hinges of the two vertical shared edges are opposite corners, and so
    are those of the two horizontal ones.
    """
    hs = {(h.a, h.b): h for h in hinges(tess, rows, cols)}
    out = []
    for r in range(rows - 1):
        for c in range(cols - 1):
            vert = (hs[((r, c), (r, c + 1))], hs[((r + 1, c), (r + 1, c + 1))])
            horz = (hs[((r, c), (r + 1, c))], hs[((r, c + 1), (r + 1, c + 1))])
            out.extend([vert, horz])
    return out


def paper_inequality(tess: Tessellation, rows: int = 4, cols: int = 4, theta: float = 0.0) -> list[dict]:
    """The paper's test for non-adjacent and opposite edges at angle ``theta``.

    For every hole and each of its two diagonals ``C1 C3`` (hinges at
    opposite hole corners), ``p1`` is the farthest point of the segment
    ``C1 C3`` covered by the two tiles hinged at ``C1`` and ``p2`` likewise
    from ``C3``.  The paper expects ``|C1 p1| + |C3 p2| < |C1 C3|``
    (``= 2 a cos(theta)`` for squares of side ``a``); a violation means the
    tiles on the two sides reach past each other along the diagonal.

    It only looks along the diagonals, so it misses collisions elsewhere in
    the hole, and a violation is not always an overlap (the covered parts of
    the line need not meet).  It is a fast pre-check, not a proof; use
    :func:`collisions` for the exact answer.

    Returns
    -------
    list of dict
        The violated diagonals: ``cells`` (the tiles at ``C1`` and at ``C3``),
        ``reach`` (``|C1 p1|``, ``|C3 p2|``) and ``length`` ``|C1 C3|``.
    """
    import shapely

    g = DeployedPolygons(tess, rows, cols, theta)
    at = {(p.row, p.col): i for i, p in enumerate(g.pls)}
    out = []
    for h1, h3 in _holes(tess, rows, cols):
        c1, c3 = (_hinge_image(tess, g.pls[at[h.a]], h.point) for h in (h1, h3))
        length = float(np.hypot(*(c3 - c1)))
        seg = shapely.LineString([c1, c3])
        reach = []
        for h, c in ((h1, c1), (h3, c3)):
            best = 0.0
            for cell in (h.a, h.b):
                part = shapely.intersection(seg, g.polys[at[cell]])
                if part.is_empty:
                    continue
                xy = shapely.get_coordinates(part)
                best = max(best, float(np.hypot(*(xy - c).T).max()))
            reach.append(best)
        if reach[0] + reach[1] >= length * (1.0 - 1e-9) and length > 0:
            out.append({"cells": [[list(h1.a), list(h1.b)], [list(h3.a), list(h3.b)]],
                        "reach": reach, "length": length})
    return out


def inequality_free_angle(tess: Tessellation, rows: int = 4, cols: int = 4, max_angle_deg: float = 45.0,
                          step_deg: float = 0.5) -> float:
    """First sampled angle (radians) at which :func:`paper_inequality` is violated.

    ``max_angle`` when it holds on the whole sweep.  Angles below 0.5 degrees
    are skipped: at 0 every diagonal has length 0 or lies along closed edges.
    """
    for t in np.arange(step_deg, max_angle_deg + 1e-9, step_deg):
        if paper_inequality(tess, rows, cols, math.radians(float(t))):
            return math.radians(float(t))
    return math.radians(max_angle_deg)


# -- input checks -------------------------------------------------------------

def require_exact_dual(tess: Tessellation) -> None:
    """Raise :class:`NotDeployable` unless T1/T2 are an exact dual pair on a parallelogram frame.

    The kinematics (hinges, placements, collisions) are only meaningful when
    T2 is T1's edge swap and the frame closes; drawings straight from the
    user are not, and must go through ``auxfab optimize`` first.
    """
    p = tess.t1.anchor_points
    u, v = p[1] - p[0], p[3] - p[0]
    scale = max(float(np.hypot(*u)), float(np.hypot(*v)), 1e-300)
    closure = float(np.hypot(*(p[2] - p[1] - v)))
    if closure > DUAL_TOL * scale:
        raise NotDeployable(
            f"T1's anchor frame is not a parallelogram (off by {closure:.3g} {tess.units}); "
            "run `auxfab optimize` first to fit the frame and make T1/T2 exact duals")
    if tess.frame is not None:
        off = max(float(np.hypot(*(np.asarray(tess.frame.u) - u))), float(np.hypot(*(np.asarray(tess.frame.v) - v))))
        if off > DUAL_TOL * scale:
            raise NotDeployable(
                f"the tessellation's frame differs from T1's anchor frame by {off:.3g} {tess.units}; "
                "run `auxfab optimize` first")
    err = dual_error(tess.t1, tess.t2)
    if not err <= DUAL_TOL * scale:
        what = "different point counts per edge" if math.isinf(err) else f"dual error {err:.3g} {tess.units}"
        raise NotDeployable(
            f"T1 and T2 are not an exact dual pair ({what}); "
            "run `auxfab optimize` first to make T2 the edge swap of T1")


# -- the deploy document ------------------------------------------------------

def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def deploy_summary(tess: Tessellation, rows: int = 4, cols: int = 4, max_angle_deg: float = 45.0,
                   free: FreeAngle | None = None) -> dict:
    """The JSON document of ``auxfab deploy``.

    Keys: ``grid`` ``[rows, cols]``, ``rotation``, ``max_free_angle_deg``,
    ``auxetic_range_deg`` (``start_deg``, ``end_deg`` of :func:`auxetic_range`;
    null when no angle is auxetic),
    ``limit`` (``cells``, ``kind``, ``edges``, ``angle_deg``; null when free
    up to ``max_angle_deg``), ``poisson`` (``angle_deg``, ``nu_xy``,
    ``nu_yx`` every degree from 1 up to the free angle) and ``area_ratio``
    (``angle_deg``, ``ratio`` deployed/closed at the same angles).
    Non-finite ratios (where a strain rate vanishes) are null.
    """
    require_exact_dual(tess)
    if free is None:
        free = max_free_angle(tess, rows, cols, max_angle_deg)
    limit = None
    if free.limit is not None:
        limit = {"cells": [list(free.limit.cells[0]), list(free.limit.cells[1])], "kind": free.limit.kind,
                 "edges": list(free.limit.edges), "angle_deg": round(math.degrees(free.limit.theta), 4)}
    angles = [float(d) for d in range(1, int(math.floor(free.angle_deg + 1e-9)) + 1)]
    pois, areas = [], []
    for d in angles:
        nxy, nyx = poisson_ratio(tess, math.radians(d))
        pois.append({"angle_deg": d, "nu_xy": _finite(nxy), "nu_yx": _finite(nyx)})
        areas.append({"angle_deg": d, "ratio": _finite(area_ratio(tess, math.radians(d)))})
    aux = auxetic_range(tess, max_angle_deg).to_dict()
    return {"grid": [rows, cols], "rotation": tess.rotation, "max_free_angle_deg": round(free.angle_deg, 4),
            "auxetic_range_deg": aux, "limit": limit, "poisson": pois, "area_ratio": areas}


def deploy(tess: Tessellation, grid: tuple[int, int] = (4, 4), max_angle_deg: float = 45.0) -> DeploySummary:
    """The deploy analysis of an ``R x C`` patch as a typed record (``auxfab.deploy``).

    The free angle and its limiting collision, Poisson's ratio and the area
    ratio every degree up to it (see :func:`deploy_summary`).

    >>> from auxfab.design.optimization import optimize
    >>> from auxfab.core.examples import example
    >>> summary = deploy(optimize(example()), grid=(3, 3))
    >>> 0 < summary.max_free_angle_deg <= 45.0
    True
    """
    from ..core.records import DeploySummary

    rows, cols = grid
    return DeploySummary.from_dict(deploy_summary(tess, rows, cols, max_angle_deg))

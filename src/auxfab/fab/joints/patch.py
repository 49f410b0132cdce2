"""Patch geometry shared by the joint builders: tiles, hinges and their motion.

A :class:`PatchGeometry` holds an exact dual tessellation in millimetres and
a patch size; it answers where every tile and hinge is at a deployed angle.
Angles are the per-tile rotation ``theta`` in radians (neighbours turn by
``2 theta`` relative to each other).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ...core.errors import FabricationError, InvalidTessellation
from ...core.model import Tessellation
from ...core.tiling import cell_kind, dual_error, hinges, lattice_vectors, placement_matrices

__all__ = ["HingeInfo", "PatchGeometry", "interval_where", "longest_arc", "corner_width"]


@dataclass(frozen=True)
class HingeInfo:
    """A hinge seen from its two tiles.

    ``t1``/``t2`` are cell indices (row-major) of the T1 and T2 tile;
    ``p1``/``p2`` the hinge point ``(2,)`` in each tile's own coordinates.
    """

    index: int
    t1: int
    t2: int
    p1: tuple[float, float]
    p2: tuple[float, float]


class PatchGeometry:
    """Tiles and hinges of an ``rows x cols`` patch of a tessellation in mm.

    Parameters
    ----------
    tess : Tessellation
        Exact dual tessellation (T2 is the edge swap of T1) with a
        parallelogram frame, in millimetres.
    rows, cols : int
    """

    def __init__(self, tess: Tessellation, rows: int, cols: int):
        if rows < 1 or cols < 1 or rows * cols < 2:
            raise FabricationError(f"patch {rows}x{cols} has no hinge; use a grid of at least 1x2")
        p = tess.t1.anchor_points
        u, v = p[1] - p[0], p[3] - p[0]
        scale = float(max(np.hypot(*u), np.hypot(*v)))
        if not np.allclose(p[2], p[0] + u + v, atol=1e-6 * scale):
            raise InvalidTessellation("the anchor frame of T1 is not a parallelogram; optimize the tessellation first")
        err = dual_error(tess.t1, tess.t2)
        if not err <= 1e-6 * scale:
            raise InvalidTessellation(f"T2 is not the exact edge swap of T1 (off by {err:.3g}); "
                                      "optimize the tessellation first")
        self.tess = tess
        self.rows, self.cols = int(rows), int(cols)
        self.cells = [(r, c, cell_kind(r, c)) for r in range(rows) for c in range(cols)]
        self.shapes = (tess.t1, tess.t2)
        self.origins = (tess.t1.anchor_points[0].copy(), tess.t2.anchor_points[0].copy())
        idx = {(r, c): i for i, (r, c, _) in enumerate(self.cells)}
        self.hinge_list: list[HingeInfo] = []
        for k, h in enumerate(hinges(tess, rows, cols)):
            ia, ib = idx[h.a], idx[h.b]
            ka = self.cells[ia][2]
            xa, ya = map(float, self.shapes[ka].anchor_points[h.corner_a])
            xb, yb = map(float, self.shapes[1 - ka].anchor_points[h.corner_b])
            pa, pb = (xa, ya), (xb, yb)
            if ka == 0:
                self.hinge_list.append(HingeInfo(k, ia, ib, pa, pb))
            else:
                self.hinge_list.append(HingeInfo(k, ib, ia, pb, pa))
        self.u, self.v = u, v

    # -- motion -------------------------------------------------------------
    def matrices(self, theta: float) -> np.ndarray:
        """``(n_cells, 3, 3)`` tile-to-patch transforms at angle ``theta``."""
        return placement_matrices(self.tess, self.rows, self.cols, float(theta))

    def hinge_points(self, theta: float, mats: np.ndarray | None = None) -> np.ndarray:
        """``(n_hinges, 2)`` deployed hinge positions at ``theta``."""
        m = self.matrices(theta) if mats is None else mats
        pts = np.array([h.p1 for h in self.hinge_list])
        t1 = np.array([h.t1 for h in self.hinge_list])
        return np.einsum("nij,nj->ni", m[t1, :2, :2], pts) + m[t1, :2, 2]

    def tile_hinges(self, cell: int) -> list[tuple[HingeInfo, tuple[float, float]]]:
        """The hinges of one tile with the hinge point in that tile's coordinates."""
        out = []
        for h in self.hinge_list:
            if h.t1 == cell:
                out.append((h, h.p1))
            elif h.t2 == cell:
                out.append((h, h.p2))
        return out

    @cached_property
    def polygons(self):
        """Shapely polygons of T1 and T2 in their own coordinates."""
        import shapely

        return tuple(shapely.Polygon(s.points) for s in self.shapes)

    @property
    def shortest_side(self) -> float:
        """Shortest side of the anchor frame (mm)."""
        return float(min(np.hypot(*self.u), np.hypot(*self.v)))

    def open_angle(self, limit: float = np.deg2rad(89.0)) -> float:
        """Per-tile angle (rad) of the fully open state: the largest lattice cell area."""
        th = np.linspace(0.0, limit, 357)
        area = np.array([abs(np.linalg.det(lattice_vectors(self.tess, t))) for t in th])
        i = int(np.argmax(area))
        lo, hi = th[max(i - 1, 0)], th[min(i + 1, len(th) - 1)]
        for _ in range(40):  # golden-free ternary search on a unimodal neighbourhood
            a, b = lo + (hi - lo) / 3, hi - (hi - lo) / 3
            if abs(np.linalg.det(lattice_vectors(self.tess, a))) < abs(np.linalg.det(lattice_vectors(self.tess, b))):
                lo = a
            else:
                hi = b
        return float(0.5 * (lo + hi))

    def placed_polygons(self, theta: float, polys_by_cell=None):
        """Shapely polygons of every tile placed at ``theta`` (tile polygons by default)."""
        from shapely import affinity

        mats = self.matrices(theta)
        out = []
        for i, (_, _, k) in enumerate(self.cells):
            poly = self.polygons[k] if polys_by_cell is None else polys_by_cell[i]
            m = mats[i]
            out.append(affinity.affine_transform(poly, [m[0, 0], m[0, 1], m[1, 0], m[1, 1], m[0, 2], m[1, 2]]))
        return out

    def window(self, size: int = 4) -> PatchGeometry:
        """The ``min(rows, size) x min(cols, size)`` corner of this patch: same tessellation, same hinges' kinds.

        The patch is a lattice of period 2 (T1/T2 alternate), and two tiles or
        two hinges can only meet within ``reach = 2`` cells.  A 4 x 4 window
        therefore holds every kind of pair a larger patch holds, boundary
        pairs included, so a check over pairs (tile bodies, ring clearances)
        on the window equals the check on the whole patch.
        """
        if self.rows <= size and self.cols <= size:
            return self
        return PatchGeometry(self.tess, min(self.rows, size), min(self.cols, size))

    def nearby_pairs(self, reach: int = 2) -> list[tuple[int, int]]:
        """Cell index pairs ``i < j`` at most ``reach`` rows and columns apart."""
        out = []
        for i, (ri, ci, _) in enumerate(self.cells):
            for j in range(i + 1, len(self.cells)):
                rj, cj, _ = self.cells[j]
                if abs(ri - rj) <= reach and abs(ci - cj) <= reach:
                    out.append((i, j))
        return out

    def body_collision_angle(self, limit: float, step: float = np.deg2rad(0.5), tol_mm2: float = 1e-4) -> float:
        """First angle in ``(0, limit]`` where plain tile bodies overlap (``limit`` if none).

        The tiles are flat polygons: this is the deployability of the
        tessellation itself, before any joint is added.
        """
        import shapely

        geom = self.window()  # every kind of tile pair (see window)
        pairs = geom.nearby_pairs()

        def overlap(theta: float) -> bool:
            polys = geom.placed_polygons(theta)
            a = np.array([polys[i] for i, _ in pairs], dtype=object)
            b = np.array([polys[j] for _, j in pairs], dtype=object)
            hit = shapely.intersects(a, b)
            if not hit.any():
                return False
            return bool((shapely.area(shapely.intersection(a[hit], b[hit])) > tol_mm2).any())

        prev = 0.0
        for t in np.arange(step, limit + 1e-12, step):
            if overlap(t):
                lo, hi = prev, t
                for _ in range(20):
                    mid = 0.5 * (lo + hi)
                    lo, hi = (lo, mid) if overlap(mid) else (mid, hi)
                return lo
            prev = t
        return float(limit)


def longest_arc(poly, centre, radius: float, quad: int):
    """The longest arc (shapely LineString) of the circle of ``radius`` about ``centre`` inside ``poly``, or None.

    The circle is a polygon of ``4 quad`` segments.
    """
    import shapely

    ring = shapely.Point(centre).buffer(radius, quad_segs=quad).exterior
    inside = ring.intersection(poly)
    pieces = [g for g in getattr(inside, "geoms", [inside]) if g.geom_type == "LineString" and g.length > 0]
    return max(pieces, key=lambda g: g.length) if pieces else None


def corner_width(poly, centre, radii, quad: int) -> float:
    """Width (mm) of a tile corner about ``centre``: the shortest of the longest arcs inside ``poly`` at ``radii``.

    0 when a circle misses ``poly``.
    """
    arcs = [longest_arc(poly, centre, float(r), quad) for r in radii]
    return float(min(0.0 if a is None else a.length for a in arcs))


def interval_where(ok, lo: float, hi: float, step: float, tol: float = 1e-5) -> tuple[float, float] | None:
    """The first interval ``[a, b]`` inside ``[lo, hi]`` on which ``ok(theta)`` holds.

    Sampled every ``step`` and refined by bisection to ``tol``; ``None`` when
    ``ok`` never holds.
    """
    ts = np.append(np.arange(lo, hi, step), hi)
    flags = [bool(ok(t)) for t in ts]
    if not any(flags):
        return None
    i = flags.index(True)
    a = ts[i]
    if i > 0:
        x, y = ts[i - 1], ts[i]
        while y - x > tol:
            m = 0.5 * (x + y)
            x, y = (m, y) if not ok(m) else (x, m)
        a = y
    j = i
    while j + 1 < len(ts) and flags[j + 1]:
        j += 1
    b = ts[j]
    if j + 1 < len(ts):
        x, y = ts[j], ts[j + 1]
        while y - x > tol:
            m = 0.5 * (x + y)
            x, y = (m, y) if ok(m) else (x, m)
        b = x
    return float(a), float(b)

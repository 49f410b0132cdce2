"""Designed dual pairs whose tiles collide in known ways (the kinematics and repair tests, the CLI's deploy tests).

Each is an exact dual tessellation with Gaussian bumps on chosen edges of T1 (:func:`designed`); the
collision each makes is named in its docstring.  :func:`naive_collides` is an independent collision
test (every pair of tiles, no spatial index) to compare the library's against.
"""

from __future__ import annotations

import numpy as np
import shapely

from auxfab.core.examples import edge_curve
from auxfab.core.geometry import resample_polyline
from auxfab.core.model import Shape
from auxfab.core.tiling import dual_tessellation, placements


def designed(bumps: dict, u=(1.0, 0.0), v=(0.0, 1.0), per_edge: int = 25, rotation: str = "ccw"):
    """An exact dual pair whose T1 edge ``k`` carries Gaussian ``bumps[k]`` (see ``edge_curve``)."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    c = np.array([[0.0, 0.0], u, u + v, v])
    edges = [resample_polyline(edge_curve(c[k], c[(k + 1) % 4], bumps.get(k, [])), per_edge + 1) for k in range(4)]
    return dual_tessellation(Shape.from_edges(edges, "T1"), rotation=rotation)


def non_adjacent_design(**kw):
    """Bumps near corner P2 on T1's edge 1 and near P0 on edge 3, both toward +x.

    In the patch, tile (0, 0)'s edge 1 and tile (1, 0)'s edge 1 (a copy of T1's
    edge 3) both reach into the hole at their common hinge: a collision of
    hinged neighbours through edges other than their shared one.
    """
    return designed({1: [(-0.25, 0.9, 0.05)], 3: [(0.25, 0.9, 0.05)]}, **kw)


def opposite_design(**kw):
    """Outward bumps near the far ends of T1's edges 1 and 3: they meet across a hole."""
    return designed({1: [(-0.35, 0.9, 0.05)], 3: [(-0.35, 0.9, 0.05)]}, **kw)


def naive_collides(tess, rows, cols, theta, rel=1e-6):
    """Every pair of tiles, no spatial index: an independent collision test."""
    pls = placements(tess, rows, cols, theta)
    polys = [shapely.Polygon(p.apply(tess.shapes[p.kind].points)) for p in pls]
    limit = rel * min(tess.t1.area, tess.t2.area)
    for i in range(len(polys)):
        for j in range(i + 1, len(polys)):
            if polys[i].intersection(polys[j]).area > limit:
                return True
    return False


def hooked_design():
    """A hook on T1's edge 1 that turns back toward its hinge P1 (CDD > 0)."""
    c = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    hook = np.array([(1, 0), (1, 0.5), (1.15, 0.6), (1.3, 0.45), (1.35, 0.6), (1.1, 0.75), (1, 0.8), (1, 1)], float)
    edges = [resample_polyline(hook if k == 1 else c[[k, (k + 1) % 4]], 40) for k in range(4)]
    return dual_tessellation(Shape.from_edges(edges, "T1"))

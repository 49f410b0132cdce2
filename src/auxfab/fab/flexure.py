"""Finite-element strain of a bridge neck: linear-elastic plane stress with scikit-fem.

The beam estimate ``w D / (2 L)`` of :mod:`auxfab.fab.joints.bridge` assumes a
straight, uniform neck whose bending centre sits on the hinge.  Real necks
are bent at the hinge, end in tile corners of any shape, and shorten or
stretch when the hinge is off their axis.  This module measures them
instead: the neck and enough of both tile corners to carry the load are
meshed (quadratic triangles) from the outline that is exported, the far part
of one tile is clamped, the far part of the other is turned rigidly about the
hinge by the relative rotation, and the strain field is solved.

Only scikit-fem is imported here (and the ``triangle`` mesher), and only
inside the functions, so ``import auxfab`` stays light.

The solution is linear in the rotation (the rotation is imposed as an
infinitesimal one), so strains scale with it; strains of a few per cent at
rotations of some tens of degrees are what linear elasticity with a
co-rotated frame gives to first order.

A straight neck of length 10 and width 1 turned by 0.2 rad about its middle
bends uniformly: away from its clamped ends it has the beam strain
``w D / (2 L)``.

>>> import shapely
>>> neck = shapely.box(-5.0, -0.5, 5.0, 0.5)
>>> r = neck_strain(neck, clamp=shapely.box(-6, -1, -5, 1), turn=shapely.box(5, -1, 6, 1),
...                 hinge=(0.0, 0.0), rotation=0.2, max_area=0.02)
>>> round(r.peak_in(shapely.box(-4, -1, 4, 1)) / (1.0 * 0.2 / (2 * 10.0)), 1)
1.0
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["NeckStrain", "neck_strain", "neck_strains", "triangulate"]


@dataclass(frozen=True, eq=False)
class NeckStrain:
    """The solved strain field of one neck.

    Attributes
    ----------
    peak : float
        Largest principal strain magnitude over the region (tension or
        compression), at the rotation given.
    at : (2,) float
        Where it occurs (mm).
    compression : float
        Largest compressive principal strain magnitude (for buckling checks).
    nodes : int
        Mesh nodes (vertices) used.
    points : (P, 2) float
        Quadrature points, for plots.
    strain : (P,) float
        Largest principal strain magnitude at each point.
    tensor : (P, 3) float
        ``exx, eyy, exy`` at each point.
    tension : float
        Largest tensile principal strain.
    vertices : (V, 2) float
        The mesh's vertices (for its quality, :meth:`mesh_quality`).
    triangles : (T, 3) int
    """

    peak: float
    at: np.ndarray
    compression: float
    nodes: int
    points: np.ndarray
    strain: np.ndarray
    tensor: np.ndarray
    tension: float
    vertices: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    triangles: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.int64))

    def mesh_quality(self, where: Any) -> tuple[float, float]:
        """``(smallest triangle angle in degrees, median edge length inside where)`` of the mesh.

        >>> import shapely
        >>> r = neck_strain(shapely.box(0, 0, 4, 1), clamp=shapely.box(-1, -1, 0, 2), turn=shapely.box(4, -1, 5, 2),
        ...                 hinge=(2.0, 0.5), rotation=0.1, max_area=0.02)
        >>> angle, edge = r.mesh_quality(shapely.box(1, 0, 3, 1))
        >>> angle >= 20.0, 0.1 < edge < 0.3
        (True, True)
        """
        import shapely

        v, t = self.vertices, self.triangles
        corners = v[t]  # (T, 3, 2)
        sides = corners[:, [1, 2, 0]] - corners  # side k runs from corner k to corner k+1
        lengths = np.hypot(sides[..., 0], sides[..., 1])
        cos = -(sides * np.roll(sides, 1, axis=1)).sum(-1) / (lengths * np.roll(lengths, 1, axis=1))
        angle = float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).min())
        centre = corners.mean(axis=1)
        inside = shapely.contains_xy(where, centre[:, 0], centre[:, 1])
        edge = float(np.median(lengths[inside] if inside.any() else lengths))
        return angle, edge
    def axial(self, where: Any, direction: Any) -> float:
        """Mean normal strain along the unit ``direction`` over the points inside ``where``."""
        import shapely

        d = np.asarray(direction, float) / np.hypot(*direction)
        inside = shapely.contains_xy(where, self.points[:, 0], self.points[:, 1])
        exx, eyy, exy = self.tensor[inside].T
        return float(np.mean(exx * d[0] ** 2 + eyy * d[1] ** 2 + 2 * exy * d[0] * d[1])) if inside.any() else 0.0

    def peak_in(self, where: Any) -> float:
        """The largest principal strain magnitude at the points inside ``where`` (a shapely geometry)."""
        import shapely

        inside = shapely.contains_xy(where, self.points[:, 0], self.points[:, 1])
        return float(self.strain[inside].max()) if inside.any() else 0.0


def triangulate(polygon: Any, max_area: float, min_angle: float = 20.0) -> tuple[np.ndarray, np.ndarray]:
    """A quality triangle mesh of a shapely polygon (holes included).

    ``min_angle`` stays at most 20 degrees: Triangle's refinement is proven to
    end only up to about 20.7 degrees, and outlines have sharper corners.

    Returns
    -------
    vertices : (V, 2) float
    triangles : (T, 3) int
        Counter-clockwise.
    """
    import shapely
    import triangle

    from ..core.geometry import close_cracks

    x0, y0, x1, y1 = polygon.bounds
    # a zero-width slit would make Triangle refine without end (and exhaust memory)
    polygon = close_cracks(polygon, 1e-6 * float(np.hypot(x1 - x0, y1 - y0)))
    polys = list(getattr(polygon, "geoms", [polygon]))
    verts, segs, holes = [], [], []
    n = 0
    for poly in polys:
        for ring in (poly.exterior, *poly.interiors):
            pts = np.asarray(ring.coords, float)[:-1]
            k = len(pts)
            verts.append(pts)
            segs.append(n + np.column_stack([np.arange(k), (np.arange(k) + 1) % k]))
            n += k
        for ring in poly.interiors:
            p = shapely.Polygon(ring).representative_point()
            holes.append((p.x, p.y))
    data: dict[str, Any] = {"vertices": np.vstack(verts), "segments": np.vstack(segs)}
    if holes:
        data["holes"] = np.asarray(holes, float)
    area = np.format_float_positional(float(max_area))  # never an exponent (triangle's switch syntax)
    out = triangle.triangulate(data, f"pq{min_angle:g}a{area}Q")
    v, t = np.asarray(out["vertices"], float), np.asarray(out["triangles"], np.int64)
    e1, e2 = v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]
    cw = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
    t[cw] = t[cw][:, ::-1]
    return v, t


def neck_strain(region: Any, *, clamp: Any, turn: Any, hinge: Any, rotation: float, max_area: float,
                poisson: float = 0.35, shift: Any = (0.0, 0.0)) -> NeckStrain:
    """Solve the plane-stress strain of ``region`` when ``turn`` rotates about ``hinge`` relative to ``clamp``.

    Parameters
    ----------
    region : shapely Polygon
        The neck with enough of both tile corners (mm).
    clamp, turn : shapely geometry
        Nodes of ``region`` within 1e-9 mm of these stay fixed, or move
        rigidly by ``rotation`` about ``hinge``.
    hinge : (2,) float
    rotation : float
        Relative rotation (rad).
    max_area : float
        Largest triangle area (mm²): the mesh size.
    poisson : float
        Poisson's ratio; the strain does not depend on Young's modulus.
    shift : (2,) float
        A rigid translation (mm) of ``turn`` on top of the rotation: the
        second-order part of a finite rotation (the shortening of a neck,
        see :func:`auxfab.fab.joints.neck_check.root_shift`), which an
        infinitesimal rotation leaves out.

    Returns
    -------
    NeckStrain
    """
    return neck_strains(region, clamp=clamp, turn=turn, hinge=hinge, loads=[(rotation, shift)], max_area=max_area,
                        poisson=poisson)[0]


def neck_strains(region: Any, *, clamp: Any, turn: Any, hinge: Any, loads: Any, max_area: float,
                 poisson: float = 0.35) -> list[NeckStrain]:
    """:func:`neck_strain` for several ``(rotation, shift)`` loads on one mesh, assembled and factorized once."""
    import shapely
    from scipy.sparse.linalg import splu
    from skfem import Basis, ElementTriP2, ElementVector, MeshTri, asm
    from skfem.models.elasticity import lame_parameters, linear_elasticity

    v, t = triangulate(region, max_area)
    mesh = MeshTri(v.T.copy(), t.T.copy())
    basis = Basis(mesh, ElementVector(ElementTriP2()))
    lam, mu = lame_parameters(1.0, poisson)
    lam = 2 * lam * mu / (lam + 2 * mu)  # plane stress
    stiffness = asm(linear_elasticity(lam, mu), basis).tocsr()
    x = basis.doflocs  # (2, N): the location of every degree of freedom
    near = 1e-9
    fixed = np.flatnonzero(shapely.dwithin(clamp, shapely.points(x.T), near))
    moved = np.flatnonzero(shapely.dwithin(turn, shapely.points(x.T), near))
    if not len(fixed) or not len(moved):
        from ..core.errors import FabricationError

        raise FabricationError("the neck's finite-element model has no clamped or no turned nodes; "
                               "the clamp and turn regions must touch the meshed region")
    h = np.asarray(hinge, float)
    d = x[:, moved] - h[:, None]
    comp = np.arange(basis.N) % 2  # ElementVector interleaves the x and y components of each node
    known = np.union1d(fixed, moved)
    free = np.setdiff1d(np.arange(basis.N), known)
    prescribed = np.zeros((basis.N, len(loads)))
    for k, (rotation, shift) in enumerate(loads):
        # infinitesimal rigid rotation about the hinge, u = rotation * k x (x - h), and a translation
        s = np.asarray(shift, float)
        prescribed[moved, k] = np.where(comp[moved] == 0, -rotation * d[1] + s[0], rotation * d[0] + s[1])
    lu = splu(stiffness[free][:, free].tocsc())
    rhs = -(stiffness[free][:, known] @ prescribed[known])
    u = prescribed.copy()
    u[free] = lu.solve(np.asarray(rhs))
    return [_principal(basis, u[:, k], mesh, v, t) for k in range(len(loads))]


def _principal(basis, u: np.ndarray, mesh, v: np.ndarray, t: np.ndarray) -> NeckStrain:
    """Principal strains at every quadrature point of the solved field ``u``."""
    grad = basis.interpolate(u).grad  # (2, 2, elements, points): d u_i / d x_j
    exx, eyy = grad[0, 0], grad[1, 1]
    exy = 0.5 * (grad[0, 1] + grad[1, 0])
    mean, rad = 0.5 * (exx + eyy), np.sqrt((0.5 * (exx - eyy)) ** 2 + exy ** 2)
    e1, e2 = mean + rad, mean - rad
    mag = np.maximum(np.abs(e1), np.abs(e2)).ravel()
    pts = basis.mapping.F(basis.quadrature[0])  # (2, elements, points)
    pts = np.stack([pts[0].ravel(), pts[1].ravel()], axis=1)
    k = int(np.argmax(mag))
    tensor = np.stack([exx.ravel(), eyy.ravel(), exy.ravel()], axis=1)
    return NeckStrain(float(mag[k]), pts[k], float(max(0.0, -float(e2.min()))), int(mesh.p.shape[1]), pts, mag,
                      tensor, float(max(0.0, float(e1.max()))), v, t)

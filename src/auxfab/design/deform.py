"""Bounding-box ARAP and boundary recovery (paper §4.2, frame step).

The anchors of a shape are moved exactly onto the template frame and the rest
of the contour follows "as rigidly as possible".  As in the paper, the mesh is
not the shape's interior alone: the contour points are triangulated together
with points scattered over the shape's bounding box expanded by a margin
``w_margin``, so the triangles outside the contour act as supports and the
deformation near an anchor spreads into them instead of folding the contour.

The solver is the local/global ARAP of Sorkine & Alexa (2007) in its
per-triangle (finite element) form: the global step solves with the P1
stiffness matrix (cotangent Laplacian), which is factorized once per mesh with
a sparse LU and reused by every iteration.  The local step takes the rotation
of each triangle's deformation gradient (2D polar decomposition, closed form).

Boundary recovery then restores, near each anchor, the local contour angles
recorded before deformation: the ``t_max = 0.05 N`` neighbours on both sides
of the anchor are rotated together about the anchor so that the angles
``p_{i-t} p_i p_{i+t}`` keep their values, and blended back into the ARAP
positions further away.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.errors import OptimizationError
from ..core.geometry import is_simple, rotation_matrix

__all__ = [
    "Mesh",
    "bbox_mesh",
    "ArapSolver",
    "arap_deform",
    "boundary_recovery",
    "anchor_angles",
    "DeformResult",
    "deform_to_template",
]


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangulation whose first ``n_contour`` vertices are the contour points.

    Attributes
    ----------
    vertices : (V, 2) float
    triangles : (T, 3) int
        Counter-clockwise vertex indices.
    n_contour : int
    inside : (T,) bool
        Triangles whose centroid lies inside the contour.
    """

    vertices: np.ndarray
    triangles: np.ndarray
    n_contour: int
    inside: np.ndarray


def _signed_areas(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def bbox_mesh(points: np.ndarray, *, w_margin: float = 0.15, density: float = 14.0,
              min_angle: float = 28.0) -> Mesh:
    """Quality triangulation of a contour and its expanded bounding box.

    Parameters
    ----------
    points : (N, 2) float
        A simple closed contour.  Its points are kept as the first ``N``
        vertices and its segments are constrained, so no triangle crosses it.
    w_margin : float
        Margin added on every side of the bounding box, as a fraction of the
        box's larger side.
    density : float
        About this many triangles across the box's larger side (an area
        constraint); the mesh is finer near the contour where its points are.
    min_angle : float
        Minimum triangle angle in degrees (Triangle's ``q`` switch).

    Returns
    -------
    Mesh
    """
    import shapely
    import triangle

    p = np.asarray(points, float)
    n = len(p)
    lo, hi = p.min(axis=0), p.max(axis=0)
    size = float((hi - lo).max())
    if not size > 0:
        raise OptimizationError("cannot mesh a contour of zero size")
    # Triangle reads its area switch without exponents ("a1.2e+18" is read as 1.2, which never
    # ends for huge contours): mesh at unit scale.  A power of two scales exactly, so the mesh
    # is the same at every scale and the contour points come back bit for bit.
    scale = 2.0 ** -np.floor(np.log2(size))
    q, lo, hi, size = p * scale, lo * scale, hi * scale, size * scale
    m = w_margin * size
    lo, hi = lo - m, hi + m
    box = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
    verts = np.vstack([q, box])
    seg = np.vstack([np.column_stack([np.arange(n), (np.arange(n) + 1) % n]),
                     n + np.array([[0, 1], [1, 2], [2, 3], [3, 0]])])
    area = (float((hi - lo).max()) / density) ** 2
    area_switch = np.format_float_positional(area)  # never an exponent
    out = triangle.triangulate({"vertices": verts, "segments": seg}, f"pq{min_angle:g}a{area_switch}Q")
    v = np.asarray(out["vertices"], float) / scale
    t = np.asarray(out["triangles"], dtype=np.int64)
    if len(v) < n or not np.array_equal(v[:n], p):
        raise OptimizationError("the triangulation did not keep the contour points; the contour may be degenerate")
    sa = _signed_areas(v, t)
    t = np.where((sa < 0)[:, None], t[:, ::-1], t)
    cen = v[t].mean(axis=1)
    inside = shapely.contains_xy(shapely.Polygon(p), cen[:, 0], cen[:, 1])
    return Mesh(v, t, n, np.asarray(inside, bool))


class ArapSolver:
    """Local/global ARAP on a fixed mesh with fixed constrained vertices.

    The stiffness matrix restricted to the free vertices is factorized once
    (sparse LU) in the constructor; :meth:`solve` reuses it for any targets.

    Parameters
    ----------
    mesh : Mesh
    handles : (H,) int
        Indices of the vertices that are moved to prescribed positions.
    """

    def __init__(self, mesh: Mesh, handles: np.ndarray) -> None:
        import scipy.sparse as sp
        from scipy.sparse.linalg import splu

        x = mesh.vertices
        t = mesh.triangles
        nv = len(x)
        e1 = x[t[:, 1]] - x[t[:, 0]]
        e2 = x[t[:, 2]] - x[t[:, 0]]
        det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        if np.any(det <= 0):
            raise OptimizationError(
                "degenerate triangle in the ARAP mesh; the contour has repeated or collinear points")
        # rows of E^-1 are the gradients of the barycentric functions 1 and 2
        inv = np.empty((len(t), 2, 2))
        inv[:, 0, 0], inv[:, 0, 1] = e2[:, 1] / det, -e2[:, 0] / det
        inv[:, 1, 0], inv[:, 1, 1] = -e1[:, 1] / det, e1[:, 0] / det
        g = np.empty((len(t), 3, 2))
        g[:, 1], g[:, 2] = inv[:, 0], inv[:, 1]
        g[:, 0] = -(g[:, 1] + g[:, 2])
        self.area = 0.5 * det
        self.triangles = t
        local = self.area[:, None, None] * np.einsum("tid,tjd->tij", g, g)
        rows = np.repeat(t, 3, axis=1).ravel()
        cols = np.tile(t, (1, 3)).ravel()
        k = sp.csc_matrix((local.ravel(), (rows, cols)), shape=(nv, nv))
        # gradient operators (T, V): J_t = sum_i y_i grad(phi_i)^T
        tri_rows = np.repeat(np.arange(len(t)), 3)
        self.dx = sp.csr_matrix((g[:, :, 0].ravel(), (tri_rows, t.ravel())), shape=(len(t), nv))
        self.dy = sp.csr_matrix((g[:, :, 1].ravel(), (tri_rows, t.ravel())), shape=(len(t), nv))
        self.dxt = (self.dx.T * 1.0).tocsr()
        self.dyt = (self.dy.T * 1.0).tocsr()
        handles = np.asarray(handles, dtype=np.int64)
        free = np.setdiff1d(np.arange(nv), handles)
        self.handles, self.free = handles, free
        self.k_fc = k[free][:, handles]
        self.lu = splu(k[free][:, free].tocsc())
        self.rest = x
        self.n = nv

    def _angles(self, y: np.ndarray) -> np.ndarray:
        gx, gy = self.dx @ y, self.dy @ y  # rows: J[:, 0] and J[:, 1] per triangle
        return np.arctan2(gx[:, 1] - gy[:, 0], gx[:, 0] + gy[:, 1])

    def _rhs(self, ang: np.ndarray) -> np.ndarray:
        # b_j = sum_t A_t R_t grad(phi_j)
        ac, as_ = self.area * np.cos(ang), self.area * np.sin(ang)
        return np.column_stack([self.dxt @ ac - self.dyt @ as_, self.dxt @ as_ + self.dyt @ ac])

    def rotations(self, y: np.ndarray) -> np.ndarray:
        """``(T, 2, 2)`` closest rotations to each triangle's deformation gradient."""
        ang = self._angles(y)
        c, s = np.cos(ang), np.sin(ang)
        return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)

    def solve(self, targets: np.ndarray, iterations: int = 40, tol: float = 1e-10) -> np.ndarray:
        """Deformed vertex positions ``(V, 2)`` with the handles at ``targets (H, 2)``.

        Starts from the least-squares affine map of the handles and runs
        local/global iterations until the largest vertex step is below
        ``tol`` times the mesh size.
        """
        targets = np.asarray(targets, float)
        x = self.rest
        src = np.column_stack([x[self.handles], np.ones(len(self.handles))])
        aff, *_ = np.linalg.lstsq(src, targets, rcond=None)
        y = np.column_stack([x, np.ones(self.n)]) @ aff
        y[self.handles] = targets
        scale = float(np.ptp(x, axis=0).max())
        fixed_part = self.k_fc @ targets
        for _ in range(max(1, iterations)):
            b = self._rhs(self._angles(y))
            yf = self.lu.solve(b[self.free] - fixed_part)
            step = float(np.abs(yf - y[self.free]).max())
            y[self.free] = yf
            if step <= tol * scale:
                break
        y[self.handles] = targets  # exactly
        return y


def _mesh_subset(n: int, anchors, max_points: int) -> np.ndarray:
    """Sorted contour indices for the mesh: every anchor, about ``max_points`` in all."""
    if n <= max_points:
        return np.arange(n)
    anchors = sorted(int(a) for a in anchors)
    step = n / max_points
    keep = set(anchors)
    for k, a in enumerate(anchors):
        b = anchors[(k + 1) % 4] + (n if k == 3 else 0)
        m = b - a
        count = max(1, int(round(m / step)))
        keep.update(int(round(a + m * j / count)) % n for j in range(count))
    return np.array(sorted(keep))


def _locate(vertices: np.ndarray, triangles: np.ndarray, points: np.ndarray,
            chunk: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Containing triangle ``(P,)`` and barycentric coordinates ``(P, 3)`` of each point."""
    a, b, c = (vertices[triangles[:, k]] for k in range(3))
    e1, e2 = b - a, c - a
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    tri = np.empty(len(points), dtype=np.int64)
    bary = np.empty((len(points), 3))
    for s in range(0, len(points), chunk):
        d = points[s:s + chunk, None, :] - a[None]  # (p, T, 2)
        l1 = (d[..., 0] * e2[:, 1] - d[..., 1] * e2[:, 0]) / det
        l2 = (e1[:, 0] * d[..., 1] - e1[:, 1] * d[..., 0]) / det
        l0 = 1.0 - l1 - l2
        worst = np.minimum(np.minimum(l0, l1), l2)
        best = np.argmax(worst, axis=1)  # inside (or nearest to inside, for rounding)
        r = np.arange(len(best))
        tri[s:s + chunk] = best
        bary[s:s + chunk] = np.column_stack([l0[r, best], l1[r, best], l2[r, best]])
    return tri, bary


def arap_deform(points: np.ndarray, anchors, targets: np.ndarray, *, w_margin: float = 0.15,
                density: float = 14.0, iterations: int = 40, max_points: int = 120
                ) -> tuple[np.ndarray, Mesh, np.ndarray]:
    """Bounding-box ARAP: move ``points[anchors]`` exactly onto ``targets``.

    Parameters
    ----------
    points : (N, 2) float
        Contour (rest state).
    anchors : sequence of 4 int
    targets : (4, 2) float
        Template corners; ``points[anchors[k]]`` goes to ``targets[k]``.
    max_points : int
        Longer contours are meshed through about this many of their points
        (all anchors included) and the others follow the piecewise-linear
        map of the mesh.  This keeps the cost independent of ``N`` and stops
        the point handles from concentrating the strain in a few tiny
        triangles of a very fine mesh.

    Returns
    -------
    contour : (N, 2) float
        Deformed contour; the anchors are exactly the targets.
    mesh : Mesh
        The rest mesh (its first ``mesh.n_contour`` vertices are contour points).
    deformed : (V, 2) float
        Deformed mesh vertices.
    """
    p = np.asarray(points, float)
    anchors = np.asarray(anchors, dtype=np.int64)
    keep = _mesh_subset(len(p), anchors, max_points)
    mesh = bbox_mesh(p[keep], w_margin=w_margin, density=density)
    handles = np.searchsorted(keep, anchors)
    solver = ArapSolver(mesh, handles)
    y = solver.solve(targets, iterations=iterations)
    if len(keep) == len(p):
        contour = y[: mesh.n_contour].copy()
    else:
        tri, bary = _locate(mesh.vertices, mesh.triangles, p)
        contour = np.einsum("pk,pkd->pd", bary, y[mesh.triangles[tri]])
        contour[keep] = y[: mesh.n_contour]
    contour[anchors] = np.asarray(targets, float)
    return contour, mesh, y


def anchor_angles(points: np.ndarray, anchor: int, t_max: int) -> np.ndarray:
    """``(t_max,)`` angles ``p_{i-t} p_i p_{i+t}`` (radians, signed) for ``t = 1..t_max``."""
    p = np.asarray(points, float)
    n = len(p)
    t = np.arange(1, t_max + 1)
    a = p[(anchor - t) % n] - p[anchor]
    b = p[(anchor + t) % n] - p[anchor]
    return np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(axis=1))


def boundary_recovery(before: np.ndarray, after: np.ndarray, anchors, t_max: int | None = None) -> np.ndarray:
    """Restore the contour angles near each anchor after a deformation.

    For anchor ``p_i`` the ``t_max`` neighbours on each side are placed at
    ``p'_i + s R(phi) (p_j - p_i)``: the local shape before deformation,
    turned by the mean rotation ``phi`` of the two sides and scaled by
    ``s``, both measured from the deformed points just outside the window.
    The inner half of the window takes the recovered positions fully (so the
    angles ``p_{i-t} p_i p_{i+t}`` are those before deformation); the outer
    half blends smoothly back to the deformed positions.  Windows never cross
    the middle of an edge.  An anchor whose recovery would make the contour
    self-intersect keeps the deformed positions.

    Parameters
    ----------
    before, after : (N, 2) float
        The contour before and after deformation (same anchors).
    anchors : sequence of 4 int
    t_max : int, optional
        Window on each side; default ``max(1, round(0.05 N))``.

    Returns
    -------
    (N, 2) float, anchors unchanged.
    """
    p = np.asarray(before, float)
    q = np.array(after, float, copy=True)
    n = len(p)
    anchors = [int(a) for a in anchors]
    if t_max is None:
        t_max = max(1, int(round(0.05 * n)))
    gaps = [(anchors[(k + 1) % 4] - anchors[k]) % n for k in range(4)]
    for k, i in enumerate(anchors):
        # window limited to less than half of each adjacent edge
        tm = min(t_max, (gaps[k] - 1) // 2, (gaps[k - 1] - 1) // 2)
        if tm < 1:
            continue
        out = tm + 1
        phis, scales = [], []
        for side in (1, -1):
            j = (i + side * out) % n
            a, b = p[j] - p[i], q[j] - q[i]
            la, lb = np.hypot(*a), np.hypot(*b)
            if la == 0 or lb == 0:
                break
            phis.append(np.arctan2(a[0] * b[1] - a[1] * b[0], a @ b))
            scales.append(lb / la)
        if len(phis) != 2:
            continue
        phi = float(np.angle(np.exp(1j * phis[0]) + np.exp(1j * phis[1])))
        r = rotation_matrix(phi) * float(np.mean(scales))
        trial = q.copy()
        inner = (tm + 1) // 2
        for t in range(1, tm + 1):
            w = 1.0 if t <= inner else 0.5 * (1.0 + np.cos(np.pi * (t - inner) / (out - inner)))
            for side in (1, -1):
                j = (i + side * t) % n
                trial[j] = w * (q[i] + r @ (p[j] - p[i])) + (1.0 - w) * q[j]
        if is_simple(trial):
            q = trial
    return q


@dataclass(frozen=True, eq=False)
class DeformResult:
    """Result of :func:`deform_to_template` for one shape.

    Attributes
    ----------
    arap : (N, 2) float
        Contour after bounding-box ARAP alone.
    recovered : (N, 2) float
        Contour after boundary recovery.
    mesh : Mesh
    mesh_deformed : (V, 2) float
    """

    arap: np.ndarray
    recovered: np.ndarray
    mesh: Mesh
    mesh_deformed: np.ndarray


def deform_to_template(points: np.ndarray, anchors, targets: np.ndarray, *, w_margin: float = 0.15,
                       t_max: int | None = None, recover: bool = True) -> DeformResult:
    """Bounding-box ARAP to the template, then boundary recovery.

    Parameters
    ----------
    points : (N, 2) float
    anchors : sequence of 4 int
    targets : (4, 2) float
        Template corners ``P0..P3``.

    The deformed contour is not guaranteed to be simple when the frame
    change is large; the merge scores that (``Insec``) and the contour step
    restores a simple shape.
    """
    arap, mesh, y = arap_deform(points, anchors, targets, w_margin=w_margin)
    rec = boundary_recovery(points, arap, anchors, t_max) if recover else arap.copy()
    return DeformResult(arap, rec, mesh, y)

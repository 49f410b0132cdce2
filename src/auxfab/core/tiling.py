"""Checkerboard geometry: the T2 edge swap, closed patches, deployed placement.

Cells are labelled ``(row, col)``.  The cell's closed-state corner is
``C = P0 + col * u + row * v``; T1 sits where ``row + col`` is even, T2
elsewhere.  Edge ``k`` of a tile borders the cell at
``(row - 1, col)``, ``(row, col + 1)``, ``(row + 1, col)``, ``(row, col - 1)``
for ``k = 0, 1, 2, 3``.  See ``docs/geometry.md``.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from .errors import InvalidTessellation
from .geometry import is_simple, rotation_matrix
from .model import Shape, Tessellation

__all__ = [
    "swap_edge_curves",
    "swap_edges",
    "swap_edge_arrays",
    "swap_offsets",
    "t2_contour",
    "tiling_is_valid",
    "dual_error",
    "dual_tessellation",
    "Placement",
    "placement_matrices",
    "Hinge",
    "cell_kind",
    "neighbour",
    "frame_corners",
    "hinge_corner",
    "tile_sign",
    "placements",
    "hinges",
    "patch_polygons",
    "lattice_vectors",
    "parse_grid",
]

#: Offsets (drow, dcol) of the neighbour across edge k.
NEIGHBOUR_STEP = ((-1, 0), (0, 1), (1, 0), (0, -1))


def swap_edge_curves(edges, u: np.ndarray, v: np.ndarray) -> list[np.ndarray]:
    """The edge swap: T2's four edges from T1's, on the frame ``u``, ``v``.

    T2 edge 0 is T1 edge 2 translated by ``-v`` and reversed, edge 1 is
    T1 edge 3 by ``+u``, edge 2 is T1 edge 0 by ``+v``, edge 3 is T1 edge 1
    by ``-u`` (see ``docs/geometry.md``).  This is the one implementation;
    :func:`swap_edges`, :func:`swap_edge_arrays` and the batch scores of
    :mod:`auxfab.design.tessellate` all call it.

    Parameters
    ----------
    edges : sequence of 4 (..., m_k, 2) float
        T1's edges, each from ``P_k`` to ``P_{k+1}``; leading axes (a batch
        of tiles) broadcast with those of ``u`` and ``v``.
    u, v : (..., 2) float
        The frame vectors ``P1 - P0`` and ``P3 - P0``.

    Returns
    -------
    list of 4 (..., m_k, 2) float
        New arrays; the ends meet the frame corners only up to rounding.

    >>> e = [np.array([[0, 0], [1, 0]], float), np.array([[1, 0], [1, 1]], float),
    ...      np.array([[1, 1], [0, 1]], float), np.array([[0, 1], [0, 0]], float)]
    >>> [x.tolist() for x in swap_edge_curves(e, np.array([1.0, 0]), np.array([0, 1.0]))][0]
    [[0.0, 0.0], [1.0, 0.0]]
    """
    u = np.asarray(u, float)[..., None, :]
    v = np.asarray(v, float)[..., None, :]
    e = [np.asarray(x)[..., ::-1, :] for x in edges]
    return [e[2] - v, e[3] + u, e[0] + v, e[1] - u]


def swap_edges(t1: Shape, name: str = "T2") -> Shape:
    """The dual tile T2 of ``t1``: its opposite edges swapped (:func:`swap_edge_curves`).

    T2's anchor frame is then T1's frame when the frame is a parallelogram.

    >>> sq = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]], float)
    >>> swap_edges(Shape(sq, (0, 2, 4, 6))).anchor_points.tolist()
    [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]
    """
    p = t1.anchor_points
    edges = swap_edge_curves(t1.edges(), p[1] - p[0], p[3] - p[0])
    # close the frame exactly: the translated ends meet only up to rounding
    for k in range(4):
        edges[k][-1] = edges[(k + 1) % 4][0]
    return Shape.from_edges(edges, name=name)


def swap_edge_arrays(edges: list[np.ndarray], corners: np.ndarray) -> list[np.ndarray]:
    """T2 edges from T1 edges on the parallelogram frame ``corners (4, 2)`` (:func:`swap_edge_curves`).

    Edge endpoints are set exactly to the frame corners.
    """
    c = np.asarray(corners, float)
    res = swap_edge_curves(edges, c[1] - c[0], c[3] - c[0])
    for k in range(4):
        res[k][0], res[k][-1] = c[k], c[(k + 1) % 4]
    return res


def swap_offsets(anchors, corners: np.ndarray, n: int) -> np.ndarray:
    """``(N, 2)``: a point of T1's edge k (``anchors``, on the frame ``corners (4, 2)``, ``n`` points) plus
    its row is the same point on T2 (see :func:`swap_edge_arrays`).

    >>> sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    >>> swap_offsets((0, 1, 2, 3), sq, 4).tolist()
    [[0.0, 1.0], [-1.0, -0.0], [-0.0, -1.0], [1.0, 0.0]]
    """
    c = np.asarray(corners, float)
    u, v = c[1] - c[0], c[3] - c[0]
    offsets = np.empty((n, 2))
    for k, shift in enumerate((v, -u, -v, u)):
        a, b = anchors[k], anchors[(k + 1) % 4]
        offsets[np.arange(a, a + (b - a) % n) % n] = shift
    return offsets


def t2_contour(points: np.ndarray, anchors, corners: np.ndarray) -> np.ndarray:
    """T2's closed contour ``(M, 2)``, from corner ``P0``, on the frame ``corners (4, 2)``.

    ``points (N, 2)`` is T1's contour with ``anchors`` (4 indices, in
    order); T2 is its edge swap (:func:`swap_edge_arrays`) on the same
    frame.
    """
    n = len(points)
    edges = []
    for k in range(4):
        a, b = anchors[k], anchors[(k + 1) % 4]
        edges.append(np.asarray(points, float)[np.arange(a, a + (b - a) % n + 1) % n])
    return np.vstack([e[:-1] for e in swap_edge_arrays(edges, corners)])


def tiling_is_valid(points: np.ndarray, anchors, corners: np.ndarray, rtol: float = 1e-9) -> bool:
    """T1 and its swap T2 are simple and their closed checkerboard has no overlaps.

    Checks T1 against its four T2 neighbours and both tiles against their
    diagonal copies (the other neighbours follow by translation).

    Parameters
    ----------
    points : (N, 2) float
        T1 contour on the frame ``corners (4, 2)``.
    """
    import shapely

    p1 = np.asarray(points, float)
    if not is_simple(p1):
        return False
    p2 = t2_contour(p1, anchors, corners)
    if not is_simple(p2):
        return False
    u, v = corners[1] - corners[0], corners[3] - corners[0]
    a1, a2 = shapely.Polygon(p1), shapely.Polygon(p2)
    tol = rtol * (a1.area + a2.area)
    shapely.prepare(a1)
    shapely.prepare(a2)
    pairs = [(a1, p2 + d) for d in (u, -u, v, -v)] + [(a1, p1 + d) for d in (u + v, u - v)] \
        + [(a2, p2 + d) for d in (u + v, u - v)]
    for poly, other in pairs:
        o = shapely.Polygon(other)
        if poly.intersects(o) and poly.intersection(o).area > tol:
            return False
    return True


def dual_error(t1: Shape, t2: Shape) -> float:
    """Largest point distance between ``t2`` and the edge swap of ``t1``.

    ``inf`` when the point counts per edge differ.  Both are taken with
    ``t2``'s anchor frame moved onto ``t1``'s (a translate).
    """
    s = swap_edges(t1)
    shift = s.anchor_points[0] - t2.anchor_points[0]
    worst = 0.0
    for k in range(4):
        a, b = s.edge(k), t2.edge(k) + shift
        if a.shape != b.shape:
            return float("inf")
        worst = max(worst, float(np.max(np.hypot(*(a - b).T))))
    return worst


def dual_tessellation(t1: Shape, rotation: str = "ccw", **kw) -> Tessellation:
    """A tessellation of ``t1`` and its exact edge-swap dual."""
    return Tessellation(t1, swap_edges(t1, name=kw.pop("t2_name", "T2")), rotation=rotation, **kw)


def cell_kind(row: int, col: int) -> int:
    """0 for a T1 cell (``row + col`` even), 1 for T2."""
    return (row + col) % 2


def neighbour(row: int, col: int, k: int) -> tuple[int, int]:
    """The cell across edge ``k`` of cell ``(row, col)``."""
    dr, dc = NEIGHBOUR_STEP[k]
    return row + dr, col + dc


def tile_sign(kind: int, rotation: str) -> int:
    """+1 when a tile of ``kind`` (0: T1, 1: T2) turns CCW, -1 when CW."""
    s = 1 if rotation == "ccw" else -1
    return s if kind == 0 else -s


def hinge_corner(kind: int, k: int, rotation: str) -> int:
    """Frame corner at which edge ``k`` of a tile of ``kind`` is hinged.

    A CCW-turning tile is hinged at the start of each CCW edge, a CW-turning
    one at the end, so the two sides of every shared edge agree.
    """
    return k if tile_sign(kind, rotation) > 0 else (k + 1) % 4


def frame_corners(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``(4, 2)`` corners of the parallelogram frame relative to ``P0``."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    return np.array([[0.0, 0.0], u, u + v, v])


@dataclass(frozen=True)
class Placement:
    """Where one tile of a patch goes: ``x -> R(angle) @ (x - P0) + offset``.

    ``x`` is a point in the tile shape's own coordinates and ``P0`` its first
    anchor; ``offset`` is the deployed position ``D_c`` of the cell's corner.
    """

    row: int
    col: int
    kind: int
    angle: float
    offset: tuple[float, float]
    origin: tuple[float, float]

    @property
    def label(self) -> str:
        """e.g. ``"T1_r0c2"``."""
        return f"T{self.kind + 1}_r{self.row}c{self.col}"

    @property
    def matrix(self) -> np.ndarray:
        """``(3, 3)`` homogeneous transform from tile to patch coordinates."""
        r = rotation_matrix(self.angle)
        m = np.eye(3)
        m[:2, :2] = r
        m[:2, 2] = np.asarray(self.offset) - r @ np.asarray(self.origin)
        return m

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Map ``(M, 2)`` tile points to patch coordinates."""
        r = rotation_matrix(self.angle)
        return (np.asarray(points, float) - self.origin) @ r.T + self.offset


@dataclass(frozen=True)
class Hinge:
    """A hinge between cells ``a`` and ``b`` (``a`` below or left of ``b``)."""

    a: tuple[int, int]
    b: tuple[int, int]
    edge_a: int
    edge_b: int
    corner_a: int
    corner_b: int
    point: tuple[float, float]  # closed-state position


def _xy(p) -> tuple[float, float]:
    """A point ``(2,)`` as a tuple of Python floats (what the frozen records hold)."""
    return float(p[0]), float(p[1])


def _cells(rows: int, cols: int) -> Iterator[tuple[int, int]]:
    for r in range(rows):
        for c in range(cols):
            yield r, c


def placements(tess: Tessellation, rows: int, cols: int, theta: float = 0.0) -> list[Placement]:
    """Deployed placement of every tile of an ``rows x cols`` patch at angle ``theta``.

    Parameters
    ----------
    tess : Tessellation
        Its frame vectors ``u`` and ``v`` define the parallelogram lattice.
    rows, cols : int
        Patch size; cell ``(0, 0)`` is a T1 that turns about its ``P0``.
    theta : float
        Per-tile rotation in radians (the angle between neighbours is ``2 theta``).

    Returns
    -------
    list of Placement, row-major.
    """
    if rows < 1 or cols < 1:
        raise InvalidTessellation(f"patch size {rows}x{cols} is empty; use at least 1x1")
    u, v = np.asarray(tess.u, float), np.asarray(tess.v, float)
    f = frame_corners(u, v)
    p0 = tess.t1.anchor_points[0]
    origins = (tess.t1.anchor_points[0], tess.t2.anchor_points[0])
    rot = [rotation_matrix(tile_sign(k, tess.rotation) * theta) for k in (0, 1)]

    def corner(r, c):
        return p0 + c * u + r * v

    def step(d_a, a, b, k):
        # D_b = D_a + R_a (H - C_a) - R_b (H - C_b)
        ka, kb = cell_kind(*a), cell_kind(*b)
        h = corner(*a) + f[hinge_corner(ka, k, tess.rotation)]
        return d_a + rot[ka] @ (h - corner(*a)) - rot[kb] @ (h - corner(*b))

    offsets: dict[tuple[int, int], np.ndarray] = {(0, 0): corner(0, 0)}
    for c in range(1, cols):
        offsets[(0, c)] = step(offsets[(0, c - 1)], (0, c - 1), (0, c), 1)
    for r in range(1, rows):
        for c in range(cols):
            offsets[(r, c)] = step(offsets[(r - 1, c)], (r - 1, c), (r, c), 2)
    out = []
    for r, c in _cells(rows, cols):
        k = cell_kind(r, c)
        out.append(Placement(r, c, k, float(tile_sign(k, tess.rotation) * theta),
                             _xy(offsets[(r, c)]), _xy(origins[k])))
    return out


def placement_matrices(tess: Tessellation, rows: int, cols: int, theta: float = 0.0) -> np.ndarray:
    """``(rows * cols, 3, 3)`` tile-to-patch transforms, row-major: :func:`placements`' matrices, vectorized.

    A step from a cell to its right or upper neighbour moves the corner by a
    vector that depends only on the kind of the cell it starts from (the
    lattice's periodicity), so the corners are cumulative sums of two
    alternating steps per direction, not a walk cell by cell.

    >>> from auxfab.core.examples import example
    >>> t = example()
    >>> m = placement_matrices(t, 3, 4, 0.3)
    >>> bool(np.allclose(m, [p.matrix for p in placements(t, 3, 4, 0.3)], atol=1e-12))
    True
    """
    if rows < 1 or cols < 1:
        raise InvalidTessellation(f"patch size {rows}x{cols} is empty; use at least 1x1")
    u, v = np.asarray(tess.u, float), np.asarray(tess.v, float)
    f = frame_corners(u, v)
    rot = np.array([rotation_matrix(tile_sign(k, tess.rotation) * theta) for k in (0, 1)])

    def step(ka: int, k: int, w: np.ndarray) -> np.ndarray:
        # D_b = D_a + R_a (H - C_a) - R_b (H - C_b), with H - C_a a frame corner and C_b = C_a + w
        h = f[hinge_corner(ka, k, tess.rotation)]
        return rot[ka] @ h - rot[1 - ka] @ (h - w)

    across = np.array([step(ka, 1, u) for ka in (0, 1)])  # to the right, from a T1 / a T2
    up = np.array([step(ka, 2, v) for ka in (0, 1)])
    r, c = np.divmod(np.arange(rows * cols), cols)
    row0 = np.concatenate([[[0.0, 0.0]], np.cumsum(across[np.arange(cols - 1) % 2], axis=0)])
    # the column starting at (0, c) steps up from kinds c, c + 1, ...
    ups = np.concatenate([np.zeros((1, cols, 2)),
                          np.cumsum(up[(np.arange(rows - 1)[:, None] + np.arange(cols)[None, :]) % 2], axis=0)])
    offsets = tess.t1.anchor_points[0] + row0[c] + ups[r, c]
    kind = (r + c) % 2
    origins = np.array([tess.t1.anchor_points[0], tess.t2.anchor_points[0]], float)
    out = np.zeros((rows * cols, 3, 3))
    out[:, :2, :2] = rot[kind]
    out[:, :2, 2] = offsets - np.einsum("nij,nj->ni", rot[kind], origins[kind])
    out[:, 2, 2] = 1.0
    return out


def hinges(tess: Tessellation, rows: int, cols: int) -> list[Hinge]:
    """Every hinge inside an ``rows x cols`` patch (closed-state positions)."""
    u, v = np.asarray(tess.u, float), np.asarray(tess.v, float)
    f = frame_corners(u, v)
    p0 = tess.t1.anchor_points[0]
    out = []
    for r, c in _cells(rows, cols):
        ka = cell_kind(r, c)
        for k, (dr, dc) in ((1, (0, 1)), (2, (1, 0))):
            rb, cb = r + dr, c + dc
            if rb >= rows or cb >= cols:
                continue
            ca = hinge_corner(ka, k, tess.rotation)
            h = p0 + c * u + r * v + f[ca]
            kb_edge = (k + 2) % 4
            cb_corner = hinge_corner(1 - ka, kb_edge, tess.rotation)
            out.append(Hinge((r, c), (rb, cb), k, kb_edge, ca, cb_corner, _xy(h)))
    return out


def patch_polygons(tess: Tessellation, rows: int, cols: int, theta: float = 0.0) -> list[tuple[Placement, np.ndarray]]:
    """Placed tile contours ``(N_k, 2)`` of a patch at angle ``theta`` (0: closed)."""
    shapes = (tess.t1.points, tess.t2.points)
    return [(p, p.apply(shapes[p.kind])) for p in placements(tess, rows, cols, theta)]


def lattice_vectors(tess: Tessellation, theta: float) -> np.ndarray:
    """``(2, 2)`` T1-to-T1 lattice vectors (columns) at angle ``theta``.

    They are ``D(1, 1) - D(0, 0)`` and ``D(-1, 1) - D(0, 0)`` in (row, col),
    i.e. the diagonal T1 neighbours along ``u + v`` and ``u - v``.
    """
    # a 2 x 3 patch holds the three T1 cells needed; D(-1, 1) - D(0, 0) is, by periodicity,
    # D(0, 2) - D(1, 1): T1 at (0, 2) minus T1 at (1, 1), the u - v diagonal
    pl = {(p.row, p.col): np.asarray(p.offset) for p in placements(tess, 2, 3, theta)}
    a = pl[(1, 1)] - pl[(0, 0)]
    b = pl[(0, 2)] - pl[(1, 1)]
    return np.column_stack([a, b])


def parse_grid(text: str) -> tuple[int, int]:
    """Parse ``"RxC"`` (e.g. ``"4x4"``) into ``(rows, cols)``."""
    import re

    # ASCII digits only: int() would also take "\uff12" (full width) and "1_0"
    m = re.fullmatch(r"\s*(\d+)\s*x\s*(\d+)\s*", str(text).lower(), re.ASCII)
    if m is None:
        raise InvalidTessellation(f"grid {text!r} is not of the form RxC, e.g. 4x4")
    r, c = int(m.group(1)), int(m.group(2))
    if not (1 <= r <= 200 and 1 <= c <= 200):
        raise InvalidTessellation(f"grid {text!r} is out of range; rows and columns run from 1 to 200")
    return r, c

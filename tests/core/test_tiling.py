"""Checkerboard geometry: edge swap, closed patches, deployed placements (tiling.py)."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from auxfab.core.errors import InvalidTessellation
from auxfab.core.geometry import rotation_matrix
from auxfab.core.model import Shape
from auxfab.core.tiling import (
    cell_kind,
    dual_error,
    hinge_corner,
    hinges,
    lattice_vectors,
    parse_grid,
    patch_polygons,
    placements,
    swap_edge_arrays,
    swap_edge_curves,
    swap_edges,
)

FIXTURES = ["square_tessellation", "rectangle_tessellation", "rhombus_tessellation", "parallelogram_tessellation"]
ANGLES = [0.0, 0.05, 0.2, np.pi / 8, 0.6, -0.3]


def frame_area(tess) -> float:
    u, v = tess.u, tess.v
    return abs(u[0] * v[1] - u[1] * v[0])


@pytest.mark.parametrize("fixture", FIXTURES)
def test_edge_swap_follows_the_convention(request, fixture):
    tess = request.getfixturevalue(fixture)
    t1, t2 = tess.t1, tess.t2
    u, v = tess.u, tess.v
    np.testing.assert_allclose(t2.anchor_points, t1.anchor_points, atol=1e-12)  # same frame
    for k, (src, shift) in enumerate(((2, -v), (3, u), (0, v), (1, -u))):
        np.testing.assert_allclose(t2.edge(k), t1.edge(src)[::-1] + shift, atol=1e-12)
    assert dual_error(t1, t2) < 1e-12
    # swapping twice gives T1 back
    assert swap_edges(t2).isclose(t1, atol=1e-12)


@pytest.mark.parametrize("fixture", FIXTURES)
@pytest.mark.parametrize("rows, cols", [(2, 2), (3, 4), (4, 4)])
def test_closed_patch_has_no_gaps_or_overlaps(request, fixture, rows, cols):
    tess = request.getfixturevalue(fixture)
    polys = [shapely.Polygon(pts) for _, pts in patch_polygons(tess, rows, cols, 0.0)]
    assert len(polys) == rows * cols
    assert all(p.is_valid for p in polys)
    total = sum(p.area for p in polys)
    union = shapely.union_all(polys)
    expected = rows * cols * frame_area(tess)  # rows * cols is even: as many T1 as T2
    assert total == pytest.approx(expected, rel=1e-9)  # T1 + T2 = two frames
    assert union.area == pytest.approx(total, rel=1e-9)  # no overlaps
    # no gaps: one piece, and every hole is rounding noise
    assert union.geom_type == "Polygon"
    assert all(shapely.Polygon(h).area < 1e-9 * expected for h in union.interiors)
    # the wavy edges are really shared: T1 edge 1 of cell (0, 0) is T2 edge 3 of cell (0, 1)
    placed = patch_polygons(tess, 1, 2, 0.0)
    (pa, ta), (pb, tb) = placed
    e1 = ta[tess.t1.edge_indices(1)]
    e3 = tb[tess.t2.edge_indices(3)]
    np.testing.assert_allclose(e1, e3[::-1], atol=1e-12)


@pytest.mark.parametrize("fixture", FIXTURES)
def test_patch_cells_at_closed_positions(request, fixture):
    tess = request.getfixturevalue(fixture)
    for p, pts in patch_polygons(tess, 3, 3, 0.0):
        shape = tess.shapes[p.kind]
        assert p.kind == cell_kind(p.row, p.col)
        corner = tess.t1.anchor_points[0] + p.col * tess.u + p.row * tess.v
        np.testing.assert_allclose(pts[list(shape.anchors)][0], corner, atol=1e-12)
        np.testing.assert_allclose(p.apply(shape.anchor_points), corner + shape.anchor_points - shape.anchor_points[0],
                                   atol=1e-12)


def _deployed_hinge_gaps(tess, rows, cols, theta):
    pl = {(p.row, p.col): p for p in placements(tess, rows, cols, theta)}
    gaps = []
    for h in hinges(tess, rows, cols):
        pa, pb = pl[h.a], pl[h.b]
        # the hinge is the same frame corner seen from both tiles, in each tile's own coordinates
        xa = tess.shapes[pa.kind].anchor_points[h.corner_a]
        xb = tess.shapes[pb.kind].anchor_points[h.corner_b]
        gaps.append(np.linalg.norm(pa.apply(xa[None])[0] - pb.apply(xb[None])[0]))
    return np.array(gaps)


@pytest.mark.parametrize("rotation", ["ccw", "cw"])
@pytest.mark.parametrize("theta", ANGLES)
def test_deployed_patch_keeps_every_hinge(parallelogram_tessellation, rotation, theta):
    tess = parallelogram_tessellation.replace(rotation=rotation)
    u, v = tess.u, tess.v
    assert abs(np.dot(u, v)) > 0.1 and abs(np.linalg.norm(u) - np.linalg.norm(v)) > 0.1  # not a rectangle/rhombus
    rows, cols = 5, 6
    hs = hinges(tess, rows, cols)
    assert len(hs) == rows * (cols - 1) + (rows - 1) * cols
    gaps = _deployed_hinge_gaps(tess, rows, cols, theta)
    assert gaps.max() < 1e-9
    # the tiles really turn: T1 by +theta for "ccw", T2 the other way
    sign = 1 if rotation == "ccw" else -1
    for p in placements(tess, rows, cols, theta):
        assert p.angle == pytest.approx(sign * theta * (1 if p.kind == 0 else -1), abs=0)


@pytest.mark.parametrize("rotation", ["ccw", "cw"])
def test_hinges_are_shared_frame_corners(parallelogram_tessellation, rotation):
    tess = parallelogram_tessellation.replace(rotation=rotation)
    for h in hinges(tess, 4, 4):
        ka, kb = cell_kind(*h.a), cell_kind(*h.b)
        assert ka != kb
        assert h.edge_b == (h.edge_a + 2) % 4
        assert h.corner_a == hinge_corner(ka, h.edge_a, rotation)
        assert h.corner_b == hinge_corner(kb, h.edge_b, rotation)
        # closed state: the corner of a and the corner of b are the same point
        ca = tess.t1.anchor_points[0] + h.a[1] * tess.u + h.a[0] * tess.v
        cb = tess.t1.anchor_points[0] + h.b[1] * tess.u + h.b[0] * tess.v
        f = np.array([[0, 0], tess.u, tess.u + tess.v, tess.v])
        np.testing.assert_allclose(ca + f[h.corner_a], h.point, atol=1e-12)
        np.testing.assert_allclose(cb + f[h.corner_b], h.point, atol=1e-12)
        # each hinge is at one end of the shared edge: an endpoint of edge_a of tile a
        ends = {h.edge_a % 4, (h.edge_a + 1) % 4}
        assert h.corner_a in ends


def test_the_wrong_hinge_end_would_tear_the_patch(parallelogram_tessellation):
    # the same patch deployed with the other rotation's hinges but this rotation's angles disconnects
    tess = parallelogram_tessellation.replace(rotation="ccw")
    pl = {(p.row, p.col): p for p in placements(tess, 3, 3, 0.3)}
    worst = 0.0
    for h in hinges(tess.replace(rotation="cw"), 3, 3):
        pa, pb = pl[h.a], pl[h.b]
        xa = tess.shapes[pa.kind].anchor_points[h.corner_a]
        xb = tess.shapes[pb.kind].anchor_points[h.corner_b]
        worst = max(worst, np.linalg.norm(pa.apply(xa[None])[0] - pb.apply(xb[None])[0]))
    assert worst > 0.1


@pytest.mark.parametrize("rotation", ["ccw", "cw"])
@pytest.mark.parametrize("theta", [0.0, 0.15, 0.5])
def test_lattice_vectors_match_placements(parallelogram_tessellation, rotation, theta):
    tess = parallelogram_tessellation.replace(rotation=rotation)
    lat = lattice_vectors(tess, theta)
    assert lat.shape == (2, 2)
    if theta == 0.0:
        np.testing.assert_allclose(lat[:, 0], tess.u + tess.v, atol=1e-12)
        np.testing.assert_allclose(lat[:, 1], tess.u - tess.v, atol=1e-12)
    pl = {(p.row, p.col): np.asarray(p.offset) for p in placements(tess, 5, 5, theta)}
    # every tile sits on the lattice of its kind: (row, col) - (r0, c0) = a (1, 1) + b (-1, 1)
    for (r, c), d in pl.items():
        r0, c0 = (0, 0) if cell_kind(r, c) == 0 else (0, 1)
        dr, dc = r - r0, c - c0
        a, b = (dr + dc) / 2, (dc - dr) / 2
        np.testing.assert_allclose(d - pl[(r0, c0)], a * lat[:, 0] + b * lat[:, 1], atol=1e-9)


def test_rotating_squares_expand_isotropically(square_tessellation):
    # the classic rotating-squares mechanism: the lattice scales by cos(t) + sin(t) and rotates
    for theta in (0.1, 0.3, 0.6):
        lat = lattice_vectors(square_tessellation, theta)
        closed = lattice_vectors(square_tessellation, 0.0)
        s = np.linalg.norm(lat, axis=0) / np.linalg.norm(closed, axis=0)
        np.testing.assert_allclose(s, np.cos(theta) + np.sin(theta), rtol=1e-12)
        # the two lattice vectors stay perpendicular
        assert abs(np.dot(lat[:, 0], lat[:, 1])) < 1e-12


def test_placement_matrix_agrees_with_apply(parallelogram_tessellation):
    for p in placements(parallelogram_tessellation, 2, 3, 0.4):
        pts = parallelogram_tessellation.shapes[p.kind].points
        homog = np.column_stack([pts, np.ones(len(pts))]) @ p.matrix.T
        np.testing.assert_allclose(homog[:, :2], p.apply(pts), atol=1e-12)
        np.testing.assert_allclose(p.matrix[:2, :2], rotation_matrix(p.angle), atol=0)
        assert p.label == f"T{p.kind + 1}_r{p.row}c{p.col}"


def test_patch_errors():
    with pytest.raises(InvalidTessellation, match="empty"):
        placements(None, 0, 3)  # type: ignore[arg-type]
    assert parse_grid("4x6") == (4, 6) and parse_grid("2X3") == (2, 3)
    for bad in ("4", "x4", "axb", "0x3", "500x2"):
        with pytest.raises(InvalidTessellation):
            parse_grid(bad)


def test_one_edge_swap_for_shapes_edge_lists_and_batches(parallelogram_tessellation):
    t1 = parallelogram_tessellation.t1
    p = t1.anchor_points
    u, v = p[1] - p[0], p[3] - p[0]
    single = swap_edge_curves(t1.edges(), u, v)
    assert all(np.allclose(a, b, atol=1e-12) for a, b in zip(single, swap_edges(t1).edges()))
    pinned = swap_edge_arrays(t1.edges(), p)
    for k, e in enumerate(pinned):
        assert np.array_equal(e[0], p[k]) and np.array_equal(e[-1], p[(k + 1) % 4])
    # a batch of two tiles (the second moved) gives each tile its own swap
    sq = Shape(np.array([[0, 0], [1, 0.2], [2, 0], [2, 1], [2, 2], [1, 2.2], [0, 2], [0.3, 1]], float), (0, 2, 4, 6))
    one = swap_edge_curves(sq.edges(), np.array([2.0, 0]), np.array([0, 2.0]))
    batch = np.stack([np.stack(sq.edges()), np.stack(sq.edges()) + [1.0, 2.0]])  # (2, 4, 3, 2)
    out = swap_edge_curves([batch[:, k] for k in range(4)], np.array([[2.0, 0]] * 2), np.array([[0, 2.0]] * 2))
    for k in range(4):
        assert np.array_equal(out[k][0], one[k]) and np.allclose(out[k][1], one[k] + [1.0, 2.0])


@pytest.mark.parametrize("rotation", ["ccw", "cw"])
@pytest.mark.parametrize("rows, cols", [(1, 2), (2, 1), (3, 4), (7, 6), (12, 12)])
def test_placement_matrices_equal_the_walk_cell_by_cell(rotation, rows, cols):
    # the vectorized transforms (lattice periodicity) are the placements' own, on both kinds of rotation
    from dataclasses import replace

    from auxfab.core.examples import example
    from auxfab.core.tiling import placement_matrices

    tess = replace(example(), rotation=rotation)
    for theta in (0.0, 0.31, -0.2):
        walk = np.stack([p.matrix for p in placements(tess, rows, cols, theta)])
        assert np.abs(placement_matrices(tess, rows, cols, theta) - walk).max() < 1e-9
    with pytest.raises(InvalidTessellation):
        placement_matrices(tess, 0, 3)

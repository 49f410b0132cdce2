"""Bounding-box ARAP and boundary recovery (auxfab.design.deform)."""

from __future__ import annotations

import numpy as np
import pytest

from auxfab.core.geometry import is_simple, rotation_matrix
from auxfab.core.model import FAMILIES, resample
from auxfab.core.tiling import dual_tessellation
from auxfab.design.deform import (
    ArapSolver,
    anchor_angles,
    arap_deform,
    bbox_mesh,
    boundary_recovery,
    deform_to_template,
)
from auxfab.design.metric import nearest_frame
from conftest import wavy_tile


def _areas(v, t):
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def _irregular(seed, n=80):
    """A wavy tile on a randomly perturbed (non-parallelogram) frame."""
    rng = np.random.default_rng(seed)
    s = wavy_tile((1.3, 0.05), (0.25, 1.0), amplitude=0.08, seed=seed)
    s = resample(s, n)
    pts = s.points.copy()
    # perturb the anchors and drag their neighbourhoods along (like a sloppy drawing)
    for a in s.anchors:
        d = rng.normal(0.0, 0.05, 2)
        idx = (a + np.arange(-4, 5)) % n
        w = 1.0 - np.abs(np.arange(-4, 5)) / 5.0
        pts[idx] += w[:, None] * d
    return s.with_points(pts)


@pytest.fixture
def example_s1(example_tessellation):
    return resample(example_tessellation.t1, 100)


def test_mesh_keeps_contour_and_covers_the_expanded_box(example_s1):
    p = example_s1.points
    mesh = bbox_mesh(p, w_margin=0.2)
    assert np.array_equal(mesh.vertices[: len(p)], p)
    size = np.ptp(p, axis=0).max()
    assert np.allclose(mesh.vertices.min(axis=0), p.min(axis=0) - 0.2 * size)
    assert np.allclose(mesh.vertices.max(axis=0), p.max(axis=0) + 0.2 * size)
    assert np.all(_areas(mesh.vertices, mesh.triangles) > 0)
    # the triangles tile the box exactly
    box = np.prod(np.ptp(mesh.vertices, axis=0))
    assert abs(_areas(mesh.vertices, mesh.triangles).sum() - box) <= 1e-9 * box
    # the contour is constrained: the inside triangles cover exactly the shape
    inside = _areas(mesh.vertices, mesh.triangles[mesh.inside]).sum()
    assert abs(inside - example_s1.area) <= 1e-9 * example_s1.area
    # scattered points outside the contour (the "bounding box" supports)
    assert (~mesh.inside).sum() > mesh.inside.sum() / 4


@pytest.mark.parametrize("family", FAMILIES)
def test_arap_moves_anchors_exactly_and_does_not_flip(example_s1, family):
    q = nearest_frame(example_s1.anchor_points, family)
    contour, mesh, y = arap_deform(example_s1.points, example_s1.anchors, q)
    assert np.array_equal(contour[list(example_s1.anchors)], q)
    a = _areas(y, mesh.triangles)
    assert np.all(a[mesh.inside] > 0), "an interior triangle flipped"
    assert np.all(a > 0), "a support triangle flipped"
    assert is_simple(contour)


@pytest.mark.parametrize("seed", range(4))
def test_arap_on_irregular_frames(seed):
    s = _irregular(seed)
    for family in FAMILIES:
        q = nearest_frame(s.anchor_points, family)
        contour, mesh, y = arap_deform(s.points, s.anchors, q)
        assert np.array_equal(contour[list(s.anchors)], q)
        assert np.all(_areas(y, mesh.triangles)[mesh.inside] > 0)


def test_arap_of_a_rigid_motion_is_that_motion(example_s1):
    r = rotation_matrix(0.7)
    t = np.array([12.0, -5.0])
    q = example_s1.anchor_points @ r.T + t
    contour, _, _ = arap_deform(example_s1.points, example_s1.anchors, q)
    expected = example_s1.points @ r.T + t
    assert np.abs(contour - expected).max() <= 1e-6 * np.ptp(expected, axis=0).max()


def test_arap_keeps_the_shape_better_than_the_affine_map(example_s1):
    """Far from the anchors the contour stays nearly rigid (local edge lengths kept)."""
    q = nearest_frame(example_s1.anchor_points, "square")
    contour, _, _ = arap_deform(example_s1.points, example_s1.anchors, q)
    src = np.column_stack([example_s1.anchor_points, np.ones(4)])
    aff, *_ = np.linalg.lstsq(src, q, rcond=None)
    affine = np.column_stack([example_s1.points, np.ones(example_s1.n)]) @ aff

    def length_change(c):
        a = np.hypot(*np.diff(np.vstack([c, c[:1]]), axis=0).T)
        b = np.hypot(*np.diff(np.vstack([example_s1.points, example_s1.points[:1]]), axis=0).T)
        return np.abs(a / b - 1).mean()

    assert length_change(contour) < length_change(affine)


def test_factorization_is_reused_for_other_targets(example_s1):
    mesh = bbox_mesh(example_s1.points)
    solver = ArapSolver(mesh, np.asarray(example_s1.anchors))
    lu = solver.lu
    for family in ("square", "rhombus"):
        q = nearest_frame(example_s1.anchor_points, family)
        y = solver.solve(q)
        assert solver.lu is lu
        assert np.array_equal(y[list(example_s1.anchors)], q)


def test_boundary_recovery_restores_local_angles(example_s1):
    q = nearest_frame(example_s1.anchor_points, "square")
    res = deform_to_template(example_s1.points, example_s1.anchors, q)
    t_max = max(1, round(0.05 * example_s1.n))
    inner = (t_max + 1) // 2
    for a in example_s1.anchors:
        before = anchor_angles(example_s1.points, a, inner)
        assert np.allclose(anchor_angles(res.recovered, a, inner), before, atol=1e-9)
        # ARAP alone changed them (the frame corner angle changed)
        assert not np.allclose(anchor_angles(res.arap, a, inner), before, atol=1e-3)
    # anchors stay on the template; points far from every anchor keep the ARAP position
    assert np.array_equal(res.recovered[list(example_s1.anchors)], q)
    far = np.ones(example_s1.n, bool)
    for a in example_s1.anchors:
        far[(a + np.arange(-t_max, t_max + 1)) % example_s1.n] = False
    assert np.array_equal(res.recovered[far], res.arap[far])
    assert is_simple(res.recovered)


def test_recovery_of_an_undeformed_shape_is_the_identity():
    s = dual_tessellation(wavy_tile((1.0, 0.0), (0.0, 1.0))).t1
    out = boundary_recovery(s.points, s.points, s.anchors)
    assert np.allclose(out, s.points, atol=1e-12)


def test_long_contours_follow_a_coarse_mesh(example_tessellation):
    s = resample(example_tessellation.t1, 400)
    q = nearest_frame(s.anchor_points, "square")
    contour, mesh, y = arap_deform(s.points, s.anchors, q, max_points=120)
    assert mesh.n_contour <= 130
    assert np.array_equal(contour[list(s.anchors)], q)
    assert np.all(_areas(y, mesh.triangles) > 0)
    assert is_simple(contour)
    # the mesh's own contour points are reproduced exactly by the piecewise-linear map
    idx = [int(np.flatnonzero((s.points == v).all(axis=1))[0]) for v in mesh.vertices[: mesh.n_contour]]
    assert np.array_equal(contour[idx], y[: mesh.n_contour])
    # and the dense result agrees with meshing every point, up to the mesh resolution
    full, _, _ = arap_deform(s.points, s.anchors, q, max_points=400)
    assert np.abs(full - contour).max() < 0.05 * np.ptp(s.points, axis=0).max()

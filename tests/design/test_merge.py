"""Correspondence and the λ merge (auxfab.design.merge)."""

from __future__ import annotations

import numpy as np
import pytest

from auxfab.core.errors import InvalidTessellation
from auxfab.core.geometry import rotation_matrix
from auxfab.core.model import Shape
from auxfab.core.records import OptimizeOptions
from auxfab.core.tiling import swap_edge_arrays, swap_edges
from auxfab.design.merge import (
    contour_of,
    correspond_edges,
    edge_deviation,
    match_anchors,
    merge_edges,
    relabel,
    search_lambda,
)
from auxfab.design.similarity import similarity
from conftest import exact, wavy_tile


def _moved(shape, angle=0.8, scale=1.7, offset=(40.0, -3.0)):
    return shape.transformed(rotation_matrix(angle) * scale, offset)


@pytest.mark.parametrize("shift", range(4))
def test_match_anchors_finds_the_labelling_and_aligns(shift):
    t = exact((1.4, 0.1), (0.3, 1.0), amplitude=0.1, seed=3)
    s2 = relabel(_moved(t.t2), shift)
    m = match_anchors(t.t1, s2)
    assert (m.shift + shift) % 4 == 0
    assert m.deviation.max() < 1e-9
    assert np.allclose(m.s2.anchor_points, t.t1.anchor_points, atol=1e-9)
    # the other labellings are clearly worse
    assert np.sort(m.costs)[1] > 10 * m.costs[m.shift] + 1e-3


def test_forced_shift_is_used():
    t = exact((1.0, 0.0), (0.0, 1.0), amplitude=0.05)
    m = match_anchors(t.t1, t.t2, shift=2, limit=10.0)
    assert m.shift == 2
    assert m.s2.anchors == relabel(t.t2, 2).anchors


def test_unmatched_s2_is_rejected():
    t = exact((1.0, 0.0), (0.0, 1.0), amplitude=0.05, seed=0)
    # an S2 with large bulges of its own cannot be the dual of a nearly straight S1
    other = wavy_tile((1.0, 0.0), (0.0, 1.0), amplitude=0.4, seed=7)
    with pytest.raises(InvalidTessellation, match="does not match S1's swapped edges"):
        match_anchors(t.t1, other)
    with pytest.raises(InvalidTessellation, match="forced labelling"):
        match_anchors(t.t1, other, shift=1)


def test_edge_deviation_is_zero_for_the_exact_swap():
    t = exact((1.2, 0.0), (0.2, 0.9), amplitude=0.08, seed=5)
    assert edge_deviation(t.t1, t.t2).max() < 1e-12
    assert edge_deviation(t.t1, _moved(t.t2)).max() < 1e-9


def test_merge_endpoints_and_limits():
    t = exact((1.0, 0.0), (0.2, 1.0), amplitude=0.08, seed=2)
    corners = t.t1.anchor_points
    other = exact((1.0, 0.0), (0.2, 1.0), amplitude=0.05, seed=9)
    ea, eb = correspond_edges(t.t1, swap_edge_arrays(other.t1.edges(), corners), 90)
    assert sum(len(e) - 1 for e in ea) == 90
    for lam in (0.0, 0.3, 1.0):
        edges = merge_edges(ea, eb, lam, corners)
        for k, e in enumerate(edges):
            assert np.array_equal(e[0], corners[k]) and np.array_equal(e[-1], corners[(k + 1) % 4])
            assert np.allclose(e, lam * ea[k] + (1 - lam) * eb[k])
    # swapping twice gives the edges back
    back = swap_edge_arrays(swap_edge_arrays(ea, corners), corners)
    assert all(np.allclose(a, b) for a, b in zip(ea, back))
    p, anchors = contour_of(ea)
    assert Shape(p, anchors).isclose(Shape.from_edges(ea))


def test_search_lambda_maximizes_e_sim(example_tessellation):
    from auxfab.design.optimization import optimize_stages

    r = optimize_stages(example_tessellation)
    s1 = r.s1
    s1p = Shape(r.deformed[0], s1.anchors, "S1'")
    s2p = Shape(r.deformed[1], r.s2.anchors, "S2'")
    m = search_lambda((s1, r.s2), (s1p, s2p), r.corners, s1.n)
    assert 0.0 <= m.lam <= 1.0
    assert m.e_sim == pytest.approx(min(m.sim1.total, m.sim2.total))
    assert m.e_sim >= m.curve[:, 1].max() - 1e-12
    assert len(m.curve) > 11  # coarse and fine passes
    for s in (m.sim1, m.sim2):
        assert 0 <= s.tar <= 1 and 0 <= s.iou <= 1 and 0 <= s.insec <= 1
    # the reported λ is the one the optimizer used
    assert r.report.lam == m.lam
    # the merged S2'' is the exact swap of S1''
    merged = Shape(*contour_of(m.edges))
    s2m = swap_edges(merged)
    direct = similarity(r.s2.points, s2m.points, r.s2.anchors[0], s2m.anchors[0])
    assert direct.total == pytest.approx(m.sim2.total, abs=1e-9)


def test_elastic_correspondence_makes_features_meet():
    from auxfab.design.merge import align_edges

    x = np.linspace(0.0, 1.0, 41)
    bump = lambda c: np.column_stack([x, 0.2 * np.exp(-((x - c) / 0.06) ** 2)])  # noqa: E731
    a, b = [bump(0.35)], [bump(0.6)]
    plain = 0.5 * (a[0] + b[0])
    ea, eb = align_edges(a, b)
    elastic = 0.5 * (ea[0] + eb[0])
    # arc-length blending leaves two half-height bumps; the elastic one keeps one bump in between
    assert plain[:, 1].max() < 0.12
    assert elastic[:, 1].max() > 0.17 and 0.4 < elastic[np.argmax(elastic[:, 1]), 0] < 0.55
    # each output is its input curve, ends exact, same point count
    for src, out in ((a[0], ea[0]), (b[0], eb[0])):
        assert len(out) == len(src) and np.array_equal(out[[0, -1]], src[[0, -1]])
        assert np.allclose(np.interp(out[:, 0], src[:, 0], src[:, 1]), out[:, 1], atol=2e-3)


def _bumped_square(bumps: dict[int, float], per_edge: int = 25) -> Shape:
    """The unit square with a Gaussian bump of height ``bumps[k]`` (outwards) in the middle of edge ``k``."""
    c = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    t = np.linspace(0.0, 1.0, per_edge)[:-1]
    edges = []
    for k in range(4):
        d = c[(k + 1) % 4] - c[k]
        h = bumps.get(k, 0.0) * np.exp(-(((t - 0.5) / 0.15) ** 2))
        edges.append(c[k] + t[:, None] * d + h[:, None] * np.array([d[1], -d[0]]))
    m = per_edge - 1
    return Shape(np.vstack(edges), (0, m, 2 * m, 3 * m))


def test_edge_merge_leans_each_edge_towards_its_figure():
    # S1's feature lies on T1 edge 0, S2's on the curve that is T1 edge 1: one λ must trade them off,
    # a λ per edge keeps more of each
    s1 = _bumped_square({0: 0.25})
    s2 = swap_edges(_bumped_square({1: 0.25}))
    corners = s1.anchor_points
    scalar = search_lambda((s1, s2), (s1, s2), corners, s1.n, merge="scalar")
    edge = search_lambda((s1, s2), (s1, s2), corners, s1.n, merge="edge")
    assert np.all(scalar.lams == scalar.lam)
    assert edge.e_sim > scalar.e_sim + 1e-3
    assert edge.lams[0] > scalar.lam + 0.05 and edge.lams[1] < scalar.lam - 0.05
    assert edge.lam == pytest.approx(edge.lams.mean())
    assert edge.evaluations > scalar.evaluations
    # the reported terms are those of the chosen λ per edge
    merged = Shape(*contour_of(edge.edges))
    assert similarity(s1.points, merged.points).total == pytest.approx(edge.sim1.total, abs=1e-9)


def test_edge_merge_keeps_the_dual_exact_and_is_never_below_scalar(example_tessellation):
    from auxfab.design.metric import cdd, fdd, opposite
    from auxfab.design.optimization import optimize_stages
    from auxfab.mechanism.kinematics import require_exact_dual

    r = optimize_stages(example_tessellation, OptimizeOptions(merge="edge"))
    s1p = Shape(r.deformed[0], r.s1.anchors, "S1'")
    s2p = Shape(r.deformed[1], r.s2.anchors, "S2'")
    scalar = search_lambda((r.s1, r.s2), (s1p, s2p), r.corners, r.s1.n, merge="scalar")
    edge = search_lambda((r.s1, r.s2), (s1p, s2p), r.corners, r.s1.n, merge="edge")
    # it starts from the scalar best, so it cannot be worse; on the example the edges part ways
    assert edge.e_sim >= scalar.e_sim
    assert np.ptp(edge.lams) > 0.05
    assert scalar.curve.shape == edge.curve.shape and np.array_equal(scalar.curve, edge.curve)
    # the merged edges end on the frame's corners whatever their λ
    for k, e in enumerate(edge.edges):
        assert np.array_equal(e[0], r.corners[k]) and np.array_equal(e[-1], r.corners[(k + 1) % 4])
    out = r.tessellation
    require_exact_dual(out)
    assert out.t2.isclose(swap_edges(out.t1, name=out.t2.name))
    assert cdd(out.t1, out.rotation) == 0.0 and cdd(out.t2, opposite(out.rotation)) == 0.0
    assert max(fdd(out.t1, r.report.frame), fdd(out.t2, r.report.frame)) <= 1e-9
    assert r.report.lam_edges == tuple(edge.lams) and r.report.merge == "edge"


def test_unknown_merge_is_rejected(example_tessellation):
    from auxfab.design.optimization import optimize_stages

    with pytest.raises(InvalidTessellation, match="merge 'blend' is unknown; use scalar or edge"):
        optimize_stages(example_tessellation, OptimizeOptions(merge="blend"))

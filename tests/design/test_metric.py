"""Deployability metric: FDD, CDD, DepDis (metric.py, docs/geometry.md)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import least_squares

from auxfab.core.errors import InvalidShape
from auxfab.core.geometry import rotation_matrix, signed_area
from auxfab.core.model import Shape, Tessellation, resample
from auxfab.core.tiling import dual_tessellation
from auxfab.design.metric import (
    FAMILIES,
    cdd,
    cdd_edges,
    cdd_edges_batch,
    choose_family,
    depdis_batch,
    evaluate,
    fdd,
    fdd_batch,
    nearest_frame,
    opposite,
    point_weights,
    rank,
    shape_metric,
)

# Which families contain a template of each family (the nesting of docs/geometry.md).
CONTAINS = {
    "square": {"square", "rectangle", "rhombus", "parallelogram"},
    "rectangle": {"rectangle", "parallelogram"},
    "rhombus": {"rhombus", "parallelogram"},
    "parallelogram": {"parallelogram"},
}


def template(family: str) -> np.ndarray:
    """``(4, 2)`` corners ``P0..P3`` of an exact (CCW) template of ``family``."""
    u = np.array([1.0, 0.0])
    v = {
        "square": np.array([0.0, 1.0]),
        "rectangle": np.array([0.0, 0.6]),
        "rhombus": np.array([math.cos(1.1), math.sin(1.1)]),
        "parallelogram": np.array([0.45, 0.7]),
    }[family]
    return np.array([[0.0, 0.0], u, u + v, v])


def similar(p: np.ndarray, angle: float, scale: float, shift) -> np.ndarray:
    return scale * p @ rotation_matrix(angle).T + np.asarray(shift, float)


# -- FDD ------------------------------------------------------------------------

@pytest.mark.parametrize("family", FAMILIES)
def test_fdd_is_zero_for_exact_templates(family):
    rng = np.random.default_rng(7)
    for _ in range(20):
        p = similar(template(family), rng.uniform(-np.pi, np.pi), rng.uniform(0.01, 100), rng.uniform(-50, 50, 2))
        f = fdd(p)
        for fam in FAMILIES:
            if fam in CONTAINS[family]:
                assert f[fam] <= 1e-12, (family, fam, f)
            else:
                assert f[fam] > 1e-3, (family, fam, f)


@pytest.mark.parametrize("fixture, family", [
    ("square_tessellation", "square"), ("rectangle_tessellation", "rectangle"),
    ("rhombus_tessellation", "rhombus"), ("parallelogram_tessellation", "parallelogram"),
])
def test_fdd_of_exact_tessellations(request, fixture, family):
    tess = request.getfixturevalue(fixture)
    for s in tess.shapes:
        f = fdd(s)
        assert all(f[fam] <= 1e-12 for fam in CONTAINS[family]), f
        m = shape_metric(s)
        assert m.frame == family
        assert m.fdd_frame <= 1e-12


def test_nearest_frame_belongs_to_its_family():
    rng = np.random.default_rng(3)
    p = template("square") + rng.normal(0, 0.15, (50, 4, 2))
    for fam in FAMILIES:
        q = nearest_frame(p, fam)
        assert q.shape == p.shape
        # a template is its own nearest frame
        np.testing.assert_allclose(nearest_frame(q, fam), q, atol=1e-12)
        u, v = q[:, 1] - q[:, 0], q[:, 3] - q[:, 0]
        np.testing.assert_allclose(q[:, 2], q[:, 0] + u + v, atol=1e-12)  # parallelogram
        if fam in ("square", "rectangle"):
            np.testing.assert_allclose((u * v).sum(1), 0, atol=1e-12)
        if fam in ("square", "rhombus"):
            np.testing.assert_allclose(np.linalg.norm(u, axis=1), np.linalg.norm(v, axis=1), atol=1e-12)


def random_quads(rng, count, noise=0.35):
    """Perturbed unit squares (mostly convex, CCW)."""
    return template("square") + rng.normal(0.0, noise, (count, 4, 2))


quad = st.lists(st.floats(-0.45, 0.45), min_size=8, max_size=8).map(
    lambda xs: template("square") + np.array(xs).reshape(4, 2))


@settings(max_examples=150, deadline=None)
@given(p=quad, angle=st.floats(-np.pi, np.pi), log_scale=st.floats(-3, 3), shift=st.tuples(st.floats(-50, 50),
                                                                                         st.floats(-50, 50)))
def test_fdd_is_invariant_under_similarity(p, angle, log_scale, shift):
    scale = 10.0**log_scale
    a = fdd(p)
    b = fdd(similar(p, angle, scale, np.asarray(shift) * scale))
    for fam in FAMILIES:
        assert b[fam] == pytest.approx(a[fam], rel=1e-9, abs=1e-12), fam


@settings(max_examples=300, deadline=None)
@given(p=st.one_of(quad, st.lists(st.floats(-10, 10), min_size=8, max_size=8)
                   .map(lambda xs: np.array(xs).reshape(4, 2))))
def test_fdd_families_are_ordered(p):
    if np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1).sum() < 1e-6:
        return  # all corners in one point: no perimeter to divide by
    f = fdd(p)
    eps = 1e-12
    assert f["square"] >= f["rectangle"] - eps
    assert f["square"] >= f["rhombus"] - eps
    assert f["rectangle"] >= f["parallelogram"] - eps
    assert f["rhombus"] >= f["parallelogram"] - eps
    assert all(v >= 0 for v in f.values())


# Brute force: the definition written out as a nonlinear least-squares problem
# over position c, rotation phi and size, solved by multistart.

_RECT = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
_RHOMB = np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, 0.0], [0.0, 1.0]])


def _model(family, x):
    c, phi = x[:2], x[2]
    if family == "square":
        t = _RECT * x[3]
    elif family == "rectangle":
        t = _RECT * x[3:5]
    else:  # rhombus: half-diagonals along the rotated axes
        t = _RHOMB * x[3:5]
    return c + t @ rotation_matrix(phi).T


def brute_fdd(p: np.ndarray, family: str, rng, starts: int = 12) -> float:
    size = np.linalg.norm(p - p.mean(0), axis=1).mean()
    best = np.inf
    for _ in range(starts):
        x0 = np.concatenate([p.mean(0), [rng.uniform(-np.pi, np.pi)],
                             rng.uniform(0.2, 1.5, 1 if family == "square" else 2) * size])
        res = least_squares(lambda x: (_model(family, x) - p).ravel(), x0, xtol=1e-15, ftol=1e-15, gtol=1e-15)
        best = min(best, float((res.fun**2).sum()))
    per = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1).sum()
    return math.sqrt(best) / per


@pytest.mark.parametrize("family", ["square", "rectangle", "rhombus"])
def test_fdd_closed_forms_match_brute_force(family):
    rng = np.random.default_rng({"square": 1, "rectangle": 2, "rhombus": 3}[family])
    quads = random_quads(rng, 12)
    quads[::3] = similar(quads[::3], 0.7, 3.0, (5.0, -2.0))
    closed = fdd_batch(quads, (family,))[family]
    for p, c in zip(quads, closed):
        b = brute_fdd(p, family, rng)
        assert c <= b + 1e-12  # the closed form is a true minimum: nothing beats it
        assert c == pytest.approx(b, abs=1e-9)


def test_fdd_parallelogram_matches_linear_least_squares():
    rng = np.random.default_rng(11)
    quads = random_quads(rng, 30)
    closed = fdd_batch(quads, ("parallelogram",))["parallelogram"]
    for p, c in zip(quads, closed):
        # Q_k = c + A t_k for any 2x2 A: linear in (c, A)
        design = np.column_stack([np.ones(4), _RECT])  # (4, 3)
        coef, *_ = np.linalg.lstsq(design, p, rcond=None)
        resid = p - design @ coef
        per = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1).sum()
        assert c == pytest.approx(np.linalg.norm(resid) / per, abs=1e-12)


def test_fdd_unknown_family_and_bad_shapes():
    with pytest.raises(InvalidShape, match="unknown"):
        nearest_frame(template("square"), "kite")
    with pytest.raises(InvalidShape, match=r"\(B, 4, 2\)"):
        fdd_batch(np.zeros((3, 5, 2)))


# -- family choice ------------------------------------------------------------

def _f(sq, re, rh, pa):
    return {"square": sq, "rectangle": re, "rhombus": rh, "parallelogram": pa}


@pytest.mark.parametrize("values, tol, expected", [
    (_f(0.015, 0.012, 0.02, 0.01), 0.01, "square"),       # square within tolerance wins
    (_f(0.025, 0.012, 0.015, 0.01), 0.01, "rectangle"),   # the better of rectangle and rhombus
    (_f(0.025, 0.015, 0.012, 0.01), 0.01, "rhombus"),
    (_f(0.05, 0.03, 0.04, 0.01), 0.01, "parallelogram"),  # none within: the parallelogram
    (_f(0.05, 0.03, 0.04, 0.01), 0.05, "square"),
    (_f(0.0, 0.0, 0.0, 0.0), 0.0, "square"),
])
def test_choose_family_rule(values, tol, expected):
    assert choose_family(values, tol) == expected
    assert choose_family(values, tol, "auto") == expected
    for fam in FAMILIES:
        assert choose_family(values, tol, fam) == fam
    with pytest.raises(InvalidShape, match="unknown"):
        choose_family(values, tol, "kite")


def test_family_choice_on_a_nearly_rectangular_frame():
    p = template("rectangle") + np.array([[0, 0], [0.004, 0.002], [0, -0.003], [0.002, 0]])
    f = fdd(p)
    assert choose_family(f) == "rectangle"
    assert choose_family(f, tolerance=0.0) == "parallelogram"
    assert choose_family(f, tolerance=1.0) == "square"


# -- CDD ------------------------------------------------------------------------

def _fold(a: float) -> float:
    """Angle between two undirected lines, in [0, pi/2]."""
    a = abs(a) % math.pi
    return min(a, math.pi - a)


def _theta(c, p, q) -> float:
    """Angle between segment p->q and the tangent at p of the circle about c through p."""
    segment = math.atan2(q[1] - p[1], q[0] - p[0])
    tangent = math.atan2(p[0] - c[0], -(p[1] - c[1]))  # radius (rx, ry) turned by +90 degrees
    return _fold(segment - tangent)


# Edge 0 is a 4-point hook (0,0) -> (2,0) -> (3,1) -> (1.2,0.5); the other edges are straight.
HOOK = [(0.0, 0.0), (2.0, 0.0), (3.0, 1.0), (1.2, 0.5)]
HOOKED = Shape(np.array(HOOK + [(1.2, 1.75), (1.2, 3.0), (0.1, 2.75), (-1.0, 2.5), (-0.5, 1.25)]), (0, 3, 5, 7), "hook")


def test_hooked_shape_is_as_constructed():
    assert signed_area(HOOKED.points) > 0 and HOOKED.anchors == (0, 3, 5, 7)
    np.testing.assert_array_equal(HOOKED.edge(0), np.array(HOOK))


def _weight(points, j) -> float:
    """CDD weight of point ``j`` of a closed contour: 100 times its half-segments' share of the perimeter."""
    pts = [tuple(p) for p in np.asarray(points).tolist()]
    n = len(pts)
    perimeter = sum(math.dist(pts[i], pts[(i + 1) % n]) for i in range(n))
    share = 0.5 * (math.dist(pts[j - 1], pts[j]) + math.dist(pts[j], pts[(j + 1) % n]))
    return 100 * share / perimeter


def test_cdd_by_hand_ccw_turn():
    # CCW turn: hinged at the start, c = p0. Distances from c: p1 = 2, p2 = sqrt(10), p3 = 1.3.
    p0, p1, p2, p3 = HOOK
    c = p0
    assert math.dist(c, p3) < math.dist(c, p1) < math.dist(c, p2)
    # p1 is obstructed by p3 only (p2 is farther), p2 by p3 only: the mean of one angle is that angle
    w = [_weight(HOOKED.points, j) for j in range(4)]
    expected = (w[1] * _theta(c, p1, p3) + w[2] * _theta(c, p2, p3)) / math.pi
    e = cdd_edges(HOOKED, "ccw")
    assert e[0] == pytest.approx(expected, rel=1e-12)
    assert expected > 0.1
    np.testing.assert_array_equal(e[1:], 0.0)
    assert cdd(HOOKED, "ccw") == pytest.approx(expected, rel=1e-12)


def test_cdd_by_hand_cw_turn():
    # CW turn: hinged at the end, walk q = p3, p2, p1, p0 from c = p3.
    p0, p1, p2, p3 = HOOK
    q0, q1, q2, q3 = p3, p2, p1, p0
    c = q0
    d1, d2, d3 = math.dist(c, q1), math.dist(c, q2), math.dist(c, q3)
    assert d2 < d3 < d1
    # q1 is obstructed by q2 and q3: the mean of their angles weighted by their length shares
    # (the contour points p1 and p0); q2 is not obstructed (q3 is farther)
    w = [_weight(HOOKED.points, j) for j in range(4)]
    mean = (w[1] * _theta(c, q1, q2) + w[0] * _theta(c, q1, q3)) / (w[1] + w[0])
    expected = w[2] * mean / math.pi
    e = cdd_edges(HOOKED, "cw")
    assert e[0] == pytest.approx(expected, rel=1e-12)
    np.testing.assert_array_equal(e[1:], 0.0)
    # the two directions differ on this edge
    assert abs(e[0] - cdd_edges(HOOKED, "ccw")[0]) > 1e-3


def _paper_cdd_edge(walk: np.ndarray) -> float:
    """Paper Eq. 3 for one walked edge, written out: sum over points of the mean angle / pi."""
    c = walk[0]
    # squared distances from the differences, as metric.py rounds them: a regular polygon has
    # pairs at equal distance from the hinge, and both sides must break those ties alike
    r2 = [(x - c[0]) * (x - c[0]) + (y - c[1]) * (y - c[1]) for x, y in walk.tolist()]
    total = 0.0
    for i in range(1, len(walk)):
        angles = [_theta(c, walk[i], walk[k]) for k in range(i + 1, len(walk)) if r2[k] < r2[i]]
        if angles:
            total += sum(angles) / (math.pi * len(angles))
    return total


def test_cdd_on_100_evenly_spaced_points_is_the_papers_sum():
    # a regular 100-gon: every segment has the same length, so every weight is 1; edge 0 runs
    # over 60 % of the circle and comes back towards its hinge after the antipode
    t = 2 * np.pi * np.arange(100) / 100
    s = Shape(np.column_stack([np.cos(t), np.sin(t)]), (0, 60, 75, 90), "ring")
    np.testing.assert_allclose(point_weights(s.points[None]), 1.0, rtol=1e-12)
    for turn in ("ccw", "cw"):
        e = cdd_edges(s, turn)
        for k in range(4):
            walk = s.edge(k) if turn == "ccw" else s.edge(k)[::-1]
            assert e[k] == pytest.approx(_paper_cdd_edge(walk), rel=1e-12, abs=0)
        assert e[0] > 1.0


def zigzag_tile(per_edge: int) -> Shape:
    """A unit-square tile whose bottom edge is a Z walking back towards its hinge (from either end).

    The same smooth curve at every ``per_edge``; about a third of the bottom
    edge is obstructed, the other edges are radially monotone.
    """
    t = np.arange(per_edge) / per_edge
    s = np.sin(2 * np.pi * t)
    edges = [np.column_stack([t + 0.3 * s, 0.12 * s]), np.column_stack([1 + 0.08 * np.sin(np.pi * t), t]),
             np.column_stack([1 - t, 1 + 0.05 * s]), np.column_stack([np.zeros(per_edge), 1 - t])]
    k = per_edge
    return Shape(np.vstack(edges), (0, k, 2 * k, 3 * k), "zigzag")


# Resolution independence (docs/geometry.md): CDD weighs each point by its share of the
# contour length, so resamplings of one curve estimate one value. What is left is the error
# of sampling the curve: at 100 points a point is 1 % of the contour and the obstructed
# stretch of the zigzag holds 8 of them, so the onset and the end of the obstruction fall
# anywhere in a point's share; from 1,000 points on the values settle.
RESOLUTION_TOL = {100: 0.15, 1000: 0.01}


@pytest.mark.parametrize("rotation", ["ccw", "cw"])
def test_depdis_does_not_depend_on_the_sampling(rotation):
    tess = dual_tessellation(zigzag_tile(5000), rotation=rotation)
    at = {n: evaluate(tess.replace(t1=resample(tess.t1, n), t2=resample(tess.t2, n))).depdis
          for n in (100, 1000, 5000)}
    assert at[5000] > 1.0  # obstructed: there is something to agree on
    for n, tol in RESOLUTION_TOL.items():
        assert at[n] == pytest.approx(at[5000], rel=tol), at
    # the paper's plain sum grows with the point count (50 times from 100 to 5,000 points):
    # each point of the 5,000 weighs 1/50 of a point of the 100
    w = point_weights(resample(tess.t1, 5000).points[None])
    assert w.mean() == pytest.approx(100 / 5000, rel=1e-12)


# Peak memory of a 10,000-point `auxfab metric` (the case: 4 GB of pair indices and a
# MemoryError before). VmHWM is the child's own peak since exec.
_CHILD = """
import contextlib, io, json, sys
from auxfab.cli import main
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    code = main(sys.argv[1:])
with open("/proc/self/status") as f:
    peak_kb = next(int(x.split()[1]) for x in f if x.startswith("VmHWM:"))
print(json.dumps({"code": code, "peak_mb": peak_kb / 1024, "doc": json.loads(buf.getvalue())}))
"""


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="reads VmHWM from /proc")
def test_metric_of_a_10000_point_pair_in_bounded_memory(tmp_path, example_tessellation):
    from auxfab import io

    ex = example_tessellation
    big = ex.replace(t1=resample(ex.t1, 10_000), t2=resample(ex.t2, 10_000))
    path = io.write(big, tmp_path / "big.json")
    p = subprocess.run([sys.executable, "-c", _CHILD, "metric", str(path), "--rotation", "auto", "--json"],
                       capture_output=True, text=True, timeout=600,
                       env=dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1"))
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    assert r["code"] == 0
    assert r["peak_mb"] < 500, r["peak_mb"]
    (res,) = r["doc"]["results"]
    assert res["rotation"] == "cw"  # as at the example's own 100 points
    # the same geometry at half the points gives the same DepDis (RESOLUTION_TOL at 1,000 and up)
    half = evaluate(ex.replace(t1=resample(ex.t1, 5000), t2=resample(ex.t2, 5000), rotation=res["rotation"]))
    assert res["depdis"] == pytest.approx(half.depdis, rel=RESOLUTION_TOL[1000])
    assert res["depdis"] > 0.1


@pytest.mark.parametrize("fixture", ["square_tessellation", "rectangle_tessellation", "rhombus_tessellation",
                                     "parallelogram_tessellation"])
def test_cdd_is_zero_for_radially_monotone_edges(request, fixture):
    tess = request.getfixturevalue(fixture)
    for s in tess.shapes:
        for turn in ("ccw", "cw"):
            # precondition: distance to the hinge end grows strictly along every edge
            for e in s.edges():
                walk = e if turn == "ccw" else e[::-1]
                assert np.all(np.diff(np.linalg.norm(walk - walk[0], axis=1)) > 0)
            np.testing.assert_array_equal(cdd_edges(s, turn), 0.0)


def _monotone_edge(radii_steps, angles):
    r = np.concatenate([[0.0], np.cumsum(radii_steps)])
    a = np.concatenate([[0.0], angles])
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def _edge_cdd(edge: np.ndarray, turn: str = "ccw") -> float:
    # edge 0 of a (not necessarily simple) point list; the other three edges are single segments
    tail = edge[-1] + np.array([[0.0, 1.0], [-1.0, 1.0], [-1.0, 0.0]])
    pts = np.vstack([edge, tail])
    m = len(edge) - 1
    return float(cdd_edges_batch(pts[None], np.array([[0, m, m + 1, m + 2]]), turn)[0, 0])


@settings(max_examples=100, deadline=None)
@given(data=st.data(), m=st.integers(2, 30))
def test_cdd_zero_iff_radially_monotone(data, m):
    steps = np.array(data.draw(st.lists(st.floats(0.01, 1.0), min_size=m, max_size=m)))
    angles = np.array(data.draw(st.lists(st.floats(-1.5, 1.5), min_size=m, max_size=m)))
    edge = _monotone_edge(steps, angles)
    assert _edge_cdd(edge) == 0.0
    # move one later point closer to the hinge than an earlier one: obstructed
    j = data.draw(st.integers(2, m))
    bent = edge.copy()
    r_prev = np.linalg.norm(edge[j - 1])
    bent[j] = edge[j] / np.linalg.norm(edge[j]) * r_prev * 0.5
    assert _edge_cdd(bent) > 0.0


def test_cdd_directions_mirror_each_other(example_tessellation):
    # mirroring swaps the turn direction: edge j of the mirror walked CCW is edge 3 - j walked CW
    for s in example_tessellation.shapes:
        m = s.transformed(np.diag([-1.0, 1.0]))
        np.testing.assert_array_equal(m.anchor_points[0], s.anchor_points[0] * [-1, 1])
        for turn in ("ccw", "cw"):
            np.testing.assert_allclose(cdd_edges(m, opposite(turn)), cdd_edges(s, turn)[::-1], rtol=1e-12, atol=0)


def test_example_has_obstructions_in_both_directions(example_tessellation):
    vals = {turn: np.concatenate([cdd_edges(s, turn) for s in example_tessellation.shapes]) for turn in ("ccw", "cw")}
    assert vals["ccw"].max() > 0.05 and vals["cw"].max() > 0.05
    assert (vals["ccw"] == 0).any()


# -- DepDis ------------------------------------------------------------------------

def test_shape_metric_adds_up(example_tessellation):
    for s in example_tessellation.shapes:
        for turn in ("ccw", "cw"):
            for frame in ("auto",) + FAMILIES:
                m = shape_metric(s, turn, frame)
                assert m.fdd == fdd(s)
                assert m.frame == (choose_family(m.fdd) if frame == "auto" else frame)
                assert m.fdd_frame == m.fdd[m.frame]
                assert m.cdd == pytest.approx(sum(m.cdd_edges), abs=0)
                assert m.depdis == m.fdd_frame + m.cdd


def test_evaluate_takes_the_worse_shape_and_opposite_turns(example_tessellation):
    for rotation in ("ccw", "cw"):
        t = example_tessellation.replace(rotation=rotation)
        m = evaluate(t)
        assert m.shapes[0].turn == rotation and m.shapes[1].turn == opposite(rotation)
        assert m.shapes[1].cdd == cdd(t.t2, opposite(rotation))
        assert m.depdis == max(s.depdis for s in m.shapes)


def _batch_shapes(example_tessellation, n=100):
    rng = np.random.default_rng(5)
    shapes = [resample(s, n) for s in example_tessellation.shapes] + [resample(HOOKED, n)]
    for k in range(6):
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        r = 1 + 0.3 * np.sin(rng.integers(2, 6) * t + rng.uniform(0, 6)) * rng.uniform(0.2, 1)
        pts = np.column_stack([r * np.cos(t), r * np.sin(t)]) * rng.uniform(1, 50)
        anchors = tuple(sorted(rng.choice(n, 4, replace=False).tolist()))
        shapes.append(Shape(pts, anchors, f"r{k}"))
    return shapes


@pytest.mark.parametrize("frame", ("auto",) + FAMILIES)
def test_depdis_batch_equals_per_shape_values(example_tessellation, frame):
    shapes = _batch_shapes(example_tessellation)
    pts = np.stack([s.points for s in shapes])
    anc = np.array([s.anchors for s in shapes])
    for turn in ("ccw", "cw"):
        batch = depdis_batch(pts, anc, turn, frame)
        single = [shape_metric(s, turn, frame).depdis for s in shapes]
        np.testing.assert_allclose(batch, single, rtol=1e-12, atol=1e-15)
    # mixed turns per shape
    signs = np.where(np.arange(len(shapes)) % 2 == 0, 1, -1)
    batch = depdis_batch(pts, anc, signs, frame)
    single = [shape_metric(s, "ccw" if g > 0 else "cw", frame).depdis for s, g in zip(shapes, signs)]
    np.testing.assert_allclose(batch, single, rtol=1e-12, atol=1e-15)
    # small chunks give the same result
    np.testing.assert_allclose(cdd_edges_batch(pts, anc, "ccw", chunk=3), cdd_edges_batch(pts, anc, "ccw"),
                               rtol=0, atol=0)


def test_depdis_batch_over_anchor_placements(example_tessellation):
    # the same contour with many candidate anchor placements
    s = resample(example_tessellation.t1, 100)
    rng = np.random.default_rng(9)
    anc = np.sort(np.stack([rng.choice(100, 4, replace=False) for _ in range(40)]), axis=1)
    batch = depdis_batch(np.broadcast_to(s.points, (40, 100, 2)), anc, "ccw")
    single = [shape_metric(Shape(s.points, tuple(a)), "ccw").depdis for a in anc.tolist()]
    np.testing.assert_allclose(batch, single, rtol=1e-12, atol=1e-15)
    with pytest.raises(InvalidShape, match="unknown"):
        depdis_batch(s.points[None], np.array([s.anchors]), "ccw", "kite")


def test_metric_of_clockwise_input_equals_ccw(example_tessellation):
    for s in example_tessellation.shapes:
        n = s.n
        a0, a1, a2, a3 = s.anchors
        cw = Shape(s.points[::-1].copy(), (n - 1 - a0, n - 1 - a3, n - 1 - a2, n - 1 - a1), s.name)
        for turn in ("ccw", "cw"):
            assert shape_metric(cw, turn) == shape_metric(s, turn)
    t = example_tessellation
    flipped = Tessellation(*(Shape(x.points[::-1].copy(),
                                   tuple(x.n - 1 - x.anchors[i] for i in (0, 3, 2, 1)), x.name) for x in t.shapes))
    assert evaluate(flipped) == evaluate(t)


def test_rank_orders_by_depdis(example_tessellation, parallelogram_tessellation, rhombus_tessellation):
    items = [("example", example_tessellation), ("par", parallelogram_tessellation), ("rh", rhombus_tessellation)]
    ranked = rank(items)
    values = [m.depdis for _, m in ranked]
    assert values == sorted(values)
    assert ranked[-1][0] == "example"
    assert {label for label, _ in ranked} == {"example", "par", "rh"}

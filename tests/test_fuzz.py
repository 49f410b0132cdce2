"""Fuzzing the metric and the optimizer with random polygons and anchors (issue 7).

Whatever contour and anchors come in, :mod:`auxfab.design.metric` and
:func:`auxfab.design.optimization.optimize` either give a valid result or raise an
:class:`~auxfab.core.errors.AuxfabError` subclass; never another exception.

A valid metric is finite, non-negative, has FDD nested by family
(square >= rectangle >= parallelogram, square >= rhombus >= parallelogram)
and does not change when the shape is scaled by a power of two.  A valid
optimization is an exact T1/T2 pair (T2 is T1's edge swap), with CDD
exactly 0 for both and the frame family's FDD at most 1e-9.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from auxfab.core.errors import AuxfabError
from auxfab.core.model import Shape, Tessellation
from auxfab.core.tiling import dual_error, swap_edges
from auxfab.design.metric import FAMILIES, cdd, evaluate, fdd, opposite, shape_metric
from auxfab.design.optimization import optimize

SETTINGS = dict(deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])

# -- strategies ---------------------------------------------------------------

scales = st.sampled_from([1.0, 1e-9, 1e-3, 1e3, 1e9])
offsets = st.sampled_from([0.0, 1.0, 1e6])


@st.composite
def star_points(draw, min_n=3, max_n=60):
    """A star-shaped polygon: sorted angles, random radii (simple unless the radii jump wildly)."""
    n = draw(st.integers(min_n, max_n))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0.0, 2 * np.pi, n))
    spread = draw(st.sampled_from([0.0, 0.2, 0.6, 0.95]))
    radii = 1.0 + spread * rng.uniform(-1.0, 1.0, n)
    aspect = draw(st.sampled_from([1.0, 1.0, 0.3, 1e-6]))
    pts = np.column_stack([np.cos(angles) * radii, aspect * np.sin(angles) * radii])
    if draw(st.booleans()):
        pts = pts[::-1]  # clockwise
    return pts * draw(scales) + draw(offsets)


@st.composite
def cloud_points(draw):
    """Random point clouds in random order (mostly self-intersecting)."""
    n = draw(st.integers(0, 30))
    coord = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
    pts = draw(st.lists(st.tuples(coord, coord), min_size=n, max_size=n))
    return np.array(pts, float).reshape(-1, 2) * draw(scales)


@st.composite
def degenerate_points(draw):
    """Collinear, repeated, non-finite or wrongly shaped point arrays."""
    kind = draw(st.sampled_from(["line", "repeat", "nan", "inf", "cols", "point", "empty", "huge"]))
    n = draw(st.integers(8, 20))
    t = np.linspace(0.0, 1.0, n)
    if kind == "line":
        return np.column_stack([t, 2 * t + 1])
    if kind == "repeat":
        p = np.column_stack([np.cos(2 * np.pi * t[:-1]), np.sin(2 * np.pi * t[:-1])])
        i = draw(st.integers(0, len(p) - 1))
        return np.insert(p, i, p[i], axis=0)
    if kind in ("nan", "inf"):
        p = np.column_stack([np.cos(2 * np.pi * t[:-1]), np.sin(2 * np.pi * t[:-1])])
        p[draw(st.integers(0, len(p) - 1)), draw(st.integers(0, 1))] = np.nan if kind == "nan" else -np.inf
        return p
    if kind == "cols":
        return np.zeros((n, 3))
    if kind == "point":
        return np.ones((n, 2))
    if kind == "empty":
        return np.zeros((0, 2))
    # coordinates near the float range
    p = np.column_stack([np.cos(2 * np.pi * t[:-1]), np.sin(2 * np.pi * t[:-1])])
    return p * 1e300


points_any = st.one_of(star_points(), star_points(min_n=8), star_points(min_n=8), cloud_points(), degenerate_points())


@st.composite
def anchor_lists(draw, n):
    """Anchor lists: mostly 4 sorted indices, sometimes 3 or 5, repeated, out of order or out of range."""
    kind = draw(st.sampled_from(["quarter"] * 4 + ["sorted"] * 3 + ["shuffled", "count", "range", "float", "bool"]))
    hi = max(n, 1)
    if kind == "quarter" and n >= 8:  # near the quarters of the contour, the usual frame corners
        start = draw(st.integers(0, n - 1))
        jitter = draw(st.lists(st.integers(-(n // 16), n // 16), min_size=4, max_size=4))
        return [(start + k * n // 4 + j) % n for k, j in enumerate(jitter)]
    if kind == "count":
        k = draw(st.sampled_from([0, 3, 5]))
        return sorted(draw(st.lists(st.integers(0, hi - 1), min_size=k, max_size=k)))
    if kind == "range":
        return draw(st.lists(st.integers(-3, hi + 3), min_size=4, max_size=4))
    if kind == "float":
        return [draw(st.sampled_from([0.5, 1.0, 2.0, math.nan, math.inf, 1e30])) for _ in range(4)]
    if kind == "bool":
        return [True, False, 2, 3]
    idx = draw(st.lists(st.integers(0, hi - 1), min_size=4, max_size=4, unique=n >= 4))
    if kind == "sorted":
        start = draw(st.integers(0, 3))
        idx = sorted(idx)
        return idx[start:] + idx[:start]  # a cyclic order need not start at the smallest index
    return idx


@st.composite
def shapes_and_anchors(draw):
    pts = draw(points_any)
    return pts, draw(anchor_lists(len(pts)))


# -- invariants -----------------------------------------------------------------

def check_shape_metric(shape: Shape, turn: str) -> None:
    m = shape_metric(shape, turn)
    values = [*m.fdd.values(), *m.cdd_edges, m.cdd, m.depdis]
    assert all(math.isfinite(x) and x >= 0.0 for x in values)
    f = m.fdd
    tol = 1e-9 * (1 + f["square"])
    assert f["square"] >= f["rectangle"] - tol and f["rectangle"] >= f["parallelogram"] - tol
    assert f["square"] >= f["rhombus"] - tol and f["rhombus"] >= f["parallelogram"] - tol
    assert m.frame in FAMILIES and m.fdd_frame == f[m.frame]
    assert m.depdis == pytest.approx(m.fdd_frame + m.cdd, abs=1e-12)
    # both terms are ratios of lengths and angles: a power-of-two scale changes nothing
    scaled = Shape(shape.points * 2.0**20, shape.anchors, shape.name)
    assert fdd(scaled) == pytest.approx(f, rel=1e-9, abs=1e-12)
    assert cdd(scaled, turn) == pytest.approx(m.cdd, rel=1e-9, abs=1e-12)


def check_optimized(out: Tessellation, rotation: str) -> None:
    t1, t2 = out.t1, out.t2
    size = float(np.ptp(t1.points, axis=0).max())
    assert dual_error(t1, t2) <= 1e-9 * size  # T2 is T1's exact edge swap
    assert cdd(t1, rotation) == 0.0 and cdd(t2, opposite(rotation)) == 0.0
    family = out.frame.family
    assert fdd(t1, family) <= 1e-9 and fdd(t2, family) <= 1e-9
    assert out.metadata["report"]["cdd_after"] == [0.0, 0.0]


# -- the fuzz tests ---------------------------------------------------------------

@settings(max_examples=60, **SETTINGS)
@given(shapes_and_anchors(), st.sampled_from(["ccw", "cw"]))
def test_metric_gives_a_valid_value_or_an_auxfab_error(case, turn):
    pts, anchors = case
    try:
        shape = Shape(pts, anchors, "fuzz")
    except AuxfabError as exc:
        event(f"refused: {type(exc).__name__}")
        return
    event("metric")
    # a shape that was accepted is a simple CCW polygon with 4 anchors in cyclic order
    assert len(shape.anchors) == 4 and shape.area > 0
    check_shape_metric(shape, turn)


@settings(max_examples=40, **SETTINGS)
@given(star_points(min_n=8), star_points(min_n=8), st.data())
def test_metric_of_two_shapes_is_valid_or_an_auxfab_error(p1, p2, data):
    try:
        s1 = Shape(p1, data.draw(anchor_lists(len(p1))), "S1")
        s2 = Shape(p2, data.draw(anchor_lists(len(p2))), "S2")
        tess = Tessellation(s1, s2, rotation=data.draw(st.sampled_from(["ccw", "cw"])))
    except AuxfabError:
        return
    m = evaluate(tess)
    assert m.depdis == max(s.depdis for s in m.shapes)
    check_shape_metric(s1, tess.rotation)
    check_shape_metric(s2, opposite(tess.rotation))


@st.composite
def tessellation_inputs(draw):
    """S1 and S2 near a dihedral pair: random T1 on a random parallelogram and its edge swap, both
    with noise, S2 turned, scaled, moved and labelled from another corner; sometimes bad anchors."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    a, b = rng.uniform(0.5, 2.0, 2)
    ang = rng.uniform(np.radians(50), np.radians(130))
    u, v = np.array([a, 0.0]), b * np.array([np.cos(ang), np.sin(ang)])
    corners = [np.zeros(2), u, u + v, v]
    amp = draw(st.sampled_from([0.0, 0.05, 0.15, 0.3]))
    edges = []
    for k in range(4):
        p, q = corners[k], corners[(k + 1) % 4]
        t = np.sort(rng.uniform(0.0, 1.0, int(rng.integers(1, 14))))
        d = q - p
        off = amp * rng.uniform(-1.0, 1.0, len(t)) * np.sin(np.pi * t)
        edges.append(np.vstack([p, p + t[:, None] * d + off[:, None] * np.array([-d[1], d[0]]), q]))
    try:
        t1 = Shape.from_edges(edges)
        t2 = swap_edges(t1)
    except AuxfabError:  # the random edges cross: the test sees the refusal
        raw = np.vstack([e[:-1] for e in edges])
        return [raw, raw], [[0, 1, 2, 3], [0, 1, 2, 3]]
    noise = draw(st.sampled_from([0.0, 0.003, 0.02]))
    p1 = t1.points + noise * rng.normal(size=t1.points.shape)
    p2 = t2.points + noise * rng.normal(size=t2.points.shape)
    turn = draw(st.floats(0.0, 2 * np.pi))
    rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    p2 = p2 @ rot.T * draw(st.sampled_from([1.0, 0.5, 3.0])) + rng.uniform(-5.0, 5.0, 2)
    shift = draw(st.integers(0, 3))
    a1, a2 = list(t1.anchors), list(np.roll(t2.anchors, -shift))
    if draw(st.integers(0, 5)) == 0:
        a1 = draw(anchor_lists(len(p1)))
    scale = draw(scales)
    return [p1 * scale, p2 * scale], [a1, a2]


@settings(max_examples=25, **SETTINGS)
@given(tessellation_inputs(), st.sampled_from(["ccw", "cw"]), st.sampled_from(["auto", "square", "parallelogram"]))
@example(  # issue 7: 1e9-scale input; Triangle read the area switch "a1.2e+18" as 1.2 and never finished
    ([np.array([[np.cos(t), np.sin(t)] for t in np.linspace(0, 2 * np.pi, 24, endpoint=False)]) * 1e9] * 2,
     [[0, 6, 12, 18], [0, 6, 12, 18]]), "ccw", "auto")
def test_optimize_gives_an_exact_deployable_pair_or_an_auxfab_error(case, rotation, frame):
    (p1, p2), (a1, a2) = case
    try:
        tess = Tessellation(Shape(p1, a1, "S1"), Shape(p2, a2, "S2"), rotation=rotation)
    except AuxfabError as exc:
        event(f"refused input: {type(exc).__name__}")
        return
    try:
        out = optimize(tess, frame=frame, points=40)
    except AuxfabError as exc:
        event(f"optimize refused: {type(exc).__name__}")
        assert str(exc).strip() and "\n" not in str(exc).strip()
        return
    event("optimized")
    check_optimized(out, rotation)

"""Validation and orientation of the frozen value types (model.py, docs/geometry.md)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auxfab.core.errors import AuxfabError, InvalidShape, InvalidTessellation
from auxfab.core.geometry import signed_area
from auxfab.core.model import Frame, Shape, Tessellation


def octagon_points(n: int = 12) -> np.ndarray:
    """A CCW convex ``n``-gon (radius 1)."""
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([np.cos(t), np.sin(t)])


GOOD = octagon_points(12)
GOOD_ANCHORS = (0, 3, 6, 9)


def test_good_shape_is_kept_as_given():
    s = Shape(GOOD, GOOD_ANCHORS, "ok")
    assert s.anchors == GOOD_ANCHORS
    np.testing.assert_array_equal(s.points, GOOD)
    assert s.area > 0


# -- every validation error of the issue ------------------------------------

def _zigzag_line(n=8):
    # out and back along a line: no duplicate consecutive points, zero area
    x = np.concatenate([np.arange(n // 2 + 1), np.arange(n // 2 - 1, 0, -1) + 0.5])[:n]
    return np.column_stack([x, np.zeros_like(x)])


def _bowtie():
    # an asymmetric figure eight: crosses itself, non-zero signed area
    return np.array([[0, 0], [1, 1], [2, 2], [4, 3.5], [3, 0], [2, 1], [1, 2], [0, 3]], float)


def _symmetric_bowtie():
    # zero signed area, but it is a crossing, not a line
    return np.array([[0, 0], [1, 1], [2, 2], [3, 3], [3, 0], [2, 1], [1, 2], [0, 3]], float)


def _duplicate():
    p = GOOD.copy()
    p[5] = p[4]
    return p


def _nan():
    p = GOOD.copy()
    p[7, 1] = np.nan
    return p


def _inf():
    p = GOOD.copy()
    p[2, 0] = np.inf
    return p


BAD = {
    "three anchors": (GOOD, (0, 4, 8), "exactly 4"),
    "five anchors": (GOOD, (0, 2, 4, 6, 8), "exactly 4"),
    "no anchors": (GOOD, (), "exactly 4"),
    "not cyclic": (GOOD, (0, 6, 3, 9), "cyclic order"),
    "not cyclic (swapped end)": (GOOD, (0, 3, 9, 6), "cyclic order"),
    "out of range": (GOOD, (0, 3, 6, 12), "out of range"),
    "negative": (GOOD, (-1, 3, 6, 9), "out of range"),
    "repeated": (GOOD, (0, 3, 3, 9), "repeated"),
    "non-integer anchor": (GOOD, (0, 3.5, 6, 9), "integer"),
    "string anchor": (GOOD, ("a", 3, 6, 9), "integer"),
    "too few points": (octagon_points(7), (0, 2, 4, 6), "at least 8"),
    "nan": (_nan(), GOOD_ANCHORS, "non-finite"),
    "inf": (_inf(), GOOD_ANCHORS, "non-finite"),
    "zero area": (_zigzag_line(), (0, 2, 4, 6), "zero area"),
    "self-intersecting": (_bowtie(), (0, 2, 4, 6), "intersects itself"),
    "self-intersecting, zero signed area": (_symmetric_bowtie(), (0, 2, 4, 6), "intersects itself"),
    "duplicate consecutive": (_duplicate(), GOOD_ANCHORS, "duplicate consecutive"),
    "duplicate across the seam": (np.vstack([GOOD, GOOD[:1]]), GOOD_ANCHORS, "duplicate consecutive"),
    "not (N, 2)": (np.zeros((10, 3)), GOOD_ANCHORS, "(N, 2)"),
    "not numbers": (np.array([["a", "b"]] * 10), GOOD_ANCHORS, "not numbers"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_validation_error_names_the_shape(case):
    points, anchors, fragment = BAD[case]
    with pytest.raises(InvalidShape) as info:
        Shape(points, anchors, name="gecko")
    msg = str(info.value)
    assert "'gecko'" in msg, msg
    assert fragment in msg, msg
    assert isinstance(info.value, AuxfabError)
    assert "\n" not in msg


def test_cyclic_order_accepts_every_rotation_of_the_anchor_list():
    # anchors need not start at index 0: any rotation of a cyclic list is fine
    for r in range(4):
        anchors = GOOD_ANCHORS[r:] + GOOD_ANCHORS[:r]
        s = Shape(GOOD, anchors)
        assert s.anchors == anchors
    with pytest.raises(InvalidShape):
        Shape(GOOD, (9, 6, 3, 0))  # CW order on a CCW contour


# -- orientation --------------------------------------------------------------

def _cw_input(points: np.ndarray, anchors: tuple[int, ...]) -> tuple[np.ndarray, tuple[int, ...]]:
    """The same shape given clockwise, anchors listed in the order the CW contour passes them."""
    n = len(points)
    rev = points[::-1]
    a0, a1, a2, a3 = anchors
    return rev, (n - 1 - a0, n - 1 - a3, n - 1 - a2, n - 1 - a1)


def _wavy(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    r = 1.0 + 0.25 * np.sin(3 * t + rng.uniform(0, 2 * np.pi)) + 0.1 * np.cos(5 * t)
    return np.column_stack([r * np.cos(t), r * np.sin(t)]) * rng.uniform(0.5, 20) + rng.uniform(-50, 50, 2)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(8, 60), seed=st.integers(0, 10_000), data=st.data())
def test_clockwise_input_is_reversed_and_p0_stays_p0(n, seed, data):
    pts = _wavy(n, seed)
    idx = sorted(data.draw(st.lists(st.integers(0, n - 1), min_size=4, max_size=4, unique=True)))
    start = data.draw(st.integers(0, 3))
    anchors = tuple(idx[start:] + idx[:start])  # P0 anywhere on the contour
    ccw = Shape(pts, anchors)
    cw_pts, cw_anchors = _cw_input(pts, anchors)
    assert signed_area(cw_pts) < 0
    cw = Shape(cw_pts, cw_anchors)
    # normalized: stored CCW
    assert signed_area(cw.points) > 0
    # P0 stays P0; the corners become P0, old P3, old P2, old P1 (same physical points)
    given_corners = cw_pts[list(cw_anchors)]
    np.testing.assert_array_equal(cw.anchor_points, given_corners[[0, 3, 2, 1]])
    # and it is exactly the shape given CCW
    assert cw.isclose(ccw, atol=0.0)
    np.testing.assert_array_equal(cw.points, ccw.points)


def test_clockwise_edges_follow_the_ccw_convention():
    cw_pts, cw_anchors = _cw_input(GOOD, GOOD_ANCHORS)
    s = Shape(cw_pts, cw_anchors)
    for k in range(4):
        e = s.edge(k)
        np.testing.assert_array_equal(e[0], s.anchor_points[k])
        np.testing.assert_array_equal(e[-1], s.anchor_points[(k + 1) % 4])


def test_transformed_by_reflection_is_normalized():
    s = Shape(GOOD, GOOD_ANCHORS)
    m = s.transformed(np.diag([-1.0, 1.0]))
    assert signed_area(m.points) > 0
    np.testing.assert_array_equal(m.anchor_points[0], s.anchor_points[0] * [-1, 1])


# -- immutability -------------------------------------------------------------

def test_arrays_are_read_only_and_copied():
    src = GOOD.copy()
    s = Shape(src, GOOD_ANCHORS)
    with pytest.raises(ValueError):
        s.points[0, 0] = 5.0
    src[0, 0] = 99.0  # the shape does not alias its input
    assert s.points[0, 0] != 99.0
    with pytest.raises(AttributeError):
        s.name = "other"  # type: ignore[misc]
    f = Frame("rhombus", [1.0, 0.0], [0.5, 0.8])
    with pytest.raises(ValueError):
        f.u[0] = 2.0


def test_tessellation_metadata_is_read_only():
    s = Shape(GOOD, GOOD_ANCHORS)
    t = Tessellation(s, s, metadata={"a": 1})
    with pytest.raises(TypeError):
        t.metadata["a"] = 2  # type: ignore[index]


def test_tessellation_and_frame_validation():
    s = Shape(GOOD, GOOD_ANCHORS)
    with pytest.raises(InvalidTessellation, match="rotation"):
        Tessellation(s, s, rotation="left")
    with pytest.raises(InvalidTessellation, match="Shape"):
        Tessellation(s, GOOD)  # type: ignore[arg-type]
    with pytest.raises(InvalidTessellation, match="unknown"):
        Frame("kite", [1, 0], [0, 1])
    with pytest.raises(InvalidTessellation, match="parallel"):
        Frame("parallelogram", [1, 0], [2, 0])


def test_edges_cover_the_contour_once():
    s = Shape(GOOD, (2, 5, 8, 11))
    idx = np.concatenate([s.edge_indices(k)[:-1] for k in range(4)])
    assert sorted(idx.tolist()) == list(range(s.n))
    rebuilt = Shape.from_edges(s.edges())
    assert rebuilt.n == s.n
    np.testing.assert_array_equal(rebuilt.anchor_points, s.anchor_points)


@pytest.mark.parametrize("offset", [1e3, 1e6, -3e7])
def test_orientation_far_from_the_origin(offset):
    # a small CCW shape far from the origin keeps its orientation and anchors
    pts = GOOD * 1e-3 + [offset, -offset]
    s = Shape(pts, GOOD_ANCHORS, "far")
    assert s.anchors == GOOD_ANCHORS
    np.testing.assert_array_equal(s.points, pts)
    assert s.area == pytest.approx(Shape(GOOD * 1e-3, GOOD_ANCHORS).area, rel=1e-6)

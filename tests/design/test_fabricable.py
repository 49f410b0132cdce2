"""The fabricability measures and the corner constraint of optimize (issue 28, item 1).

Each constraint is tested on a case that violates it without the constraint: a designed pair with a
10-degree needle at T1's anchor P0, and the knight/plane and star/heart pairs of tests/data, whose
optimized tiles meet an anchor at 10 and 3 degrees with the constraint off.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from auxfab.core.geometry import resample_polyline
from auxfab.core.model import Shape
from auxfab.core.options import CornerLimits, OptimizeOptions
from auxfab.core.tiling import dual_tessellation, swap_edges, t2_contour, tiling_is_valid
from auxfab.design.fabricable import (
    corner_angles,
    hinge_radius,
    limit_warnings,
    measure,
    open_corners,
    shortfalls,
    split_erosion,
    spread_rays,
    tile_minima,
)
from auxfab.design.metric import cdd, opposite
from auxfab.design.optimization import optimize, optimize_stages
from auxfab.io import read

DATA = Path(__file__).resolve().parent.parent / "data"
OFF = {"min_anchor_angle": 0.0, "min_hinge_radius": 0.0}


def needle_pair():
    """T1 on the unit square whose edge 0 leaves P0 at 80 degrees: a 10-degree needle at P0 (edge 3 arrives
    along x = 0).  Edge 0 moves away from its hinge P0 all along, so the pair is deployable turning ccw."""
    edge0 = resample_polyline(np.array([[0, 0], [0.03, 0.17], [0.3, 0.25], [0.6, 0.15], [1, 0]], float), 40)
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    straight = [resample_polyline(np.array([corners[k], corners[(k + 1) % 4]]), 20) for k in (1, 2, 3)]
    return dual_tessellation(Shape.from_edges([edge0, *straight], "T1"), rotation="ccw"), corners


def test_the_needle_pair_violates_the_angle_today():
    tess, corners = needle_pair()
    t1 = tess.t1
    assert tiling_is_valid(t1.points, t1.anchors, corners)
    assert cdd(t1, "ccw") == 0.0 and cdd(tess.t2, "cw") == 0.0
    angles = corner_angles(t1.points, t1.anchors)
    assert angles[0] == pytest.approx(10.0, abs=1.5)
    assert shortfalls(t1.points, t1.anchors, corners, CornerLimits())[0][0] == (1, 0)


def test_open_corners_opens_the_needle_and_keeps_the_pair_exact_and_deployable():
    tess, corners = needle_pair()
    t1 = tess.t1
    points, report = open_corners(t1.points, t1.anchors, corners, "ccw", CornerLimits())
    assert report.met and report.turned > 5.0
    opened = Shape(points, t1.anchors, "T1")
    t2 = swap_edges(opened)
    assert np.allclose(t2.points, t2_contour(points, t1.anchors, corners))
    assert tiling_is_valid(points, t1.anchors, corners)
    assert cdd(opened, "ccw") == 0.0 and cdd(t2, "cw") == 0.0
    for shape in (opened, t2):
        m = measure(shape.points, shape.anchors)
        assert min(m.corner_angle) >= 20.0 - 1e-6
        assert min(m.hinge_radius) >= 0.04 - 1e-9
    # the anchors stay where they were: the frame is untouched
    assert np.array_equal(points[list(t1.anchors)], t1.points[list(t1.anchors)])


def test_open_corners_leaves_a_pair_that_meets_the_limits_as_it_is():
    tess, corners = needle_pair()
    points, report = open_corners(tess.t1.points, tess.t1.anchors, corners, "ccw", CornerLimits(5.0, 0.0))
    assert report.met and report.turned == 0.0 and points is not None
    assert np.array_equal(points, tess.t1.points)


@pytest.mark.parametrize("name", ["issue26_knight_plane", "issue26_star_heart"])
def test_optimize_opens_the_needles_of_real_pairs(name):
    tess = read(str(DATA / f"{name}.json"))
    off = optimize(tess, **OFF).metadata["report"]["minima"]
    assert min(min(m["corner_angle_deg"]) for m in off.values()) < 12.0  # a needle without the constraint
    out = optimize(tess)
    rep = out.metadata["report"]
    for m in rep["minima"].values():
        assert min(m["corner_angle_deg"]) >= 20.0 - 1e-6
    assert rep["corners"]["turned_deg"] > 0
    # still the exact, deployable dual pair
    assert cdd(out.t1, out.rotation) == 0.0 and cdd(out.t2, opposite(out.rotation)) == 0.0
    assert out.t2.isclose(swap_edges(out.t1, name=out.t2.name))


def test_star_heart_meets_the_hinge_neighbourhood_that_it_misses_today():
    tess = read(str(DATA / "issue26_star_heart.json"))
    off = optimize(tess, **OFF).metadata["report"]["minima"]
    on = optimize(tess).metadata["report"]["minima"]
    assert min(min(m["hinge_radius"]) for m in off.values()) < 0.04
    assert min(min(m["hinge_radius"]) for m in on.values()) >= 0.04 - 1e-9


def test_a_corner_the_optimizer_cannot_open_is_reported_and_warned():
    tess = read(str(DATA / "issue26_knight_plane.json"))
    result = optimize_stages(tess, OptimizeOptions())
    rep = result.report
    lines = limit_warnings(dict(rep.minima), CornerLimits())
    assert rep.corners["met"] == (not lines)
    names = {"T1": result.tessellation.t1.name, "T2": result.tessellation.t2.name}
    assert [(names[s.split()[0]], s.split()[1]) for s in rep.corners["short"]] == \
        [(line.split()[1], line.split()[4].rstrip(":")) for line in lines]
    for line in lines:
        assert "hinge neighbourhood" in line and "anchor P" in line


def test_the_report_carries_the_minima_of_the_written_tiles():
    tess = read(str(DATA / "issue26_star_heart.json"))
    out = optimize(tess)
    doc = json.loads(json.dumps(out.metadata["report"]))
    assert doc["minima"] == tile_minima(out.shapes)
    assert set(doc["minima"]) == {out.t1.name, out.t2.name}


@pytest.mark.parametrize(("key", "value"), [("min_anchor_angle", 75.0), ("min_anchor_angle", -1.0),
                                            ("min_hinge_radius", 0.2)])
def test_out_of_range_limits_are_refused(key, value):
    from auxfab.core.errors import InvalidTessellation

    with pytest.raises(InvalidTessellation, match=key):
        OptimizeOptions(**{key: value})


# -- the measures ----------------------------------------------------------------------------------

def test_corner_angles_of_a_triangle_and_its_needle():
    tri = np.array([[0, 0], [1, 0], [0.5, 0.2], [0.45, 0.21]], float)
    a = corner_angles(tri, (0, 1, 2, 3), arc=0.01)
    assert a[0] == pytest.approx(np.degrees(np.arctan2(0.21, 0.45)), abs=1e-6)
    assert a.sum() == pytest.approx(360.0, abs=1e-6)  # a quadrilateral's interior angles


def test_hinge_radius_of_a_square_corner():
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    # the best centre within 0.5 of the corner is on the diagonal at 0.5: radius 0.5 / sqrt(2)
    assert hinge_radius(sq, np.zeros(2), 0.5) == pytest.approx(0.5 / np.sqrt(2), rel=0.01)


def test_split_erosion_of_a_dumbbell():
    left, right = shapely.box(0, 0, 1, 1), shapely.box(2, 0, 3, 1)
    neck = shapely.box(0.9, 0.45, 2.1, 0.55)  # 0.1 wide
    ring = np.asarray(shapely.union_all([left, right, neck]).exterior.coords)[:-1]
    assert split_erosion(ring, 0.3) == pytest.approx(0.05, abs=0.002)
    assert split_erosion(np.asarray(left.exterior.coords)[:-1], 0.3) == 0.3  # never splits: the cap


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.floats(-np.pi, np.pi), st.lists(st.floats(1e-3, 1.0), min_size=4, max_size=4),
       st.lists(st.floats(0, 60), min_size=4, max_size=4))
def test_spread_rays_gives_every_gap_its_least(start, weights, least):
    """Four rays in counter-clockwise order (the corners at a lattice vertex): every gap gets its least,
    the rays keep their order, and rays that meet it are left alone."""
    gaps0 = 2 * np.pi * np.asarray(weights) / np.sum(weights)
    a = start + np.concatenate([[0.0], np.cumsum(gaps0[:3])])
    m = np.radians(least)
    turns = spread_rays(a, m)
    b = a + turns
    gaps = np.diff(np.append(b, b[0] + 2 * np.pi))  # unwrapped: a ray pushed past its neighbour gives a gap < 0
    assert np.all(gaps >= m - 1e-6)
    assert np.all(gaps0 >= m) == np.allclose(turns, 0.0)

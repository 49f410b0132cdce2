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
    RAY_ARC,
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
OFF = {"min_anchor_angle": 0.0, "min_hinge_radius": 0.0, "fit_keep_range": 0.0}  # as before issue 28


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
    assert (1, 0) in shortfalls(t1.points, t1.anchors, corners, CornerLimits())[0]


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


def test_a_stalk_at_an_anchor_is_widened_where_a_wider_angle_would_not_help():
    """fish+dove as ``tessellate`` pairs them (the tessellation file it writes): T1 meets P0 at 45 degrees,
    but on a stalk 0.047 sqrt(A) wide, so its hinge neighbourhood is 0.024 sqrt(A) without the constraint."""
    from auxfab.design.fabricable import swell_ends

    tess = read(str(DATA / "issue28_stalk_fish_dove.json"))
    off = optimize(tess, **OFF).metadata["report"]["minima"]
    t1_off = off[tess.t1.name]
    assert t1_off["hinge_radius"][0] < 0.03 and t1_off["corner_angle_deg"][0] > 40.0
    out = optimize(tess)
    on = out.metadata["report"]["minima"]
    assert min(min(m["hinge_radius"]) for m in on.values()) >= 0.04 - 1e-9
    assert min(min(m["corner_angle_deg"]) for m in on.values()) >= 20.0 - 1e-6
    assert cdd(out.t1, out.rotation) == 0.0 and cdd(out.t2, opposite(out.rotation)) == 0.0
    # a swell moves the points beyond the corner's ray only: the anchors and the rays (at the same arc) stay
    t1, root = out.t1, on[out.t1.name]["sqrt_area"]
    swells = np.zeros((4, 2))
    swells[0, 0] = 0.01 * root
    moved = swell_ends(t1.points, t1.anchors, swells, root)
    assert np.array_equal(moved[list(t1.anchors)], t1.points[list(t1.anchors)])
    arc = RAY_ARC * root
    assert np.allclose(corner_angles(moved, t1.anchors, arc), corner_angles(t1.points, t1.anchors, arc), atol=1e-9)
    assert not np.allclose(moved, t1.points)


def test_a_beak_at_an_anchor_is_thickened_where_swelling_its_edge_ends_would_not_help():
    """The bird glyph with its library partner (``tests/data/issue28_beak_bird.json``, what optimize made of
    it before ``thicken``): T1 P0 sits at the tip of a beak at 120 degrees whose far side lies further along
    the edge than a swell of the edge ends reaches; its hinge neighbourhood stayed 0.037 sqrt(A)."""
    from auxfab.design.fabricable import thicken

    tess = read(str(DATA / "issue28_beak_bird.json"))
    limits = OptimizeOptions().limits
    t1, corners = tess.t1, tess.t1.anchor_points
    short, _ = shortfalls(t1.points, t1.anchors, corners, limits)
    assert list(short) == [(1, 0)] and short[(1, 0)][0] > 100.0 and short[(1, 0)][1] < 0.038  # wide, thin
    points, report = open_corners(t1.points, t1.anchors, corners, tess.rotation, limits)
    assert report.met and not shortfalls(points, t1.anchors, corners, limits)[0]
    assert tiling_is_valid(points, t1.anchors, corners)
    opened = Shape(points, t1.anchors, "T1")
    assert cdd(opened, tess.rotation) == 0.0 and cdd(swap_edges(opened), opposite(tess.rotation)) == 0.0
    # thicken moves T1 out about a T1 centre (T2 in): the anchors stay, the corners away from it too
    root = measure(t1.points, t1.anchors).sqrt_area
    centre = t1.points[t1.anchors[0]] + np.array([0.0, -0.04 * root])
    moved = thicken(t1.points, t1.anchors, corners, [(1, centre, 0.01 * root)], root)
    assert np.array_equal(moved[list(t1.anchors)], t1.points[list(t1.anchors)])
    assert shapely.Polygon(moved).area > shapely.Polygon(t1.points).area
    arc = RAY_ARC * root
    before, after = corner_angles(t1.points, t1.anchors, arc), corner_angles(moved, t1.anchors, arc)
    assert np.allclose(after[1:], before[1:], atol=1e-9) and after[0] > before[0]  # P0 only opens further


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


# -- the opening range the fit may cost ------------------------------------------------------------

def test_the_fit_keeps_nine_tenths_of_the_collision_free_range():
    """fish+dove: the fit takes the closed patch's collision-free range from 35 to 22 degrees per tile
    when it may cost any range; by default it is weakened until it keeps 90 % of it."""
    tess = read(str(DATA / "issue28_stalk_fish_dove.json"))
    free = optimize(tess, fit_keep_range=0.0).metadata["report"]["range"]
    assert free["fit_weight"] == 1.0 and free["fitted_deg"] < 0.8 * free["unfitted_deg"]
    out = optimize(tess)
    kept = out.metadata["report"]["range"]
    assert kept["unfitted_deg"] == free["unfitted_deg"] and kept["keep"] == 0.9
    assert kept["fitted_deg"] >= 0.9 * kept["unfitted_deg"] - 1e-9
    assert 0.0 <= kept["fit_weight"] < 1.0
    # measured again on the tiles written, by the deploy check's own search
    from auxfab.mechanism.kinematics import max_free_angle

    assert np.degrees(max_free_angle(out, 4, 4, 45.0).angle) == pytest.approx(kept["fitted_deg"], abs=1e-9)
    assert cdd(out.t1, out.rotation) == 0.0 and cdd(out.t2, opposite(out.rotation)) == 0.0


def test_a_drawn_pair_is_not_fitted_and_reports_no_range():
    tess, _ = needle_pair()
    assert "range" not in optimize(tess).metadata["report"]


def test_a_strand_is_warned():
    """The tessellations above have none (their least splitting erosion is 0.047 sqrt(A) over the benchmark's
    pairs and singles); a dumbbell tile has one, measured and warned."""
    left, right = shapely.box(0, 0, 1, 1), shapely.box(2, 0, 3, 1)
    ring = np.asarray(shapely.union_all([left, right, shapely.box(0.9, 0.48, 2.1, 0.52)]).exterior.coords)[:-1]
    anchors = tuple(int(i) for i in np.linspace(0, len(ring), 4, endpoint=False))
    m = measure(ring, anchors)
    assert m.split_erosion < 0.02
    lines = limit_warnings({"T1": m.to_dict()}, CornerLimits(0.0, 0.0))
    assert len(lines) == 1 and "strand" in lines[0] and lines[0].startswith("tile T1")

"""Deployment kinematics: patches, exact collisions, free angle, the paper's inequality."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from auxfab.core.errors import NotDeployable
from auxfab.core.model import Shape
from auxfab.design.metric import cdd
from auxfab.mechanism.kinematics import (
    collision_kind,
    collisions,
    deployed_patch,
    hinge_gap,
    inequality_free_angle,
    max_free_angle,
    paper_inequality,
    require_exact_dual,
)
from conftest import exact
from designs import hooked_design, naive_collides, non_adjacent_design, opposite_design

FAMILY_FRAMES = {
    "square": ((1.0, 0.0), (0.0, 1.0)),
    "rectangle": ((1.6, 0.0), (0.0, 1.0)),
    "rectangle-tall": ((0.7, 0.0), (0.0, 1.5)),
    "rhombus": ((1.0, 0.0), (math.cos(1.2), math.sin(1.2))),
    "parallelogram": ((1.5, 0.1), (0.35, 1.0)),
}


# -- the deployed patch -------------------------------------------------------

@pytest.mark.parametrize("family", FAMILY_FRAMES)
@pytest.mark.parametrize("rotation", ["ccw", "cw"])
def test_every_hinge_stays_connected(family, rotation):
    tess = exact(*FAMILY_FRAMES[family], rotation=rotation)
    scale = max(np.hypot(*tess.u), np.hypot(*tess.v))
    for theta in (0.0, 0.2, 0.6, 1.1):
        assert hinge_gap(tess, 4, 5, theta) < 1e-12 * scale * 20


@pytest.mark.parametrize("family", FAMILY_FRAMES)
def test_closed_patch_tiles_without_gap_or_overlap(family):
    tess = exact(*FAMILY_FRAMES[family])
    patch = deployed_patch(tess, 4, 4, 0.0)
    polys = [shapely.Polygon(p) for p in patch.polygons]
    union = shapely.union_all(polys)
    cell = abs(tess.u[0] * tess.v[1] - tess.u[1] * tess.v[0])
    assert union.area == pytest.approx(16 * cell, rel=1e-9)
    assert sum(p.area for p in polys) == pytest.approx(16 * cell, rel=1e-9)
    assert collisions(tess, 4, 4, 0.0) == []


def test_rotation_override_turns_tiles_the_other_way(square_tessellation):
    a = deployed_patch(square_tessellation, 2, 2, 0.3)
    b = deployed_patch(square_tessellation, 2, 2, 0.3, rotation="cw")
    assert a.rotation == "ccw" and b.rotation == "cw"
    for pa, pb in zip(a.placements, b.placements):
        assert pa.angle == pytest.approx(-pb.angle)


# -- free angle ---------------------------------------------------------------

@pytest.mark.parametrize("frame", [FAMILY_FRAMES["square"], FAMILY_FRAMES["rectangle"], FAMILY_FRAMES["rectangle-tall"],
                                   ((2.5, 0.0), (0.0, 1.0))])
@pytest.mark.parametrize("rotation", ["ccw", "cw"])
def test_straight_squares_and_rectangles_never_collide_up_to_45(frame, rotation):
    tess = exact(*frame, rotation=rotation, amplitude=0.0)
    res = max_free_angle(tess, 4, 4, 45.0)
    assert res.free and res.limit is None
    assert res.angle_deg == pytest.approx(45.0)
    assert not naive_collides(tess, 4, 4, math.radians(45.0))


def test_gently_wavy_tiles_with_zero_cdd_deploy_freely(square_tessellation, parallelogram_tessellation):
    for tess in (square_tessellation, parallelogram_tessellation):
        assert cdd(tess.t1, tess.rotation) == 0.0
        assert max_free_angle(tess, 4, 4, 45.0).free


def test_non_adjacent_collision_reports_the_pair_and_kind():
    tess = non_adjacent_design()
    assert cdd(tess.t1, "ccw") == 0.0 and cdd(tess.t2, "cw") == 0.0
    res = max_free_angle(tess, 4, 4, 45.0)
    assert 5.0 < res.angle_deg < 40.0
    lim = res.limit
    assert lim.kind == "non-adjacent"
    assert set(lim.cells) == {(0, 0), (1, 0)}
    assert lim.edges == (1, 1)
    # just past the limit the overlap exists, just below nothing overlaps
    assert naive_collides(tess, 4, 4, lim.theta)
    assert not naive_collides(tess, 4, 4, res.angle)


def test_opposite_collision_reports_the_pair_and_kind():
    res = max_free_angle(opposite_design(), 4, 4, 45.0)
    assert res.limit.kind == "opposite"
    assert res.limit.cells == ((0, 0), (1, 1))
    assert res.limit.edges == (1, 3)


@pytest.mark.parametrize("make", [non_adjacent_design, opposite_design])
def test_free_angle_matches_an_independent_dense_sweep(make):
    tess = make()
    res = max_free_angle(tess, 3, 3, 45.0)
    dense = None
    for deg in np.arange(0.0, 45.0, 0.05):
        if naive_collides(tess, 3, 3, math.radians(deg)):
            dense = deg - 0.05
            break
    assert dense is not None
    assert abs(res.angle_deg - dense) <= 0.1


def test_collision_kinds_follow_figure_9():
    assert collision_kind((2, 2), (2, 3), 1, 3) == "adjacent"
    assert collision_kind((2, 2), (1, 2), 0, 2) == "adjacent"
    assert collision_kind((2, 2), (2, 3), 1, 2) == "non-adjacent"
    assert collision_kind((2, 2), (3, 2), 1, 1) == "non-adjacent"
    assert collision_kind((2, 2), (3, 3), 1, 3) == "opposite"
    assert collision_kind((2, 2), (2, 4), 1, 3) == "distant"


def test_adjacent_collision_from_an_obstructing_edge():
    # the two copies of the hooked edge collide as soon as they turn
    tess = hooked_design()
    assert cdd(tess.t1, "ccw") > 0
    res = max_free_angle(tess, 3, 3, 45.0)
    assert res.limit.kind == "adjacent"
    assert set(res.limit.cells) == {(0, 0), (0, 1)} and res.limit.edges == (1, 3)
    assert res.angle_deg < 1.0


# -- the paper's inequality ---------------------------------------------------

def test_inequality_agrees_with_the_exact_check_on_opposite_edges():
    tess = opposite_design()
    exact_angle = max_free_angle(tess, 4, 4, 45.0).angle_deg
    pre = math.degrees(inequality_free_angle(tess, 4, 4, 45.0, step_deg=0.25))
    # the tiles reach past each other along the hole's diagonal right where they collide
    assert abs(pre - exact_angle) <= 1.0
    assert paper_inequality(tess, 4, 4, math.radians(pre))
    assert naive_collides(tess, 4, 4, math.radians(pre))


def test_inequality_is_silent_on_straight_tiles_and_misses_off_diagonal_collisions():
    for frame in (FAMILY_FRAMES["square"], FAMILY_FRAMES["rectangle"]):
        tess = exact(*frame, amplitude=0.0)
        assert all(not paper_inequality(tess, 4, 4, math.radians(d)) for d in (5, 20, 44))
    # the non-adjacent bumps meet beside the diagonals: only the exact check sees them
    tess = non_adjacent_design()
    exact_angle = max_free_angle(tess, 4, 4, 45.0).angle_deg
    assert math.degrees(inequality_free_angle(tess, 4, 4, 45.0)) > exact_angle + 5.0


# -- input checks -------------------------------------------------------------

def test_require_exact_dual_rejects_drawings(example_tessellation, square_tessellation):
    require_exact_dual(square_tessellation)
    with pytest.raises(NotDeployable, match="auxfab optimize"):
        require_exact_dual(example_tessellation)
    t2 = square_tessellation.t2
    pts = t2.points.copy()
    pts[3] += (0.0, 1e-3)
    bad = square_tessellation.replace(t2=Shape(pts, t2.anchors, t2.name))
    with pytest.raises(NotDeployable, match="not an exact dual pair.*auxfab optimize"):
        require_exact_dual(bad)


# -- the auxetic range -----------------------------------------------------------------------------

def _numeric_auxetic_end(tess, step_deg=0.05, delta=1e-4) -> float:
    """First sampled angle (deg) where some line of the lattice shortens as it opens a little more.

    Independent of :mod:`auxfab.mechanism.poisson`: the deformation ``F = L(t + d) L(t)^-1`` of the lattice
    vectors from :func:`auxfab.core.tiling.lattice_vectors`, applied to 360 directions.
    """
    from auxfab.core.tiling import lattice_vectors

    dirs = np.stack([np.cos(np.linspace(0, np.pi, 360)), np.sin(np.linspace(0, np.pi, 360))])
    for deg in np.arange(0.0, 45.0 + 1e-9, step_deg):
        t = math.radians(float(deg))
        f = lattice_vectors(tess, t + delta) @ np.linalg.inv(lattice_vectors(tess, t))
        if (np.hypot(*(f @ dirs)) <= 1.0).any():
            return float(deg)
    return 45.0


@pytest.mark.parametrize("family", ["square", "rectangle", "rhombus", "parallelogram"])
@pytest.mark.parametrize("rotation", ["ccw", "cw"])
def test_auxetic_range_agrees_with_the_lattice_strain(family, rotation, request):
    from auxfab.mechanism.kinematics import auxetic_range

    tess = request.getfixturevalue(f"{family}_tessellation").replace(rotation=rotation)
    r = auxetic_range(tess)
    assert r.start_deg == 0.0 and not r.empty
    assert abs(r.end_deg - _numeric_auxetic_end(tess)) <= 0.5


def test_auxetic_range_of_rectangles_is_the_closed_form(rectangle_tessellation):
    from auxfab.mechanism.kinematics import auxetic_range

    r = auxetic_range(rectangle_tessellation)
    assert r.end_deg == pytest.approx(math.degrees(math.atan(1 / 1.6)), abs=1e-4)
    assert r.contains(10.0) and not r.contains(33.0)
    assert r.to_dict() == {"start_deg": 0.0, "end_deg": round(r.end_deg, 4)}


def test_auxetic_range_can_be_empty_and_short_ranges_end_at_the_search_limit(square_tessellation):
    from auxfab.mechanism.kinematics import AuxeticRange, auxetic_range

    assert auxetic_range(square_tessellation, 20.0) == AuxeticRange(0.0, 20.0, 20.0)
    empty = AuxeticRange(0.0, 0.0, 45.0)
    assert empty.empty and empty.to_dict() is None and not empty.contains(0.0)


@pytest.mark.parametrize("make", [non_adjacent_design, opposite_design])
def test_a_4x4_window_collides_where_a_larger_patch_does(make):
    # run checks a large patch on its 4 x 4 corner (every kind of tile pair, by periodicity)
    tess = make()
    window = max_free_angle(tess, 4, 4, 45.0)
    assert not window.free
    for rows, cols in ((7, 6), (5, 9)):
        whole = max_free_angle(tess, rows, cols, 45.0)
        assert whole.angle_deg == pytest.approx(window.angle_deg, abs=1e-12)
        assert whole.limit.kind == window.limit.kind

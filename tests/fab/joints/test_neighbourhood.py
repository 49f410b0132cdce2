"""Parts built once per neighbourhood and pairs checked once per class equal the all-parts build."""

from __future__ import annotations

import numpy as np
import pytest

from auxfab.core.records import FabricationSpec
from auxfab.fab.joints import load_preset
from auxfab.fab.joints.neighbourhood import motion, neighbourhoods, pair_classes
from auxfab.fab.joints.patch import PatchGeometry
from auxfab.fab.joints.snap_ring import RingDims, interference, interference_by_class
from auxfab.fab.joints.snap_ring import build_snap_ring as build
from auxfab.fab.solids import bounds, surface_area, volume
from auxfab.fab.units import to_mm

FAMILIES = ["square_tessellation", "rhombus_tessellation", "wavy_cw_tessellation"]


@pytest.fixture
def wavy_cw_tessellation():
    from conftest import exact

    return exact((1.5, 0.1), (0.35, 1.0), rotation="cw", amplitude=0.1, seed=2)


def _both(tess, n: int):
    geom = PatchGeometry(to_mm(tess, 40.0), n, n)
    preset, spec = load_preset("snap-ring"), FabricationSpec()
    return geom, build(geom, preset, spec, share=True), build(geom, preset, spec, share=False)


def _same_parts(shared, each):
    (p1, r1), (p2, r2) = shared, each
    assert [p.name for p in p1] == [p.name for p in p2]
    for a, b in zip(p1, p2):
        assert volume(a.mesh) == pytest.approx(volume(b.mesh), rel=1e-9), a.name
        assert surface_area(a.mesh) == pytest.approx(surface_area(b.mesh), rel=1e-9), a.name
        np.testing.assert_allclose(bounds(a.mesh), bounds(b.mesh), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(a.placement, b.placement, atol=1e-9)
        assert a.marks == b.marks
        np.testing.assert_allclose(sorted(a.holes), sorted(b.holes), atol=1e-9)
    # the interference verdict and the range are the all-pairs check's
    assert r1.angle_range_deg == r2.angle_range_deg and r1.angle_deg == r2.angle_deg
    v1, v2 = r1.checks.max_interference_mm3, r2.checks.max_interference_mm3
    assert (v1 <= 1e-3) == (v2 <= 1e-3) and v1 == pytest.approx(v2, abs=1e-4)
    assert r1.details["variants"] == r2.details["variants"]


@pytest.mark.parametrize("family, n", [pytest.param("square_tessellation", 3, marks=pytest.mark.slow),
                                       *[pytest.param(f, 4, marks=pytest.mark.slow) for f in FAMILIES]])
def test_parts_built_once_per_neighbourhood_equal_the_all_parts_build(request, family, n):
    geom, shared, each = _both(request.getfixturevalue(family), n)
    _same_parts(shared, each)
    # identical parts share one mesh in memory: as many meshes as variants
    assert len({id(p.mesh) for p in shared[0]}) == len(shared[1].details["variants"])


@pytest.mark.slow
@pytest.mark.parametrize("family", FAMILIES)
def test_six_by_six_panels_equal_the_all_parts_build(request, family):
    _, shared, each = _both(request.getfixturevalue(family), 6)
    _same_parts(shared, each)


def test_classes_stop_growing_with_the_panel(square_tessellation):
    """A panel of any size has the corner, edge and interior cases only: the classes are bounded."""
    tess = to_mm(square_tessellation, 40.0)
    counts = []
    for n in (6, 10, 16):
        geom = PatchGeometry(tess, n, n)
        hood = neighbourhoods(geom, motion(geom, np.deg2rad(8.0), np.deg2rad(40.0)), 4.6)
        counts.append((len(hood.representatives), len(pair_classes(geom, hood))))
        assert sorted(set(hood.classes)) == list(range(len(hood.representatives)))
    assert counts[0] == counts[1] == counts[2]


def test_pair_classes_hold_the_same_relative_placement(square_tessellation):
    """Lattice periodicity, checked: pairs of one class have one relative transform at every angle."""
    geom = PatchGeometry(to_mm(square_tessellation, 40.0), 5, 5)
    hood = neighbourhoods(geom, motion(geom, np.deg2rad(8.0), np.deg2rad(40.0)), 4.6)
    groups = pair_classes(geom, hood)
    assert sum(len(g) for g in groups) == len(geom.nearby_pairs(2))
    for t in np.deg2rad([9.3, 17.0, 33.1]):  # not the sample angles the classes were made at
        m = geom.matrices(t)
        for g in groups:
            rel = [np.linalg.inv(m[i]) @ m[j] for i, j in g]
            assert max(np.abs(r - rel[0]).max() for r in rel) < 1e-9
            assert len({(hood.classes[i], hood.classes[j]) for i, j in g}) == 1


def test_class_check_equals_the_all_pairs_check_where_parts_collide(square_tessellation):
    """Over a range that runs into collisions, one pair per class gives the all-pairs volumes."""
    geom = PatchGeometry(to_mm(square_tessellation, 40.0), 4, 4)
    parts, report = build(geom, load_preset("snap-ring"), FabricationSpec(), check_interference=False)
    dims = RingDims(load_preset("snap-ring"), 6.0)
    origins = [np.asarray(geom.origins[k], float) for _, _, k in geom.cells]
    lo = np.deg2rad(report.angle_range_deg[0])
    thetas = np.deg2rad([0.0, 2.0, 5.0]) + 0.0  # below the free range the rings collide
    thetas = np.append(thetas, [lo, lo + 0.3])
    hood = neighbourhoods(geom, motion(geom, lo, np.deg2rad(report.angle_range_deg[1])), dims.r_cut)
    every = interference(list(parts), geom, dims, origins, thetas)
    once = interference_by_class(list(parts), geom, dims, origins, thetas, pair_classes(geom, hood))
    assert max(every) > 1e-3  # the test sees collisions
    for a, b in zip(every, once):
        assert (a > 1e-4) == (b > 1e-4)
        if a > 1e-4:  # the class check moves each pair before intersecting it: float rounding, 1e-6 of it
            assert b == pytest.approx(a, rel=1e-6)


@pytest.mark.parametrize("fixture", FAMILIES)
def test_window_checks_equal_the_whole_patch(fixture, request, monkeypatch):
    # the ring clearances and the tile bodies are checked on a 4 x 4 window (PatchGeometry.window):
    # by the lattice's periodicity that is every kind of pair; here the whole 7 x 6 patch says the same
    from auxfab.fab.joints.snap_ring import free_range

    geom = PatchGeometry(to_mm(request.getfixturevalue(fixture), 40.0), 7, 6)
    assert (geom.window().rows, geom.window().cols) == (4, 4)
    dims = RingDims(load_preset("snap-ring"), 6.0)
    cap = geom.open_angle()
    windowed = free_range(geom, dims, 80.0), geom.body_collision_angle(cap)
    monkeypatch.setattr(PatchGeometry, "window", lambda self, size=4: self)
    whole = free_range(geom, dims, 80.0), geom.body_collision_angle(cap)
    assert windowed == whole
    assert whole[0][1] > whole[0][0] > 0.0


def test_hinge_pieces_give_the_whole_parts_overlap(square_tessellation):
    """Intersecting only the parts' pieces about their hinges gives the whole parts' overlap volume."""
    import shapely

    from auxfab.fab.joints.snap_ring import _HingePieces, _placed, assembly_matrices
    from auxfab.fab.solids import footprint, to_affine3x4

    geom = PatchGeometry(to_mm(square_tessellation, 40.0), 3, 3)
    parts, _ = build(geom, load_preset("snap-ring"), FabricationSpec(), check_interference=False)
    dims = RingDims(load_preset("snap-ring"), 6.0)
    origins = [np.asarray(geom.origins[k], float) for _, _, k in geom.cells]
    local = _HingePieces(dims.r_cut + 0.5 * dims.min_wall)
    shadows = [footprint(p.mesh) for p in parts]
    colliding = pieces_used = 0
    for t in np.deg2rad([0.0, 3.0, 6.0, 20.0]):  # rings collide below the free range, not at 20 degrees
        mats = assembly_matrices(geom, origins, [p.kind for p in parts], dims.h, t)
        for i, j in geom.nearby_pairs(2):
            meet = _placed(shadows[i], mats[i]).intersection(_placed(shadows[j], mats[j]))
            if meet.is_empty:
                continue
            a, b = (parts[k].mesh.transform(to_affine3x4(mats[k])) for k in (i, j))
            whole = volume(a ^ b)
            at, bt = local.placed(parts[i], shadows[i], mats[i]), local.placed(parts[j], shadows[j], mats[j])
            assert local.overlap(parts[i], mats[i], at, parts[j], mats[j], bt) == pytest.approx(whole, rel=1e-6,
                                                                                               abs=1e-9)
            colliding += whole > 1e-3
            discs = shapely.union_all([_placed(d, mats[i]) for d, _ in local.pieces(parts[i])])
            pieces_used += meet.difference(discs).area < 1e-12
    assert colliding > 0 and pieces_used > 0  # the test sees collisions, and the pieces at work

"""Solids: scaling to mm, extrusion and the part checks."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from auxfab.errors import FabricationError
from auxfab.solids import check_solid, cylinder, extrude, mesh_arrays, to_mm, to_trimesh

FAMILIES = ["square_tessellation", "rhombus_tessellation", "parallelogram_tessellation"]


@pytest.mark.parametrize("fixture", FAMILIES)
def test_to_mm_sets_u_length_and_scales_areas(fixture, request):
    tess = request.getfixturevalue(fixture)
    out = to_mm(tess, 37.5)
    assert out.units == "mm"
    assert np.hypot(*out.u) == pytest.approx(37.5, rel=1e-12)
    s = 37.5 / np.hypot(*tess.u)
    assert out.t1.area == pytest.approx(tess.t1.area * s * s, rel=1e-12)
    assert out.t2.area == pytest.approx(tess.t2.area * s * s, rel=1e-12)
    assert out.metadata["scale"] == pytest.approx(s)


def test_to_mm_rejects_bad_size(square_tessellation):
    for bad in (0.0, -3.0, float("nan")):
        with pytest.raises(FabricationError):
            to_mm(square_tessellation, bad)


@pytest.mark.parametrize("fixture", FAMILIES)
@pytest.mark.parametrize("height", [0.8, 6.0])
def test_tile_extrusion_volume_is_area_times_height(fixture, height, request):
    tess = to_mm(request.getfixturevalue(fixture), 40.0)
    for shape in tess.shapes:
        solid = extrude(shape.points, height)
        chk = check_solid(solid, expected_volume=shape.area * height, rtol=1e-9)
        assert chk.ok, chk.problems
        assert chk.genus == 0 and chk.components == 1
        bb = np.asarray(solid.bounding_box())
        assert bb[2] == pytest.approx(0.0) and bb[5] == pytest.approx(height)


def test_polygon_with_hole_extrudes_with_its_hole():
    outer = shapely.box(0, 0, 30, 20)
    poly = outer.difference(shapely.Point(10, 10).buffer(4, quad_segs=16))
    solid = extrude(poly, 3.0, z0=1.0)
    chk = check_solid(solid, expected_volume=poly.area * 3.0, rtol=1e-9)
    assert chk.ok, chk.problems
    assert chk.genus == 1
    assert np.asarray(solid.bounding_box())[2] == pytest.approx(1.0)


def test_mesh_arrays_and_trimesh_agree_with_manifold():
    solid = cylinder(5.0, 0.0, 2.0, segments=40) + extrude(shapely.box(-2, -2, 12, 2), 1.0)
    v, f = mesh_arrays(solid)
    assert v.shape[1] == 3 and f.shape[1] == 3 and f.max() < len(v)
    tm = to_trimesh(solid)
    assert tm.is_watertight
    assert tm.volume == pytest.approx(solid.volume(), rel=1e-9)
    t = np.eye(4)
    t[:3, 3] = (100.0, -5.0, 2.0)
    moved = to_trimesh(solid, t)
    assert moved.bounds[0] == pytest.approx(tm.bounds[0] + t[:3, 3])


def test_check_solid_reports_wrong_volume_and_components():
    two = extrude(shapely.box(0, 0, 1, 1), 1.0) + extrude(shapely.box(3, 0, 4, 1), 1.0)
    chk = check_solid(two, expected_volume=3.0, components=1)
    assert not chk.ok
    assert any("differs" in p for p in chk.problems)
    assert any("components" in p for p in chk.problems)
    assert check_solid(two, expected_volume=2.0, components=2).ok


def test_extrude_rejects_non_positive_height():
    with pytest.raises(FabricationError):
        extrude(shapely.box(0, 0, 1, 1), 0.0)

"""Solids: scaling to mm, extrusion and the part checks."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from auxfab.core.errors import FabricationError
from auxfab.fab.solids import check_solid, cylinder, extrude, mesh_arrays, to_trimesh
from auxfab.fab.units import to_mm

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


# -- the adapter's contract: what every supported manifold3d release must give ------------
def test_only_the_adapter_imports_manifold3d():
    """A new manifold3d release is one file's change: no other module may import it."""
    import ast
    from pathlib import Path

    import auxfab

    root = Path(auxfab.__file__).parent
    offenders = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else [])
            if any(n.split(".")[0] == "manifold3d" for n in names):
                offenders.append(f"{path.relative_to(root)}:{node.lineno}")
    assert offenders and all(o.startswith("fab/solids.py:") for o in offenders), offenders


def test_extrusion_contract_volume_genus_status_bounds():
    from auxfab.fab.solids import bounds, component_count, is_valid, volume

    ring = shapely.Point(0, 0).buffer(10, quad_segs=32).difference(shapely.Point(0, 0).buffer(6, quad_segs=32))
    solid = extrude(ring, 4.0, z0=-1.0)
    assert is_valid(solid) and solid.genus() == 1 and component_count(solid) == 1
    assert volume(solid) == pytest.approx(ring.area * 4.0, rel=1e-9)
    lo, hi = np.array(ring.bounds[:2]), np.array(ring.bounds[2:])
    np.testing.assert_allclose(bounds(solid), [*lo, -1.0, *hi, 3.0], atol=1e-9)


def test_revolve_contract_matches_pappus():
    from auxfab.fab.solids import bounds, is_valid, revolve_profile, volume

    # a rectangle r in [2, 3], z in [0, 5]: volume pi (3^2 - 2^2) 5 for a fine polygon
    prof = np.array([[2.0, 0.0], [3.0, 0.0], [3.0, 5.0], [2.0, 5.0]])
    n = 256
    solid = revolve_profile(prof, n)
    inscribed = 0.5 * n * np.sin(2 * np.pi / n)  # area of the unit n-gon / pi
    assert is_valid(solid) and solid.genus() == 1
    assert volume(solid) == pytest.approx(inscribed * (9 - 4) * 5, rel=1e-9)
    b = bounds(solid)
    assert b[2] == pytest.approx(0.0) and b[5] == pytest.approx(5.0) and b[3] == pytest.approx(3.0, rel=1e-6)


def test_booleans_contract_add_subtract_intersect_compose():
    from auxfab.fab.solids import box, component_count, compose, is_valid, subtract_all, union_all, volume

    a, b = box((0, 0, 0), (2, 2, 2)), box((1, 1, 1), (3, 3, 3))
    assert volume(union_all([a, b])) == pytest.approx(15.0, rel=1e-12)
    assert volume(subtract_all(a, [b])) == pytest.approx(7.0, rel=1e-12)
    assert volume(a ^ b) == pytest.approx(1.0, rel=1e-12)
    assert union_all([]) is None and subtract_all(a, []) is a
    apart = [box((4 * i, 0, 0), (4 * i + 1, 1, 1)) for i in range(5)]
    group = compose(apart)
    assert is_valid(group) and component_count(group) == 5 and volume(group) == pytest.approx(5.0, rel=1e-12)
    # intersections of composed groups are what the snap-ring interference check sums
    assert volume(group ^ box((0.5, 0, 0), (4.5, 1, 1))) == pytest.approx(1.0, rel=1e-9)
    assert component_count(compose([])) == 0



def test_vertical_wall_sees_a_floor_that_horizontal_sections_cannot():
    """A 1.2 mm floor under an annular relief: thin only in a vertical section through the axis."""
    from auxfab.fab.solids import box, cylinder, subtract_all
    from auxfab.fab.walls import part_wall, vertical_wall

    block = box((-5, -5, 0), (5, 5, 4))
    relief = subtract_all(cylinder(3.0, 1.2, 5.0, segments=96), [cylinder(1.5, 0.0, 6.0, segments=96)])
    part = block - relief
    horizontal, _ = part_wall(part)
    vertical, (x, y, _) = vertical_wall(part, [(0.0, 0.0)], 4.5)
    assert horizontal > 1.4  # the relief's inner and outer walls are 1.5 mm and more
    assert vertical == pytest.approx(1.2, abs=0.01) and (x, y) == (0.0, 0.0)


def test_part_wall_equals_measuring_every_section():
    # part_wall skips a section whose erosion by half the thinnest width so far keeps its topology; on a
    # solid whose sections thin out and thicken again that gives the minimum over every section
    from auxfab.fab.solids import box, mesh_arrays, section, subtract_all, union_all
    from auxfab.fab.walls import part_wall, section_wall

    plate = box((0, 0, 0), (30, 20, 2))
    tubes = [subtract_all(cylinder(ro, z0, z0 + 1.5, center=c, segments=96), [cylinder(ri, z0 - 1, z0 + 3, center=c,
                                                                                      segments=96)])
             for (ro, ri, z0, c) in ((4.0, 2.5, 2.0, (6, 6)), (4.0, 3.1, 3.5, (6, 6)), (3.0, 1.2, 2.0, (22, 12)))]
    solid = union_all([plate, *tubes])
    z = np.unique(np.round(mesh_arrays(solid)[0][:, 2], 4))
    every = min((section_wall(section(solid, float(h))), float(h))
                for a, b in zip(z[:-1], z[1:]) if b - a >= 1e-3 for h in (a + min(1e-3, (b - a) / 4),
                                                                         b - min(1e-3, (b - a) / 4)))
    width, height = part_wall(solid)
    assert (width, height) == every
    assert width == pytest.approx(0.9, abs=0.01)  # the 4.0 / 3.1 tube, the thinnest of the three


def test_a_wall_memo_shared_by_a_builds_parts_answers_as_measuring_each_alone():
    """The snap-ring parts share their hinge kits' section pieces: one memo measures each once, same walls."""
    from auxfab.fab.fabrication import fabricate
    from auxfab.fab.walls import WallMemo, part_wall, vertical_wall
    from conftest import exact

    fab = fabricate(exact((1.0, 0.0), (0.5, 0.8)), joint="snap-ring", grid=(2, 3))
    distinct = list({id(p.mesh): p for p in fab.parts}.values())
    assert len(distinct) >= 4
    memo, alone, shared = WallMemo(), [], []
    for p in distinct:
        axes = [m[:2] for m in p.marks if str(m[2]).startswith("h")]
        alone.append((part_wall(p.mesh), vertical_wall(p.mesh, axes, 4.0)))
        shared.append((part_wall(p.mesh, memo=memo), vertical_wall(p.mesh, axes, 4.0, memo=memo)))
    assert shared == alone
    # fewer measured pieces than the parts measured alone: the pins and rings of every part are alike
    per_part = [WallMemo() for _ in distinct]
    for p, m in zip(distinct, per_part):
        part_wall(p.mesh, memo=m)
        vertical_wall(p.mesh, [q[:2] for q in p.marks if str(q[2]).startswith("h")], 4.0, memo=m)
    assert len(memo.walls) + len(memo.keeps) < sum(len(m.walls) + len(m.keeps) for m in per_part)

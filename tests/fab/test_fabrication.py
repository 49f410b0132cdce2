"""The fabricate stage: snap-ring parts and bridged sheets on exact tessellations."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from auxfab.core.errors import FabricationError, JointError
from auxfab.core.tiling import cell_kind, hinges, placements
from auxfab.fab.fabrication import fabricate
from auxfab.fab.joints import load_preset
from auxfab.fab.joints.plates import footprint_on_plate
from auxfab.fab.solids import check_solid, cylinder, planar_to_3d, to_affine3x4
from auxfab.fab.units import to_mm

FAMILIES = ["square_tessellation", "rhombus_tessellation", "parallelogram_tessellation", "wavy_cw_tessellation"]
GRID = (3, 3)
H = 6.0
CELL = 40.0


@pytest.fixture
def wavy_cw_tessellation():
    """Deeper waves on a parallelogram frame, T1 turning clockwise."""
    from conftest import exact

    return exact((1.5, 0.1), (0.35, 1.0), rotation="cw", amplitude=0.1, seed=2)


@pytest.fixture(scope="module")
def snap_cache():
    return {}


@pytest.fixture
def snap(request, snap_cache):
    """Snap-ring fabrication of the family named by the test's parameter (cached per module)."""
    name = request.param
    if name not in snap_cache:
        snap_cache[name] = (request.getfixturevalue(name), fabricate(request.getfixturevalue(name), joint="snap-ring",
                                                                     grid=GRID, cell_mm=CELL, height_mm=H))
    return snap_cache[name]


def _assembly(tess, fab, theta_deg):
    """Parts placed at ``theta_deg``, recomputed from tiling.placements (independent of fabricate)."""
    tmm = to_mm(tess, CELL)
    out = []
    at = {(p.row, p.col): p for p in placements(tmm, *GRID, math.radians(theta_deg))}
    ref = {(p.row, p.col): p for p in placements(tmm, *GRID, math.radians(fab.angle_deg))}
    for part in fab.parts:
        r, c = (int(x) for x in part.name.split("_r")[1].split("c"))
        # part -> tile coordinates from the part's placement at the assembly angle, then tile -> patch at theta
        tile_from_part = np.linalg.inv(planar_to_3d(ref[(r, c)].matrix)) @ part.placement
        m = planar_to_3d(at[(r, c)].matrix) @ tile_from_part
        out.append(((r, c), part.mesh.transform(to_affine3x4(m))))
    return out


def _pair_overlaps(placed):
    vols = []
    for i in range(len(placed)):
        for j in range(i + 1, len(placed)):
            (ra, ca), a = placed[i]
            (rb, cb), b = placed[j]
            if max(abs(ra - rb), abs(ca - cb)) <= 1:
                vols.append(float((a ^ b).volume()))
    return vols


@pytest.mark.parametrize("snap", FAMILIES, indirect=True)
def test_snap_parts_are_valid_solids(snap):
    tess, fab = snap
    assert fab.kind == "snap-ring" and len(fab.parts) == GRID[0] * GRID[1]
    names = {p.name for p in fab.parts}
    assert names == {f"T{cell_kind(r, c) + 1}_r{r}c{c}" for r in range(GRID[0]) for c in range(GRID[1])}
    for part in fab.parts:
        chk = check_solid(part.mesh, name=part.name)
        assert chk.ok, chk.problems
        bb = np.asarray(part.mesh.bounding_box())
        assert bb[2] == pytest.approx(0.0, abs=1e-9) and bb[5] == pytest.approx(H, abs=1e-9)
        # T2 parts carry one through bore per hinge
        cell = part.name.split("_")[1]
        nh = sum(1 for h in hinges(to_mm(tess, CELL), *GRID) if cell in (f"r{h.a[0]}c{h.a[1]}", f"r{h.b[0]}c{h.b[1]}"))
        assert chk.genus == (nh if part.kind == 1 else 0)
        assert len(part.holes) == (nh if part.kind == 1 else 0)
    assert fab.info["checks"]["watertight"] is True


@pytest.mark.parametrize("snap", FAMILIES, indirect=True)
def test_snap_part_volume_matches_its_layers(snap):
    tess, fab = snap
    d = fab.info["ring"]
    p = fab.info["joint"]
    rc, ring_h = d["cut_radius_mm"], d["ring_height_mm"]
    for part in fab.parts:
        foot = shapely.Polygon(part.outline.exterior)  # the footprint without bores
        centres = [(x, y) for x, y, t in part.marks if t.startswith("h")]
        discs = shapely.union_all([shapely.Point(q).buffer(rc, quad_segs=64) for q in centres])
        n = len(centres)
        if part.kind == 0:  # full footprint in the lower layer, cut above; the pin relief and pin
            expect = foot.area * ring_h + foot.difference(discs).area * (H - ring_h)
            rp, s, wall = p["pin_radius_mm"], p["slot_width_mm"], p["min_wall_mm"]
            expect -= n * math.pi * (rp + s) ** 2 * (ring_h - wall)
            expect += n * math.pi * rp ** 2 * (H - wall) - n * s * 2 * rp * (H - wall - 0.2)
        else:  # the ring on top, the tile below, the bores through
            expect = foot.area * ring_h + foot.difference(discs).area * (H - ring_h)
            expect -= n * math.pi * d["bore_radius_mm"] ** 2 * ring_h
        assert part.mesh.volume() == pytest.approx(expect, rel=0.01), part.name


@pytest.mark.parametrize("snap", FAMILIES, indirect=True)
def test_rings_stay_in_their_half_of_the_thickness(snap):
    tess, fab = snap
    R = fab.info["ring"]["outer_radius_mm"]
    assert fab.info["ring"]["ring_height_mm"] <= H / 2
    placed = dict(_assembly(tess, fab, fab.angle_deg))
    tmm = to_mm(tess, CELL)
    pl = {(p.row, p.col): p for p in placements(tmm, *GRID, math.radians(fab.angle_deg))}
    for h in hinges(tmm, *GRID):
        x, y = pl[h.a].apply(tmm.shapes[cell_kind(*h.a)].anchor_points[h.corner_a][None])[0]
        probe = cylinder(R - 0.1, -1, H + 1, (x, y), 64) - cylinder(R - 0.4, -2, H + 2, (x, y), 64)
        for cell in (h.a, h.b):
            ring = placed[cell] ^ probe
            bb = np.asarray(ring.bounding_box())
            assert ring.volume() > 0
            if cell_kind(*cell) == 0:
                assert bb[5] <= H / 2 + 1e-6  # the T1 ring in the lower half
            else:
                assert bb[2] >= H / 2 - 1e-6  # the T2 ring in the upper half


@pytest.mark.parametrize("snap", FAMILIES, indirect=True)
def test_no_interference_over_the_reported_range(snap):
    tess, fab = snap
    lo, hi = fab.info["angle_range_deg"]
    checks = fab.info["checks"]
    assert 0 < lo < fab.angle_deg < hi <= 45.0
    assert checks["max_interference_mm3"] <= 1e-3
    assert checks["interference_step_deg"] <= 1.0
    assert checks["interference_samples"] >= (hi - lo) / 1.0
    for theta in (lo, 0.5 * (lo + hi), hi):
        assert max(_pair_overlaps(_assembly(tess, fab, theta))) <= 1e-3, theta
    # below theta_min the rings of a frame vertex collide: the range starts as low as the rings allow
    assert max(_pair_overlaps(_assembly(tess, fab, lo - 0.5))) > 1e-3


@pytest.mark.parametrize("snap", FAMILIES, indirect=True)
def test_pin_and_bore_share_the_hinge_axis(snap):
    tess, fab = snap
    by_name = {p.name: p for p in fab.parts}
    for part in fab.parts:
        if part.kind != 1:
            continue
        for x, y, _r in part.holes:
            axis = part.placement @ np.array([x, y, 0.0, 1.0])
            # some T1 neighbour has its pin on this axis: its mark maps to the same point
            hits = []
            for other in by_name.values():
                if other.kind != 0:
                    continue
                for mx, my, t in other.marks:
                    if t.startswith("h"):
                        q = other.placement @ np.array([mx, my, 0.0, 1.0])
                        hits.append(np.hypot(*(q[:2] - axis[:2])))
            assert min(hits) < 1e-6


@pytest.mark.parametrize("snap", FAMILIES, indirect=True)
def test_plates_lay_parts_flat_without_overlap(snap):
    tess, fab = snap
    items = [i for plate in fab.plates for i, _ in plate.items]
    assert sorted(items) == list(range(len(fab.parts)))
    for plate in fab.plates:
        bed = shapely.box(0, 0, *plate.size)
        placed = [footprint_on_plate(fab.parts[i].outline, t) for i, t in plate.items]
        for q in placed:
            assert bed.contains(q)
        for a in range(len(placed)):
            for b in range(a + 1, len(placed)):
                assert placed[a].distance(placed[b]) >= 5.0 - 1e-6
        for _i, t in plate.items:  # flat: bottom on the bed
            assert t[2, 3] == 0.0 and np.allclose(t[2, :3], [0, 0, 1])


@pytest.mark.slow  # sixteen FE-sized sheets: the issue-14 acceptance runs in the slow lane
@pytest.mark.parametrize("fixture", FAMILIES)
@pytest.mark.parametrize("joint", ["bridge-pla", "bridge-leather"])
def test_bridge_sheet_is_one_connected_body(fixture, joint, request):
    tess = request.getfixturevalue(fixture)
    fab = fabricate(tess, joint=joint, grid=GRID, cell_mm=CELL, height_mm=H)
    assert fab.kind == "bridge" and len(fab.parts) == 1
    sheet = fab.parts[0]
    assert sheet.name == "sheet" and sheet.kind == -1
    assert sheet.outline.geom_type == "Polygon"  # one outer boundary
    assert len(sheet.outline.interiors) == (GRID[0] - 1) * (GRID[1] - 1)
    b = fab.info["bridge"]
    chk = check_solid(sheet.mesh, expected_volume=sheet.outline.area * b["thickness_mm"], rtol=1e-6, components=1)
    assert chk.ok, chk.problems
    assert len(sheet.mesh.decompose()) == 1
    # the beam estimate is w D / 2L with D the largest relative rotation away from the fabrication angle;
    # the peak strain is the finite elements' (root fillets, tile corners, the forced shortening: above it)
    lo, hi = b["deploy_range_deg"]
    d = 2 * math.radians(max(b["fabrication_angle_deg"] - lo, hi - b["fabrication_angle_deg"]))
    assert b["beam_strain"] == pytest.approx(b["width_mm"] * d / (2 * b["length_mm"]))
    assert b["beam_strain"] < b["peak_strain"] <= b["allowable_strain"]
    assert fab.info["checks"]["peak_bridge_strain"] == b["peak_strain"] == max(n["peak_strain"] for n in b["necks"])
    p = load_preset(joint)
    if p["process"] == "print":
        assert b["width_mm"] >= 2 * p["nozzle_mm"] - 1e-12
    else:
        assert b["width_mm"] >= p["thickness_mm"] - 1e-12 and b["min_gap_mm"] >= 2 * p["kerf_mm"] - 1e-9
    assert not any("strain" in w for w in fab.info["warnings"])
    # the sheet's tiles sit at the fabrication angle: every tile's label lies inside the sheet
    for x, y, t, *_ in sheet.marks:
        if t.startswith("T"):
            assert sheet.outline.contains(shapely.Point(x, y))


def test_mid_range_fabrication_lowers_the_peak_strain(square_tessellation):
    p = load_preset("bridge-leather").replace(length_mm=13.0)
    mid = fabricate(square_tessellation, joint=p, grid=(2, 2))
    edge = fabricate(square_tessellation, joint=p, grid=(2, 2), angle_deg=12.0)
    assert mid.info["bridge"]["peak_strain"] < edge.info["bridge"]["peak_strain"]
    # a fixed neck that does not survive is refused, with what to change
    with pytest.raises(FabricationError, match=r"finite elements.*use length_mm = \"auto\".*max_angle_deg"):
        fabricate(square_tessellation, joint=p.replace(length_mm=5.0), grid=(2, 2))
    fixed = fabricate(square_tessellation, joint=p.replace(length_mm="auto"), grid=(2, 2))  # the fix it names works
    assert fixed.info["bridge"]["peak_strain"] <= fixed.info["bridge"]["allowable_strain"]


def test_bad_parameters_are_clear_errors(square_tessellation, tmp_path):
    with pytest.raises(JointError, match="taller than h/2"):  # a fixed ring height (auto follows h)
        fabricate(square_tessellation, joint=load_preset("snap-ring").replace(ring_height_mm=2.8), grid=(2, 2),
                  height_mm=5.0)
    bad = tmp_path / "loose.toml"
    bad.write_text('kind = "snap-ring"\nclearance_mm = -0.3\n')
    with pytest.raises(JointError, match="clearance_mm"):
        fabricate(square_tessellation, joint=bad, grid=(2, 2))
    with pytest.raises(JointError, match="unknown"):
        fabricate(square_tessellation, joint="snap", grid=(2, 2))
    # a cell given that is too small for the joint is refused (a default one grows: test_acceptance_joints)
    with pytest.raises(FabricationError, match="too small"):
        fabricate(square_tessellation, joint="snap-ring", grid=(2, 2), cell_mm=8.0, cell_search=False)
    with pytest.raises(FabricationError, match="too small"):  # necks <= 0.45 x 8 mm
        fabricate(square_tessellation, joint="bridge-leather", grid=(2, 2), cell_mm=8.0, cell_search=False)
    with pytest.raises(FabricationError, match="outside"):
        fabricate(square_tessellation, joint="snap-ring", grid=(2, 2), angle_deg=1.0)


def test_smaller_cell_starts_the_free_range_later(square_tessellation):
    # the rings of a frame vertex must be 2R + c apart: on a smaller cell that takes a larger angle
    small = fabricate(square_tessellation, joint="snap-ring", grid=(2, 2), cell_mm=20.0)
    large = fabricate(square_tessellation, joint="snap-ring", grid=(2, 2), cell_mm=40.0)
    assert small.info["angle_range_deg"][0] > large.info["angle_range_deg"][0]


@pytest.mark.slow
@pytest.mark.parametrize("joint", ["snap-ring", "bridge-pla", "bridge-leather"])
def test_optimized_example_fabricates(example_tessellation, joint):
    from auxfab.design.optimization import optimize

    tess = optimize(example_tessellation)
    fab = fabricate(tess, joint=joint, grid=GRID)
    for part in fab.parts:
        chk = check_solid(part.mesh, name=part.name)
        assert chk.ok, chk.problems
    if joint == "snap-ring":
        assert fab.info["checks"]["max_interference_mm3"] <= 1e-3
    else:
        assert fab.parts[0].outline.geom_type == "Polygon" and len(fab.parts[0].mesh.decompose()) == 1


@pytest.mark.parametrize("changes, height", [
    # these check the solids; a zero clearance deepens the undercut beyond PLA's strain, so a tougher material
    ({"clearance_mm": 0.0, "lip_mm": 0.3, "permissible_strain": 0.04}, 6.0),
    ({"clearance_mm": 0.6, "lip_mm": 0.8, "slot_width_mm": 1.5}, 6.0),
    ({"ring_height_mm": 1.8, "permissible_strain": 0.09}, 4.0),
    ({"ring_height_mm": 4.8, "pin_radius_mm": 2.5, "segments": 32}, 10.0),
])
def test_preset_variants_build_valid_parts(square_tessellation, changes, height):
    p = load_preset("snap-ring").replace(**changes)
    fab = fabricate(square_tessellation, joint=p, grid=(2, 2), height_mm=height)
    for part in fab.parts:
        chk = check_solid(part.mesh, name=part.name)
        assert chk.ok, chk.problems
        assert chk.genus == (len(part.holes) if part.kind == 1 else 0)
    assert fab.info["checks"]["max_interference_mm3"] <= 1e-3
    assert fab.info["ring"]["ring_height_mm"] <= height / 2


@pytest.mark.parametrize("snap", FAMILIES[:2], indirect=True)
def test_parts_print_flat_without_supports(snap):
    """In print pose (part coordinates) no face overhangs more than 45 degrees except on the bed."""
    from auxfab.fab.solids import to_trimesh

    tess, fab = snap
    for part in fab.parts:
        tm = to_trimesh(part.mesh)
        nz = tm.face_normals[:, 2]
        zs = tm.vertices[tm.faces][:, :, 2]
        zmax = zs.max(axis=1)
        # the debossed ID's ceiling bridges the letters (at most a cap height, 5 mm) at its depth
        depth = fab.info["joint"]["id_depth_mm"]
        bridge = (np.abs(zs - depth) < 1e-6).all(axis=1)
        overhang = (nz < -math.cos(math.radians(45)) - 1e-6) & (zmax > 1e-6) & ~bridge
        assert not overhang.any(), f"{part.name}: {overhang.sum()} faces need support"
        assert tm.bounds[0][2] == pytest.approx(0.0, abs=1e-9)


def test_the_3d_check_narrows_the_range(square_tessellation, monkeypatch):
    """Where the 3D check finds overlap, the reported range shrinks to the longest clean run."""
    import auxfab.fab.joints.snap_ring.checks as sr

    real = sr.interference_by_class

    def spiky(parts, geom, dims, origins, thetas, pairs):
        vols = real(parts, geom, dims, origins, thetas, pairs)
        return [1.0 if j < 3 else v for j, v in enumerate(vols)]  # pretend the first samples overlap

    monkeypatch.setattr(sr, "interference_by_class", spiky)
    wide = fabricate(square_tessellation, joint="snap-ring", grid=(2, 2))
    monkeypatch.setattr(sr, "interference_by_class", real)
    ref = fabricate(square_tessellation, joint="snap-ring", grid=(2, 2))
    lo, hi = wide.info["angle_range_deg"]
    assert lo > ref.info["angle_range_deg"][0] and hi == ref.info["angle_range_deg"][1]
    assert lo <= wide.angle_deg <= hi and wide.info["checks"]["max_interference_mm3"] <= 1e-3
    assert any("narrowed" in w for w in wide.info["warnings"])


@pytest.mark.slow
def test_issue_7_example_at_clearance_0_2_stays_watertight_in_single_precision(example_tessellation):
    # found by a clearance sweep: booleans left vertices closer than float32 resolution on four T1 parts
    from auxfab.design.optimization import optimize

    # (the deeper undercut of clearance 0.2 strains the pin root to 3.2%: a tougher material than PLA)
    fab = fabricate(optimize(example_tessellation),
                    joint=load_preset("snap-ring").replace(clearance_mm=0.2, permissible_strain=0.035),
                    grid=(3, 3))
    for part in fab.parts:
        chk = check_solid(part.mesh, name=part.name, components=1)
        assert chk.ok, chk.problems


# -- measured walls (issue 5 audit) --------------------------------------------

@pytest.mark.parametrize("snap", FAMILIES[:2], indirect=True)
def test_min_wall_is_measured_on_the_solids(snap):
    from auxfab.fab.walls import part_wall

    tess, fab = snap
    p, d = fab.info["joint"], fab.info["ring"]
    measured = fab.info["walls_measured_mm"]
    assert set(measured) == {q.name for q in fab.parts}
    wall = fab.info["checks"]["min_wall_mm"]
    assert wall == pytest.approx(min(measured.values()), abs=1e-4)
    assert wall >= p["min_wall_mm"] and wall != p["min_wall_mm"]
    assert not [w for w in fab.info["warnings"] if "wall" in w]
    # the thinnest wall is the T2 ring at the top of its countersink: R (polygon, at its chord midpoints)
    # minus the countersink's top radius
    quad = max(3, p["segments"] // 4)
    ring = d["outer_radius_mm"] * math.cos(math.pi / (4 * quad)) - d["bore_radius_mm"] - 2 * d["lip_mm"]
    assert wall == pytest.approx(ring, abs=0.01)
    # T2 prints upside down: the ring's top (z = 0) is the thinnest, but its variant ID is cut there; above
    # the ID the 45-degree countersink has narrowed by the ID's depth, and the wall is that much thicker
    t2 = next(q for q in fab.parts if q.kind == 1)
    depth = p["id_depth_mm"]
    w, z = part_wall(t2.mesh, above=depth)
    assert w == pytest.approx(measured[t2.name] + depth, abs=0.01) and z < depth + 0.01


def test_a_thin_ring_wall_is_measured_and_refused(square_tessellation):
    """Issue 25: a wall under min_wall_mm is refused, no longer only warned (the fix: test_issue_25_nozzle)."""
    with pytest.raises(FabricationError, match=r"walls thinner than min_wall_mm 0.8 \(T\d_r\dc\d 0\.7\d mm at z") as e:
        fabricate(square_tessellation, joint=load_preset("snap-ring").replace(ring_wall_mm=0.8, segments=24),
                  grid=(2, 2))
    # the 24-gon ring is thinner than the nominal 0.8, by its chords
    got = float(str(e.value).split(" mm at z")[0].split()[-1])
    assert got < 0.8 and got == pytest.approx(0.8, abs=0.05)


@pytest.mark.slow  # FE-sized 4x4 sheets
@pytest.mark.parametrize("joint", ["bridge-pla", "bridge-leather"])
def test_optimized_example_necks_root_inside_their_tile_corners(example_tessellation, joint):
    """No neck hangs over a tile corner's side (issue 5 audit: 6 PLA and 18 leather necks did).

    The sheet stays one body.
    """
    from auxfab.design.optimization import optimize

    fab = fabricate(optimize(example_tessellation), joint=joint)
    b = fab.info["bridge"]
    assert b["narrow_necks"] == 0  # bent necks (PLA) or none (leather: its longer necks all run straight)
    assert not [w for w in fab.info["warnings"] if "necks meet" in w or "tip, not the neck" in w]
    sheet = fab.parts[0]
    assert sheet.outline.geom_type == "Polygon" and len(sheet.outline.interiors) == b["holes"] == 3 * 3
    chk = check_solid(sheet.mesh, expected_volume=sheet.outline.area * b["thickness_mm"], rtol=1e-6, components=1)
    assert chk.ok and chk.watertight, chk.problems
    lo, hi = b["deploy_range_deg"]
    d = 2 * math.radians(max(b["fabrication_angle_deg"] - lo, hi - b["fabrication_angle_deg"]))
    assert b["beam_strain"] == pytest.approx(b["width_mm"] * d / (2 * b["length_mm"]))
    assert all(n["peak_strain"] <= n["allowable_strain"] for n in b["necks"])


# -- issue 13: the snap pin passes its bore, survives, and follows h -------------------------------------------
def _written(part, tmp_path):
    """The part as a maker gets it: written to STL by the exporter and read back (trimesh)."""
    import trimesh

    from auxfab.fab.exporters import export

    path = tmp_path / f"{part.name}.stl"
    export(part, path)
    return trimesh.load(path, force="mesh")


def _hinges(part):
    return [np.array(m[:2], float) for m in part.marks if m[2].startswith("h")]


def _outline_points(mesh, z, centre, radius):
    """Endpoints of the mesh's section segments at ``z`` within ``radius`` of ``centre`` (relative, (N, 2))."""
    from trimesh.intersections import mesh_plane

    seg = mesh_plane(mesh, [0, 0, 1], [0, 0, z])
    pts = seg.reshape(-1, 3)[:, :2] - centre
    return pts[np.hypot(*pts.T) < radius]


def _drop(mesh, xy, top):
    """Height where a probe dropped at ``xy`` from ``top`` first meets the mesh (a caliper's depth probe).

    The mesh's section by the plane ``x = xy[0]`` is crossed at ``y = xy[1]``:
    the highest crossing below ``top`` is where the probe stops.
    """
    from trimesh.intersections import mesh_plane

    seg = mesh_plane(mesh, [1, 0, 0], [xy[0], 0, 0])[:, :, 1:]  # (S, 2, (y, z))
    (y0, z0), (y1, z1) = seg[:, 0].T, seg[:, 1].T
    cross = (np.minimum(y0, y1) <= xy[1]) & (np.maximum(y0, y1) > xy[1]) & (y0 != y1)
    t = (xy[1] - y0[cross]) / (y1[cross] - y0[cross])
    z = z0[cross] + t * (z1[cross] - z0[cross])
    return float(z[z < top].max())


def _bore_inscribed(mesh, centre, z, radius):
    """Distance from the axis to the nearest bore segment at height ``z``: the bore's inscribed radius."""
    from trimesh.intersections import mesh_plane

    seg = mesh_plane(mesh, [0, 0, 1], [0, 0, z])[:, :, :2] - centre
    a, b = seg[:, 0], seg[:, 1]
    d = b - a
    t = np.clip(-(a * d).sum(1) / np.maximum((d * d).sum(1), 1e-18), 0, 1)
    dist = np.hypot(*(a + t[:, None] * d).T)
    return float(dist[dist < radius].min())


@pytest.mark.parametrize("snap", FAMILIES, indirect=True)
def test_issue_13_lip_clears_the_bore_and_strain_is_permissible(snap, tmp_path):
    """Measured on the STL meshes: closed lip inside the bore less the clearance, root strain in the limit."""
    tess, fab = snap
    p = load_preset("snap-ring")
    ins = fab.info["checks"]["insertion"]
    delta, lip, d = ins["deflection_mm"], p["lip_mm"], fab.info["ring"]
    t1 = next(q for q in fab.parts if q.kind == 0)
    t2 = next(q for q in fab.parts if q.kind == 1)
    m1, m2 = _written(t1, tmp_path), _written(t2, tmp_path)
    # T2 prints upside down: its bore's straight part is at print z in [2 lip, ring height]
    q2 = _hinges(t2)[0]
    r_in = _bore_inscribed(m2, q2, 0.5 * (2 * lip + d["ring_height_mm"]), d["bore_radius_mm"] + 0.5)
    assert r_in == pytest.approx(ins["bore_inscribed_radius_mm"], abs=2e-3)
    for q in _hinges(t1):
        closed, opened = [], []
        for z in np.linspace(H - 2 * lip + 0.01, H - 0.01, 25):
            pts = _outline_points(m1, z, q, 3.0)
            up, down = pts[pts[:, 1] > 0], pts[pts[:, 1] < 0]
            closed.append(max(np.hypot(*(up - [0, delta]).T).max(), np.hypot(*(down + [0, delta]).T).max()))
            opened.append((np.hypot(*pts.T).max(), z))
        assert max(closed) <= r_in - p["clearance_mm"] + 2e-3
        widest, z_w = max(opened)
        undercut = widest - r_in
        assert undercut > 0.1  # the lip still catches in the countersink
        root = _drop(m1, q, H + 1.0)  # straight down the slot, onto the slot floor
        mid = _outline_points(m1, 0.5 * (root + H - 2 * lip), q, 3.0)
        t = np.ptp(mid[mid[:, 1] > 0][:, 1])
        strain = 1.5 * t * undercut / (z_w - root) ** 2
        assert strain <= p["permissible_strain"]
        assert strain == pytest.approx(ins["strain"], rel=0.05)


@pytest.mark.parametrize("snap", FAMILIES[:2], indirect=True)
def test_issue_13_pin_floor_fillet_and_vertical_walls(snap, tmp_path):
    """The floor under the pin relief is >= 1.2 mm and 3 layers, the root has a fillet, both are measured."""
    tess, fab = snap
    p = load_preset("snap-ring")
    rp, s = p["pin_radius_mm"], p["slot_width_mm"]
    t1 = next(q for q in fab.parts if q.kind == 0)
    mesh = _written(t1, tmp_path)
    floors = []
    for q in _hinges(t1):
        floor = _drop(mesh, q + [0, rp + 0.9 * s], H + 1.0)  # the relief, away from the slot
        floors.append(floor)
        assert floor >= max(1.2, 3 * p["layer_height_mm"]) - 1e-3
        # just outside the pin the fillet stands above the floor; near the relief's outer wall it does not
        assert _drop(mesh, q + [0, rp + 0.05], H - 2 * p["lip_mm"] - 0.1) > floor + 0.15
        assert _drop(mesh, q + [0, rp + p["pin_fillet_mm"] + 0.05], H - 2 * p["lip_mm"] - 0.1) == \
            pytest.approx(floor, abs=1e-3)
    c = fab.info["checks"]
    # the vertical sections see the floor (the horizontal ones cannot)
    assert c["min_wall_vertical_mm"] == pytest.approx(min(floors), abs=0.02)
    assert c["min_wall_mm"] == min(c["min_wall_vertical_mm"], c["min_wall_horizontal_mm"])


def _ring_tops(fab, tmp_path):
    """Per hinge, ``(T1 ring top, T2 ring top, pin tip)`` in print coordinates, probed on the STL meshes."""
    d = fab.info["ring"]
    probe = 0.5 * (d["bore_radius_mm"] + 2 * d["lip_mm"] + d["outer_radius_mm"])  # on the ring wall
    out = []
    for part in fab.parts:
        mesh = _written(part, tmp_path)
        for q in _hinges(part):
            top = _drop(mesh, q + [probe, 0.0], 2 * fab.info["height_mm"])
            tip = float(mesh.vertices[np.hypot(*(mesh.vertices[:, :2] - q).T) < 2.5][:, 2].max())
            out.append((part.kind, top, tip))
    return out


@pytest.mark.parametrize("height, changes", [
    (6.0, {}), (8.0, {}), (12.0, {}),
    # at h = 4 the default pin is too short for PLA (see the refusal below): a narrower slot and a
    # PETG-like strain limit (3%) pass
    pytest.param(4.0, {"slot_width_mm": 0.7, "permissible_strain": 0.03}, marks=pytest.mark.slow),
])
def test_issue_13_ring_height_follows_h(square_tessellation, tmp_path, height, changes):
    """``ring_height_mm = "auto"``: rings <= h/2 with the preset's axial play, the pin reaching h."""
    p = load_preset("snap-ring").replace(**changes)
    fab = fabricate(square_tessellation, joint=p, grid=(2, 2), cell_mm=CELL, height_mm=height)
    tops = _ring_tops(fab, tmp_path)
    t1 = {round(top, 3) for k, top, _ in tops if k == 0}
    t2 = {round(top, 3) for k, top, _ in tops if k == 1}
    assert len(t1) == len(t2) == 1
    (a,), (b,) = t1, t2
    assert a <= height / 2 and b <= height / 2
    assert height - a - b == pytest.approx(p["axial_play_mm"], abs=2e-3)
    assert all(tip == pytest.approx(height, abs=1e-3) for k, _, tip in tops if k == 0)


def test_issue_13_fixed_ring_height_still_works(square_tessellation, tmp_path):
    fab = fabricate(square_tessellation, joint=load_preset("snap-ring").replace(ring_height_mm=2.5), grid=(2, 2),
                    cell_mm=CELL, height_mm=8.0)
    assert {round(top, 3) for _, top, _ in _ring_tops(fab, tmp_path)} == {2.5}


def test_issue_13_a_pin_that_cannot_snap_or_survive_is_refused(square_tessellation):
    with pytest.raises(JointError, match="permissible_strain.*") as err:  # printed asked for: no dowel instead
        fabricate(square_tessellation, joint=load_preset("snap-ring").replace(pin="printed"), grid=(2, 2),
                  cell_mm=CELL, height_mm=4.0)
    assert "slot_width_mm" in str(err.value) and "--height" in str(err.value)
    # a slot no wider than twice the clearance leaves no undercut: the pin would not hold
    with pytest.raises(JointError, match="does not snap.*slot_width_mm"):
        fabricate(square_tessellation, joint=load_preset("snap-ring").replace(slot_width_mm=0.6),
                  grid=(2, 2), cell_mm=CELL, height_mm=H)


@pytest.mark.parametrize("snap", FAMILIES[:2], indirect=True)
def test_issue_13_parts_with_one_variant_id_are_the_same_solid(snap, tmp_path):
    """Read back from STL: same variant -> same vertices (print coordinates); different variants differ."""
    tess, fab = snap
    variants = fab.info["variants"]
    assert sum(v["count"] for v in variants) == len(fab.parts)
    assert fab.info["checks"]["variants"] == {v["id"]: v["count"] for v in variants}
    by_name = {q.name: q for q in fab.parts}

    def key(name):
        mesh = _written(by_name[name], tmp_path)
        v = np.round(np.asarray(mesh.vertices), 3)
        return v[np.lexsort(v.T[::-1])], round(float(mesh.volume), 2)

    reps = []
    for v in variants:
        (ref, vol), *others = [key(n) for n in v["parts"]]
        assert v["id"].startswith(by_name[v["parts"][0]].name[:2] + "-")
        for verts, vol2 in others:
            assert verts.shape == ref.shape and np.abs(verts - ref).max() <= 2e-3 and vol2 == vol
        reps.append((v["id"], ref, vol))
    for i in range(len(reps)):
        for j in range(i + 1, len(reps)):
            a, b = reps[i], reps[j]
            assert a[1].shape != b[1].shape or np.abs(a[1] - b[1]).max() > 1e-2 or a[2] != b[2], (a[0], b[0])
    # a twin (the same solid under another name, as interior parts of a larger patch are) joins its variant
    import dataclasses

    from auxfab.fab.joints.variants import part_variants

    twin = dataclasses.replace(fab.parts[0], name="twin")
    again = part_variants(list(fab.parts) + [twin])
    assert len(again) == len(variants)
    joined = next(v for v in again if "twin" in v.parts)
    before = next(v for v in variants if fab.parts[0].name in v["parts"])
    assert fab.parts[0].name in joined.parts and joined.count == before["count"] + 1

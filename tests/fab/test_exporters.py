"""Exporters: every file is read back with a real reader (trimesh, lib3mf, ezdxf, PrusaSlicer).

The fabrications here are built in the test from exact conftest tessellations:
plain extrusions with one pin hole per tile (snap-ring-like parts) and a
bridged sheet (tiles unioned with discs at the hinges), so the exporters are
tested independently of the joint code.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
import shapely
import trimesh
from shapely.geometry import Point, Polygon

from auxfab.core.errors import ExportError
from auxfab.core.tiling import placements
from auxfab.fab.exporters import export, layout
from auxfab.fab.exporters.drawing import drawing
from auxfab.fab.parts import T_COLORS, Fabrication, Part, Plate
from auxfab.fab.solids import extrude

CELL = 40.0
HEIGHT = 6.0
PIN_R = 1.5
BED = (256.0, 256.0)


def _solid(poly: Polygon, height: float):
    return extrude(poly, height)


def _pack(parts, bed=BED, gap=5.0):
    """Shelf packing of part footprints (part coordinates) onto beds."""
    plates, items, x, y, row_h = [], [], gap, gap, 0.0
    for i, p in enumerate(parts):
        minx, miny, maxx, maxy = p.outline.bounds
        w, h = maxx - minx, maxy - miny
        if x + w + gap > bed[0]:
            x, y, row_h = gap, y + row_h + gap, 0.0
        if y + h + gap > bed[1]:
            plates.append(Plate(tuple(items), bed))
            items, x, y, row_h = [], gap, gap, 0.0
        m = np.eye(4)
        m[:2, 3] = (x - minx, y - miny)
        items.append((i, m))
        x += w + gap
        row_h = max(row_h, h)
    plates.append(Plate(tuple(items), bed))
    return tuple(plates)


def tile_fabrication(tess, rows=2, cols=3, theta_deg=15.0) -> Fabrication:
    """One extruded part per tile, each with a pin hole, placed deployed."""
    scale = CELL / float(np.hypot(*tess.u))
    parts = []
    for pl in placements(tess, rows, cols, np.deg2rad(theta_deg)):
        shape = tess.shapes[pl.kind]
        local = (shape.points - shape.anchor_points[0]) * scale
        poly = Polygon(local)
        c = poly.representative_point()
        outline = poly.difference(Point(c.x, c.y).buffer(PIN_R, quad_segs=16))
        mesh = _solid(outline, HEIGHT)
        placement = np.eye(4)
        r = pl.matrix[:2, :2]
        placement[:2, :2] = r
        placement[:2, 3] = pl.apply(shape.anchor_points[:1])[0] * scale
        parts.append(Part(pl.label, pl.kind, mesh, outline, placement, holes=((c.x, c.y, PIN_R),),
                          marks=((0.0, 0.0, ""),)))
    return Fabrication("snap-ring", tuple(parts), _pack(parts), theta_deg)


def sheet_fabrication(tess, rows=3, cols=3, theta_deg=12.0) -> Fabrication:
    """The deployed tiles joined by discs at their frame corners: one body with inner holes."""
    scale = CELL / float(np.hypot(*tess.u))
    polys = []
    for pl in placements(tess, rows, cols, np.deg2rad(theta_deg)):
        shape = tess.shapes[pl.kind]
        polys.append(Polygon(pl.apply(shape.points) * scale))
        polys.extend(Point(*(pl.apply(shape.anchor_points[k:k + 1])[0] * scale)).buffer(1.2) for k in range(4))
    sheet = shapely.union_all(polys)
    assert sheet.geom_type == "Polygon"
    part = Part("sheet", -1, _solid(sheet, 1.2), sheet, np.eye(4))
    return Fabrication("bridge", (part,), _pack([part], bed=(400.0, 400.0)), theta_deg)


@pytest.fixture
def fab(square_tessellation):
    return tile_fabrication(square_tessellation)


@pytest.fixture
def sheet(square_tessellation):
    return sheet_fabrication(square_tessellation)


# -- STL ---------------------------------------------------------------------

def test_stl_part_is_watertight_with_the_extruded_volume(fab, tmp_path):
    part = fab.parts[0]
    path = export(part, tmp_path / f"{part.name}.stl")
    mesh = trimesh.load(path, force="mesh")
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(part.outline.area * HEIGHT, rel=1e-6)
    assert mesh.bounds[0][2] == pytest.approx(0.0) and mesh.bounds[1][2] == pytest.approx(HEIGHT)


def test_stl_plate_holds_its_parts_on_the_bed(fab, tmp_path):
    plate = fab.plates[0]
    path = export(fab, tmp_path / "plate1.stl", plate=0)
    mesh = trimesh.load(path, force="mesh")
    assert mesh.is_watertight
    bodies = mesh.split(only_watertight=True)
    assert len(bodies) == len(plate.items)
    expected = sum(fab.parts[i].outline.area for i, _ in plate.items) * HEIGHT
    assert mesh.volume == pytest.approx(expected, rel=1e-6)
    lo, hi = mesh.bounds
    assert lo[0] >= 0 and lo[1] >= 0 and hi[0] <= plate.size[0] and hi[1] <= plate.size[1]
    assert lo[2] == pytest.approx(0.0)


def test_stl_sheet_is_one_connected_body(sheet, tmp_path):
    mesh = trimesh.load(export(sheet, tmp_path / "sheet.stl"), force="mesh")
    assert mesh.is_watertight
    assert len(mesh.split(only_watertight=True)) == 1
    assert mesh.volume == pytest.approx(sheet.parts[0].outline.area * 1.2, rel=1e-6)


# -- 3MF ---------------------------------------------------------------------

def _read_3mf(path):
    import lib3mf

    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    model.QueryReader("3mf").ReadFromFile(str(path))
    return wrapper, model


def test_3mf_assembly_has_one_named_coloured_object_per_part(fab, tmp_path):
    import lib3mf

    path = export(fab, tmp_path / "assembly.3mf")
    wrapper, model = _read_3mf(path)
    assert model.GetUnit() == lib3mf.ModelUnit.MilliMeter
    objects = {}
    it = model.GetMeshObjects()
    while it.MoveNext():
        o = it.GetCurrentMeshObject()
        objects[o.GetName()] = o
    assert sorted(objects) == sorted(p.name for p in fab.parts) and len(objects) == 2 * 3
    for part in fab.parts:
        o = objects[part.name]
        assert o.IsManifoldAndOriented()
        group_id, property_id, ok = o.GetObjectLevelProperty()
        assert ok
        c = model.GetBaseMaterialGroupByID(group_id).GetDisplayColor(property_id)
        assert (c.Red, c.Green, c.Blue, c.Alpha) == T_COLORS[part.kind]
    # build items place the parts where the deployed assembly has them
    scene = trimesh.load(path)
    assert len(scene.geometry) == len(fab.parts)
    assert scene.units in (None, "mm", "millimeters", "millimeter")
    for part in fab.parts:
        t = part.placement
        placed = shapely.affinity.affine_transform(part.outline, [*t[:2, :2].ravel(), *t[:2, 3]])
        nodes = [n for n in scene.graph.nodes_geometry if scene.graph[n][1] == part.name]
        assert len(nodes) == 1
        m, g = scene.graph[nodes[0]]
        v = trimesh.transform_points(scene.geometry[g].vertices, m)
        assert np.allclose(v[:, :2].min(axis=0), placed.bounds[:2], atol=1e-3)
        assert np.allclose(v[:, :2].max(axis=0), placed.bounds[2:], atol=1e-3)


def shared_fabrication(count: int = 6) -> Fabrication:
    """``count`` instances of one solid (one mesh object, as a part variant's instances are), in a row."""
    outline = Polygon([(0, 0), (20, 0), (20, 12), (8, 18), (0, 12)]).difference(Point(10, 8).buffer(PIN_R))
    mesh = _solid(outline, HEIGHT)
    parts = []
    for i in range(count):
        placement = np.eye(4)
        placement[:2, :2] = [[0.0, -1.0], [1.0, 0.0]]  # a quarter turn, then a shift along x
        placement[:2, 3] = (30.0 * i + 20.0, 5.0)
        parts.append(Part(f"T1_r0c{i}", 0, mesh, outline, placement, variant="T1-A"))
    return Fabrication("snap-ring", tuple(parts), _pack(parts), 0.0)


def test_3mf_instances_of_a_variant_share_one_mesh_resource(tmp_path):
    shared = shared_fabrication()
    path = export(shared, tmp_path / "assembly.3mf")
    wrapper, model = _read_3mf(path)
    meshes, it = [], model.GetMeshObjects()
    while it.MoveNext():
        meshes.append(it.GetCurrentMeshObject().GetName())
    assert meshes == ["T1-A"]  # the solid is stored once, named after its variant
    items, it = [], model.GetBuildItems()
    while it.MoveNext():
        obj = it.GetCurrent().GetObjectResource()
        assert obj.IsComponentsObject()
        items.append(obj.GetName())
    assert items == [p.name for p in shared.parts]
    # trimesh resolves the components: every instance where its placement puts it
    scene = trimesh.load(path)
    assert len(scene.geometry) == 1 and len(scene.graph.nodes_geometry) == len(shared.parts)
    placed = sorted(trimesh.transform_points(scene.geometry[g].vertices, m)[:, 0].min()
                    for m, g in (scene.graph[n] for n in scene.graph.nodes_geometry))
    assert placed == pytest.approx([30.0 * i + 20.0 - 18.0 for i in range(len(shared.parts))], abs=1e-4)
    # and the file holds one mesh: far smaller than the same parts each with a copy of the solid
    copies = Fabrication("snap-ring", tuple(Part(p.name, 0, _solid(p.outline, HEIGHT), p.outline, p.placement)
                                            for p in shared.parts), shared.plates, 0.0)
    def model_bytes(p):
        with zipfile.ZipFile(p) as z:
            return sum(i.file_size for i in z.infolist() if i.filename.endswith(".model"))

    assert model_bytes(path) < 0.4 * model_bytes(export(copies, tmp_path / "copies.3mf"))


def test_identical_plates_are_one_plate_file_with_its_count():
    from auxfab.fab.parts import plate_files

    shared = shared_fabrication(6)
    t = np.eye(4)
    same = [Plate(((i, t), (i + 1, t @ _shift(40.0))), BED) for i in (0, 2)]  # two plates, same variants alike
    other = Plate(((4, t), (5, t @ _shift(45.0))), BED)  # placed otherwise
    fab = Fabrication("snap-ring", shared.parts, (*same, other), 0.0)
    files = plate_files(fab)
    assert [(f.stem, f.plates) for f in files] == [("plate1_x2", (0, 1)), ("plate2", (2,))]
    # parts of no variant are never taken for one another
    lone = tuple(dataclasses.replace(p, variant="") for p in shared.parts)
    assert len(plate_files(Fabrication("snap-ring", lone, (*same, other), 0.0))) == 3


def _shift(x: float) -> np.ndarray:
    m = np.eye(4)
    m[0, 3] = x
    return m


def test_3mf_unit_and_colours_in_the_xml(fab, tmp_path):
    path = export(fab, tmp_path / "plate1.3mf", plate=0)
    with zipfile.ZipFile(path) as z:
        name = next(n for n in z.namelist() if n.endswith(".model"))
        root = ET.fromstring(z.read(name))
    ns = {"m": "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"}
    assert root.get("unit") == "millimeter"
    colors = {b.get("displaycolor").upper() for b in root.iter(f"{{{ns['m']}}}base")}
    want = {"#" + "".join(f"{x:02X}" for x in c) for c in T_COLORS}
    assert colors == want
    items = root.findall("m:build/m:item", ns)
    assert len(items) == len(fab.plates[0].items)


# -- DXF ---------------------------------------------------------------------

def _cut_order_ok(msp):
    """Every CUT ring and HOLES circle inside an outer ring comes before it."""
    outers, inners = [], []
    for i, e in enumerate(msp):
        if e.dxftype() == "LWPOLYLINE" and e.dxf.layer == "CUT":
            ring = Polygon([p[:2] for p in e.get_points("xy")])
            area = shapely.geometry.polygon.orient(ring).area
            (outers if shapely.LinearRing(ring.exterior.coords).is_ccw else inners).append((i, ring, area))
        elif e.dxftype() == "CIRCLE" and e.dxf.layer == "HOLES":
            inners.append((i, Point(e.dxf.center.x, e.dxf.center.y).buffer(e.dxf.radius), 0))
    for j, outer, _ in outers:
        for i, inner, _ in inners:
            if outer.contains(inner.representative_point()):
                assert i < j
    return len(outers), len(inners)


def test_dxf_audits_clean_in_mm_with_closed_cuts_inner_first(fab, tmp_path):
    import ezdxf

    path = export(fab, tmp_path / "layout.dxf")
    doc = ezdxf.readfile(path)
    auditor = doc.audit()
    assert not auditor.has_errors, [str(e) for e in auditor.errors]
    assert doc.header["$INSUNITS"] == 4 and doc.dxfversion == "AC1024"
    # one colour per layer, so laser software that maps operations by colour tells them apart
    colors = {name: doc.layers.get(name).color for name in ("CUT", "HOLES", "MARK")}
    assert colors["CUT"] == 1 and len(set(colors.values())) == 3
    msp = doc.modelspace()
    # the header holds the true extents of what is drawn, not ezdxf's 1e20 placeholders
    from ezdxf import bbox

    box = bbox.extents(msp)
    assert tuple(doc.header["$EXTMIN"])[:2] == pytest.approx(tuple(box.extmin)[:2], abs=1e-6)
    assert tuple(doc.header["$EXTMAX"])[:2] == pytest.approx(tuple(box.extmax)[:2], abs=1e-6)
    cut = bbox.extents(msp.query("*[layer=='CUT']"))
    assert box.extmin.x <= cut.extmin.x and box.extmax.x >= cut.extmax.x and box.size.x < 2 * cut.size.x + 50
    cuts = msp.query("*[layer=='CUT']")
    assert len(cuts) and all(e.dxftype() == "LWPOLYLINE" and e.closed for e in cuts)
    n_outer, n_inner = _cut_order_ok(msp)
    assert n_outer == len(fab.parts)
    assert len(msp.query("CIRCLE[layer=='HOLES']")) == sum(len(p.holes) for p in fab.parts)
    texts = {e.dxf.text for e in msp.query("TEXT[layer=='MARK']")}
    assert texts >= {p.name for p in fab.parts}
    assert len(msp.query("LINE[layer=='MARK']")) == 2 * len(fab.parts)


def test_dxf_sheet_has_one_outer_boundary_and_its_inner_holes(sheet, tmp_path):
    import ezdxf

    doc = ezdxf.readfile(export(sheet, tmp_path / "sheet.dxf"))
    assert not doc.audit().has_errors
    n_outer, n_inner = _cut_order_ok(doc.modelspace())
    assert n_outer == 1
    assert n_inner == len(sheet.parts[0].outline.interiors) > 0


@pytest.mark.parametrize("kerf", [0.1, 0.3])
def test_kerf_moves_the_cut_outward_by_half_the_kerf(fab, kerf):
    lay = layout(fab.parts[0])
    nominal = drawing(lay)
    cut = drawing(lay, kerf_mm=kerf)
    a, b = Polygon(nominal.outer[0]), Polygon(cut.outer[0])
    assert b.contains(a)
    # every point of the cut path is kerf/2 from the nominal outline
    d = np.array([a.exterior.distance(Point(p)) for p in cut.outer[0]])
    assert np.allclose(d, kerf / 2, rtol=0.02)
    assert b.area - a.area == pytest.approx(a.exterior.length * kerf / 2, rel=0.05)
    assert [r for *_, r in cut.holes] == pytest.approx([r - kerf / 2 for *_, r in nominal.holes])


# -- SVG / PNG ---------------------------------------------------------------

def test_svg_parses_in_mm_with_the_same_contours(fab, tmp_path):
    import svgelements

    path = export(fab, tmp_path / "layout.svg")
    root = ET.parse(path).getroot()
    assert root.get("width").endswith("mm") and root.get("height").endswith("mm")
    vb = [float(x) for x in root.get("viewBox").split()]
    assert vb[2] == pytest.approx(float(root.get("width")[:-2]))
    svg = "{http://www.w3.org/2000/svg}"
    groups = {g.get("id"): g for g in root.iter(f"{svg}g")}
    d = drawing(layout(fab))
    assert len(groups["CUT"].findall(f"{svg}path")) == len(d.inner) + len(d.outer)
    assert len(groups["HOLES"].findall(f"{svg}circle")) == len(d.holes)
    # a real SVG reader (1 px = 1 mm at 25.4 ppi, origin at the viewBox corner) sees
    # the drawing at its size in mm, y flipped
    doc = svgelements.SVG.parse(str(path), ppi=25.4)
    paths = [e for e in doc.elements() if isinstance(e, svgelements.Path)]
    box = np.array([p.bbox() for p in paths if p.stroke == "#ff0000"])
    x = np.array([box[:, 0].min(), box[:, 2].max()]) + vb[0]
    y = -(np.array([box[:, 3].max(), box[:, 1].min()]) + vb[1])
    assert np.allclose(x, d.bounds[[0, 2]], atol=1e-3)
    assert np.allclose(y, d.bounds[[1, 3]], atol=1e-3)


def test_png_previews_show_both_tile_colours(fab, tmp_path):
    from PIL import Image

    for kw, name in (({}, "deployed.png"), ({"plate": 0}, "plate1.png")):
        img = np.asarray(Image.open(export(fab, tmp_path / name, **kw)).convert("RGB")).reshape(-1, 3).astype(int)
        for c in T_COLORS:
            assert (np.abs(img - np.array(c[:3])).sum(axis=1) < 6).sum() > 100


# -- errors ------------------------------------------------------------------

def test_unknown_suffix_option_or_plate_is_an_export_error(fab, tmp_path):
    with pytest.raises(ExportError, match="unknown suffix"):
        export(fab, tmp_path / "x.obj")
    with pytest.raises(ExportError, match="unknown option"):
        export(fab, tmp_path / "x.stl", kerf_mm=0.1)
    with pytest.raises(ExportError, match="plate 7 does not exist"):
        export(fab, tmp_path / "x.stl", plate=7)
    with pytest.raises(ExportError, match="kerf"):
        export(fab, tmp_path / "x.dxf", kerf_mm=-1.0)
    assert list(tmp_path.iterdir()) == []


def test_unwritable_target_is_an_export_error_and_leaves_nothing(fab, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(ExportError, match="is a file"):
        export(fab, blocker / "x.stl")
    with pytest.raises(ExportError, match="cannot create"):
        export(fab, blocker / "sub" / "x.dxf")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_a_failing_writer_leaves_no_partial_file(fab, tmp_path):
    bad = Part("bad", 0, fab.parts[0].mesh, Polygon(), np.eye(4))
    with pytest.raises(ExportError, match="empty outline"):
        export(bad, tmp_path / "bad.dxf")
    assert list(tmp_path.iterdir()) == []


# -- PrusaSlicer -------------------------------------------------------------

PRUSA = shutil.which("prusa-slicer")


def _slice(path, tmp_path, bed=(400, 400)):
    ini = tmp_path / "bed.ini"
    ini.write_text(f"bed_shape = 0x0,{bed[0]}x0,{bed[0]}x{bed[1]},0x{bed[1]}\n"
                   "max_print_height = 200\nlayer_height = 0.3\nfirst_layer_height = 0.3\n"
                   "nozzle_diameter = 0.4\nfill_density = 10%\nperimeters = 2\n")
    out = tmp_path / (path.stem + ".gcode")
    proc = subprocess.run([PRUSA, "--export-gcode", "--load", str(ini), "--dont-arrange", "--output", str(out),
                           str(path)],
                          capture_output=True, text=True, timeout=240)
    return proc, out


@pytest.mark.slow
@pytest.mark.skipif(PRUSA is None, reason="prusa-slicer is not installed (CI installs it)")
def test_prusaslicer_slices_the_plate_stl_and_the_3mf(fab, tmp_path):
    files = (export(fab, tmp_path / "plate1.stl", plate=0), export(fab, tmp_path / "plate1.3mf", plate=0),
             export(fab, tmp_path / "assembly.3mf"), export(shared_fabrication(), tmp_path / "shared.3mf"))
    for path in files:
        proc, out = _slice(path, tmp_path)
        assert proc.returncode == 0, proc.stderr[-2000:]
        text = out.read_text()
        layers = text.count(";LAYER_CHANGE")
        assert layers == pytest.approx(HEIGHT / 0.3, abs=1)


# -- STEP --------------------------------------------------------------------

@pytest.mark.slow
def test_step_assembly_reads_back_with_the_part_volumes(fab, tmp_path):
    import build123d as bd

    path = export(fab, tmp_path / "assembly.step")
    shape = bd.import_step(path)
    solids = shape.solids()
    assert len(solids) == len(fab.parts)
    assert all(s.is_valid for s in solids)
    got = sorted(s.volume for s in solids)
    want = sorted(p.mesh.volume() for p in fab.parts)
    assert got == pytest.approx(want, rel=1e-6)
    # placed as in the deployed assembly
    lo = np.min([tuple(s.bounding_box().min) for s in solids], axis=0)
    placed = shapely.union_all([shapely.affinity.affine_transform(p.outline, [*p.placement[:2, :2].ravel(),
                                                                              *p.placement[:2, 3]])
                                for p in fab.parts])
    assert np.allclose(lo[:2], placed.bounds[:2], atol=1e-4)
    assert sorted(c.label for c in shape.children) == sorted(p.name for p in fab.parts)


# -- snap-ring cut drawing (issue 5 audit) -------------------------------------

@pytest.fixture(scope="module")
def snap_fab():
    """A real snap-ring fabrication: its deployed footprints stack at the ring discs."""
    from auxfab.fab.fabrication import fabricate
    from conftest import exact

    return fabricate(exact((1.0, 0.0), (0.0, 1.0)), joint="snap-ring", grid=(2, 3))


def _dxf_cut_rings(msp):
    return [Polygon([p[:2] for p in e.get_points("xy")]) for e in msp.query("LWPOLYLINE[layer=='CUT']")]


def test_snap_ring_dxf_cuts_each_outline_and_bore_once_without_overlap(snap_fab, tmp_path):
    import ezdxf

    from auxfab.fab.exporters.drawing import FLAT_NOTE
    from auxfab.fab.exporters.layout import overlapping_pairs

    fab = snap_fab
    lay = layout(fab)
    assert overlapping_pairs(lay.items)  # deployed, the ring discs of neighbours stack
    doc = ezdxf.readfile(export(fab, tmp_path / "layout.dxf"))
    auditor = doc.audit()
    assert not auditor.has_errors, [str(e) for e in auditor.errors]
    assert doc.header["$INSUNITS"] == 4 and doc.dxfversion == "AC1024" and doc.layers.get("CUT").color == 1
    msp = doc.modelspace()
    cuts = msp.query("*[layer=='CUT']")
    assert all(e.dxftype() == "LWPOLYLINE" and e.closed for e in cuts)
    n_outer, _ = _cut_order_ok(msp)
    assert n_outer == len(fab.parts)
    rings = _dxf_cut_rings(msp)
    outers = [r for r in rings if shapely.LinearRing(r.exterior.coords).is_ccw]
    worst = max(outers[a].intersection(outers[b]).area for a in range(len(outers)) for b in range(a + 1, len(outers)))
    assert worst < 1e-6
    # each part's whole footprint is cut once
    want = sorted(shapely.Polygon(p.outline.exterior).area for p in fab.parts)
    assert sorted(r.area for r in outers) == pytest.approx(want, rel=1e-9)
    # every bore once: a HOLES circle, and no CUT ring where a bore is
    circles = msp.query("CIRCLE[layer=='HOLES']")
    bores = [(c.dxf.center.x, c.dxf.center.y, c.dxf.radius) for c in circles]
    assert len(bores) == sum(len(p.holes) for p in fab.parts) > 0
    assert len({(round(x, 6), round(y, 6)) for x, y, _ in bores}) == len(bores)
    for x, y, r in bores:
        near = Point(x, y).buffer(2 * r)
        assert not [g for g in rings if near.contains(g)]
    assert sum(1 for e in msp.query("CIRCLE") if e.dxf.layer != "HOLES") == 0
    texts = {e.dxf.text for e in msp.query("TEXT[layer=='MARK']")}
    # each part is labelled with its variant ID, the one debossed into it
    assert texts >= {v["id"] for v in fab.info["variants"]} | {FLAT_NOTE}
    assert {p.marks[0][2] for p in fab.parts} == {v["id"] for v in fab.info["variants"]}
    assert any(t.startswith("h") for t in texts)  # hinge marks


def test_snap_ring_svg_matches_the_flat_dxf_drawing(snap_fab, tmp_path):
    import re

    path = export(snap_fab, tmp_path / "layout.svg")
    root = ET.parse(path).getroot()
    svg = "{http://www.w3.org/2000/svg}"
    groups = {g.get("id"): g for g in root.iter(f"{svg}g")}
    paths = [Polygon(np.array(re.findall(r"(-?[\d.]+),(-?[\d.]+)", p.get("d")), float))
             for p in groups["CUT"].findall(f"{svg}path")]
    assert len(paths) == len(snap_fab.parts)  # no bore drawn as a contour
    assert max(paths[a].intersection(paths[b]).area for a in range(len(paths)) for b in range(a + 1, len(paths))) < 1e-6
    assert len(groups["HOLES"].findall(f"{svg}circle")) == sum(len(p.holes) for p in snap_fab.parts)
    vb = [float(x) for x in root.get("viewBox").split()]
    note = [t for t in groups["MARK"].findall(f"{svg}text") if "laid flat" in t.text]
    assert len(note) == 1 and vb[1] <= float(note[0].get("y")) <= vb[1] + vb[3]


def test_bridge_sheet_drawing_stays_deployed(sheet):
    lay = layout(sheet)
    assert lay.flat is None and lay.cut_items == lay.items


def test_deployed_preview_draws_each_hinge_label_once_and_at_zlib_level_1(snap_fab, tmp_path, monkeypatch):
    from dataclasses import replace

    from PIL import Image

    import auxfab.fab.exporters.png as png

    lay = layout(snap_fab)
    texts = drawing(replace(lay, flat=None), labels=True).texts
    distinct = {(round(x, 3), round(y, 3), t) for x, y, _, t in texts}
    assert len(distinct) < len(texts)  # deployed, the two parts of a hinge carry its label at one point
    shown = []

    def capture(fig, path, *, dpi):
        shown.extend((round(t.get_position()[0], 3), round(t.get_position()[1], 3), t.get_text())
                     for ax in fig.axes for t in ax.texts)
        fig.savefig(path, format="png", dpi=dpi)

    monkeypatch.setattr(png, "save_png", capture)
    export(lay, tmp_path / "deployed.png")
    assert sorted(shown) == sorted(distinct)  # each label once, none lost
    monkeypatch.undo()
    path = export(lay, tmp_path / "again.png")
    assert Image.open(path).size == Image.open(tmp_path / "deployed.png").size
    # the level is the zlib stream's: its header's FLEVEL bits read 0 (fastest) for level 1
    data = path.read_bytes()
    idat = data.index(b"IDAT") + 4
    assert data[idat] & 0x0F == 8 and data[idat + 1] >> 6 == 0

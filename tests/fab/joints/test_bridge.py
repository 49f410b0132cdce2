"""Issue 14: flexures that survive — FE-sized necks, filleted roots, labels off the necks, laser-ready drawings.

Measured on what is written: the DXF read back with ezdxf, the manifest, the CLI's exit code and stderr.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import shapely
from tests.conftest import run_main

from auxfab import FabricationSpec, fabricate
from auxfab.fab.exporters import export
from auxfab.fab.joints import load_preset
from auxfab.fab.joints.bridge import label_box
from auxfab.fab.joints.neck_check import NeckLoad, NeckShape, check_neck, euler_strain, root_shift

LAYER_NAMES = ("CUT", "HOLES", "MARK", "LABEL")


def _dxf_rings(path):
    """CUT rings of a written DXF as shapely LinearRings, and the document."""
    import ezdxf

    doc = ezdxf.readfile(path)
    msp = doc.modelspace()
    rings = [shapely.LinearRing([p[:2] for p in e.get_points("xy")]) for e in msp.query("LWPOLYLINE[layer=='CUT']")]
    return doc, rings


def concave_corners(ring: shapely.LinearRing, body: shapely.Polygon) -> list[tuple[np.ndarray, float]]:
    """``(vertex, notch angle in degrees)`` of every vertex of ``ring`` where the material side is reflex.

    The notch angle is the opening of the material-free wedge: 180 for a
    straight run, small for a sharp notch (a crack starter).
    """
    pts = np.asarray(ring.coords)[:-1]
    out = []
    for i, p in enumerate(pts):
        a, b = pts[i - 1] - p, pts[(i + 1) % len(pts)] - p
        if np.hypot(*a) < 1e-9 or np.hypot(*b) < 1e-9:
            continue
        angle = math.degrees(math.acos(np.clip(np.dot(a, b) / (np.hypot(*a) * np.hypot(*b)), -1, 1)))
        bis = (a / np.hypot(*a) + b / np.hypot(*b))
        if np.hypot(*bis) < 1e-9:
            continue
        probe = p + 1e-3 * bis / np.hypot(*bis)
        if body.contains(shapely.Point(probe)):  # material inside the small angle: a convex corner
            continue
        out.append((p, angle))
    return out


@pytest.fixture(scope="module")
def leather_sheet(tmp_path_factory):
    from tests.conftest import exact

    tess = exact((1.0, 0.0), (0.0, 1.0))
    fab = fabricate(tess, joint="bridge-leather", grid=(2, 2), spec=FabricationSpec(cell_mm=40.0))
    out = tmp_path_factory.mktemp("leather")
    export(fab, out / "layout.dxf", kerf_mm=fab.report.kerf_mm, labels=True)
    return fab, out / "layout.dxf"


def test_root_shift_is_the_arc_excess_of_a_finite_rotation():
    for d in (0.1, 0.3, 0.5):
        s = root_shift((0.0, 0.0), (-5.0, 0.0), (5.0, 0.0), d)
        # B comes toward A by L (sin(a)/a - cos(a)) ~ L D^2 / 12
        assert s[0] == pytest.approx(-10.0 * (math.sin(d / 2) / (d / 2) - math.cos(d / 2)), rel=1e-12)
        assert s[0] == pytest.approx(-10.0 * d * d / 12, rel=0.02) and s[1] == pytest.approx(0.0, abs=1e-12)


def test_a_straight_neck_shortens_by_d_squared_over_12_and_its_buckling_is_checked():
    w, length = 1.0, 10.0
    a = shapely.box(-20, -8, -length / 2, 8)
    b = shapely.box(length / 2, -8, 20, 8)
    neck = shapely.box(-length / 2 - 0.1, -w / 2, length / 2 + 0.1, w / 2)
    sheet = shapely.union_all([a, b, neck]).buffer(w / 2, quad_segs=16).buffer(-w / 2, quad_segs=16)
    d = 0.6
    chk, _ = check_neck(sheet, 0, (0.0, 0.0), a, b, NeckShape(w, length, True, None, ((-5.0, 0.0), (5.0, 0.0))),
                        NeckLoad((-d, d), 0.05), mesh_per_width=4)
    # the middle of the neck carries the forced shortening (the stiff corners take a little of it)
    assert 0.6 * d * d / 12 < chk.compression < 1.05 * d * d / 12
    assert chk.buckling_strain == pytest.approx(euler_strain(w, length))
    assert chk.buckling_safety == pytest.approx(chk.buckling_strain / chk.compression)


def test_every_neck_is_within_its_allowable_and_reported(leather_sheet):
    fab, _ = leather_sheet
    b = fab.info["bridge"]
    assert len(b["necks"]) == b["hinges"] and b["distinct_necks"] <= b["hinges"]
    for n in b["necks"]:
        assert n["peak_strain"] <= n["allowable_strain"] == b["allowable_strain"] == 0.1
        assert n["safety_factor"] == pytest.approx(n["allowable_strain"] / n["peak_strain"]) and n["safety_factor"] >= 1
        if not n["bent"]:
            assert n["buckling_safety_factor"] >= 1.0 and n["buckling_strain"] > 0
    # the FE peak is above the beam estimate: root fillets, corners, shortening
    assert b["peak_strain"] > b["beam_strain"]
    assert fab.info["checks"]["peak_bridge_strain"] == b["peak_strain"]
    assert fab.report.strain_field is not None and fab.report.strain_field.peak == pytest.approx(b["peak_strain"])


def test_neck_roots_are_filleted_on_the_written_dxf(leather_sheet):
    fab, path = leather_sheet
    doc, rings = _dxf_rings(path)
    b = fab.info["bridge"]
    w = b["width_mm"]
    sheet = shapely.Polygon(max(rings, key=lambda r: shapely.Polygon(r).area),
                            [r for r in rings if r is not max(rings, key=lambda r: shapely.Polygon(r).area)])
    geom_roots = _roots(fab)
    near = shapely.MultiPoint(geom_roots).buffer(2 * w)
    notches = [notch for ring in rings for p, notch in concave_corners(ring, sheet) if near.contains(shapely.Point(p))]
    assert min(notches) >= 60.0
    # and rounded: the fillet arcs are there, many vertices each turning by a few degrees
    assert len(notches) > 4 * len(geom_roots) and np.mean(np.asarray(notches) > 140.0) > 0.9


def reversals(ring: shapely.LinearRing, degrees: float = 1.0) -> list[np.ndarray]:
    """Vertices where ``ring`` turns back on itself (within ``degrees`` of a U-turn): the tips of zero-width slits."""
    pts = np.asarray(ring.coords)[:-1]
    a, b = np.roll(pts, 1, axis=0) - pts, np.roll(pts, -1, axis=0) - pts
    cos = (a * b).sum(axis=1) / np.maximum(np.hypot(*a.T) * np.hypot(*b.T), 1e-300)
    return list(pts[cos > math.cos(math.radians(degrees))])


@pytest.mark.parametrize("joint", ["bridge-pla", "bridge-leather"])
def test_cut_outlines_have_no_zero_width_slits(joint, square_tessellation, tmp_path):
    # a slit is a cut of no width into a tile: the laser burns it, it starts a tear, and the FE mesher
    # refines at it without end; fillets meeting trim arcs used to leave them by the neck roots
    fab = fabricate(square_tessellation, joint=joint, grid=(2, 2))
    export(fab, tmp_path / "layout.dxf", kerf_mm=0.0, labels=False)
    _, rings = _dxf_rings(tmp_path / "layout.dxf")
    assert rings and all(r.is_simple for r in rings)
    assert [p for r in rings for p in reversals(r)] == []


def _roots(fab):
    """The neck roots of the sheet, rebuilt from the report's geometry (the hinges at the fabrication angle)."""
    from tests.conftest import exact

    from auxfab.fab.joints import bridge as B
    from auxfab.fab.joints.patch import PatchGeometry
    from auxfab.fab.units import to_mm

    b = fab.info["bridge"]
    geom = PatchGeometry(to_mm(exact((1.0, 0.0), (0.0, 1.0)), 40.0), *fab.report.grid)
    th = math.radians(b["fabrication_angle_deg"])
    tiles = geom.placed_polygons(th)
    necks = B._neck_layout(geom, tiles, geom.hinge_points(th), b["width_mm"], b["length_mm"], 8)
    return [tuple(r) for pair in necks.roots for r in pair]


def test_labels_stay_inside_their_tiles_clear_of_necks_and_cuts(leather_sheet):
    import ezdxf

    fab, path = leather_sheet
    doc = ezdxf.readfile(path)
    msp = doc.modelspace()
    labels = list(msp.query("TEXT[layer=='LABEL']"))
    assert len(labels) == len(fab.parts[0].marks) > 0
    assert not list(msp.query("TEXT[layer=='MARK']"))  # no hinge labels on the necks any more
    _, rings = _dxf_rings(path)
    cuts = shapely.MultiLineString([list(r.coords) for r in rings])
    gaps = shapely.Polygon(shapely.box(*cuts.bounds)).difference(fab.parts[0].outline.buffer(0))
    for e in labels:
        x, y = e.dxf.align_point.x, e.dxf.align_point.y
        box = label_box(x, y, e.dxf.height, e.dxf.text)
        assert box.distance(cuts) >= 2.0 - 1e-6  # at least 2 mm from any cut
        assert not box.intersects(gaps)  # never across a gap
    # and never on a neck: every neck lies within L/2 + w of its hinge, every label box further out
    b = fab.info["bridge"]
    roots = np.asarray(_roots(fab)).reshape(-1, 2, 2)
    for pair in roots:
        hinge = pair.mean(axis=0)
        zone = shapely.Point(*hinge).buffer(0.5 * b["length_mm"] + b["width_mm"])
        for e in labels:
            box = label_box(e.dxf.align_point.x, e.dxf.align_point.y, e.dxf.height, e.dxf.text)
            assert not box.intersects(zone)


def test_four_layers_of_distinct_colours_true_extents_and_a_clean_audit(leather_sheet):
    import ezdxf
    from ezdxf import bbox

    _, path = leather_sheet
    doc = ezdxf.readfile(path)
    assert not doc.audit().has_errors
    colors = {name: doc.layers.get(name).color for name in LAYER_NAMES}
    assert len(set(colors.values())) == 4 and colors == {"CUT": 1, "HOLES": 6, "MARK": 5, "LABEL": 3}
    box = bbox.extents(doc.modelspace())
    assert tuple(doc.header["$EXTMIN"])[:2] == pytest.approx(tuple(box.extmin)[:2], abs=1e-6)
    assert tuple(doc.header["$EXTMAX"])[:2] == pytest.approx(tuple(box.extmax)[:2], abs=1e-6)
    assert abs(doc.header["$EXTMAX"][0]) < 1e6


def test_leather_writes_no_plate_and_records_its_thickness(leather_sheet):
    fab, _ = leather_sheet
    assert fab.plates == () and fab.report.height_mm == 2.0 == fab.info["bridge"]["thickness_mm"]


def test_issue_26_a_sheet_larger_than_its_bed_is_built_at_the_cell_that_fits(square_tessellation):
    from auxfab.fab.joints.plates import check_sheet_fits

    for joint, spec, bed in (("bridge-pla", FabricationSpec(cell_mm=40.0, bed_mm=(100.0, 100.0)), "print bed"),
                             ("bridge-leather", FabricationSpec(cell_mm=40.0, sheet_mm=(80.0, 60.0)), "laser bed")):
        fab = fabricate(square_tessellation, joint=joint, grid=(2, 3), spec=spec)
        choice = fab.report.cell_choice
        assert choice is not None and choice.reason == "bed" and choice.requested_mm == 40.0
        assert 15.0 < fab.report.cell_mm == choice.chosen_mm < 40.0
        assert fab.report.warnings[0] == choice.detail and "mm " + bed in choice.detail
        assert fab.info["cell_choice"]["chosen_mm"] == fab.report.cell_mm
        check_sheet_fits(fab.parts[0].outline, load_preset(joint)["process"], spec, 5.0, (2, 3))  # it fits


def _bad_run(capsys, tmp_path, *argv):
    out = tmp_path / "out"
    code, _, err = run_main(capsys, "run", str(tmp_path / "tess.json"), "--quiet", "-o", str(out), *argv)
    return code, err, out


@pytest.fixture
def tess_file(tmp_path, square_tessellation):
    from auxfab.io import write

    write(square_tessellation, tmp_path / "tess.json")
    return tmp_path / "tess.json"


def test_cli_builds_a_sheet_larger_than_the_laser_bed_at_a_smaller_cell(capsys, tmp_path, tess_file):
    import json

    code, err, out = _bad_run(capsys, tmp_path, "--joint", "bridge-leather", "--grid", "2x3", "--sheet", "80x60")
    assert code == 0 and err.count("auxfab: warning: cell 40 mm -> ") == 1 and "laser bed" in err
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["cell_choice"]["reason"] == "bed" and manifest["cell_mm"] == manifest["cell_choice"]["chosen_mm"]


def test_cli_refuses_a_gap_narrower_than_two_nozzles_at_every_angle(capsys, tmp_path, tess_file):
    narrow = tmp_path / "narrow.toml"
    narrow.write_text('kind = "bridge"\nmaterial = "PLA"\nallowable_strain = 0.05\nmax_angle_deg = 2.0\n')
    code, err, out = _bad_run(capsys, tmp_path, "--joint", str(narrow), "--grid", "2x2")
    assert code == 2 and err.count("\n") == 1 and err.startswith("auxfab: error: ")
    assert "narrower than 2 nozzle widths (0.8 mm) at every fabrication angle up to" in err and not out.exists()
    refusal = err
    import re

    # a fixed angle is kept, and its narrow gap refused
    code, err, out = _bad_run(capsys, tmp_path, "--joint", "bridge-pla", "--grid", "2x2", "--angle", "0.5")
    assert code == 2 and "narrower than 2 nozzle widths" in err and "0.5 degrees" in err and not out.exists()
    # issue 26: the refusal names every cell it built (gaps do not grow in proportion to the cell) and no cell unbuilt
    assert re.search(r"no cell from 40 to \d+ mm holds it", refusal) and "at 40 mm a gap" in refusal


def test_manifest_lists_every_neck_and_strain_png(capsys, tmp_path, tess_file):
    out = tmp_path / "out"
    code, _, err = run_main(capsys, "run", str(tess_file), "--quiet", "-o", str(out), "--joint", "bridge-leather",
                            "--grid", "2x2")
    assert code == 0, err
    m = json.loads((out / "manifest.json").read_text())
    assert "strain.png" in m["files"]["png"] and (out / "strain.png").stat().st_size > 10_000
    assert not [f for f in m["files"]["stl"] if f.startswith("plate")] and not list(out.glob("plate*"))
    assert m["height_mm"] == 2.0
    assert m["checks"]["strain_safety_factor"] >= 1.0
    assert len(m["necks"]) == 4 and all(n["peak_strain"] <= n["allowable_strain"] == 0.1 for n in m["necks"])
    assert min(n["safety_factor"] for n in m["necks"]) == pytest.approx(m["checks"]["strain_safety_factor"])
    # tile labels are off by default on a one-piece sheet: the LABEL layer is there, empty
    import ezdxf

    doc = ezdxf.readfile(out / "layout.dxf")
    assert doc.layers.get("LABEL").color == 3 and not list(doc.modelspace().query("TEXT"))
    assert "<text" not in (out / "layout.svg").read_text()
    assert m["joint"]["allowable_strain"] == 0.1 and m["joint"]["service"] == "few-cycles"  # resolved from:
    assert m["joint"]["materials"]["leather"]["few_cycles_strain"] == 0.1 and m["joint"]["materials"]["PLA"]["source"]


ACCEPTANCE = ["example_tessellation", "square_tessellation", "rhombus_tessellation", "parallelogram_tessellation"]


@pytest.mark.slow
@pytest.mark.parametrize("fixture", ACCEPTANCE)
@pytest.mark.parametrize("joint", ["bridge-pla", "bridge-leather"])
def test_every_neck_of_the_acceptance_sheets_survives(fixture, joint, request):
    """The issue's acceptance: the example (optimized, 4x4) and three test tessellations (3x3), both presets."""
    from auxfab.design.optimization import optimize

    tess = request.getfixturevalue(fixture)
    grid = (4, 4) if fixture == "example_tessellation" else (3, 3)
    if fixture == "example_tessellation":
        tess = optimize(tess)
    fab = fabricate(tess, joint=joint, grid=grid)
    b = fab.info["bridge"]
    assert len(b["necks"]) == b["hinges"]
    for n in b["necks"]:
        assert n["peak_strain"] <= n["allowable_strain"] and n["safety_factor"] >= 1.0
        assert n["bent"] or n["buckling_safety_factor"] >= 1.0
    gap_need = 2 * load_preset(joint)["nozzle_mm"] if b["process"] == "print" else 2 * b["kerf_mm"]
    assert b["min_gap_mm"] >= gap_need - 1e-9
    print(f"\n{fixture} {joint}: w {b['width_mm']} L {b['length_mm']} angle {b['fabrication_angle_deg']:g} "
          f"peak {100 * b['peak_strain']:.2f}% (beam {100 * b['beam_strain']:.2f}%) "
          f"of {100 * b['allowable_strain']:g}%, "
          f"safety {b['safety_factor']:.3f}, buckling {b['min_buckling_safety_factor']}, "
          f"bent {b['bent_necks']}/{b['hinges']}, distinct {b['distinct_necks']}, gap {b['min_gap_mm']:.2f}")

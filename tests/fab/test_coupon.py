"""auxfab coupon: a calibration plate of labelled hinge pairs, measured on the written files."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
import shapely
import trimesh

from auxfab.design.metric import cdd_edges
from auxfab.fab.coupon import build_coupon, square_pair
from auxfab.fab.joints import load_preset
from auxfab.fab.lettering import text_outline
from conftest import mesh_section, run_main

VALUES = (0.3, 0.35, 0.4)


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """``auxfab coupon --vary clearance_mm=0.3,0.35,0.4``, its manifest and its 3MF read back."""
    from auxfab.cli import main

    out = tmp_path_factory.mktemp("coupon") / "c"
    assert main(["coupon", "--vary", "clearance_mm=" + ",".join(map(str, VALUES)), "-o", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    scene = trimesh.load(out / "coupon.3mf")
    return out, manifest, scene


def test_the_plate_holds_one_labelled_pair_per_value(written):
    out, manifest, scene = written
    assert sorted(p.name for p in out.iterdir()) == [".auxfab.json", "coupon.3mf", "coupon.png", "coupon.stl",
                                                     "manifest.json"]
    pairs = manifest["pairs"]
    assert [q["params"]["clearance_mm"] for q in pairs] == list(VALUES)
    assert [q["label"] for q in pairs] == ["0.3", "0.35", "0.4"]
    assert sorted(scene.geometry) == sorted(n for q in pairs for n in q["parts"])
    plate = trimesh.load(out / "coupon.stl")
    assert len(plate.split(only_watertight=True)) == 2 * len(VALUES)  # six separate watertight bodies
    assert plate.bounds[0][2] == pytest.approx(0.0, abs=1e-6)
    for q in pairs:
        assert q["insertion"]["strain"] <= q["insertion"]["permissible_strain"]
        for name in q["parts"]:  # the value is debossed into the bed face
            mesh = scene.geometry[name]
            face, above = mesh_section(mesh, 0.25).area, mesh_section(mesh, 0.6).area
            glyph = text_outline(q["label"], 2.0).area  # a lower bound: labels are at least 2 mm tall
            assert above - face > 0.9 * glyph, name


def _pin_and_bore(scene, pair) -> tuple[float, float]:
    """The pin's radius (T1, above its disc) and the bore's inscribed radius (T2), measured on the meshes."""
    t1, t2 = (scene.geometry[n] for n in pair["parts"])
    # above the 2.8 mm disc and below the lip, the slot splits the pin into its two halves: the section's two
    # smallest pieces, symmetric about the hinge axis
    halves = sorted(getattr(mesh_section(t1, 4.0), "geoms", []), key=lambda g: g.area)[:2]
    axis = np.asarray(shapely.union_all(halves).envelope.centroid.coords[0])
    r_pin = max(np.hypot(*(np.asarray(g.exterior.coords) - axis).T).max() for g in halves)
    ring = mesh_section(t2, 2.0)  # T2 prints upside down: its bore's straight part is below the countersink
    hole = min((shapely.Polygon(r) for g in getattr(ring, "geoms", [ring]) for r in g.interiors), key=lambda h: h.area)
    centre = hole.centroid
    return float(r_pin), float(hole.exterior.distance(centre))


def test_each_pair_has_its_clearance_between_pin_and_bore(written):
    """What a maker calibrates: the radial play grows with the value, as a caliper would measure it."""
    _, manifest, scene = written
    plays = []
    for q in manifest["pairs"]:
        r_pin, r_bore = _pin_and_bore(scene, q)
        plays.append(r_bore - r_pin)
        # the polygonal bore is smaller than its nominal radius by at most 0.02 mm
        assert r_bore - r_pin == pytest.approx(q["params"]["clearance_mm"], abs=0.02)
    assert np.diff(plays) == pytest.approx(np.diff(VALUES), abs=2e-3)


def test_coupon_tiles_are_straight_squares():
    tess = square_pair()
    assert np.abs(cdd_edges(tess.t1)).max() == pytest.approx(0.0, abs=1e-12)
    c = build_coupon(load_preset("snap-ring"), [])
    assert [q.label for q in c.pairs] == ["0.3"] and len(c.fabrication.parts) == 2  # labelled by its clearance


@pytest.mark.parametrize("argv, message", [
    (["--joint", "bridge-pla"], "coupons test the hinges of snap-ring"),
    (["--vary", "colour=1,2"], "not a key of joint preset"),
    (["--vary", "clearance_mm=0.2"], "coupon value 0.2: joint preset 'snap-ring': inserting the pin strains"),
    (["--vary", "clearance_mm=3"], "clearance_mm"),
    (["--vary", "clearance_mm"], "expected KEY=V1,V2"),
])
def test_bad_coupons_exit_2_and_write_nothing(capsys, tmp_path, argv, message):
    out = tmp_path / "c"
    code, stdout, err = run_main(capsys, "coupon", *argv, "-o", out)
    assert code == 2 and message in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("prusa-slicer") is None, reason="prusa-slicer is not installed (CI installs it)")
def test_prusaslicer_slices_the_coupon(written, tmp_path):
    out, _, _ = written
    ini = tmp_path / "printer.ini"
    ini.write_text("bed_shape = 0x0,256x0,256x256,0x256\nmax_print_height = 200\nlayer_height = 0.2\n"
                   "first_layer_height = 0.2\nnozzle_diameter = 0.4\nfill_density = 15%\n")
    for name in ("coupon.stl", "coupon.3mf"):
        gcode = tmp_path / (name + ".gcode")
        proc = subprocess.run(["prusa-slicer", "--export-gcode", "--load", str(ini), "--dont-arrange",
                               "--output", str(gcode), str(out / name)], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, (name, proc.stderr[-2000:])
        text = gcode.read_text()
        assert text.count(";LAYER_CHANGE") == pytest.approx(6.0 / 0.2, abs=1), name

"""Joint presets, the snap-ring dimensions, neck sizing and plate packing."""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
import shapely

from auxfab.core.errors import FabricationError, JointError
from auxfab.fab.joints import SCHEMAS, load_preset, preset_dirs
from auxfab.fab.joints.bridge import allowable_strain, choose_neck, neck_strain
from auxfab.fab.joints.plates import footprint_on_plate, pack_plates
from auxfab.fab.joints.snap_ring import RingDims
from auxfab.fab.joints.snap_ring.pins import t1_pin

PRESETS = ["snap-ring", "bridge-pla", "bridge-leather"]
REPO_JOINTS = Path(__file__).resolve().parents[3] / "joints"


@pytest.mark.parametrize("name", PRESETS)
def test_presets_load_from_the_top_level_folder(name):
    p = load_preset(name)
    assert Path(p.source).resolve() == (REPO_JOINTS / f"{name}.toml").resolve()
    assert set(p.params) == set(SCHEMAS[p.kind])
    assert p.as_dict()["kind"] == p.kind


def test_package_presets_folder_mirrors_the_top_level_one():
    dirs = [d.resolve() for d in preset_dirs()]
    assert REPO_JOINTS.resolve() in dirs
    pkg = Path(__import__("auxfab.fab.joints", fromlist=["x"]).__file__).parent / "presets"
    assert sorted(p.name for p in pkg.glob("*.toml")) == sorted(f"{n}.toml" for n in PRESETS)


@pytest.mark.parametrize("name", PRESETS)
def test_every_key_of_a_preset_file_is_documented(name):
    lines = (REPO_JOINTS / f"{name}.toml").read_text().splitlines()
    data = tomllib.loads("\n".join(lines))
    kind = data["kind"]
    assert set(data) - {"kind"} == set(SCHEMAS[kind]), "the file lists every key of its kind"
    for i, line in enumerate(lines):
        m = re.match(r"^([a-z_]+)\s*=", line)
        if m and m.group(1) != "kind":
            j = i - 1  # keys may share one comment block (e.g. a range's two ends)
            while j > 0 and re.match(r"^[a-z_]+\s*=", lines[j]):
                j -= 1
            assert j >= 0 and lines[j].startswith("#"), f"{m.group(1)} has no comment above it"


def test_preset_by_path_and_bad_presets(tmp_path):
    good = tmp_path / "mine.toml"
    good.write_text('kind = "snap-ring"\nclearance_mm = 0.4\n')
    assert load_preset(str(good))["clearance_mm"] == 0.4
    assert load_preset(good)["ring_height_mm"] == SCHEMAS["snap-ring"]["ring_height_mm"].default
    cases = {
        'kind = "snap-ring"\nclearence_mm = 0.4\n': "unknown key 'clearence_mm'",
        'kind = "snap-ring"\nclearance_mm = -0.1\n': "clearance_mm = -0.1 is out of range",
        'kind = "snap-ring"\nring_height_mm = "tall"\n': "must be a number",
        'kind = "hinge"\n': "kind 'hinge' is unknown",
        'clearance_mm = 0.3\n': "no 'kind' key",
        'kind = "bridge"\nprocess = "glue"\n': "is not one of",
        'kind = "bridge"\nallowable_strain = 0\n': "allowable_strain = 0 is out of range",
        'kind = "snap-ring"\nlip_mm = 0.2\n': "must exceed clearance_mm",
        'kind = "snap-ring\n': "not valid TOML",
    }
    for i, (text, message) in enumerate(cases.items()):
        f = tmp_path / f"bad{i}.toml"
        f.write_text(text)
        with pytest.raises(JointError, match=re.escape(message)):
            load_preset(f)
    with pytest.raises(JointError, match="unknown; use one of"):
        load_preset("snap-rings")
    with pytest.raises(JointError, match="does not exist"):
        load_preset(tmp_path / "missing.toml")


def test_preset_replace_validates_again():
    p = load_preset("snap-ring")
    assert p.replace(clearance_mm=0.0)["clearance_mm"] == 0.0
    with pytest.raises(JointError, match="clearance_mm"):
        p.replace(clearance_mm=-0.2)
    with pytest.raises(JointError, match="unknown key"):
        p.replace(colour="red")


def test_ring_dimensions_follow_the_preset_and_respect_walls():
    p = load_preset("snap-ring")
    d = RingDims(p, 6.0)
    assert d.R == pytest.approx(p["pin_radius_mm"] + p["clearance_mm"] + 2 * p["lip_mm"] + p["ring_wall_mm"])
    assert d.ring_h <= 6.0 / 2
    assert min(d.walls.values()) >= p["min_wall_mm"] - 1e-12
    assert 0 < d.snap_strain < 0.05
    # the T1 disc+pin and the T2 cut are watertight kits of the expected height
    pin = t1_pin(d)
    assert pin.status().name == "NoError" and pin.volume() > 0
    assert np.asarray(pin.bounding_box())[5] == pytest.approx(6.0)


@pytest.mark.parametrize("h, ring", [(5.0, 2.6), (6.0, 3.01), (4.0, 2.8)])
def test_ring_taller_than_half_the_height_is_rejected(h, ring):
    p = load_preset("snap-ring").replace(ring_height_mm=ring)
    with pytest.raises(JointError, match="taller than h/2"):
        RingDims(p, h)


def test_neck_strain_formula():
    assert neck_strain(1.0, 10.0, 0.2) == pytest.approx(0.01)
    assert neck_strain(1.0, 10.0, -0.2) == pytest.approx(0.01)


@pytest.mark.parametrize("name", ["bridge-pla", "bridge-leather"])
@pytest.mark.parametrize("rotation_deg", [10.0, 30.0, 50.0])
def test_auto_neck_keeps_strain_and_process_limits(name, rotation_deg):
    p = load_preset(name)
    thickness = 2.0 if p["process"] == "cut" else 6.0
    rot = math.radians(rotation_deg)
    w, length, warns = choose_neck(p, thickness=thickness, kerf=p["kerf_mm"], rotation=rot,
                                   fab_angle=math.radians(15), max_length=12.0)
    w_min = 2 * p["nozzle_mm"] if p["process"] == "print" else thickness
    assert w == pytest.approx(w_min)
    assert length <= 12.0 + 1e-9
    strain = neck_strain(w, length, rot)
    allowable = allowable_strain(p.params)  # "auto": the materials table's value
    assert allowable == p["materials"][p["material"]]["few_cycles_strain"]
    if warns:
        assert strain > allowable and length == pytest.approx(12.0)
    else:
        assert strain <= allowable + 1e-9
    if p["process"] == "cut":
        assert length * math.sin(math.radians(15)) >= 2 * p["kerf_mm"] - 1e-9


def test_neck_below_the_process_limit_is_rejected():
    p = load_preset("bridge-leather").replace(width_mm=1.0)
    with pytest.raises(JointError, match="material thickness"):
        choose_neck(p, thickness=2.0, kerf=0.2, rotation=0.5, fab_angle=0.26, max_length=12.0)
    with pytest.raises(FabricationError, match="too small"):
        choose_neck(load_preset("bridge-leather"), thickness=2.0, kerf=0.2, rotation=0.5, fab_angle=0.26,
                    max_length=3.0)


def test_plates_hold_every_part_without_overlap():
    rng = np.random.default_rng(3)
    polys = []
    for _ in range(40):
        w, d = rng.uniform(20, 70, 2)
        poly = shapely.box(0, 0, w, d)
        polys.append(shapely.affinity.rotate(poly, rng.uniform(0, 180), origin=(0, 0)))
    plates = pack_plates(polys, bed=(200.0, 180.0), gap=5.0)
    assert sorted(i for p in plates for i, _ in p.items) == list(range(40))
    bed = shapely.box(5, 5, 195, 175)
    for plate in plates:
        placed = [footprint_on_plate(polys[i], t) for i, t in plate.items]
        for q, (i, _) in zip(placed, plate.items):
            assert q.area == pytest.approx(polys[i].area)
            assert bed.buffer(1e-6).contains(q)
        for a in range(len(placed)):
            for b in range(a + 1, len(placed)):
                assert placed[a].distance(placed[b]) >= 5.0 - 1e-6
    with pytest.raises(FabricationError, match="does not fit"):
        pack_plates([shapely.box(0, 0, 300, 300)], bed=(256, 256))


# -- issue 11: wrong types, infinities and overflowing numbers in presets ------------------------

@pytest.mark.parametrize("line, match", [
    ("segments = inf", "segments = inf must be finite"),
    ("segments = nan", "must be finite"),
    ("clearance_mm = -inf", "must be finite"),
    ("segments = 1" + "0" * 400, r"segments = 1000000000.*\.\.\. is out of range"),  # beyond the float range
    ("clearance_mm = 1e999", "outside the floating-point range"),
    ("clearance_mm = 0." + "1" * 500, "absurdly long"),
    ("segments = " + "1" * 5000, "over 4300 digits"),
    ("segments = [48]", "must be a number"),
    ("clearance_mm = {a = 1}", "must be a number"),
    ("clearance_mm = 1979-05-27", "must be a number"),
])
def test_issue_11_preset_values_of_the_wrong_type_or_infinite(tmp_path, line, match):
    p = tmp_path / "j.toml"
    p.write_text(f'kind = "snap-ring"\n{line}\n')
    with pytest.raises(JointError, match=match) as info:
        load_preset(p)
    assert len(str(info.value)) < 300  # the 5000-digit number is not repeated


@pytest.mark.parametrize("kind", ['["snap-ring"]', "{a = 1}", "3"])
def test_issue_11_preset_kind_of_the_wrong_type(tmp_path, kind):
    p = tmp_path / "j.toml"
    p.write_text(f"kind = {kind}\n")
    with pytest.raises(JointError, match="is unknown"):
        load_preset(p)


def test_issue_11_preset_that_is_not_a_regular_file(tmp_path):
    import os

    p = tmp_path / "fifo.toml"
    os.mkfifo(p)
    with pytest.raises(JointError, match="FIFO"):
        load_preset(p)


def test_issue_13_auto_ring_height_follows_h():
    """``ring_height_mm = "auto"`` (the default): both rings share h less the axial play, from h = 4 to 20."""
    p = load_preset("snap-ring")
    assert p["ring_height_mm"] == "auto"
    for h in np.arange(4.0, 20.01, 0.5):
        d = RingDims(p, float(h))
        assert d.ring_h <= h / 2
        assert h - 2 * d.ring_h == pytest.approx(p["axial_play_mm"])
        assert d.pin_free == pytest.approx(h - p["pin_floor_mm"] - 0.2 - p["lip_mm"])
    with pytest.raises(JointError, match="pin_floor_mm"):
        load_preset("snap-ring").replace(pin_floor_mm=1.2, layer_height_mm=0.5)

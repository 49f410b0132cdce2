"""Issue 25 / 29 item 5: no written part carries a feature narrower than the process minimum.

Each part is measured from the STL the run wrote, as a slicer would see it:
horizontal trimesh sections just above, between and just below every height
where the mesh has vertices (above the debossed IDs), each section opened by
the minimum with shapely.  A feature thinner than the minimum is a piece the
opening removes that reaches more than half the minimum past what it keeps
(a strand, whisker pillar, sliver or island; the rounding of an ordinary
corner reaches less), a piece the erosion splits (a neck) or a hole it opens
(a wall).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely
import trimesh

from auxfab.core.errors import FabricationError
from auxfab.fab.fabrication import fabricate
from auxfab.fab.joints import load_preset
from conftest import run_main
from measure import thinnest_feature

# s10: a generated rhombus-like pair (tests/generators.make_pair(10) on branch issue26-generator), optimized
S10 = Path(__file__).parents[2] / "data" / "issue25_s10.json"

def _written_parts(out: Path):
    man = json.loads((out / "manifest.json").read_text())
    return man, {p.name: trimesh.load(p) for p in sorted((out / "parts").glob("*.stl"))}


def _run(capsys, *argv) -> str:
    """``auxfab run ARGV --quiet --jobs 1``; its stderr, after checking that it succeeded."""
    code, stdout, stderr = run_main(capsys, "run", *argv, "--quiet", "--jobs", "1")
    assert code == 0, stderr
    return stderr


def _assert_no_thin_feature(out: Path) -> None:
    """Every part ``out`` wrote is watertight and has no feature under min_wall_mm (less 0.02 mm of chords)."""
    man, parts = _written_parts(out)
    minimum, above = man["joint"]["min_wall_mm"], man["joint"]["id_depth_mm"] + 0.01
    for name, mesh in parts.items():
        assert mesh.is_watertight, name
        thin = thinnest_feature(mesh, minimum - 0.02, above)  # 0.02: the chords of the rings' polygons
        assert thin is None, (name, thin)
    assert man["checks"]["max_interference_mm3"] <= 1e-3


@pytest.mark.slow
def test_issue_25_example_parts_have_no_feature_under_min_wall(tmp_path, capsys):
    _run(capsys, "example:", "--grid", "2x2", "-o", str(tmp_path / "run"))
    _assert_no_thin_feature(tmp_path / "run")


@pytest.mark.slow
def test_issue_25_s10_narrow_corner_is_warned_and_its_strands_are_removed(tmp_path, capsys):
    """s10 at 2x2 shipped T2 parts with 0.07 and 0.19 mm strands beside a 2.45 mm ring corner.

    Now the strands are removed (``details["repairs"]``) and no written part has
    a feature under min_wall_mm.  The corner prints (it is three times
    min_wall_mm) but is under min_corner_mm: one warning says so and the
    defaults still build; the larger cell it names widens it.
    """
    out = tmp_path / "run"
    code, _, stderr = run_main(capsys, "run", str(S10), "--grid", "2x2", "-o", str(out), "--quiet", "--jobs", "1")
    assert code == 0, stderr
    man = json.loads((out / "manifest.json").read_text())
    assert 0.8 <= man["checks"]["min_corner_mm"] < 3.0
    assert any("narrower than min_corner_mm 3" in w and "larger cell_mm" in w for w in man["warnings"])
    assert man["fabrication"]["repairs"] and all(r["width_mm"] < 0.8 for r in man["fabrication"]["repairs"])
    _assert_no_thin_feature(out)
    preset = tmp_path / "wide-ring.toml"
    text = (Path(load_preset("snap-ring").source)).read_text().replace("ring_wall_mm = 1.2", "ring_wall_mm = 1.8")
    preset.write_text(text)
    wide = tmp_path / "wide"
    _run(capsys, str(S10), "--grid", "2x2", "--cell", "60", "--joint", str(preset), "-o", str(wide))
    man = json.loads((wide / "manifest.json").read_text())
    assert man["checks"]["min_corner_mm"] >= 3.0
    _assert_no_thin_feature(wide)


def test_issue_25_opening_removes_a_whisker_and_keeps_the_rest():
    """The repair itself: a 0.08 mm whisker and a 0.02 mm island go, the tile does not move."""
    from auxfab.fab.joints.snap_ring import _opened, _Where

    tile = shapely.box(0, 0, 20, 20)
    whisker = shapely.box(20, 9.96, 23.2, 10.04)  # 0.08 mm wide, 3.2 mm long
    island = shapely.box(25, 0, 25.02, 5)
    where = _Where("T1_r0c0", np.zeros(2), 0.8)
    kept, features, repairs = _opened(shapely.union_all([tile, whisker, island]), 0.8, where, 400.0, "a test")
    assert kept.within(tile.buffer(1e-9)) and kept.area == pytest.approx(400.0, abs=0.01)  # the corners stay
    assert len(features) == 2 and sorted(r["width_mm"] for r in repairs) == pytest.approx([0.02, 0.08], abs=0.01)


def test_issue_25_a_wall_under_the_minimum_is_refused_and_the_fix_builds(square_tessellation):
    """A 24-gon ring of ring_wall_mm 0.8 is 0.78 mm thick: refused with the shortfall; the fix builds."""
    preset = load_preset("snap-ring").replace(ring_wall_mm=0.8, segments=24)
    with pytest.raises(FabricationError, match=r"thinner than min_wall_mm 0.8 .*thicken ring_wall_mm by ") as err:
        fabricate(square_tessellation, joint=preset, grid=(2, 2), cell_mm=40.0, height_mm=6.0)
    by = float(str(err.value).split("thicken ring_wall_mm by ")[1].split(" mm")[0])
    assert 0 < by <= 0.05
    fab = fabricate(square_tessellation, joint=preset.replace(ring_wall_mm=0.8 + by), grid=(2, 2), cell_mm=40.0,
                    height_mm=6.0)
    assert fab.info["checks"]["min_wall_mm"] >= 0.8


def test_a_ring_disc_over_a_notch_leaves_no_hole_a_nozzle_cannot_keep_open():
    """The knight/plane pair's T1 parts had a tunnel: a ring disc spanning the mouth of a narrow notch in the
    tile enclosed its bottom (genus 1, the part refused).  Such a hole is filled; a wide one stays."""
    from auxfab.fab.joints.snap_ring.tiles import _closed

    tile = shapely.box(0, 0, 20, 20).difference(shapely.box(9.8, 10, 10.2, 20))  # a 0.4 mm notch from the top
    disc = shapely.Point(10, 17).buffer(2.0)  # a ring disc over the notch's mouth region, not its bottom
    footprint = shapely.union_all([tile, disc])
    assert len(footprint.interiors) == 1  # the notch's bottom, enclosed
    closed = _closed(footprint, 0.8)
    assert not closed.interiors and closed.area == pytest.approx(footprint.area + shapely.Polygon(
        footprint.interiors[0]).area)
    wide = shapely.union_all([shapely.box(0, 0, 20, 20).difference(shapely.box(8, 10, 12, 20)),
                              shapely.Point(10, 17).buffer(2.5)])
    assert len(_closed(wide, 0.8).interiors) == len(wide.interiors) == 1

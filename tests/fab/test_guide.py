"""The assembly guide: which variant goes where, drawn as SVG and PNG."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest
import shapely
from PIL import Image

from auxfab.core.errors import ExportError
from auxfab.fab.exporters import export
from auxfab.fab.fabrication import fabricate
from auxfab.fab.guide import assembly_guide

NS = {"s": "http://www.w3.org/2000/svg"}


@pytest.fixture(scope="module")
def snap_fab():
    from conftest import exact

    return fabricate(exact((1.0, 0.0), (0.0, 1.0)), joint="snap-ring", grid=(3, 3), cell_mm=40.0, height_mm=6.0)


def test_guide_places_every_variant_where_it_goes(snap_fab):
    g = assembly_guide(snap_fab)
    vid = {n: v["id"] for v in snap_fab.info["variants"] for n in v["parts"]}
    assert {t.part for t in g.tiles} == {p.name for p in snap_fab.parts}
    assert all(t.id == vid[t.part] for t in g.tiles)
    assert [t.kind for t in g.tiles] == sorted(t.kind for t in g.tiles)  # T1 first: step 1 lays them out
    # deployed at the assembly angle: the footprints are the parts' own, placed, and they do not overlap
    # except where a T2 ring sits over a T1 ring
    for t in g.tiles:
        part = next(p for p in snap_fab.parts if p.name == t.part)
        assert t.outline.area == pytest.approx(part.outline.area, rel=1e-9)
    t1 = [t.outline for t in g.tiles if t.kind == 0]
    assert max(a.intersection(b).area for i, a in enumerate(t1) for b in t1[i + 1:]) < 1e-6
    assert g.angle_deg == snap_fab.info["assembly_angle_deg"]
    assert dict(g.counts) == {v["id"]: v["count"] for v in snap_fab.info["variants"]}
    assert "press each T2" in g.steps[1] and g.steps[2].startswith("Contract")


def test_guide_files_read_back(snap_fab, tmp_path):
    g = assembly_guide(snap_fab)
    root = ET.parse(export(g, tmp_path / "assembly.svg")).getroot()
    step1 = root.find("s:g[@id='step1']", NS)
    step2 = root.find("s:g[@id='step2']", NS)
    ids1 = [p.get("data-id") for p in step1.findall("s:path", NS)]
    ids2 = [p.get("data-id") for p in step2.findall("s:path", NS)]
    assert all(i.startswith("T1-") for i in ids1) and len(ids1) == sum(p.kind == 0 for p in snap_fab.parts)
    assert sorted(ids2) == sorted(t.id for t in g.tiles)
    labels = [t.text for t in step2.findall("s:text", NS) if t.get("class") == "id"]
    assert sorted(labels) == sorted(ids2)
    steps = [t.text for t in root.find("s:g[@id='steps']", NS).findall("s:text", NS)]
    assert steps[0].startswith("1. Lay out the T1 parts") and len(steps) == len(g.steps) + 1
    # the drawn paths are the placed footprints (page coordinates: y down, shifted)
    first = step2.find("s:path", NS).get("d")
    xy = [tuple(map(float, q.lstrip("ML").split(","))) for q in first.split(" Z")[0].split()]
    assert shapely.Polygon(xy).area == pytest.approx(shapely.Polygon(g.tiles[0].outline.exterior).area, rel=1e-3)
    with Image.open(export(g, tmp_path / "assembly.png")) as im:
        assert im.format == "PNG" and im.size[0] > 1000
        assert len(im.convert("RGB").getcolors(maxcolors=1 << 20)) > 8  # drawn, not blank


def test_a_bridged_sheet_has_no_guide(square_tessellation, tmp_path):
    fab = fabricate(square_tessellation, joint="bridge-pla", grid=(2, 2))
    with pytest.raises(ExportError, match="one piece"):
        assembly_guide(fab)
    with pytest.raises(ExportError, match=".svg or .png"):
        export(assembly_guide(fabricate(square_tessellation, joint="snap-ring", grid=(2, 2))), tmp_path / "g.dxf")

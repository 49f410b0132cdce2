"""Variant IDs debossed into the bed face, measured on the written STL files."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
import trimesh

from auxfab.fab.exporters import export
from auxfab.fab.fabrication import fabricate
from auxfab.fab.lettering import text_outline
from conftest import mesh_section

H = 6.0


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """A 3x3 snap-ring panel of the wavy clockwise family, every part written to STL and read back."""
    from conftest import exact

    tess = exact((1.5, 0.1), (0.35, 1.0), rotation="cw", amplitude=0.1, seed=2)
    fab = fabricate(tess, joint="snap-ring", grid=(3, 3), cell_mm=40.0, height_mm=H)
    out = tmp_path_factory.mktemp("ids")
    meshes = {p.name: trimesh.load(export(p, out / f"{p.name}.stl"), force="mesh") for p in fab.parts}
    return fab, meshes


def _away_from_hinges(part, radius: float):
    """The part's footprint less discs of ``radius`` about its hinge axes (its rings, bores and countersinks)."""
    axes = [shapely.Point(x, y).buffer(radius) for x, y, t in part.marks if str(t).startswith("h")]
    return part.outline.difference(shapely.union_all(axes))


def test_every_part_carries_its_id(written):
    """Away from the hinges, the bed-face section is the footprint less the ID's letters (area within 10 %)."""
    fab, meshes = written
    ids = {v["id"]: v for v in fab.info["variants"]}
    by_part = {n: v["id"] for v in fab.info["variants"] for n in v["parts"]}
    assert set(by_part) == {p.name for p in fab.parts}
    keep = fab.info["ring"]["cut_radius_mm"] + 0.5  # the countersink's cone changes the section there
    for part in fab.parts:
        mark = ids[by_part[part.name]]["deboss"]
        assert 0.4 <= mark["depth_mm"] <= 0.6
        assert mark["cap_height_mm"] >= 2.5  # legible: strokes of at least two nozzle widths
        glyph = text_outline(by_part[part.name], mark["cap_height_mm"]).area  # independent of the placement
        room = _away_from_hinges(part, keep)
        face = mesh_section(meshes[part.name], mark["depth_mm"] / 2).intersection(room).area
        above = mesh_section(meshes[part.name], mark["depth_mm"] + 0.1).intersection(room).area
        assert room.area - face == pytest.approx(glyph, rel=0.10), part.name
        assert above == pytest.approx(room.area, rel=1e-4), part.name  # only the bed face is cut
        assert part.marks[0][2] == by_part[part.name]  # drawings and plates show the same ID


def test_parts_with_one_id_are_one_solid(written):
    """Same ID, same solid: volume, area and bounds agree, and the meshes overlap completely."""
    fab, meshes = written
    for v in fab.info["variants"]:
        ref = meshes[v["parts"][0]]
        for name in v["parts"][1:]:
            m = meshes[name]
            assert m.volume == pytest.approx(ref.volume, rel=1e-6)
            assert m.area == pytest.approx(ref.area, rel=1e-6)
            np.testing.assert_allclose(m.bounds, ref.bounds, atol=1e-5)
    kinds = {v["kind"] for v in fab.info["variants"]}
    assert kinds == {"T1", "T2"}
    assert sum(v["count"] for v in fab.info["variants"]) == len(fab.parts)


def test_ids_differ_between_variants(written):
    """Different IDs are different solids (a maker could not tell them apart otherwise)."""
    fab, meshes = written
    reps = [meshes[v["parts"][0]] for v in fab.info["variants"]]
    sigs = {(round(m.volume, 1), round(m.area, 1)) for m in reps}
    assert len(sigs) == len(reps)


def test_id_reads_from_below(written):
    """The letters are mirrored in part coordinates: turned over (x -> -x), they read as the ID."""
    fab, _ = written
    part = fab.parts[0]
    vid = part.marks[0][2]
    mark = next(v["deboss"] for v in fab.info["variants"] if v["id"] == vid)
    plain = text_outline(vid, mark["cap_height_mm"])
    mirrored = text_outline(vid, mark["cap_height_mm"], mirror=True)
    flipped = shapely.affinity.scale(mirrored, -1.0, 1.0, origin=(0, 0))
    assert flipped.symmetric_difference(plain).area < 1e-6 * plain.area
    assert mirrored.symmetric_difference(plain).area > 0.2 * plain.area  # "T1-A" is not mirror-symmetric

"""Hardware pin styles (dowel, screw): solids, coaxial bores, bill of materials, heights, slicing."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
import shapely
import trimesh

from auxfab.core.errors import JointError
from auxfab.fab.exporters import export
from auxfab.fab.fabrication import fabricate
from auxfab.fab.joints import load_preset
from auxfab.fab.joints.snap_ring.pin_styles import DOWEL_LENGTHS_MM, M3, M3_LENGTHS_MM
from auxfab.fab.solids import bounds, check_solid
from conftest import mesh_section, prusa_slice

STYLES = [("dowel", 4.0), ("dowel", 6.0), ("screw", 10.0), ("loose", 12.0)]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Each style on a 2x2 rhombic panel, every part written to STL and read back."""
    from conftest import exact

    a = np.deg2rad(70.0)
    tess = exact((1.0, 0.0), (np.cos(a), np.sin(a)))
    out = {}
    for style, h in STYLES:
        fab = fabricate(tess, joint=load_preset("snap-ring").replace(pin=style), grid=(2, 2), cell_mm=40.0,
                        height_mm=h)
        folder = tmp_path_factory.mktemp(style)
        meshes = {p.name: trimesh.load(export(p, folder / f"{p.name}.stl"), force="mesh") for p in fab.parts}
        export(fab, folder / "plate1.stl", plate=0)
        out[style, h] = fab, meshes, folder
    return out


@pytest.mark.parametrize("key", STYLES)
def test_parts_are_watertight_with_one_bore_per_hinge(built, key):
    fab, meshes, _ = built[key]
    for part in fab.parts:
        chk = check_solid(part.mesh, name=part.name)
        assert chk.ok, chk.problems
        if part.kind == 2:  # a loose pin
            assert chk.genus == 0
            continue
        assert chk.genus == len(part.holes) > 0  # a through-bore at every hinge, in T1 and T2 alike
        assert meshes[part.name].is_watertight and meshes[part.name].is_winding_consistent
    ring = fab.info["ring"]
    assert ring["ring_height_mm"] <= key[1] / 2
    assert ring["axial_play_mm"] == pytest.approx(0.4)
    if key[0] != "loose":
        assert fab.info["checks"]["insertion"] is None  # hardware does not snap
    assert fab.info["checks"]["max_interference_mm3"] <= 1e-3


def _bore_centres(mesh, z: float, radius: float) -> list[np.ndarray]:
    """Centres of the section's holes of about ``radius`` (a caliper's reading of the bores)."""
    sec = mesh_section(mesh, z)
    holes = [shapely.Polygon(r) for g in getattr(sec, "geoms", [sec]) for r in g.interiors]
    return [np.asarray(h.centroid.coords[0]) for h in holes
            if abs(np.sqrt(h.area / np.pi) - radius) < 0.1]


@pytest.mark.parametrize("key", STYLES)
def test_bores_are_coaxial_at_the_assembly_angle(built, key):
    """Each T1 bore meets a T2 bore within 0.01 mm once both parts are placed as assembled."""
    fab, meshes, _ = built[key]
    ring = fab.info["ring"]
    z = ring["ring_height_mm"] / 2 + 0.3  # inside both rings' bores, off the nut trap and the counterbore
    if key[0] == "screw":
        z = ring["ring_height_mm"] - 0.3
    placed: dict[int, list] = {0: [], 1: []}
    for part in fab.parts:
        if part.kind == 2:
            continue
        r = ring["t1_bore_radius_mm"] if part.kind == 0 else ring["bore_radius_mm"]
        centres = _bore_centres(meshes[part.name], z, r)
        assert len(centres) == len(part.holes), part.name
        m = part.placement
        placed[part.kind] += [m[:2, :2] @ c + m[:2, 3] for c in centres]
    t1, t2 = np.array(placed[0]), np.array(placed[1])
    assert len(t1) == len(t2) > 0  # a T2 bore over every T1 bore
    d = np.hypot(*(t1[:, None, :] - t2[None, :, :]).transpose(2, 0, 1)).min(axis=1)
    assert d.max() < 0.01


def test_bill_of_materials_names_stock_hardware(built):
    fab, _, _ = built["screw", 10.0]
    hinges = sum(len(p.holes) for p in fab.parts if p.kind == 0)
    bom = fab.info["bom"]
    assert [b["item"].split(",")[0] for b in bom] == ["socket head screw ISO 4762", "hex nut ISO 4032"]
    assert all(b["count"] == hinges for b in bom)
    length = bom[0]["length_mm"]
    assert length in M3_LENGTHS_MM
    # the screw lies inside the panel: from the counterbore's floor down to at most the bed face, through the nut
    top = 10.0 - (M3["head_h"] + 0.2)
    assert top - length >= -1e-9 and top - length <= M3["nut_h"] + 0.2 - 1.5
    fab, _, _ = built["dowel", 4.0]
    (dowel,) = fab.info["bom"]
    assert dowel["length_mm"] in DOWEL_LENGTHS_MM and dowel["length_mm"] <= 4.0
    assert dowel["count"] == sum(len(p.holes) for p in fab.parts if p.kind == 0)


def test_dowel_press_fits_t1_and_turns_free_in_t2(built):
    fab, meshes, _ = built["dowel", 6.0]
    ring = fab.info["ring"]
    p = fab.info["joint"]
    assert ring["t1_bore_radius_mm"] == pytest.approx(p["pin_diameter_mm"] / 2 - p["press_fit_mm"])
    assert ring["bore_radius_mm"] == pytest.approx(p["pin_diameter_mm"] / 2 + p["clearance_mm"])


def test_screw_recesses_keep_head_and_nut_below_the_faces(built):
    """Measured on the T1 mesh: a hex nut trap in its bed face; on T2: a round counterbore in its bed face."""
    fab, meshes, _ = built["screw", 10.0]
    t1 = next(p for p in fab.parts if p.kind == 0)
    t2 = next(p for p in fab.parts if p.kind == 1)
    sec = mesh_section(meshes[t1.name], 1.0)
    traps = [shapely.Polygon(r) for g in getattr(sec, "geoms", [sec]) for r in g.interiors]
    hexes = [h for h in traps if len(shapely.Polygon(h.exterior).simplify(1e-3).exterior.coords) == 7]
    assert len(hexes) == len(t1.holes)
    across = 2 * min(h.exterior.distance(h.centroid) for h in hexes)
    assert across >= M3["nut_af"]  # the nut fits its trap
    sec = mesh_section(meshes[t2.name], 1.0)  # T2 prints upside down: its top face is on the bed
    bores = [shapely.Polygon(r) for g in getattr(sec, "geoms", [sec]) for r in g.interiors]
    assert min(2 * b.exterior.distance(b.centroid) for b in bores) >= M3["head_d"]


@pytest.mark.parametrize("style, height, message", [
    ("screw", 6.0, "raise --height to at least"),
    ("screw", 8.0, "raise --height to at least 8.4"),
])
def test_a_style_that_does_not_fit_the_height_is_refused(square_tessellation, style, height, message):
    with pytest.raises(JointError, match=message):
        fabricate(square_tessellation, joint=load_preset("snap-ring").replace(pin=style), grid=(2, 2),
                  height_mm=height)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("prusa-slicer") is None, reason="prusa-slicer is not installed (CI installs it)")
@pytest.mark.parametrize("key", STYLES)
def test_prusaslicer_slices_each_style(built, key, tmp_path):
    _, _, folder = built[key]
    proc, text = prusa_slice(folder / "plate1.stl", tmp_path, layer=0.2, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert text.count(";LAYER_CHANGE") == pytest.approx(key[1] / 0.2, abs=1)


def test_loose_pins_snap_into_both_sockets_and_print_flat(built):
    """The loose pin: insertion figures, a pin per hinge in its sockets, halves that bend in the layers' plane."""
    from auxfab.fab.solids import volume

    fab, meshes, _ = built["loose", 12.0]
    ins = fab.info["checks"]["insertion"]
    assert ins["lip_margin_mm"] >= -1e-4 and ins["strain"] <= ins["permissible_strain"]
    pins = [p for p in fab.parts if p.kind == 2]
    t1 = [p for p in fab.parts if p.kind == 0]
    assert len(pins) == sum(len(p.holes) for p in t1) == fab.info["bom"][0]["count"]
    # measured on the written pin: its lip after closing the slot clears the bore (as for printed pins)
    pin = meshes[pins[0].name]
    assert pin.bounds[0][2] == pytest.approx(0.0, abs=1e-6)  # on its flat
    length, width, thick = pin.extents
    assert length == pytest.approx(12.0, abs=1e-6) and thick < width  # lying down, not standing
    # the slot runs through the pin's thickness: near each end the section is two halves side by side
    sec = mesh_section(pin, thick / 2)
    for end in (shapely.box(-1, -10, 1.0, 10), shapely.box(length - 1.0, -10, length + 1, 10)):
        assert len(getattr(sec.intersection(end), "geoms", [None])) == 2
    # in the assembly every pin sits in its two sockets without touching either ring
    placed = [q.mesh.transform(q.placement[:3]) for q in fab.parts]
    tiles = [m for m, q in zip(placed, fab.parts) if q.kind != 2]
    bores = np.array([(q.placement @ [x, y, 0.0, 1.0])[:2] for q in t1 for x, y, _ in q.holes])
    for m in [m for m, q in zip(placed, fab.parts) if q.kind == 2][:6]:
        assert max(volume(m ^ t) for t in tiles) < 1e-6
        lo, hi = np.asarray(m.bounding_box()[:3]), np.asarray(m.bounding_box()[3:])
        assert np.hypot(*(bores - (lo[:2] + hi[:2]) / 2).T).min() < 0.01  # on a hinge axis
        assert lo[2] == pytest.approx(0.0, abs=1e-6) and hi[2] == pytest.approx(12.0, abs=1e-6)  # through both



@pytest.mark.parametrize("style, height", [("dowel", 4.0), ("dowel", 8.0), ("loose", 12.0), ("screw", 12.0)])
def test_ring_height_and_pin_follow_the_unit_height(square_tessellation, style, height):
    """ring_height_mm = "auto" for every style (printed pins: test_fabrication): rings of (h - play) / 2."""

    p = load_preset("snap-ring").replace(pin=style)
    fab = fabricate(square_tessellation, joint=p, grid=(2, 2), height_mm=height)
    ring = fab.info["ring"]
    assert ring["ring_height_mm"] == pytest.approx((height - p["axial_play_mm"]) / 2)
    assert ring["axial_play_mm"] == pytest.approx(p["axial_play_mm"])
    for part in fab.parts:  # every tile is the unit's height; a loose pin lies on its flat
        assert bounds(part.mesh)[5] == pytest.approx(height if part.kind != 2 else 2 * (p["pin_radius_mm"] - 0.3))
    if style == "loose":  # each half flexes from the middle bridge to its lip
        ins = fab.info["checks"]["insertion"]
        assert ins["cantilever_mm"] == pytest.approx(height / 2 - 0.5 - p["lip_mm"], abs=0.1)
        assert ins["strain"] <= ins["permissible_strain"]
    assert fab.info["bom"][0]["length_mm"] <= height


def test_printed_pins_in_thin_panels_point_to_the_dowel(square_tessellation):
    with pytest.raises(JointError, match='use pin = "dowel"'):
        fabricate(square_tessellation, joint=load_preset("snap-ring").replace(pin="printed"), grid=(2, 2),
                  height_mm=4.0)


@pytest.mark.parametrize("height, style", [(4.0, "dowel"), (5.0, "dowel"), (6.0, "printed")])
def test_the_default_auto_pin_is_printed_where_it_snaps_and_a_dowel_where_it_cannot(square_tessellation, height,
                                                                                    style):
    # a printed PLA pin in a 4 or 5 mm panel would strain its root beyond 2.5 %: the default builds a dowel instead
    assert load_preset("snap-ring")["pin"] == "auto"
    fab = fabricate(square_tessellation, joint="snap-ring", grid=(2, 2), height_mm=height)
    assert fab.info["joint"]["pin"] == style  # the manifest says what was built
    said = [w for w in fab.info["warnings"] if 'pin = "auto"' in w]
    ins = fab.info["checks"]["insertion"]
    if style == "dowel":
        assert len(said) == 1 and "would strain its root" in said[0] and ins is None
        assert fab.info["bom"][0]["count"] == len([h for p in fab.parts if p.kind == 0 for h in p.holes])
    else:
        assert not said and ins["strain"] <= ins["permissible_strain"]
    for part in fab.parts:  # the rings follow h, as the acceptance asks of --height 4 ... 12
        assert bounds(part.mesh)[5] == pytest.approx(height)
    assert fab.info["ring"]["ring_height_mm"] == pytest.approx((height - 0.4) / 2)

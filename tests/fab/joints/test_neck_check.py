"""FE check of a bridged sheet's necks (groundwork for issue 14; not yet wired into the bridge builder)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely

from auxfab.fab.joints.neck_check import NeckLoad, NeckShape, check_neck, euler_strain, neck_key, neck_model


def test_euler_strain_of_a_clamped_strut():
    # pi^2 E I / (K L)^2 with K = 1/2, divided by E A: pi^2 w^2 / (3 L^2)
    assert euler_strain(1.0, 10.0) == pytest.approx(math.pi ** 2 / 300)
    assert euler_strain(0.8, 20.0) == pytest.approx(euler_strain(0.4, 10.0))


def _two_tiles(gap_angle: float = 0.3):
    """Two square tile corners meeting at a hinge at the origin, joined by a straight neck along x."""
    w, length = 1.0, 10.0
    a = shapely.box(-20, -8, -length / 2, 8)
    b = shapely.box(length / 2, -8, 20, 8)
    neck = shapely.box(-length / 2 - 0.1, -w / 2, length / 2 + 0.1, w / 2)
    sheet = shapely.union_all([a, b, neck]).buffer(w / 2, quad_segs=16).buffer(-w / 2, quad_segs=16)
    return sheet, a, b, w, length


def test_model_region_holds_the_neck_and_both_corners_with_separate_rims():
    sheet, a, b, w, length = _two_tiles()
    region, clamp, turn = neck_model(sheet, (0.0, 0.0), a, b, width=w, length=length)
    assert region.contains(shapely.Point(0, 0)) and region.intersects(a) and region.intersects(b)
    assert clamp.length > 2 * w and turn.length > 2 * w and clamp.distance(turn) > length / 2
    assert region.area < sheet.area


def test_straight_filleted_neck_strain_and_buckling_over_the_range():
    sheet, a, b, w, length = _two_tiles()
    rots = (-math.radians(40), math.radians(30))
    check, unit = check_neck(sheet, 0, (0.0, 0.0), a, b, NeckShape(w, length, True), NeckLoad(rots, 0.05))
    beam = w * math.radians(40) / (2 * length)
    # the root fillet concentrates the beam strain by a factor a little above one
    assert 1.0 < check.peak_strain / beam < 1.5
    assert check.safety == pytest.approx(0.05 / check.peak_strain)
    # turning about the neck's middle hardly shortens it: far from buckling
    assert check.buckling_strain == pytest.approx(euler_strain(w, length))
    assert check.compression < 0.1 * check.buckling_strain and check.ok
    d = check.to_dict()
    assert d["peak_strain"] == check.peak_strain and d["buckling_safety_factor"] == check.buckling_safety


def test_a_hinge_beside_a_straight_neck_shortens_it_toward_buckling():
    sheet, a, b, w, length = _two_tiles()
    rots = (-0.5, 0.5)
    off = check_neck(sheet, 0, (0.0, -2.0), a, b, NeckShape(w, length, True), NeckLoad(rots, 0.05))[0]
    centred = check_neck(sheet, 0, (0.0, 0.0), a, b, NeckShape(w, length, True), NeckLoad(rots, 0.05))[0]
    # one end of the range moves the far corner by 0.5 rad x 2 mm along the neck: about 1 mm of 10 shortening
    assert off.compression > 0.5 * 1.0 / length > 10 * centred.compression
    assert off.buckling_safety < 1.0 and not off.ok


def test_congruent_necks_share_a_key():
    sheet, a, b, w, length = _two_tiles()
    region, _, _ = neck_model(sheet, (0.0, 0.0), a, b, width=w, length=length)
    moved = shapely.affinity.translate(region, 100.0, -40.0)
    assert neck_key(moved, np.array([100.0, -40.0])) == neck_key(region, (0.0, 0.0))
    assert neck_key(shapely.affinity.rotate(region, 90, origin=(0, 0)), (0.0, 0.0)) != neck_key(region, (0.0, 0.0))


def test_issue_26_a_notch_the_beam_contradicts_is_measured_when_two_meshes_agree():
    """A neck of the knight/plane leather sheet, frozen before the root fillet filled its notch: the FE peak sits on
    the notch, 12x the beam estimate.

    The beam formula knows no notch; the finer mesh gives the same peak (within ``CONVERGED``), so the figure is
    the sheet's and is reported (the builder then lengthens the neck or refuses, on a true number), not an internal
    error.  The next test shows the builder's fillet leaves no such notch.
    """
    import json
    from pathlib import Path

    from auxfab.fab.joints.neck_check import CONVERGED, TRUST_FACTOR

    d = json.loads((Path(__file__).parents[2] / "data" / "issue26_notched_neck.json").read_text())
    sheet, a, b = (shapely.from_wkt(d[k]) for k in ("sheet", "tile_a", "tile_b"))
    shape = NeckShape(d["width"], d["length"], d["straight"], d["direction"], d["roots"])
    load = NeckLoad(tuple(d["rotations"]), d["allowable"])
    checks = [check_neck(sheet, 2, d["hinge"], a, b, shape, load, mesh_per_width=m)[0] for m in (4.0, 8.0)]
    for chk in checks:
        assert chk.remeshed and chk.trust > TRUST_FACTOR and chk.peak_strain > d["allowable"] and not chk.ok
    assert abs(checks[1].peak_strain - checks[0].peak_strain) <= CONVERGED * checks[1].peak_strain
    sheet, a, b, w, length = _two_tiles()
    sound = check_neck(sheet, 0, (0.0, 0.0), a, b, NeckShape(w, length, True), NeckLoad((-0.3, 0.3), 0.05))[0]
    assert 0.5 < sound.trust <= TRUST_FACTOR and sound.across >= 3 and not sound.remeshed
    assert sound.to_dict()["fe_over_beam"] == sound.trust


def test_a_peak_that_disagrees_with_the_beam_and_moves_with_the_mesh_is_an_internal_error(monkeypatch):
    """A broken model (here: a solver whose peak doubles with the mesh) is auxfab's bug, not the user's input."""
    import dataclasses

    import auxfab.fab.joints.neck_check as nc

    real = nc.neck_strains

    def growing(region, *, max_area, **kw):  # the peak grows as the mesh refines: no converged figure
        return [dataclasses.replace(f, peak=f.peak * 10.0 / max_area ** 0.5, strain=f.strain * 10.0 / max_area ** 0.5)
                for f in real(region, max_area=max_area, **kw)]

    monkeypatch.setattr(nc, "neck_strains", growing)
    sheet, a, b, w, length = _two_tiles()
    with pytest.raises(nc.NeckModelError, match="internal error.*times its beam estimate.*moving with the mesh"):
        check_neck(sheet, 0, (0.0, 0.0), a, b, NeckShape(w, length, True), NeckLoad((-0.3, 0.3), 0.05))


def test_the_peak_is_taken_away_from_the_models_cut_rims():
    """Within a neck width of the clamped or turned arc the field is the cut's: the peak is taken past it."""
    sheet, a, b, w, length = _two_tiles()
    region, clamp, turn = neck_model(sheet, (0.0, 0.0), a, b, width=w, length=length)
    chk, field = check_neck(sheet, 0, (0.0, 0.0), a, b, NeckShape(w, length, True), NeckLoad((-0.3, 0.3), 0.05))
    rims = shapely.union_all([clamp, turn])
    assert rims.distance(shapely.Point(*field.at)) > w and chk.peak_strain == field.peak


def test_issue_26_the_knight_plane_neck_root_has_no_notch_and_agrees_with_its_beam():
    """Rebuilt from its two tiles, the knight/plane neck's root fillet fills the notch the trim left outside both tiles.

    Before the fix the notch's tip carried 83% strain (12.3 x the beam estimate, an internal error); filled, the
    FE peak is within the sound models' 1.1-1.9 x of the beam estimate on the default mesh.
    """
    import json
    import types
    from pathlib import Path

    from auxfab.fab.joints.bridge import _neck_layout, _sheet_polygon

    d = json.loads((Path(__file__).parents[2] / "data" / "issue26_notched_neck.json").read_text())
    a, b = (shapely.from_wkt(d[k]) for k in ("tile_a", "tile_b"))
    geom = types.SimpleNamespace(hinge_list=[types.SimpleNamespace(t1=0, t2=1)])  # the one hinge of the two tiles
    hp = np.array([d["hinge"]])
    necks = _neck_layout(geom, [a, b], hp, d["width"], d["length"], 8)
    sheet = _sheet_polygon(necks)
    axis = necks.axes[0]
    assert sheet.geom_type == "Polygon" and axis is not None
    shape = NeckShape(d["width"], d["length"], True, (np.cos(axis), np.sin(axis)), necks.roots[0])
    load = NeckLoad(tuple(d["rotations"]), d["allowable"])
    chk = check_neck(sheet, 0, hp[0], a, b, shape, load, mesh_per_width=4.0)[0]
    assert chk.trust < 2.0 and not chk.remeshed and chk.peak_strain < d["allowable"]

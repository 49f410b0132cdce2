"""Finite-element neck strain (scikit-fem): against the beam formula, under refinement, and its kinematics."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from auxfab.core.errors import FabricationError
from auxfab.fab.flexure import neck_strain, triangulate

W, L = 1.0, 10.0
NECK = shapely.box(-L / 2, -W / 2, L / 2, W / 2)
CLAMP, TURN = shapely.box(-L / 2 - 1, -1, -L / 2, 1), shapely.box(L / 2, -1, L / 2 + 1, 1)
MID = shapely.box(-L / 2 + W, -W, L / 2 - W, W)  # the free length, one width away from the clamped ends


def beam(rotation: float) -> float:
    """Euler-Bernoulli: a neck turned by D about its middle bends uniformly, peak strain w D / (2 L)."""
    return W * rotation / (2 * L)


def _blocks_neck(fillet: float):
    """A uniform neck between two tile corners (blocks), its concave root corners rounded by ``fillet``."""
    body = shapely.union_all([shapely.box(-L / 2 - 3, -2, -L / 2, 2), NECK, shapely.box(L / 2, -2, L / 2 + 3, 2)])
    clamp, turn = shapely.box(-L / 2 - 4, -3, -L / 2 - 2.9, 3), shapely.box(L / 2 + 2.9, -3, L / 2 + 4, 3)
    return body.buffer(fillet, quad_segs=16).buffer(-fillet, quad_segs=16), clamp, turn


def test_triangulate_covers_the_polygon_with_its_holes():
    poly = shapely.box(0, 0, 4, 3).difference(shapely.Point(2, 1.5).buffer(0.8, quad_segs=16))
    v, t = triangulate(poly, 0.05)
    e1, e2 = v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]
    areas = 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    assert (areas > 0).all() and areas.max() <= 0.05 + 1e-12
    assert areas.sum() == pytest.approx(poly.area, rel=1e-9)


@pytest.mark.parametrize("rotation", [0.05, 0.3])
def test_straight_uniform_neck_matches_the_beam_formula_within_15_percent(rotation):
    r = neck_strain(NECK, clamp=CLAMP, turn=TURN, hinge=(0.0, 0.0), rotation=rotation, max_area=0.02)
    assert r.peak_in(MID) == pytest.approx(beam(rotation), rel=0.15)
    # and closer than that: pure bending is what plane-stress elements resolve well
    assert r.peak_in(MID) == pytest.approx(beam(rotation), rel=0.03)


def test_the_solution_converges_under_mesh_refinement():
    peaks = [neck_strain(NECK, clamp=CLAMP, turn=TURN, hinge=(0.0, 0.0), rotation=0.2, max_area=a).peak_in(MID)
             for a in (0.08, 0.04, 0.02, 0.01)]
    steps = np.abs(np.diff(peaks))
    assert steps[-1] < steps[0] and steps[-1] < 0.01 * peaks[-1]  # changes shrink, the last under 1 %
    assert peaks[-1] == pytest.approx(beam(0.2), rel=0.02)


def test_a_filleted_root_concentrates_strain_and_still_converges():
    body, clamp, turn = _blocks_neck(fillet=W / 2)
    coarse, fine = (neck_strain(body, clamp=clamp, turn=turn, hinge=(0.0, 0.0), rotation=0.2, max_area=a)
                    for a in (0.04, 0.01))
    assert abs(fine.peak - coarse.peak) < 0.01 * fine.peak
    # the peak sits at a root fillet, above the beam value by a stress concentration factor near 1.2
    assert 1.05 < fine.peak / beam(0.2) < 1.5
    assert abs(abs(fine.at[0]) - L / 2) < W


def test_strain_is_linear_in_the_rotation():
    a, b = (neck_strain(NECK, clamp=CLAMP, turn=TURN, hinge=(0.0, 0.0), rotation=d, max_area=0.04)
            for d in (0.1, 0.3))
    assert b.peak == pytest.approx(3 * a.peak, rel=1e-9)
    np.testing.assert_allclose(b.strain, 3 * a.strain, rtol=1e-9, atol=1e-15)


def test_a_hinge_off_the_neck_axis_adds_axial_strain():
    """Turning about a point beside the neck stretches or shortens it on top of the bending."""
    centred = neck_strain(NECK, clamp=CLAMP, turn=TURN, hinge=(0.0, 0.0), rotation=0.1, max_area=0.04)
    below = neck_strain(NECK, clamp=CLAMP, turn=TURN, hinge=(0.0, -1.5), rotation=0.1, max_area=0.04)
    above = neck_strain(NECK, clamp=CLAMP, turn=TURN, hinge=(0.0, 1.5), rotation=0.1, max_area=0.04)
    # turning about (0, -1.5) moves the right end by -rotation * 1.5 along x: the neck shortens by 0.15,
    # a mean axial strain of -0.015 on top of the bending; about (0, 1.5) it stretches as much
    assert below.compression > centred.compression + 0.8 * 0.15 / L
    assert above.peak > centred.peak + 0.8 * 0.15 / L
    assert above.compression < below.compression
    # the mean strain along the neck is that shortening (or stretch) over its length
    assert abs(centred.axial(MID, (1.0, 0.0))) < 0.05 * 0.15 / L
    assert below.axial(MID, (1.0, 0.0)) == pytest.approx(-0.15 / L, rel=0.05)
    assert above.axial(MID, (1.0, 0.0)) == pytest.approx(0.15 / L, rel=0.05)


def test_a_model_without_clamped_nodes_is_refused():
    with pytest.raises(FabricationError, match="clamp"):
        neck_strain(NECK, clamp=shapely.box(20, 20, 21, 21), turn=TURN, hinge=(0.0, 0.0), rotation=0.1,
                    max_area=0.05)

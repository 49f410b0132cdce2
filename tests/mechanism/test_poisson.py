"""Poisson's ratio: numeric incremental values against the closed forms, area ratio."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from auxfab.mechanism.poisson import (
    area_ratio,
    closed_form,
    nu_parallelogram,
    nu_rectangle,
    nu_rhombus,
    nu_square,
    paper_eq9,
    paper_eq11,
    poisson_ratio,
    strain_rate,
)
from conftest import exact

ANGLES = np.radians([2.0, 10.0, 17.5, 25.0, 33.0, 44.0])


def _close(x, y, tol=1e-6):
    """Equal to ``tol``, relative for large values (near a pole the ratio is huge)."""
    return abs(x - y) <= tol * max(1.0, abs(y))


def _finite(*values, big=1e6):
    """Skip angles at a pole of the ratio (a strain rate vanishes there)."""
    return all(abs(float(x)) < big for x in values)


def _agree(tess, closed):
    """Check numeric nu against ``closed(theta) -> (nu_xy, nu_yx)`` at every finite angle of ANGLES.

    Returns the ``(theta, numeric nu_yx)`` pairs that were checked.
    """
    checked = []
    for t in ANGLES:
        cxy, cyx = closed(t)
        if not _finite(cxy, cyx):
            continue
        nxy, nyx = poisson_ratio(tess, t)
        assert _close(nxy, float(cxy)) and _close(nyx, float(cyx))
        checked.append((t, nyx))
    return checked


def rhombus(phi, rotation="ccw"):
    """A rhombus frame with angle ``phi`` at P0 and the diagonal ``u + v`` on the x-axis."""
    u = (math.cos(-phi / 2), math.sin(-phi / 2))
    v = (math.cos(phi / 2), math.sin(phi / 2))
    return exact(u, v, rotation=rotation)


@pytest.mark.parametrize("rotation", ["ccw", "cw"])
def test_rotating_squares_are_minus_one(rotation):
    for tess in (exact((1.0, 0.0), (0.0, 1.0), rotation=rotation),
                 exact((0.0, 2.0), (-2.0, 0.0), rotation=rotation, amplitude=0.1)):  # turned, wavier
        for t in ANGLES:
            nxy, nyx = poisson_ratio(tess, t)
            assert _close(nxy, -1.0) and _close(nyx, -1.0)
            assert np.allclose(nu_square(t), -1.0)


@pytest.mark.parametrize("a,b", [(1.6, 1.0), (1.0, 1.6), (2.5, 1.0), (1.0, 0.4)])
@pytest.mark.parametrize("rotation", ["ccw", "cw"])
def test_rectangles_match_eq9_with_angle_between_units_2theta(a, b, rotation):
    tess = exact((a, 0.0), (0.0, b), rotation=rotation)
    checked = _agree(tess, lambda t: nu_rectangle(a, b, t))
    for t, nyx in checked:
        # the paper's Eq. 9 is our nu_yx when its angle (between units) is 2 theta
        assert _close(nyx, float(paper_eq9(a, b, 2 * t)))
    assert len(checked) >= 4


def test_eq9_does_not_match_with_the_per_tile_angle():
    # the mapping is not a matter of taste: theta itself as the paper's angle disagrees
    tess = exact((1.6, 0.0), (0.0, 1.0))
    t = math.radians(20.0)
    assert not _close(poisson_ratio(tess, t)[1], float(paper_eq9(1.6, 1.0, t)), 1e-2)
    assert not _close(poisson_ratio(tess, t)[0], float(paper_eq9(1.6, 1.0, 2 * t)), 1e-2)


@pytest.mark.parametrize("phi_deg", [50.0, 70.0, 110.0, 130.0])
@pytest.mark.parametrize("rotation", ["ccw", "cw"])
def test_rhombi_match_eq10_11_with_phi_the_frame_angle(phi_deg, rotation):
    phi = math.radians(phi_deg)
    tess = rhombus(phi, rotation)
    checked = _agree(tess, lambda t: nu_rhombus(phi, t))
    for t, nyx in checked:
        assert _close(nyx, float(paper_eq11(2 * t, phi)))
        # Eq. 10 is the same expression before the tangent identity
        eq10 = (math.sin((2 * t - phi) / 2) * math.sin((2 * t + phi) / 2)) / (
            math.cos((2 * t - phi) / 2) * math.cos((2 * t + phi) / 2))
        assert _close(float(paper_eq11(2 * t, phi)), eq10, 1e-12)
    assert len(checked) >= 4


@pytest.mark.parametrize("family", ["square", "rectangle", "rhombus", "parallelogram"])
def test_closed_form_parallelogram_covers_every_family(family, request):
    tess = request.getfixturevalue(f"{family}_tessellation")
    assert len(_agree(tess, lambda t: closed_form(tess, t))) >= 4


@settings(max_examples=25, deadline=None)
@given(p=st.floats(0.5, 2.0), q=st.floats(0.5, 2.0), beta=st.floats(-math.pi, math.pi),
       phi=st.floats(0.6, 2.5), theta=st.floats(0.02, 0.75), ccw=st.booleans())
def test_parallelogram_closed_form_matches_numeric(p, q, beta, phi, theta, ccw):
    u = (p * math.cos(beta), p * math.sin(beta))
    v = (q * math.cos(beta + phi), q * math.sin(beta + phi))
    tess = exact(u, v, rotation="ccw" if ccw else "cw", amplitude=0.0)
    e = strain_rate(tess, theta)
    # away from the poles where a strain rate vanishes
    if min(abs(e[0, 0]), abs(e[1, 1])) < 1e-3:
        return
    nxy, nyx = poisson_ratio(tess, theta)
    cxy, cyx = nu_parallelogram(u, v, theta, tess.rotation)
    assert _close(nxy, float(cxy)) and _close(nyx, float(cyx))


def test_ratio_depends_on_the_frame_only():
    straight = exact((1.5, 0.1), (0.35, 1.0), amplitude=0.0)
    wavy = exact((1.5, 0.1), (0.35, 1.0), amplitude=0.08, seed=3)
    for t in ANGLES:
        assert np.allclose(poisson_ratio(straight, t), poisson_ratio(wavy, t), rtol=1e-9)


@pytest.mark.parametrize("a,b", [(1.0, 1.0), (1.6, 1.0), (0.7, 1.5)])
def test_area_ratio_of_rectangles(a, b):
    tess = exact((a, 0.0), (0.0, b))
    assert area_ratio(tess, 0.0) == pytest.approx(1.0)
    for t in ANGLES:
        c, s = math.cos(t), math.sin(t)
        # the cell spans (a cos + b sin) by (a sin + b cos)
        assert area_ratio(tess, t) == pytest.approx((a * c + b * s) * (a * s + b * c) / (a * b), rel=1e-12)

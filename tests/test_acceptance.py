"""Acceptance over generated inputs (issue 26): a valid input gives an exact result or a true error.

The inputs come from :mod:`generators`: hand-drawn-like dihedral pairs over
the four frame families and both rotations.  For each one,
:func:`auxfab.design.optimization.optimize` must either return an exact deployable
pair (:func:`test_fuzz.check_optimized`: CDD 0, FDD <= 1e-9, T2 the exact
edge swap of T1) with simple contours, or raise an
:class:`~auxfab.core.errors.AuxfabError` whose claim :func:`check_claim` verifies
on the input.  An :class:`~auxfab.core.errors.InternalError` (auxfab broke its own
invariant) or any other exception fails the test as it is.

The fast lane runs a sample; the slow lane (``-m slow``) 300 pairs.  Inputs
that once failed live in ``tests/data/regressions/`` (one JSON each, with the
cause), and :func:`test_regression` runs every file there.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from auxfab.core.errors import AuxfabError
from auxfab.core.geometry import is_simple
from auxfab.core.model import Tessellation, resample
from auxfab.design.metric import FAMILIES, evaluate, fdd, opposite
from auxfab.design.optimization import optimize
from generators import PairCase, make_pair, pair_document, pair_from_document, pairs
from test_fuzz import check_optimized, check_shape_metric

REGRESSIONS = Path(__file__).parent / "data" / "regressions"
#: optimize's default family tolerance, and the FDD below which a frame is "at" its template: the generator's
#: frames are exact and only the hand-drawn noise moves their anchors, by far less than this.
TOLERANCE = 0.01
FRAME_AT_TEMPLATE = 2e-3

# -- the claims an error may make, each checked on the input ----------------------------------------


def _shape(tess: Tessellation, name: str):
    return next(s for s in tess.shapes if s.name == name)


def _claim_duplicates(tess, match) -> bool:
    s = _shape(tess, match["name"])
    i, j = int(match["i"]), int(match["j"])
    return i < s.n and j < s.n and bool(np.all(s.points[i] == s.points[j]))


def _claim_deformation_fold(tess, match) -> bool:
    """"S intersects itself after the frame deformation: its anchor frame is too far from a template frame".

    False when both frames are within :data:`FRAME_AT_TEMPLATE` of the family optimize picks: the
    deformation then moves each anchor by a fraction of a percent of the frame, which folds no contour
    whose features are larger than that (the generator's are).
    """
    f = [fdd(s) for s in tess.shapes]
    worst = {fam: max(x[fam] for x in f) for fam in FAMILIES}
    fam = next(x for x in FAMILIES if worst[x] - worst["parallelogram"] <= TOLERANCE)
    return worst[fam] > FRAME_AT_TEMPLATE


def _claim_resample_crosses(tess, match) -> bool:
    s = _shape(tess, match["name"])
    try:
        resample(s, int(match["n"]))
    except AuxfabError:
        return True
    return False


#: message pattern -> check that the claim is true of the input (named groups feed the check).
CLAIMS = [
    (r"shape '(?P<name>[^']+)': points (?P<i>\d+) and (?P<j>\d+) are the same", _claim_duplicates),
    (r"shape '(?P<name>[^']+)' intersects itself after the frame deformation: its anchor frame is too far",
     _claim_deformation_fold),
    (r"shape '(?P<name>[^']+)': resampling to (?P<n>\d+) points makes the contour cross itself",
     _claim_resample_crosses),
]


def check_claim(exc: AuxfabError, tess: Tessellation) -> None:
    """Fail unless ``exc``'s message is one of :data:`CLAIMS` and true of ``tess``."""
    text = str(exc)
    assert text.strip() and "\n" not in text.strip()
    for pattern, check in CLAIMS:
        found = re.search(pattern, text)
        if found:
            assert check(tess, found.groupdict()), f"{type(exc).__name__} is not true of the input: {text}"
            return
    pytest.fail(f"{type(exc).__name__} with a claim no check covers (add one to CLAIMS): {text}")


def check_exact(out: Tessellation, rotation: str) -> None:
    check_optimized(out, rotation)
    assert all(is_simple(s.points) for s in out.shapes)


def accept(tess: Tessellation, **options) -> str:
    """``"exact"`` or ``"input error"`` for ``tess``; any other outcome fails the test."""
    try:
        out = optimize(tess, **options)
    except AuxfabError as exc:
        check_claim(exc, tess)
        return "input error"
    check_exact(out, options.get("rotation") or tess.rotation)
    return "exact"


# -- the generator itself ------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(40))
def test_generated_pairs_are_valid_and_read_back_exactly(seed):
    case = make_pair(seed)
    tess = case.tessellation
    assert case.family in FAMILIES and tess.rotation in ("ccw", "cw")
    for s in tess.shapes:  # the model's own validation accepted them; check the promises it makes
        assert is_simple(s.points) and s.area > 0 and len(set(s.anchors)) == 4 and 20 <= s.n <= 400
    back = pair_from_document(json.loads(json.dumps(pair_document(tess))))
    assert back.isclose(tess, atol=0.0)


def test_generator_is_seeded_and_covers_the_families():
    a, b = make_pair(7), make_pair(7)
    assert a.tessellation.isclose(b.tessellation, atol=0.0) and a.features == b.features
    drawn = [make_pair(s) for s in range(60)]
    assert {c.family for c in drawn} == set(FAMILIES)
    assert {c.rotation for c in drawn} == {"ccw", "cw"}
    assert any(c.features["degenerate"] for c in drawn) and any(c.features["uneven"] for c in drawn)
    assert any(any(c.features["hooks"]) for c in drawn) and any(c.features["clockwise"] for c in drawn)
    sizes = [c.tessellation.t1.n for c in drawn]
    assert min(sizes) < 60 and max(sizes) > 300


# -- optimize: fast sample and slow lane -------------------------------------------------------------


@settings(max_examples=6, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(pairs(max_points=160))
def test_optimize_sample_is_exact_or_a_true_error(case: PairCase):
    accept(case.tessellation)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(100_000, 100_300))
def test_optimize_300_pairs_exact_or_a_true_error(seed):
    case = make_pair(seed)
    try:
        accept(case.tessellation)
    except AssertionError as exc:  # the label says how to rebuild the input
        raise AssertionError(f"{case.label()}: {exc}") from exc


# -- metric on generated pairs -------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(30))
def test_metric_of_generated_pairs_is_valid(seed):
    case = make_pair(seed)
    tess = case.tessellation
    m = evaluate(tess)
    assert m.depdis == max(s.depdis for s in m.shapes)
    check_shape_metric(tess.t1, tess.rotation)
    check_shape_metric(tess.t2, opposite(tess.rotation))
    # the generator's frames are exact members of their family, up to the hand-drawn noise on the anchors
    assert fdd(tess.t1)[case.family] < 0.05


# -- regressions -------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", sorted(REGRESSIONS.glob("*.json")), ids=lambda p: p.stem)
def test_regression(path):
    doc = json.loads(path.read_text())
    tess = pair_from_document(doc["input"])
    assert accept(tess, **doc.get("options", {})) == doc["expect"], doc["cause"]


# -- the causes, one by one -----------------------------------------------------------------------------


def test_merged_edges_never_repeat_points_and_keep_the_curve():
    from auxfab.design.merge import merge_edges

    c = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    # an alignment that dwells: S1's edge repeats its last points (the anchor), S2's moves on
    ea = [np.array([c[k], c[k] + 0.5 * (c[(k + 1) % 4] - c[k]), c[(k + 1) % 4], c[(k + 1) % 4]]) for k in range(4)]
    eb = [np.linspace(c[k], c[(k + 1) % 4], 4) for k in range(4)]
    for e, a in zip(merge_edges(ea, eb, 1.0, c), ea):
        assert len(e) == 4 and np.all(np.hypot(*np.diff(e, axis=0).T) > 0)
        assert np.array_equal(e[[0, -1]], a[[0, -1]])
        # the same polyline: every point lies on the input's segments
        d, chord = e[1:-1] - a[0], a[-1] - a[0]
        assert np.allclose(d[:, 0] * chord[1] - d[:, 1] * chord[0], 0.0)


def test_a_point_on_the_hinge_gets_a_radius_of_its_own():
    from auxfab.design.deployable import _outward_radii

    rho = _outward_radii(np.array([0.0, 0.0, 0.5, 1.0, 2.0]), np.zeros(4), 1e-6)
    assert np.all(np.diff(rho) > 0) and rho[-1] == 2.0  # strictly outward, the far anchor fixed
    assert rho[1] > 0.49  # just inside its successor, not left on the hinge


def test_labelling_of_a_thin_straight_parallelogram_follows_its_frame():
    from auxfab.design.merge import frame_misfit, match_anchors, relabel

    u, v = np.array([1.0, 0.0]), 4.0 * np.array([np.cos(0.3), np.sin(0.3)])
    corners = [np.zeros(2), u, u + v, v]
    edges = [np.linspace(corners[k], corners[(k + 1) % 4], 6) for k in range(4)]
    from auxfab.core.model import Shape
    from auxfab.core.tiling import swap_edges

    t1 = Shape.from_edges(edges, "S1")
    t2 = swap_edges(t1)
    match = match_anchors(t1, relabel(t2, 1))
    # back to T2's own labelling (shift 3) or its half turn (shift 1), which a parallelogram maps onto itself
    assert match.shift in (1, 3) and frame_misfit(t1, match.s2) < 1e-12


def test_an_internal_error_is_reported_as_a_bug(monkeypatch, capsys):
    import auxfab.commands.metric as metric_command
    from auxfab.cli import main
    from auxfab.core.errors import InternalError

    def broken(args):
        raise InternalError("auxfab built an invalid T1 after the contour step (points 50 and 51 are the same)")

    monkeypatch.setattr(metric_command, "run", broken)
    assert main(["metric", "example:"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("auxfab: internal error: auxfab built an invalid T1") and "--debug" in err
    assert "InternalError:" not in err and "remove duplicate" not in err


def test_a_refused_computed_shape_is_an_internal_error():
    from auxfab.core.errors import InternalError, internal
    from auxfab.core.model import Shape

    pts = np.array([[0, 0], [1, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]], float)
    with pytest.raises(InternalError, match="invalid T1 after the contour step") as info:
        with internal("T1 after the contour step"):
            Shape(pts, (0, 3, 5, 7), "S1")
    assert not isinstance(info.value, AuxfabError)


# -- silhouettes and joint requests ------------------------------------------------------------------------


def _roundness(p: np.ndarray) -> float:
    """Area over perimeter squared: the same for any pose and size of an outline."""
    from auxfab.core.geometry import perimeter, signed_area

    return abs(signed_area(p)) / perimeter(p) ** 2


@pytest.mark.parametrize("seed", range(4))
def test_silhouettes_read_back_as_their_outline(seed, tmp_path):
    from auxfab.core.geometry import signed_area
    from auxfab.io import read_contour
    from generators import make_silhouette, partner_outlines, write_png, write_svg

    names = sorted(partner_outlines())
    outline = partner_outlines()[names[seed * 37 % len(names)]] if seed % 2 else make_silhouette(seed)
    files = [write_png(outline, tmp_path / f"s{size}.png", size) for size in (64, 256, 900)]
    files.append(write_svg(outline, tmp_path / "s.svg", seed))  # arcs, a group transform and a hole
    for path in files:
        c = read_contour(str(path))
        assert is_simple(c) and signed_area(c) > 0, path.name
        # the outer outline, whatever the pose, the pixels or the hole; at 64 px the reader's smoothing
        # fills the partners' narrow gaps between limbs (about 25 % rounder), at 256 px and up a few %
        assert _roundness(c) == pytest.approx(_roundness(outline), rel=0.4 if "64" in path.name else 0.08), path.name


@pytest.mark.parametrize("seed", range(6))
def test_joint_requests_are_valid_specs(seed):
    from auxfab.fab.joints import load_preset
    from auxfab.pipeline import RunConfig
    from generators import make_joint_config

    req = make_joint_config(seed)
    load_preset(req["joint"])
    spec = RunConfig.of(joint=req["joint"], grid=req["grid"], cell_mm=req["cell_mm"], height_mm=req["height_mm"]).spec
    assert 4.0 <= spec.height_mm <= 12.0 and spec.cell_mm == req["cell_mm"]

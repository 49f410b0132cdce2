"""The fit after the merge (:mod:`auxfab.design.fit`, issue 15): T1 moved towards the inputs by their silhouette IoU."""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_optimization import imperfect

from auxfab.core.errors import InvalidTessellation
from auxfab.core.examples import example
from auxfab.core.records import OptimizeOptions
from auxfab.core.tiling import t2_contour, tiling_is_valid
from auxfab.design.fit import BALANCE, fit_to_inputs
from auxfab.design.metric import cdd, fdd, opposite
from auxfab.design.optimization import optimize_stages
from auxfab.design.similarity import posed_iou
from auxfab.mechanism.kinematics import require_exact_dual

#: Drawn S1/S2 whose shared edges disagree (bumps 30 % off): the merge cuts into both, the fit can win back.
MISMATCHED = {
    "square": imperfect(1, (1.0, 0.0), (0.0, 1.0), hooks={0: 0.22}, mismatch=0.3),
    "rectangle-cw": imperfect(2, (1.5, 0.0), (0.0, 1.0), hooks={1: 0.2}, rotation="cw", mismatch=0.3),
    "parallelogram-cw": imperfect(4, (1.4, 0.15), (0.35, 1.0), hooks={0: 0.2}, rotation="cw", mismatch=0.3),
}


def _square(per_edge: int = 10) -> np.ndarray:
    t = np.linspace(0.0, 1.0, per_edge + 1)[:-1]
    return np.vstack([np.c_[t, 0 * t], np.c_[1 + 0 * t, t], np.c_[1 - t, 1 + 0 * t], np.c_[0 * t, 1 - t]])


def test_a_square_leans_towards_a_domino_and_keeps_its_frame():
    sq = _square()
    corners = sq[[0, 10, 20, 30]]
    domino = np.array([[0, 0], [2, 0], [2, 1], [0, 1]], float)
    r = fit_to_inputs(sq, (0, 10, 20, 30), corners, sq, domino, count=80)
    assert len(r.points) == 80 and r.steps > 0
    np.testing.assert_array_equal(r.points[list(r.anchors)], corners)  # the anchors (hinges) never move
    assert tiling_is_valid(r.points, r.anchors, corners)
    assert r.iou_after[1] > r.iou_before[1] + 0.1  # T2 reads more as the domino ...
    gain = sum(r.iou_after) - BALANCE * abs(r.iou_after[0] - r.iou_after[1])
    assert gain > sum(r.iou_before) - BALANCE * abs(r.iou_before[0] - r.iou_before[1])  # ... and F rose


def test_inputs_that_tile_already_are_left_as_they_are():
    sq = _square()
    corners = sq[[0, 10, 20, 30]]
    r = fit_to_inputs(sq, (0, 10, 20, 30), corners, sq, sq)
    assert r.iou_before == pytest.approx((1.0, 1.0), abs=1e-9)
    assert r.steps == 0
    np.testing.assert_allclose(r.points, sq, atol=1e-12)


@pytest.mark.parametrize("label", sorted(MISMATCHED))
def test_optimize_with_the_fit_is_exact_and_reads_closer_to_both_inputs(label):
    tess = MISMATCHED[label]
    plain = optimize_stages(tess, OptimizeOptions(points=80, fit="none"))
    fitted = optimize_stages(tess, OptimizeOptions(points=80, fit="inputs"))
    out, rep = fitted.tessellation, fitted.tessellation.metadata["report"]
    assert rep["fit"] == "inputs" and plain.tessellation.metadata["report"]["fit"] == "none"
    assert out.t1.n == 160  # the fit works on twice the merge's points
    require_exact_dual(out)
    assert cdd(out.t1, out.rotation) == 0.0 and cdd(out.t2, opposite(out.rotation)) == 0.0
    assert fdd(out.t1, rep["frame"]) <= 1e-9 and max(rep["fdd_after"]) <= 1e-9
    np.testing.assert_allclose(out.t1.anchor_points, plain.tessellation.t1.anchor_points, atol=1e-12)
    before = [posed_iou(plain.s1.points, plain.tessellation.t1.points),
              posed_iou(plain.s2.points, plain.tessellation.t2.points)]
    after = [posed_iou(fitted.s1.points, out.t1.points), posed_iou(fitted.s2.points, out.t2.points)]
    assert min(a - b for a, b in zip(after, before)) > -0.002, (before, after)
    assert sum(after) > sum(before) + 0.01, (before, after)
    assert rep["iou"] == pytest.approx(after, abs=1e-9)  # the report measures the fitted tiles
    # E_sim is the fitted contour's (the merge's λ stays), and the stages still draw the merge itself
    assert rep["lambda"] == plain.tessellation.metadata["report"]["lambda"]
    assert rep["e_sim"] != plain.tessellation.metadata["report"]["e_sim"]
    assert len(t2_contour(fitted.merged, fitted.merged_anchors, fitted.corners)) == 80


def test_auto_fits_the_pairs_tessellate_built_and_nothing_else():
    drawn = example()
    assert optimize_stages(drawn).tessellation.metadata["report"]["fit"] == "none"  # a drawn dual: as merged
    pair = drawn.replace(metadata={"source": ["fish", "bird"], "labelled": True})
    assert optimize_stages(pair).tessellation.metadata["report"]["fit"] == "inputs"
    single = drawn.replace(metadata={"source": ["fish"], "labelled": True})  # one figure: T1 fits it
    assert optimize_stages(single).tessellation.metadata["report"]["fit"] == "inputs"
    with pytest.raises(InvalidTessellation, match="fit 'silhouettes' is unknown"):
        optimize_stages(drawn, OptimizeOptions(fit="silhouettes"))


def test_cli_optimize_takes_fit(tmp_path, capsys):
    from auxfab.cli import main

    out = tmp_path / "t.json"
    assert main(["optimize", "example:", "--fit", "inputs", "-o", str(out)]) == 0
    assert json.loads(out.read_text())["report"]["fit"] == "inputs"
    capsys.readouterr()
    assert main(["optimize", "example:", "--fit", "maybe"]) == 2
    assert "argument --fit: invalid choice: 'maybe'" in capsys.readouterr().err


def test_run_takes_fit_and_merge(tmp_path, capsys):
    """``auxfab run --fit/--merge`` reach the optimize stage (test_sweep_cache: and the sweep cache's key)."""
    from auxfab.cli import main
    from auxfab.pipeline import RunConfig

    out = tmp_path / "run"
    argv = ["run", "example:", "--grid", "2x2", "--quiet", "--fit", "inputs", "--merge", "edge", "-o", str(out)]
    assert main(argv) == 0
    optimize = json.loads((out / "manifest.json").read_text())["report"]
    assert (optimize["fit"], optimize["merge"]) == ("inputs", "edge")  # the drawn example: auto would not fit it
    capsys.readouterr()
    assert main(["run", "--fit", "maybe"]) == 2
    assert "argument --fit: invalid choice: 'maybe'" in capsys.readouterr().err
    for bad, words in (({"fit": "maybe"}, "fit 'maybe' is unknown"),
                       ({"merge": "vector"}, "merge 'vector' is unknown")):
        with pytest.raises(InvalidTessellation, match=words):
            RunConfig.of(**bad).validate()


def test_a_single_figure_is_fitted_alone_and_its_dual_stays_a_tile():
    """One figure (S2 only its swap): T1 moves towards it further than a pair's fit would move it, and T2
    is held near its unfitted shape (DUAL_WEIGHT), not left as whatever T1's fit leaves."""
    drawn = example()
    single = drawn.replace(metadata={"source": ["fish"], "labelled": True})
    fitted = optimize_stages(single)
    plain = optimize_stages(single, OptimizeOptions(fit="none")).tessellation
    out = fitted.tessellation
    figure = single.t1.points
    alone = posed_iou(figure, out.t1.points)
    assert alone > posed_iou(figure, plain.t1.points) + 0.005
    as_pair = optimize_stages(drawn.replace(metadata={"source": ["fish", "bird"], "labelled": True}))
    assert alone >= posed_iou(figure, as_pair.tessellation.t1.points) - 1e-9  # T1 first, T2 is only its dual
    assert posed_iou(plain.t2.points, out.t2.points) > 0.85  # the dual keeps its shape


def test_a_library_partner_counts_less_than_the_users_figure():
    """A single figure paired with a library partner (metadata ``partner``): the user's figure gains."""
    drawn = example()
    pair = drawn.replace(metadata={"source": ["fish", "bird"], "labelled": True})
    even = optimize_stages(pair).tessellation
    partnered = optimize_stages(pair.replace(metadata={**pair.metadata, "partner": "bird"})).tessellation
    figure = drawn.t1.points
    assert posed_iou(figure, partnered.t1.points) >= posed_iou(figure, even.t1.points) - 1e-9
    assert partnered.metadata["report"]["iou"] != even.metadata["report"]["iou"]

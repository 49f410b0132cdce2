"""The finalists of the anchor search: posed IoU, near twins, B's rotations, fallback candidates (issue 15)."""

from __future__ import annotations

import numpy as np

from auxfab.core.errors import InvalidShape
from auxfab.design.similarity import posed_iou, silhouette_iou
from auxfab.design.tessellate import Outline
from auxfab.design.tessellate import candidates as ca
from auxfab.design.tessellate import search as se
from auxfab.io import read_outline
from conftest import exact

KNIGHT = "glyph:♞@DejaVu Sans"


def _turned(points: np.ndarray, degrees: float) -> np.ndarray:
    a = np.deg2rad(degrees)
    m = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return points @ m.T


def test_posed_iou_finds_a_figure_turned_half_round_where_one_start_does_not():
    knight = read_outline(KNIGHT)[1]
    turned = 2.5 * _turned(knight, 160.0) + 40.0
    # the same figure: the similarity-aligned IoU is 1, which one start from the pose as given misses
    assert silhouette_iou(knight, turned, starts=1) < 0.9
    assert posed_iou(knight, turned) > 0.99
    # a different figure stays a different figure
    plane = read_outline("glyph:✈@DejaVu Sans")[1]
    assert posed_iou(knight, plane) < 0.8


def _candidate(sa, sb, angle_deg: float, proxy: float, rotation: str = "ccw") -> ca._Candidate:
    tess = exact([1.0, 0.0], [0.0, 1.0], rotation=rotation)
    z = complex(np.exp(1j * np.deg2rad(angle_deg)))
    return ca._Candidate(np.asarray(sa, float), np.asarray(sb, float), (z, 0j), proxy=proxy, tess=tess, raw=tess.t1)


def test_finalists_drop_near_twins_and_try_each_rotation_of_b_first():
    base = [0.0, 0.25, 0.5, 0.75]
    best = _candidate(base, base, 0.0, 0.9)
    twin = _candidate(np.add(base, 0.01), base, 3.0, 0.85)  # every anchor within 0.02 of the best's
    same_turn = _candidate(np.add(base, 0.1), base, 10.0, 0.8)
    quarter = _candidate(np.add(base, 0.05), np.add(base, 0.2), 95.0, 0.6)
    other_way = _candidate(base, base, 0.0, 0.7, rotation="cw")  # the other turn is no twin
    fallback = _candidate(np.add(base, 0.15), base, 180.0, ca.FALLBACK)
    order = ca._diverse([twin, quarter, fallback, same_turn, other_way, best], keep=10)
    # the best of B's rotations near 0 and near 95 degrees first; a fallback is no rotation's head
    assert [c.proxy for c in order] == [0.9, 0.6, 0.8, 0.7, ca.FALLBACK]
    assert all(c is not twin for c in order)
    assert len(ca._diverse([twin, quarter, fallback, same_turn, other_way, best], keep=2)) == 2


def test_single_shape_t1_is_built_by_arap_where_the_cheap_warp_crosses(monkeypatch):
    outline = Outline(*read_outline(KNIGHT))
    anchors = [c.sa for c in ca.tessellate_one(outline, keep=8)]

    def crossing(shape, targets):
        raise InvalidShape("the cheap warp crosses")

    monkeypatch.setattr(ca, "_warp_shape", crossing)
    built = [ca._single_build(outline, sa, 160, "auto") for sa in anchors]
    built = [b for b in built if b[2] is not None]
    assert len(built) >= 2  # ARAP builds the knight with a simple dual on several of its best anchor sets
    s1, t1, t2, _ = built[0]
    assert t2.n == t1.n == s1.n and t1.anchors == s1.anchors
    # anchors on the template frame: a parallelogram, P0 + P2 = P1 + P3
    p = t1.anchor_points
    assert np.allclose(p[0] + p[2], p[1] + p[3], atol=1e-9 * np.ptp(p))
    assert posed_iou(outline.contour, t1.points) > 0.75


def test_pair_candidates_whose_cheap_blend_crosses_still_reach_the_full_pipeline(monkeypatch):
    from auxfab.design.metric import cdd, opposite

    a, b = (Outline(*read_outline(f"glyph:{c}@DejaVu Sans")) for c in "♥★")
    monkeypatch.setattr(ca, "_merged", lambda *args: None)  # every cheap blend "crosses"
    cands = ca.tessellate_two(a, b, keep=3)
    assert cands and all(c.proxy == ca.FALLBACK and c.iou == () for c in cands)
    best, spent = se._best_optimized(cands, "auto", [a, b])
    assert spent == min(len(cands), se.BUDGET)
    out = best.result.tessellation
    assert cdd(out.t1, out.rotation) == 0.0 and cdd(out.t2, opposite(out.rotation)) == 0.0
    assert min(best.final_iou) > 0.5


def test_placement_refinement_moves_one_anchor_and_never_loses_to_the_winner():
    a, b = (Outline(*read_outline(f"glyph:{c}@DejaVu Sans")) for c in "♥★")
    best, _ = se._best_optimized(ca.tessellate_two(a, b, keep=2), "auto", [a, b])
    near = se._nudged(best, [a, b], 160, "auto")
    assert len(near) >= 8
    here = np.concatenate([best.sa, best.sb])
    for c in near:
        d = np.abs(np.concatenate([c.sa, c.sb]) - here) % 1.0
        moved = np.minimum(d, 1.0 - d)
        # exactly one anchor moved, by NUDGE grid steps; B's similarity fitted again
        assert np.sum(moved > 1e-12) == 1 and np.isclose(moved.max(), se.NUDGE / se.GRID)
        assert c.sim is not None and c.tess is not None
    chosen, tried = se._refine_placement(best, [a, b], 160, "auto", budget=2)
    assert len(tried) == 2 and all(c.e_sim is not None or c.result is None for c in tried)
    assert se._rank(chosen) >= se._rank(best)
    assert se._rank(chosen) == max(se._rank(c) for c in [best] + tried if c.e_sim is not None)
    none, nothing = se._refine_placement(best, [a, b], 160, "auto", budget=0)
    assert none is best and nothing == []


def test_the_finalists_budget_counts_optimizes_and_runs_on_while_every_one_failed(monkeypatch):
    """The budget is work (full optimizes), not seconds: any machine reaches the same finalists."""
    calls: list[int] = []

    def optimize_one(c, frame, merge="scalar", fit="none"):
        calls.append(1)
        if len(calls) <= 3:  # the first three fail (optimize refuses their placement)
            return "OptimizationError: refused"
        c.e_sim, c.final_iou = 1.0, (0.5 + 0.01 * len(calls),)  # each later one a little better
        return None

    monkeypatch.setattr(se, "_optimize_one", optimize_one)
    for budget, spent_expected in ((2, 4), (6, 6), (20, 8)):
        calls.clear()
        cands = [_candidate([0, 0.25, 0.5, 0.75], [0, 0.25, 0.5, 0.75], 30.0 * k, 1.0 - 0.01 * k)
                 for k in range(8)]
        best, spent = se._best_optimized(cands, "auto", [], budget=budget)
        # past a budget of 2 until one succeeded; then exactly the budget, or every finalist
        assert spent == len(calls) == spent_expected and best is cands[spent - 1]

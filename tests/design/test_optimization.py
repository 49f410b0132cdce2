"""The optimization stage and ``auxfab optimize`` (issue 3 acceptance)."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np
import pytest

from auxfab.core.errors import InvalidShape, InvalidTessellation
from auxfab.core.examples import edge_curve
from auxfab.core.geometry import is_simple, resample_polyline, rotation_matrix
from auxfab.core.model import FAMILIES, Shape, Tessellation
from auxfab.core.records import OptimizeOptions
from auxfab.core.tiling import dual_error, patch_polygons, swap_edges
from auxfab.design.merge import relabel
from auxfab.design.metric import cdd, fdd, opposite
from auxfab.design.optimization import (
    contour_heuristic,
    enforce_deployable,
    optimize,
    optimize_stages,
    tiling_is_valid,
)
from auxfab.design.similarity import anchored_iou

REPORT_KEYS = {"frame", "fdd_before", "fdd_after", "lambda", "lambda_edges", "merge", "fit", "e_sim", "sim",
               "cdd_before", "cdd_after", "iterations", "seconds", "iou", "rotation", "corners", "minima"}
POINTS = 80


@dataclass(frozen=True)
class Drawing:
    """How an :func:`imperfect` pair is drawn: hooks per edge, frame jitter, edge mismatch, S2's anchor shift."""

    hooks: dict | None = None
    jitter: float = 0.04
    mismatch: float = 0.1
    s2_shift: int = 0
    rotation: str = "ccw"
    per_edge: int = 30


def imperfect(seed, u, v, **drawing) -> Tessellation:
    """A hand-drawn-like S1/S2: irregular frames, mismatched shared edges, hooks, S2 posed anywhere.

    S2's edge ``k`` follows S1's edge ``k + 2`` reversed (the swap), with its
    own frame jitter and perturbed bumps; S2 is then rotated, scaled, moved
    and its anchors relabelled by ``s2_shift``.  Draws that cross themselves
    are redrawn (deterministically, from the same seeded generator).
    ``drawing``: the fields of :class:`Drawing`.
    """
    rng = np.random.default_rng(seed)
    d = Drawing(**drawing)
    for _ in range(50):
        try:
            return _draw(rng, u, v, d)
        except InvalidShape:
            continue
    raise AssertionError("could not draw a simple imperfect tessellation")


def _draw(rng, u, v, d: Drawing):
    hooks, jitter, mismatch = d.hooks or {}, d.jitter, d.mismatch
    u, v = np.asarray(u, float), np.asarray(v, float)
    base = np.array([[0.0, 0.0], u, u + v, v])
    size = max(np.hypot(*u), np.hypot(*v))
    c1 = base + rng.normal(0.0, jitter * size, (4, 2))
    c2 = base + rng.normal(0.0, jitter * size, (4, 2))
    specs1 = []
    for k in range(4):
        bumps = [(rng.choice([-1, 1]) * rng.uniform(0.05, 0.13), rng.uniform(0.3, 0.7), rng.uniform(0.09, 0.15))
                 for _ in range(rng.integers(1, 3))]
        specs1.append((bumps, hooks.get(k, 0.0)))
    specs2 = []
    for k in range(4):
        bumps, hook = specs1[(k + 2) % 4]
        b2 = [(-a * (1 + mismatch * rng.normal()), 1 - c + 0.2 * mismatch * rng.normal(),
               w * (1 + mismatch * rng.normal()))
              for a, c, w in bumps]
        specs2.append((b2, hook * (1 + mismatch * rng.normal())))

    def shape(corners, specs, name):
        edges = [resample_polyline(edge_curve(corners[k], corners[(k + 1) % 4], *specs[k]), d.per_edge + 1)
                 for k in range(4)]
        return Shape.from_edges(edges, name)

    s1 = shape(c1, specs1, "S1")
    s2 = shape(c2, specs2, "S2")
    s2 = s2.transformed(rotation_matrix(rng.uniform(-np.pi, np.pi)) * rng.uniform(0.6, 1.5),
                        rng.uniform(-5, 5, 2) * size)
    return Tessellation(s1, relabel(s2, d.s2_shift), rotation=d.rotation)


_rh = np.deg2rad(65.0)
#: (label, tessellation, forced frame or "auto")
CASES = [
    ("square-hook-ccw", imperfect(1, (1.0, 0.0), (0.0, 1.0), hooks={0: 0.22}), "square"),
    ("rectangle-hook-cw", imperfect(2, (1.5, 0.0), (0.0, 1.0), hooks={1: 0.2}, rotation="cw"), "rectangle"),
    ("rhombus-2hooks-ccw", imperfect(3, (1.0, 0.0), (np.cos(_rh), np.sin(_rh)), hooks={2: 0.22, 3: 0.2}), "rhombus"),
    ("parallelogram-cw", imperfect(4, (1.4, 0.15), (0.35, 1.0), hooks={0: 0.2}, rotation="cw"), "parallelogram"),
    ("auto-sloppy-shifted", imperfect(5, (1.2, 0.0), (0.1, 1.0), jitter=0.07, mismatch=0.25, s2_shift=1), "auto"),
    ("parallelogram-as-square-cw", imperfect(6, (1.3, 0.2), (0.3, 1.1), hooks={3: 0.22}, rotation="cw"), "square"),
    ("rectangle-auto-shift3", imperfect(7, (1.6, 0.0), (0.0, 1.0), hooks={0: 0.21, 2: 0.2}, s2_shift=3), "auto"),
    ("rhombus-as-parallelogram-cw", imperfect(8, (1.0, 0.0), (np.cos(_rh), np.sin(_rh)), hooks={1: 0.22},
                                              rotation="cw"), "parallelogram"),
]


@pytest.fixture(scope="module")
def results():
    from auxfab.io import read

    out = {}
    ex = read("example:")
    for rot in ("ccw", "cw"):
        options = OptimizeOptions(rotation=rot, points=POINTS)
        out[f"example-{rot}"] = (ex.replace(rotation=rot), "auto", optimize_stages(ex, options))
    for label, tess, frame in CASES:
        out[label] = (tess, frame, optimize_stages(tess, OptimizeOptions(frame=frame, points=POINTS)))
    return out


LABELS = ["example-ccw", "example-cw"] + [c[0] for c in CASES]


@pytest.mark.parametrize("label", LABELS)
def test_acceptance(results, label):
    tess, frame, res = results[label]
    out = res.tessellation
    t1, t2 = out.t1, out.t2
    family = out.frame.family
    if frame != "auto":
        assert family == frame
    assert family in FAMILIES and res.report.frame == family
    # the frame is exactly of its family, for both shapes
    assert fdd(t1, family) <= 1e-9 and fdd(t2, family) <= 1e-9
    ap = t1.anchor_points
    assert np.array_equal(out.frame.u, ap[1] - ap[0]) and np.array_equal(out.frame.v, ap[3] - ap[0])
    # T2 is exactly the edge swap of T1
    assert dual_error(t1, t2) <= 1e-9
    assert t2.isclose(swap_edges(t1), atol=0.0)
    # simple shapes, CDD exactly 0 (T1 turning `rotation`, T2 the other way)
    assert is_simple(t1.points) and is_simple(t2.points)
    assert out.rotation == tess.rotation
    assert cdd(t1, out.rotation) == 0.0
    assert cdd(t2, opposite(out.rotation)) == 0.0
    assert t1.n == POINTS and t2.n == POINTS
    # a 4x4 closed patch has no gaps or overlaps
    import shapely

    polys = [shapely.Polygon(p) for _, p in patch_polygons(out, 4, 4)]
    total = sum(p.area for p in polys)
    # noded on a grid of 1e-9 of the patch's size: a shared edge placed from two cells coincides only up to
    # rounding, which one GEOS release unions into slivers and another into a tile standing apart
    union = shapely.union_all(polys, grid_size=1e-9 * np.sqrt(total))
    assert abs(union.area - total) <= 1e-9 * total
    assert union.geom_type == "Polygon"
    holes = sum(shapely.Polygon(r).area for r in union.interiors)  # rounding slivers only
    assert holes <= 1e-9 * total
    cell = abs(out.frame.u[0] * out.frame.v[1] - out.frame.u[1] * out.frame.v[0])
    assert abs(total - 16 * cell) <= 1e-9 * total


@pytest.mark.parametrize("label", LABELS)
def test_report(results, label):
    tess, _, res = results[label]
    rep = res.tessellation.metadata["report"]
    assert set(rep) == REPORT_KEYS
    assert rep["cdd_after"] == [0.0, 0.0]
    assert max(rep["fdd_after"]) <= 1e-9
    fam = rep["frame"]
    assert rep["fdd_before"][0] == pytest.approx(fdd(res.s1, fam))
    rot = res.tessellation.rotation
    assert rep["cdd_before"] == pytest.approx([cdd(tess.t1, rot), cdd(tess.t2, opposite(rot))])
    assert 0.0 <= rep["lambda"] <= 1.0
    # the paper's single λ (the default merge) is reported for each edge of T1 too
    assert rep["merge"] == "scalar" and rep["lambda_edges"] == [rep["lambda"]] * 4
    for key in ("S1", "S2"):
        sim = rep["sim"][key]
        assert set(sim) == {"tar", "iou", "insec"}
        assert all(0.0 <= sim[t] <= 1.0 for t in sim)
    assert rep["e_sim"] == pytest.approx(min(sum(rep["sim"]["S1"].values()), sum(rep["sim"]["S2"].values())))
    s = rep["seconds"]
    assert set(s) == {"frame", "merge", "contour", "fit", "corners", "total"}
    assert s["total"] >= s["frame"] + s["merge"] + s["contour"] + s["corners"] - 1e-9
    assert isinstance(rep["iterations"], int) and rep["iterations"] >= 0
    # the tiles' IoU with the inputs, aligned with the areas equal: the tiles are edited copies of them
    from auxfab.design.similarity import silhouette_iou

    assert rep["iou"][0] == pytest.approx(silhouette_iou(res.s1.points, res.tessellation.t1.points), abs=0.02)
    assert all(0.5 < x <= 1.0 for x in rep["iou"])
    # the report survives the JSON format
    from auxfab.io import jsonfmt

    back = jsonfmt.loads(jsonfmt.dumps(res.tessellation))
    assert back.isclose(res.tessellation) and set(back.metadata["report"]) == REPORT_KEYS


def test_similarity_to_the_inputs(results, capsys):
    """Median and worst IoU between each input shape (aligned) and its output."""
    ious = []
    for label in LABELS:
        _, _, res = results[label]
        out = res.tessellation
        for src, dst in ((res.s1, out.t1), (res.s2, out.t2)):
            ious.append(anchored_iou(src.points, dst.points, src.anchors[0], dst.anchors[0]))
    ious = np.array(ious)
    with capsys.disabled():
        lams = [results[k][2].report.lam for k in LABELS]
        print(f"\n[optimize] IoU input->output over {len(ious)} shapes: median {np.median(ious):.3f}, "
              f"worst {ious.min():.3f}; lambda {min(lams):.2f}..{max(lams):.2f}")
    assert np.median(ious) >= 0.8
    assert ious.min() > 0.5


def test_s2_labelling_is_found_and_can_be_forced(results):
    tess, frame, res = results["rectangle-auto-shift3"]
    assert res.s2_anchor_shift == 1  # undoes the relabelling by 3
    forced = optimize(tess, frame=frame, points=POINTS, s2_anchor_shift=1)
    assert forced.isclose(res.tessellation, atol=0.0)
    wrong = optimize(tess, frame=frame, points=POINTS, s2_anchor_shift=0)
    assert not wrong.isclose(res.tessellation, atol=1e-6)
    assert cdd(wrong.t1, wrong.rotation) == 0.0


def test_rotation_argument_overrides_the_input():
    tess = CASES[0][1]
    out = optimize(tess, rotation="cw", points=POINTS)
    assert out.rotation == "cw"
    assert cdd(out.t1, "cw") == 0.0 and cdd(out.t2, "ccw") == 0.0


# -- the contour steps -----------------------------------------------------------

def _hooked_t1(seed=0, hook=0.2, rotation="ccw"):
    """A T1 exactly on a square frame with strongly hooked edges (not deployable)."""
    rng = np.random.default_rng(seed)
    corners = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    edges = []
    for k in range(4):
        h = hook if k % 2 == 0 else 0.0
        if h:  # a fin like the example's: a lobe and a dip, with a hook
            f, dc = rng.uniform(0.9, 1.1), rng.uniform(-0.04, 0.04)
            bumps = [(0.16 * f, 0.38 + dc, 0.11), (-0.07 * f, 0.78 + dc, 0.08)]
        else:
            bumps = [(rng.uniform(-0.06, 0.06), rng.uniform(0.4, 0.6), 0.14)]
        edges.append(resample_polyline(edge_curve(corners[k], corners[(k + 1) % 4], bumps, h), 31))
    return Shape.from_edges(edges), corners


@pytest.mark.parametrize("rotation", ["ccw", "cw"])
def test_heuristic_keeps_anchors_and_validity(rotation):
    t1, corners = _hooked_t1(1, rotation=rotation)
    before = cdd(t1, rotation)
    assert before > 0
    p, it = contour_heuristic(t1.points, t1.anchors, rotation, corners, max_iterations=40)
    assert np.array_equal(p[list(t1.anchors)], t1.points[list(t1.anchors)])
    assert 0 < it <= 40
    assert tiling_is_valid(t1.points, t1.anchors, corners)  # the designed input is a valid tiling ...
    assert tiling_is_valid(p, t1.anchors, corners)  # ... and the heuristic keeps it one
    assert cdd(Shape(p, t1.anchors), rotation) < before


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("rotation", ["ccw", "cw"])
def test_enforcement_gives_cdd_exactly_zero(seed, rotation):
    t1, corners = _hooked_t1(seed, rotation=rotation)
    p, blend = enforce_deployable(t1.points, t1.anchors, rotation, corners)
    out = Shape(p, t1.anchors)
    t2 = swap_edges(out)
    assert cdd(out, rotation) == 0.0 and cdd(t2, opposite(rotation)) == 0.0
    assert tiling_is_valid(p, t1.anchors, corners)
    assert np.array_equal(p[list(t1.anchors)], t1.points[list(t1.anchors)])
    assert np.all((blend >= 0) & (blend <= 1))


def test_enforcement_moves_points_radially_and_leaves_deployable_edges_alone():
    from conftest import wavy_tile

    t1 = wavy_tile((1.0, 0.0), (0.0, 1.0), amplitude=0.05)
    corners = t1.anchor_points
    assert cdd(t1, "ccw") == 0.0
    p, blend = enforce_deployable(t1.points, t1.anchors, "ccw", corners)
    assert np.abs(p - t1.points).max() <= 1e-4  # only the 1e-6 margin can move points
    hooked, corners = _hooked_t1(3)
    q, blend = enforce_deployable(hooked.points, hooked.anchors, "ccw", corners)
    if np.all(blend == 1.0):
        # along each edge, points moved along their ray from the hinge (the start, for ccw)
        for k in range(4):
            idx = hooked.edge_indices(k)
            c = hooked.points[idx[0]]
            a, b = hooked.points[idx] - c, q[idx] - c
            assert np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).max() <= 1e-9
    moved = np.hypot(*(q - hooked.points).T)
    assert moved.max() < 0.5 and moved.max() > 0


def test_tiling_check_detects_overlap():
    t1, corners = _hooked_t1(0, hook=0.0)
    assert tiling_is_valid(t1.points, t1.anchors, corners)
    # a bulge that reaches past the opposite edge of the neighbour overlaps it
    p = t1.points.copy()
    idx = t1.edge_indices(1)
    mid = idx[len(idx) // 2]
    p[mid] = p[mid] + np.array([1.6, 0.0])
    assert not tiling_is_valid(p, t1.anchors, corners)


# -- bad input ---------------------------------------------------------------------

def _densify(corners, per=4):
    c = np.asarray(corners, float)
    pts = []
    for k in range(len(c)):
        a, b = c[k], c[(k + 1) % len(c)]
        pts.extend(a + (b - a) * t for t in np.arange(per) / per)
    return np.array(pts)


def test_degenerate_anchor_frame_is_rejected():
    # a square contour with three anchors nearly on one side
    pts = _densify([[0, 0], [4, 0], [4, 4], [0, 4]])
    s = Shape(pts, (0, 1, 2, 3), "flat")
    with pytest.raises(InvalidTessellation, match="degenerate"):
        optimize(Tessellation(s, s), points=None)


def test_self_intersecting_anchor_frame_is_rejected():
    # a simple contour visiting the anchors (0,0) (2,2) (2,0) (0,2) in this order: a bow-tie frame
    poly = [[0, 0], [3, -1], [3, 3], [2, 2], [2, 0], [0, 2]]
    pts = _densify(poly, 3)
    anchors = (0, 9, 12, 15)
    s = Shape(pts, anchors, "bowtie")
    with pytest.raises(InvalidTessellation, match="intersects itself"):
        optimize(Tessellation(s, s), points=None)


def test_unmatched_s2_is_rejected():
    from conftest import exact, wavy_tile

    t = exact((1.0, 0.0), (0.0, 1.0), amplitude=0.05)
    other = wavy_tile((1.0, 0.0), (0.0, 1.0), amplitude=0.4, seed=7)
    with pytest.raises(InvalidTessellation, match="S2"):
        optimize(Tessellation(t.t1, other), points=POINTS)


# -- CLI ---------------------------------------------------------------------------

def test_cli_writes_the_tessellation(tmp_path, capsys):
    from auxfab.cli import main
    from auxfab.io import read

    out = tmp_path / "opt.json"
    png = tmp_path / "stages.png"
    assert main(["optimize", "example:", "-o", str(out), "--frame", "rhombus", "--rotation", "cw",
                 "--points", "80", "--plot", str(png)]) == 0
    t = read(str(out))
    assert t.frame.family == "rhombus" and t.rotation == "cw"
    assert fdd(t.t1, "rhombus") <= 1e-9 and dual_error(t.t1, t.t2) <= 1e-9
    assert cdd(t.t1, "cw") == 0.0 and cdd(t.t2, "ccw") == 0.0
    doc = json.loads(out.read_text())
    assert set(doc["report"]) == REPORT_KEYS
    from PIL import Image

    with Image.open(png) as im:
        assert im.format == "PNG" and im.size[0] > 3 * im.size[1]
    assert not list(tmp_path.glob(".*part"))


def test_cli_summary_line(capsys):
    from auxfab.cli import main

    assert main(["optimize", "example:", "--points", "60"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    line = lines[0]
    for word in ("example:", "frame", "FDD", "lambda", "E_sim", "CDD", "time"):
        assert word in line



def test_cli_merge_edge_reports_a_lambda_per_edge(tmp_path, capsys):
    import re

    from auxfab.cli import main
    from auxfab.io import read

    out = tmp_path / "t.json"
    assert main(["optimize", "example:", "--merge", "edge", "-o", str(out)]) == 0
    rep = read(str(out)).metadata["report"]
    assert rep["merge"] == "edge" and np.ptp(rep["lambda_edges"]) > 0.05
    assert main(["optimize", "example:", "--merge", "edge"]) == 0
    shown = re.search(r"lambda (\S+) \(([\d./]+)\)", capsys.readouterr().out)
    assert shown and [float(x) for x in shown.group(2).split("/")] == pytest.approx(rep["lambda_edges"], abs=5e-3)
    assert float(shown.group(1)) == pytest.approx(rep["lambda"], abs=5e-3)


def test_cli_bad_input_exits_2_without_output(tmp_path, capsys):
    from auxfab.cli import main
    from auxfab.io import write

    pts = _densify([[0, 0], [3, -1], [3, 3], [2, 2], [2, 0], [0, 2]], 3)
    s = Shape(pts, (0, 9, 12, 15), "bowtie")
    bad = tmp_path / "bad.json"
    write(Tessellation(s, s), bad)
    out = tmp_path / "out.json"
    assert main(["optimize", str(bad), "-o", str(out), "--points", "40"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("auxfab: error:") and "anchor frame" in err and len(err.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.glob(".*part"))
    assert main(["optimize", "example:", "-o", str(tmp_path / "x.txt")]) == 2


@pytest.mark.parametrize("label", LABELS)
def test_shared_edges_separate_when_deploying(results, label):
    """CDD = 0 made segment-exact: tiles sharing an edge never overlap at small angles."""
    kinematics = pytest.importorskip("auxfab.mechanism.kinematics")
    out = results[label][2].tessellation
    for deg in (0.25, 2.0):
        kinds = {c.kind for c in kinematics.collisions(out, 4, 4, np.deg2rad(deg))}
        assert "adjacent" not in kinds


def test_target_angle_runs_the_collision_repair():
    pytest.importorskip("auxfab.mechanism.kinematics")
    from auxfab.io import read

    out = optimize(read("example:"), points=60, target_angle=15.0)
    assert "repair" in out.metadata and set(out.metadata["report"]) == REPORT_KEYS
    assert cdd(out.t1, out.rotation) == 0.0 and cdd(out.t2, opposite(out.rotation)) == 0.0
    assert dual_error(out.t1, out.t2) <= 1e-9


def test_enforcement_falls_back_toward_the_chord_when_rays_cannot_fix_an_edge():
    """A segment that turns by more than 90 degrees about the hinge needs its angles changed too."""
    line = lambda a, b: np.linspace(a, b, 5)  # noqa: E731
    e0 = np.array([[0, 0], [0.1, -0.2], [0.15, 0.12], [0.5, 0.1], [1, 0]], float)
    t1 = Shape.from_edges([e0, line([1, 0], [1, 1]), line([1, 1], [0, 1]), line([0, 1], [0, 0])])
    corners = t1.anchor_points
    assert cdd(t1, "ccw") > 0
    p, blend = enforce_deployable(t1.points, t1.anchors, "ccw", corners)
    assert blend[0] < 1.0 and np.all(blend[1:] == 1.0)
    out = Shape(p, t1.anchors)
    assert cdd(out, "ccw") == 0.0 and cdd(swap_edges(out), "cw") == 0.0
    assert tiling_is_valid(p, t1.anchors, corners)


@pytest.mark.parametrize("seed", range(20))
def test_outward_radii_property(seed):
    from auxfab.design.deployable import _outward_radii

    rng = np.random.default_rng(seed)
    m = int(rng.integers(3, 40))
    angles = np.cumsum(rng.normal(0, 0.3, m))
    angles -= angles[-1]
    r = np.concatenate([[0.0], np.abs(rng.normal(1.0, 0.5, m))])
    rho = _outward_radii(r, angles, 1e-6)
    if np.any(np.cos(np.diff(angles)) <= 1e-6):
        assert rho is None
        return
    assert rho[0] == 0.0 and rho[-1] == r[-1]
    # every segment moves away from the hinge along its whole length
    pts = rho[1:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
    d = np.diff(pts, axis=0)
    assert np.all((pts[:-1] * d).sum(axis=1) > 0)
    # already outward radii are kept (up to the margin)
    again = _outward_radii(rho, angles, 1e-6)
    assert np.allclose(again, rho, rtol=1e-5)


def test_cli_output_keeps_the_repair_report_and_input_cdd(tmp_path):
    import json

    from auxfab.cli import main
    from auxfab.design.metric import evaluate
    from auxfab.io import read

    out = tmp_path / "o.json"
    assert main(["optimize", "example:", "--target-angle", "20", "-o", str(out)]) == 0
    report = json.loads(out.read_text())["report"]
    assert report["repair"]["status"] in ("already-free", "reached")
    assert report["repair"]["free_angle_after_deg"] >= 20
    # "before" figures are the input's own, as `auxfab metric` gives them (no resampling in between)
    m = evaluate(read("example:"))
    assert report["cdd_before"] == pytest.approx([s.cdd for s in m.shapes], abs=1e-12)


def test_prefer_auxetic_picks_the_family_that_stays_auxetic_longest():
    from auxfab.design.optimization import _auxetic_end, _choose_template

    frames = np.array([[[0.0, 0.0], [1.6, 0.0], [1.6, 1.0], [0.0, 1.0]]] * 2)
    # rectangle and rhombus both within the tolerance of the parallelogram's FDD; square not
    worst = {"square": 0.5, "rectangle": 0.001, "rhombus": 0.005, "parallelogram": 0.0}
    regular, rc = _choose_template(frames, worst, "auto", 0.01, "ccw", "regular")
    auxetic, ac = _choose_template(frames, worst, "auto", 0.01, "ccw", "auxetic")
    assert regular == "rectangle" and auxetic != regular
    assert _auxetic_end(ac, "ccw") > _auxetic_end(rc, "ccw") + 1.0
    assert _auxetic_end(rc, "ccw") == pytest.approx(np.degrees(np.arctan(1 / 1.6)), abs=1e-3)
    # a forced family is kept either way
    assert _choose_template(frames, worst, "rectangle", 0.01, "ccw", "auxetic")[0] == "rectangle"
    with pytest.raises(InvalidTessellation, match="prefer .longest. is unknown"):
        _choose_template(frames, worst, "auto", 0.01, "ccw", "longest")


def test_optimize_keeps_its_keywords_and_builds_the_records(example_tessellation):
    # the public keywords: OptimizeOptions' fields and the tuning of the steps, as before the records
    out = optimize(example_tessellation, frame="square", points=60, merge="edge", fit="none", tolerance=0.01)
    staged = optimize_stages(example_tessellation, OptimizeOptions(frame="square", points=60, merge="edge",
                                                                   fit="none"), tolerance=0.01)
    assert out.isclose(staged.tessellation, atol=0.0)
    assert (out.frame.family, out.metadata["report"]["merge"]) == ("square", "edge")
    with pytest.raises(TypeError):
        optimize(example_tessellation, point=60)

"""``auxfab metric`` end to end (in-process via cli.main, and as a real subprocess)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auxfab import io
from auxfab.core.model import Shape
from auxfab.design.metric import EXACT_TOL, choose_rotation, evaluate, is_exact, pick_rotation, shape_metric
from conftest import run_main, run_process

DATA = Path(__file__).parent / "data"
SHAPE_KEYS = {"name", "fdd", "frame", "fdd_frame", "cdd", "cdd_edges", "depdis"}
FAMILY_KEYS = {"square", "rectangle", "rhombus", "parallelogram"}


def check_schema(doc):
    assert set(doc) == {"results"}
    for r in doc["results"]:
        assert {"input", "rotation", "depdis", "shapes"} <= set(r)
        assert r["rotation"] in ("ccw", "cw")
        assert 1 <= len(r["shapes"]) <= 2
        for s in r["shapes"]:
            assert SHAPE_KEYS <= set(s)
            assert set(s["fdd"]) == FAMILY_KEYS
            assert s["frame"] in FAMILY_KEYS
            assert s["fdd_frame"] == s["fdd"][s["frame"]]
            assert len(s["cdd_edges"]) == 4
            assert s["cdd"] == pytest.approx(sum(s["cdd_edges"]), abs=1e-15)
            assert s["depdis"] == pytest.approx(s["fdd_frame"] + s["cdd"], abs=1e-15)
        assert r["depdis"] == max(s["depdis"] for s in r["shapes"])


@pytest.fixture
def inputs(tmp_path, example_tessellation, parallelogram_tessellation):
    ex = io.write(example_tessellation, tmp_path / "example.json")
    par = io.write(parallelogram_tessellation, tmp_path / "par.txt")
    gold = DATA / "golden_tessellation.txt"
    return {"example": ex, "par": par, "golden": gold}


def test_json_output_is_one_document_ranked(capsys, inputs, example_tessellation):
    specs = [str(inputs["example"]), "example:", str(inputs["golden"]), str(inputs["par"])]
    code, out, err = run_main(capsys, "metric", *specs, "--json")
    assert code == 0 and err == ""
    doc = json.loads(out)  # raises if stdout holds anything but one JSON document
    check_schema(doc)
    res = doc["results"]
    assert sorted(r["input"] for r in res) == sorted(specs)
    values = [r["depdis"] for r in res]
    assert values == sorted(values)  # best first
    # the values are the library's
    m = evaluate(example_tessellation)
    for r in res:
        if r["input"] == "example:":
            assert r["depdis"] == m.depdis
            assert [s["cdd_edges"] for s in r["shapes"]] == [list(s.cdd_edges) for s in m.shapes]
    # the exact tessellations deploy (no FDD, no CDD), the example does not
    assert res[-1]["input"] in ("example:", str(inputs["example"]))
    assert res[0]["depdis"] < 1e-12


def test_table_output(capsys, inputs):
    code, out, err = run_main(capsys, "metric", "example:", str(inputs["golden"]))
    assert code == 0 and err == ""
    lines = out.splitlines()
    assert lines[0].split() == ["rank", "input", "rot", "shape", "frame", "FDD", "CDD", "DepDis"]
    body = [ln for ln in lines[2:] if ln.strip()]
    ranks = [ln.split()[0] for ln in body if ln.split()[0].isdigit()]
    assert ranks == ["1", "2"]
    assert "golden" in body[0]  # the exact golden pair ranks first
    totals = [float(ln.split()[-1]) for ln in body if "DepDis of the tessellation" in ln]
    assert len(totals) == 2 and totals == sorted(totals)
    assert totals[1] == pytest.approx(evaluate(io.read("example:")).depdis, abs=1e-4)


def test_table_keeps_the_file_names_of_long_paths(capsys, tmp_path, example_tessellation):
    """Long paths were cut from the right, so two files in one deep folder showed identically."""
    deep = tmp_path / ("a-rather-long-folder-name-" * 3) / "tests" / "data"
    deep.mkdir(parents=True)
    specs = [str(io.write(example_tessellation, deep / name)) for name in ("fish_and_birds_v1.json",
                                                                         "fish_and_birds_v2.json")]
    specs.append(str(DATA / "golden_tessellation.txt"))
    code, out, err = run_main(capsys, "metric", *specs)
    assert code == 0 and err == ""
    lines = out.splitlines()
    start = lines[0].index("input")
    width = lines[0].index("rot") - start - 1
    shown = [ln[start:start + width + 1] for ln in lines[2:] if ln[:4].strip().isdigit()]
    assert len(shown) == 3 and all(s.endswith(" ") for s in shown)  # the column keeps its width
    shown = [s.strip() for s in shown]
    assert len(set(shown)) == 3, shown
    for spec in specs:  # every file name is shown whole, the start of a path that does not fit is cut
        name = Path(spec).name
        row = next(s for s in shown if s.endswith(name))
        assert len(spec) <= width or (row.startswith("...") and spec.endswith(row[3:]) and len(row) <= width)


def test_points_option_resamples(capsys, example_tessellation):
    code, out, _ = run_main(capsys, "metric", "example:", "--points", "64", "--json")
    assert code == 0
    r = json.loads(out)["results"][0]
    t = io.read("example:", points=64)
    assert t.t1.n == 64
    assert r["depdis"] == evaluate(t).depdis
    # and without --points the input is evaluated as given
    code, out, _ = run_main(capsys, "metric", "example:", "--json")
    assert json.loads(out)["results"][0]["depdis"] == evaluate(example_tessellation).depdis


@pytest.mark.parametrize("frame", ["square", "rectangle", "rhombus", "parallelogram"])
def test_frame_forced(capsys, frame, example_tessellation):
    code, out, _ = run_main(capsys, "metric", "example:", "--frame", frame, "--json")
    assert code == 0
    r = json.loads(out)["results"][0]
    check_schema({"results": [r]})
    for s in r["shapes"]:
        assert s["frame"] == frame
        assert s["fdd_frame"] == s["fdd"][frame]
    assert r["depdis"] == evaluate(example_tessellation, frame=frame).depdis


def test_rotation_option(capsys, example_tessellation):
    for rot in ("ccw", "cw"):
        code, out, _ = run_main(capsys, "metric", "example:", "--rotation", rot, "--json")
        r = json.loads(out)["results"][0]
        assert r["rotation"] == rot
        assert r["depdis"] == evaluate(example_tessellation.replace(rotation=rot)).depdis
    # the two directions differ on the hooked example
    ccw = evaluate(example_tessellation.replace(rotation="ccw")).depdis
    cw = evaluate(example_tessellation.replace(rotation="cw")).depdis
    assert ccw != cw


def test_rotation_auto_picks_the_lower_depdis(capsys, tmp_path, example_tessellation):
    ccw = evaluate(example_tessellation.replace(rotation="ccw")).depdis
    cw = evaluate(example_tessellation.replace(rotation="cw")).depdis
    assert cw < ccw  # the example deploys better clockwise
    code, out, _ = run_main(capsys, "metric", "example:", "--rotation", "auto", "--json")
    r = json.loads(out)["results"][0]
    assert code == 0 and r["rotation"] == "cw" and r["depdis"] == cw
    # a tie (an exact tessellation deploys both ways) keeps the file's own direction
    from auxfab.design.optimization import optimize

    exact = optimize(example_tessellation, rotation="ccw", points=60)
    for own in ("ccw", "cw"):
        assert is_exact(evaluate(exact.replace(rotation=own)).depdis)
        path = io.write(exact.replace(rotation=own), tmp_path / f"{own}.json")
        code, out, _ = run_main(capsys, "metric", path, "--rotation", "auto", "--json")
        assert code == 0 and json.loads(out)["results"][0]["rotation"] == own
    # optimize chooses the same way and reports the choice
    out_json = tmp_path / "o.json"
    code, _, err = run_main(capsys, "optimize", "example:", "--rotation", "auto", "--points", "60", "-o", out_json)
    doc = json.loads(out_json.read_text())
    assert code == 0, err
    assert doc["rotation"] == "cw" and doc["report"]["rotation"] == "cw"
    assert doc["report"]["rotation_auto"] == pytest.approx({"ccw": ccw, "cw": cw}, rel=0.05)


@pytest.fixture(scope="module")
def exact_pair():
    """An exact tessellation (optimize's output: FDD within EXACT_TOL, CDD 0 both ways)."""
    from auxfab.design.optimization import optimize

    return optimize(io.read("example:"), rotation="ccw", points=60)


def _nudged(tess, seed: int):
    """``tess`` with every coordinate moved by +-1e-15 of the tile's extent (a few rounding steps)."""
    rng = np.random.default_rng(seed)
    extent = float(np.ptp(tess.t1.points))
    shapes = [Shape(s.points + 1e-15 * extent * rng.choice([-1.0, 1.0], s.points.shape), s.anchors, s.name)
              for s in tess.shapes]
    return tess.replace(t1=shapes[0], t2=shapes[1])


def _report(capsys, path, *opts):
    code, out, err = run_main(capsys, "metric", str(path), "--json", *opts)
    assert code == 0, err
    return json.loads(out)["results"]


def _table(capsys, path, *opts) -> str:
    code, out, err = run_main(capsys, "metric", str(path), *opts)
    assert code == 0, err
    from auxfab.commands.metric import _fit

    return out.replace(_fit(str(path), 28), "INPUT")


def _same_report(got, ref) -> None:
    """Equal documents: the zeros (exact figures) exactly, the other figures within EXACT_TOL."""
    if isinstance(ref, dict):
        assert set(got) == set(ref)
        for k in ref:
            if k != "input":
                _same_report(got[k], ref[k])
    elif isinstance(ref, list):
        assert len(got) == len(ref)
        for a, b in zip(got, ref):
            _same_report(a, b)
    elif isinstance(ref, float):
        # a figure within EXACT_TOL of 0 is reported as 0 (metric.snap), so the nudge cannot show there
        assert (got == 0.0) if ref == 0.0 else (got == pytest.approx(ref, abs=EXACT_TOL))
    else:
        assert got == ref


def test_exact_results_do_not_move_under_1e15_perturbations(capsys, tmp_path, exact_pair):
    """Issue 26: another OpenBLAS kernel gave DepDis 3.2e-17 for an exact tessellation, and ties
    were broken by ``==``. Nudged copies must give the same reports, ties and choices."""
    for own in ("ccw", "cw"):
        base = exact_pair.replace(rotation=own)
        ref_path = io.write(base, tmp_path / f"ref_{own}.json")
        ref_auto = _report(capsys, ref_path, "--rotation", "auto")
        ref_plain = _report(capsys, ref_path)
        ref_table = _table(capsys, ref_path, "--rotation", "auto")
        assert all(s["depdis"] == 0.0 for r in ref_auto + ref_plain for s in r["shapes"])
        assert ref_auto[0]["rotation"] == own  # an exact pair deploys both ways: a tie keeps the file's own
        for seed in range(4):
            nudged = _nudged(base, seed)
            assert any(not np.array_equal(a.points, b.points) for a, b in zip(nudged.shapes, base.shapes))
            turn, scores = choose_rotation(nudged)
            assert turn == own and scores == {"ccw": 0.0, "cw": 0.0}  # reported as 0: no rounding left
            path = io.write(nudged, tmp_path / f"n_{own}_{seed}.json")
            # the reports are the same, figure for figure, apart from the file name
            for opts, ref in ((("--rotation", "auto"), ref_auto), ((), ref_plain)):
                _same_report(_report(capsys, path, *opts), ref)
            assert _table(capsys, path, "--rotation", "auto") == ref_table
    # optimize --rotation auto keeps the input's direction on a tie as well
    for own in ("ccw", "cw"):
        src = io.write(_nudged(exact_pair.replace(rotation=own), 9), tmp_path / f"opt_{own}.json")
        out_json = tmp_path / f"o_{own}.json"
        code, _, err = run_main(capsys, "optimize", src, "--rotation", "auto", "-o", out_json)
        assert code == 0, err
        doc = json.loads(out_json.read_text())
        assert doc["rotation"] == own and doc["report"]["rotation_auto"] == {"ccw": 0.0, "cw": 0.0}


@pytest.mark.parametrize("value", [0.0, 0.3, 2.5])
def test_ties_hold_under_1e15_perturbations_of_the_values(value):
    for own in ("ccw", "cw"):
        other = "cw" if own == "ccw" else "ccw"
        for d in (-1e-15, 0.0, 1e-15, -EXACT_TOL, EXACT_TOL):
            assert pick_rotation({own: value, other: value + d}, own) == own
        # a real difference decides
        assert pick_rotation({own: value + 1e-6, other: value}, own) == other
        assert pick_rotation({own: value, other: value + 1e-6}, own) == own


def _clockwise_txt(shapes) -> str:
    # each shape written clockwise, anchors in the order the CW contour passes them (P0 kept)
    out = []
    for s in shapes:
        n = s.n
        a0, a1, a2, a3 = s.anchors
        out.append(str(n))
        out.append(f"{n - 1 - a0} {n - 1 - a3} {n - 1 - a2} {n - 1 - a1}")
        out.extend(f"{x!r}, {y!r}" for x, y in s.points[::-1].tolist())
    return "\n".join(out) + "\n"


def test_clockwise_contour_gives_the_same_values(tmp_path, capsys, example_tessellation):
    ccw = io.write(example_tessellation, tmp_path / "ccw.txt")
    cw = tmp_path / "cw.txt"
    cw.write_text(_clockwise_txt(example_tessellation.shapes))
    # one shape on its own as well
    single = tmp_path / "single_cw.txt"
    single.write_text(_clockwise_txt([example_tessellation.t1]))
    results = {}
    for p in (ccw, cw, single):
        code, out, err = run_main(capsys, "metric", str(p), "--json")
        assert code == 0, err
        results[p.name] = json.loads(out)["results"][0]
    a, b = results["ccw.txt"], results["cw.txt"]
    assert a["depdis"] == b["depdis"]
    assert a["shapes"] == b["shapes"]
    assert results["single_cw.txt"]["shapes"][0] == a["shapes"][0]
    assert results["single_cw.txt"]["depdis"] == shape_metric(example_tessellation.t1).depdis


# -- bad input: exit 2, one stderr line, no traceback ----------------------------

def _bad_files(tmp_path: Path) -> dict[str, list[str]]:
    good = io.read(DATA / "golden_tessellation.txt")
    txt = (DATA / "golden_tessellation.txt").read_text()
    lines = txt.splitlines()

    def write(name, text):
        p = tmp_path / name
        p.write_text(text)
        return str(p)

    pts = good.t1.points.tolist()
    n = len(pts)
    # a bow tie: swap two far-apart points of S1
    bow = list(pts)
    bow[2], bow[n // 2 + 2] = bow[n // 2 + 2], bow[2]
    bow_txt = "\n".join([str(n), " ".join(map(str, good.t1.anchors))] + [f"{x!r} {y!r}" for x, y in bow]) + "\n"
    anchor_line = lines.index(", ".join(map(str, good.t1.anchors)))  # S1's anchors
    three = list(lines)
    three[anchor_line] = "0, 6, 12"
    nan = list(lines)
    nan[anchor_line + 3] = "nan, 0.5"
    malformed = list(lines)
    malformed[anchor_line + 4] = "1.2.3, 0.5"
    return {
        "missing file": [str(tmp_path / "nope.txt")],
        "empty file": [write("empty.txt", "")],
        "empty json": [write("empty.json", "")],
        "malformed numbers": [write("malformed.txt", "\n".join(malformed) + "\n")],
        "3 anchors": [write("three.txt", "\n".join(three) + "\n")],
        "NaN": [write("nan.txt", "\n".join(nan) + "\n")],
        "self-intersecting": [write("bow.txt", bow_txt)],
        "truncated": [write("trunc.txt", "\n".join(lines[:10]) + "\n")],
        "binary": [str(_binary(tmp_path))],
        "folder": [str(tmp_path)],
        "bad option": ["example:", "--points", "zero"],
        "bad frame": ["example:", "--frame", "kite"],
        "unknown example": ["example:nope"],
        "too few points": ["example:", "--points", "5"],
    }


def _binary(tmp_path):
    p = tmp_path / "blob.txt"
    p.write_bytes(bytes(range(256)) * 8)
    return p


EXPECT = {
    "missing file": "no such file", "empty file": "empty", "empty json": "empty", "malformed numbers": "not a number",
    "3 anchors": "3 anchors", "NaN": "non-finite", "self-intersecting": "intersects itself", "truncated": "truncated",
    "binary": "binary", "folder": "folder", "bad option": "integer", "bad frame": "invalid choice",
    "unknown example": "unknown example", "too few points": "at least 8",
}


@pytest.mark.parametrize("case", sorted(EXPECT))
def test_bad_input_in_process(tmp_path, capsys, case):
    argv = _bad_files(tmp_path)[case]
    code, out, err = run_main(capsys, "metric", *argv)
    assert code == 2
    assert out == ""
    assert len(err.splitlines()) == 1, err
    assert err.startswith("auxfab: error:")
    assert EXPECT[case] in err, err


@pytest.mark.parametrize("case", ["missing file", "empty file", "malformed numbers", "3 anchors", "NaN",
                                  "self-intersecting"])
def test_bad_input_subprocess(tmp_path, case):
    argv = _bad_files(tmp_path)[case]
    p = run_process("metric", *argv, "--json")
    assert p.returncode == 2
    assert p.stdout == ""
    assert len(p.stderr.splitlines()) == 1, p.stderr
    assert p.stderr.startswith("auxfab: error:")
    assert "Traceback" not in p.stderr
    assert EXPECT[case] in p.stderr


def test_console_script_json(tmp_path):
    exe = Path(sys.executable).with_name("auxfab")
    argv = [str(exe)] if exe.exists() else [sys.executable, "-m", "auxfab"]
    p = subprocess.run(argv + ["metric", "example:", str(DATA / "golden_cw_shape.txt"), "--json"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    check_schema(doc)
    assert [r["input"] for r in doc["results"]][0].endswith("golden_cw_shape.txt")
    assert all(math.isfinite(r["depdis"]) for r in doc["results"])


def test_glyph_is_read_in_a_fresh_process():
    """``glyph:`` was 'no such file' unless another silhouette reader had been imported first
    (readers registered on import); the readers are a static table now."""
    r = run_process("metric", "glyph:A@DejaVu Sans", "--json")
    assert r.returncode == 0, r.stderr
    (entry,) = json.loads(r.stdout)["results"]
    assert entry["input"] == "glyph:A@DejaVu Sans" and entry["shapes"][0]["name"] == "glyph"
    assert entry["depdis"] == pytest.approx(shape_metric(io.read("glyph:A@DejaVu Sans"), "ccw").depdis)

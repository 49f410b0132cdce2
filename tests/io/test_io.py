"""Readers, writers and resampling (auxfab.io)."""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from auxfab import io
from auxfab.core.errors import ExportError, InputFormatError, InvalidShape
from auxfab.core.geometry import is_simple, perimeter, signed_area
from auxfab.core.model import Frame, Shape, Tessellation, resample
from auxfab.core.tiling import dual_error
from auxfab.io import jsonfmt, read, txtfmt

DATA = Path(__file__).parents[1] / "data"


def _load_make_golden():
    spec = importlib.util.spec_from_file_location("make_golden", DATA / "make_golden.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def assert_same_shape(a: Shape, b: Shape) -> None:
    assert a.name == b.name
    assert a.anchors == b.anchors
    assert a.points.shape == b.points.shape
    np.testing.assert_array_equal(a.points, b.points)  # atol 0: exact


def assert_same_tessellation(a: Tessellation, b: Tessellation) -> None:
    assert_same_shape(a.t1, b.t1)
    assert_same_shape(a.t2, b.t2)
    assert a.rotation == b.rotation
    assert a.units == b.units
    assert (a.frame is None) == (b.frame is None)
    if a.frame is not None:
        assert a.frame.family == b.frame.family
        np.testing.assert_array_equal(a.frame.u, b.frame.u)
        np.testing.assert_array_equal(a.frame.v, b.frame.v)


# -- golden inputs ------------------------------------------------------------

def test_golden_files_match_their_generator(tmp_path):
    mg = _load_make_golden()
    mg.main(["make_golden.py", str(tmp_path)])
    for name in mg.FILES:
        assert (tmp_path / name).read_text() == (DATA / name).read_text(), f"regenerate {name}"


def test_golden_tessellation_reads_as_an_exact_dual_pair():
    mg = _load_make_golden()
    t1, a1, t2, a2 = mg.tiles()
    tess = io.read(DATA / "golden_tessellation.txt")
    assert isinstance(tess, Tessellation)
    # block 1 is comma-separated, block 2 space-separated: both read exactly
    np.testing.assert_array_equal(tess.t1.points, t1)
    np.testing.assert_array_equal(tess.t2.points, t2)
    assert tess.t1.anchors == tuple(a1) and tess.t2.anchors == tuple(a2)
    assert (tess.t1.name, tess.t2.name) == ("S1", "S2")
    # the independently built swap agrees with tiling.swap_edges
    assert dual_error(tess.t1, tess.t2) < 1e-12


def test_golden_clockwise_shape_is_normalized():
    mg = _load_make_golden()
    _, rolled, ccw_anchors = mg.cw_shape_text()
    s = io.read(DATA / "golden_cw_shape.txt")
    assert isinstance(s, Shape)
    assert signed_area(s.points) > 0
    np.testing.assert_array_equal(s.anchor_points, rolled[ccw_anchors])
    # same polygon as the CCW original, up to where the contour starts
    assert shapely.Polygon(s.points).symmetric_difference(shapely.Polygon(rolled)).area < 1e-12


# -- JSON ---------------------------------------------------------------------

def test_json_round_trip_is_exact(parallelogram_tessellation, tmp_path):
    t = parallelogram_tessellation.replace(
        rotation="cw", units="mm",
        frame=Frame("parallelogram", [1.5, 0.1], [0.35, 1.0]),
        metadata={"report": {"lambda": 0.3, "iterations": [1, 2, 3]}},
    )
    path = io.write(t, tmp_path / "t.json")
    back = io.read(path)
    assert_same_tessellation(t, back)
    assert dict(back.metadata["report"]) == {"lambda": 0.3, "iterations": [1, 2, 3]}
    doc = json.loads(path.read_text())
    assert doc["format"] == "auxfab.tessellation/1"
    assert set(doc) >= {"format", "rotation", "units", "shapes", "frame", "report"}
    # writing what was read gives the same document
    assert jsonfmt.dumps(back) == path.read_text()


def test_json_single_shape_and_optional_keys(tmp_path):
    s = Shape(np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]], float), (0, 2, 4, 6), "sq")
    p = io.write(s, tmp_path / "s.json")
    back = io.read(p)
    assert isinstance(back, Shape)
    assert_same_shape(s, back)
    # frame and report are optional on input
    doc = {"format": "auxfab.tessellation/1", "shapes": [jsonfmt.to_document(s)["shapes"][0]] * 2}
    t = jsonfmt.loads(json.dumps(doc))
    assert isinstance(t, Tessellation) and t.frame is None and t.rotation == "ccw"


_coord = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None)
@given(scale=st.floats(1e-6, 1e6), dx=_coord, dy=_coord, seed=st.integers(0, 2**31))
def test_json_round_trip_exact_for_arbitrary_floats(scale, dx, dy, seed):
    rng = np.random.default_rng(seed)
    n = 16
    t = np.sort(rng.uniform(0, 2 * np.pi, n))
    t += np.arange(n) * 1e-3  # strictly increasing angles
    r = rng.uniform(0.8, 1.2, n)
    pts = np.column_stack([r * np.cos(t), r * np.sin(t)]) * scale + [dx, dy]
    if not is_simple(pts) or abs(signed_area(pts)) <= 1e-9 * scale * scale:
        return
    s = Shape(pts, (0, 4, 8, 12), "blob")
    tess = Tessellation(s, s.renamed("blob2"))
    assert_same_tessellation(tess, jsonfmt.loads(jsonfmt.dumps(tess)))
    back = txtfmt.loads(txtfmt.dumps(tess))
    np.testing.assert_array_equal(back.t1.points, s.points)


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "JSON object"),
        ('{"format": "other/1", "shapes": []}', "format"),
        ('{"format": "auxfab.tessellation/1"}', "shapes"),
        ('{"format": "auxfab.tessellation/1", "shapes": [{}, {}, {}]}', "shapes"),
        ('{"format": "auxfab.tessellation/1", "shapes": [{"name": "a", "points": [[0, 0]]}]}', "anchors"),
        ('{"format": "auxfab.tessellation/1", "shapes": [{"name": "a", "points": [["x", 1]], '
         '"anchors": [0, 1, 2, 3]}]}',
         "numbers"),
        ('{"format": "auxfab.tessellation/1", "shapes": [{"name": "a", "points": [[0, 0]], '
         '"anchors": ["0", 1, 2, 3]}]}',
         "anchors"),
    ],
)
def test_json_malformed(tmp_path, text, fragment):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(InputFormatError) as info:
        io.read(p)
    assert fragment in str(info.value)
    assert str(p) in str(info.value)


def test_json_nan_point_is_rejected(tmp_path):
    pts = [[float(np.cos(a)), float(np.sin(a))] for a in np.linspace(0, 6, 10)]
    pts[3][0] = float("nan")
    p = tmp_path / "nan.json"
    p.write_text(json.dumps({"format": "auxfab.tessellation/1",
                             "shapes": [{"name": "fishy", "points": pts, "anchors": [0, 2, 5, 7]}]}))
    with pytest.raises(InvalidShape, match="fishy.*non-finite"):
        io.read(p)


# -- plain text ---------------------------------------------------------------

def _square_block(sep: str, n_side: int = 3, offset=(0.0, 0.0)) -> tuple[str, np.ndarray]:
    t = np.arange(n_side) / n_side
    pts = np.vstack([np.column_stack([t, 0 * t]), np.column_stack([1 + 0 * t, t]),
                     np.column_stack([1 - t, 1 + 0 * t]), np.column_stack([0 * t, 1 - t])]) + offset
    lines = [str(len(pts)), sep.join(str(k * n_side) for k in range(4))]
    lines += [f"{x!r}{sep}{y!r}" for x, y in pts.tolist()]
    return "\n".join(lines) + "\n", pts


@pytest.mark.parametrize("sep", [" ", ",", ", ", "\t", " , "])
def test_txt_one_block_is_a_shape(sep):
    text, pts = _square_block(sep)
    s = txtfmt.loads(text)
    assert isinstance(s, Shape)
    np.testing.assert_array_equal(s.points, pts)
    assert s.anchors == (0, 3, 6, 9)


def test_txt_two_blocks_are_a_tessellation_with_comments():
    a, pa = _square_block(",")
    b, pb = _square_block(" ", 4, offset=(1.0, 0.0))
    text = "# header comment\n\n" + a + "\n   \n" + b.replace("\n", "  # trailing\n", 1)
    t = txtfmt.loads(text)
    assert isinstance(t, Tessellation)
    np.testing.assert_array_equal(t.t1.points, pa)
    np.testing.assert_array_equal(t.t2.points, pb)
    assert t.t2.anchors == (0, 4, 8, 12)


def test_txt_write_read_round_trip(parallelogram_tessellation, example_tessellation, tmp_path):
    for i, t in enumerate((parallelogram_tessellation, example_tessellation)):
        p = io.write(t, tmp_path / f"t{i}.txt")
        back = io.read(p)
        for a, b in zip(t.shapes, back.shapes):
            assert a.anchors == b.anchors
            np.testing.assert_array_equal(a.points, b.points)
        # and the text format of a single shape
        q = io.write(t.t1, tmp_path / f"s{i}.txt")
        s = io.read(q)
        assert isinstance(s, Shape)
        np.testing.assert_array_equal(s.points, t.t1.points)
    assert not list(tmp_path.glob("*.part")), "atomic writes leave no temporary files"


def test_txt_reader_also_reads_json_content(parallelogram_tessellation, tmp_path):
    p = tmp_path / "really_json.txt"
    p.write_text(jsonfmt.dumps(parallelogram_tessellation))
    assert_same_tessellation(parallelogram_tessellation, io.read(p))


def _malformed():
    good, _ = _square_block(" ")
    lines = good.splitlines()
    return {
        "empty": (b"", "empty"),
        "blank": (b"  \n\n \t\n", "empty"),
        "only comments": (b"# nothing here\n", "empty"),
        "header only": (b"12\n", "truncated"),
        "truncated points": (("\n".join(lines[:8]) + "\n").encode(), "truncated"),
        "non-number point": (good.replace(lines[4], "0.5 abc").encode(), "'abc' is not a number"),
        "non-number count": (("twelve\n" + "\n".join(lines[1:])).encode(), "'twelve' is not a number"),
        "fractional count": (("12.5\n" + "\n".join(lines[1:])).encode(), "point count"),
        "zero count": (b"0\n0 1 2 3\n", "point count"),
        "three columns": (good.replace(lines[4], "0.5 0.5 0.5").encode(), "two numbers"),
        "three blocks": ((good * 3).encode(), "more than two shapes"),
        "binary": (bytes(range(256)) * 4, "binary"),
        "not utf-8": (b"12\n0 3 6 9\n\xff\xfe 1\n", "UTF-8"),
    }


@pytest.mark.parametrize("case", sorted(_malformed()))
def test_txt_malformed_files(tmp_path, case):
    data, fragment = _malformed()[case]
    p = tmp_path / "bad.txt"
    p.write_bytes(data)
    with pytest.raises(InputFormatError) as info:
        io.read(p)
    msg = str(info.value)
    assert fragment in msg, msg
    assert str(p) in msg
    assert "\n" not in msg


def test_txt_bad_anchors_are_invalid_shapes(tmp_path):
    good, _ = _square_block(" ")
    lines = good.splitlines()
    for anchors, fragment in (("0 3 6", "3 anchors"), ("0 3 6 9 11", "5 anchors"), ("0 3.5 6 9", "integer"),
                              ("0 6 3 9", "cyclic order"), ("0 3 6 12", "out of range")):
        p = tmp_path / "a.txt"
        p.write_text("\n".join([lines[0], anchors] + lines[2:]) + "\n")
        with pytest.raises(InvalidShape, match=fragment) as info:
            io.read(p)
        assert "'S1'" in str(info.value)


def test_read_missing_folder_and_unknown_example(tmp_path):
    with pytest.raises(InputFormatError, match="no such file"):
        io.read(tmp_path / "missing.txt")
    with pytest.raises(InputFormatError, match="folder"):
        io.read(tmp_path)
    with pytest.raises(InputFormatError, match="unknown example"):
        io.read("example:nope")
    with pytest.raises(ExportError, match="suffix"):
        io.write(Shape(_square_block(" ")[1], (0, 3, 6, 9)), tmp_path / "x.xyz")
    assert not list(tmp_path.iterdir())


# -- resampling ---------------------------------------------------------------

def _distance_to_polyline(points: np.ndarray, contour: np.ndarray) -> np.ndarray:
    ring = shapely.LinearRing(contour)
    return shapely.distance(shapely.points(points), ring)


@pytest.mark.parametrize("n", [8, 13, 50, 100, 257])
def test_resample_keeps_anchors_and_proportions(example_tessellation, n):
    for s in example_tessellation.shapes:
        r = resample(s, n)
        assert r.n == n
        assert r.name == s.name
        # anchors kept exactly, P0 first
        np.testing.assert_array_equal(r.anchor_points, s.anchor_points)
        assert r.anchors[0] == 0
        # still simple, CCW, on the original contour
        assert is_simple(r.points) and signed_area(r.points) > 0
        assert np.max(_distance_to_polyline(r.points, s.points)) < 1e-9 * perimeter(s.points)
        # counts in proportion to edge length (two segments per edge at least, largest remainder)
        lengths = np.array([perimeter(e, closed=False) for e in s.edges()])
        counts = np.array([len(r.edge(k)) - 1 for k in range(4)])
        assert counts.sum() == n
        assert np.all(counts >= 2)
        assert np.all(np.abs(counts - 2 - (n - 8) * lengths / lengths.sum()) < 1.0)


def test_resample_spacing_is_even_along_each_edge(parallelogram_tessellation):
    s = parallelogram_tessellation.t1
    r = resample(s, 400)
    for k in range(4):
        e = r.edge(k)
        seg = np.hypot(*np.diff(e, axis=0).T)
        # chords of equal arc-length steps: never longer than the step, and close to it
        step = perimeter(s.edge(k), closed=False) / len(seg)
        assert np.all(seg <= step * (1 + 1e-12))
        assert np.all(seg >= 0.9 * step)


def test_resample_errors_and_read_points(example_tessellation, tmp_path):
    with pytest.raises(InvalidShape, match="at least 8"):
        resample(example_tessellation.t1, 7)
    p = io.write(example_tessellation, tmp_path / "ex.json")
    t = io.read(p, points=64)
    assert (t.t1.n, t.t2.n) == (64, 64)
    np.testing.assert_array_equal(t.t1.anchor_points, example_tessellation.t1.anchor_points)


def test_resample_narrow_feature_that_would_cross_raises():
    # a meander: a slit from the top beside a tongue from the bottom; coarse
    # chords of the top edge cut through the tongue
    corners = [[0, 0], [2.9, 0], [2.9, 3.5], [3.1, 3.5], [3.1, 0], [5, 0], [5, 4], [2.1, 4], [2.1, 0.5],
               [1.9, 0.5], [1.9, 4], [0, 4]]
    c = np.array(corners, float)
    dense = np.vstack([np.linspace(c[i], c[(i + 1) % 12], 10, endpoint=False) for i in range(12)])
    s = Shape(dense, (0, 50, 60, 110), "meander")
    with pytest.raises(InvalidShape, match="meander.*cross itself"):
        resample(s, 8)
    for n in range(10, 40):  # enough points: the result is a valid simple shape
        r = resample(s, n)
        assert is_simple(r.points)
        np.testing.assert_array_equal(r.anchor_points, s.anchor_points)


# -- issue 11: anchor-less research files, limits, numbers ----------------------------------------

def _ring(n, r=1.0):
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


@pytest.mark.parametrize("with_count", [True, False])
def test_issue_11_txt_contour_without_anchor_line(with_count):
    """Anchor-less research files were refused as '2 anchors given': read as a silhouette,
    provisional anchors at quarter arc lengths."""
    from auxfab.io import txtfmt

    pts = _ring(40) * [3.0, 1.0]
    body = "\n".join(f"{x!r} {y!r}" for x, y in pts.tolist())
    shape = txtfmt.loads(("40\n" if with_count else "# no count\n") + body + "\n", "r.txt")
    assert isinstance(shape, Shape)
    assert np.array_equal(shape.points, pts)
    assert shape.anchors == (0, 10, 20, 30)


def test_issue_11_quarter_anchors_follow_arc_length():
    from auxfab.io.txtfmt import quarter_anchors

    dense = np.column_stack([np.linspace(0, 1, 50, endpoint=False), np.zeros(50)])  # 50 points on one side
    square = np.vstack([dense, [[1, 0], [1, 0.5], [1, 1], [0.5, 1], [0, 1], [0, 0.5]]])
    idx = quarter_anchors(square)
    assert [tuple(square[i]) for i in idx] == [(0, 0), (1, 0), (1, 1), (0, 1)]


def test_issue_11_txt_two_anchor_line_is_still_named():
    """An anchor line of 2 indices is not taken for the first point: the extra x y line gives it away."""
    from auxfab.io import txtfmt

    body = "\n".join(f"{x!r} {y!r}" for x, y in _ring(12).tolist())
    with pytest.raises(InvalidShape, match="line 2\\): 2 anchors given"):
        txtfmt.loads(f"12\n0 6\n{body}\n", "a.txt")


def test_issue_11_txt_anchorless_pair_is_refused():
    from auxfab.io import txtfmt

    body = "\n".join(f"{x!r} {y!r}" for x, y in _ring(12).tolist())
    with pytest.raises(InputFormatError, match="anchors of both shapes"):
        txtfmt.loads(f"12\n0 3 6 9\n{body}\n12\n{body}\n", "m.txt")


def test_issue_11_tessellate_chooses_anchors_for_an_anchorless_txt(tmp_path, capsys):
    from auxfab import cli, io

    p = tmp_path / "research.txt"
    pts = _ring(60) * [2.0, 1.0]
    p.write_text("60\n" + "\n".join(f"{x!r} {y!r}" for x, y in pts.tolist()) + "\n")
    code = cli.main(["tessellate", str(p), "-o", str(tmp_path / "t.json")])
    _, err = capsys.readouterr()
    assert code == 0, err
    t = io.read(tmp_path / "t.json")
    assert np.ptp(t.t1.points, axis=0) == pytest.approx([4.0, 2.0], rel=0.1)


@pytest.mark.parametrize("text, match", [
    ('{"a": ' + "1" * 5000 + "}", "5000 characters"),
    ('{"a": 1e999}', "outside the floating-point range"),
    ('{"a": -' + "9" * 320 + "}", "outside the floating-point range"),
    ("[" * 50_000 + "]" * 50_000, "nested too deeply"),
])
def test_issue_11_json_numbers_and_nesting(text, match):
    from auxfab.io import jsonfmt

    with pytest.raises(InputFormatError, match=match):
        jsonfmt.loads(text, "x.json")


def test_issue_11_json_nan_and_infinity_still_name_the_point(tmp_path):
    from auxfab.core.errors import InvalidShape

    p = tmp_path / "n.json"
    doc = {"format": "auxfab.tessellation/1", "shapes": [{"points": _ring(8).tolist(), "anchors": [0, 2, 4, 6]}]}
    p.write_text(json.dumps(doc).replace("1.0, 0.0", "Infinity, 0.0", 1))
    with pytest.raises(InvalidShape, match="point 0 has a non-finite"):
        read(p)


@pytest.mark.parametrize("text, match", [
    ("0 0\n" + "1" * 500 + " 0\n", "500 characters"),
    ("0 0\n1 0\n1e999 0\n", "outside the floating-point range"),
    ("2000000\n0 1 2 3\n0 0\n", "reads at most 1000000"),
])
def test_issue_11_txt_numbers_and_counts(text, match):
    from auxfab.io import txtfmt

    with pytest.raises(InputFormatError, match=match):
        txtfmt.loads(text, "x.txt")


def test_issue_11_long_contours_are_resampled_down(tmp_path, monkeypatch):
    from auxfab.io import limits

    p = tmp_path / "c.json"
    n = 400
    p.write_text(json.dumps({"format": "auxfab.tessellation/1", "shapes": [
        {"points": _ring(n).tolist(), "anchors": [0, 100, 200, 300]}]}))
    monkeypatch.setattr(limits, "MAX_POINTS", 100)
    s = read(p)
    assert s.n == 100 and s.anchors == (0, 25, 50, 75)
    assert np.allclose(s.anchor_points, _ring(n)[[0, 100, 200, 300]])  # anchors kept exactly
    assert read(p, points=60).n == 60
    with pytest.raises(InvalidShape, match="at most 100"):
        read(p, points=101)
    monkeypatch.setattr(limits, "MAX_READ_POINTS", 399)
    with pytest.raises(InputFormatError, match="400 points; auxfab reads at most 399"):
        read(p)


@pytest.mark.slow
def test_issue_11_a_million_point_contour_is_read_into_max_points(tmp_path):
    """It asked for 58 GiB: read (about a second) and resampled down to MAX_POINTS."""
    from auxfab.io import limits

    p = tmp_path / "m.txt"
    pts = _ring(1_000_000, 1000.0)
    p.write_text("1000000\n0 250000 500000 750000\n" + "\n".join(f"{x:.6f} {y:.6f}" for x, y in pts))
    s = read(p)
    assert s.n == limits.MAX_POINTS
    assert np.allclose(s.anchor_points, pts[[0, 250_000, 500_000, 750_000]], atol=1e-6)


def test_issue_11_input_bytes_cap_and_non_regular_files(tmp_path, monkeypatch):
    from auxfab.io import limits

    p = tmp_path / "c.json"
    p.write_text(json.dumps({"format": "auxfab.tessellation/1", "shapes": [
        {"points": _ring(8).tolist(), "anchors": [0, 2, 4, 6]}]}))
    assert read(p).n == 8
    monkeypatch.setattr(limits, "MAX_INPUT_BYTES", p.stat().st_size - 1)
    with pytest.raises(InputFormatError, match="at most"):
        read(p)
    fifo = tmp_path / "f.json"
    os.mkfifo(fifo)
    with pytest.raises(InputFormatError, match="FIFO"):
        read(fifo)  # refused before it is opened: no writer, so opening it would block
    with pytest.raises(InputFormatError, match="FIFO"):
        limits.read_bytes(fifo)  # opened non-blocking and checked with fstat
    with pytest.raises(InputFormatError, match="device"):
        read("/dev/zero")


def test_anchorless_contour_with_huge_coordinates_is_refused_without_a_warning(tmp_path):
    """Found by the reader fuzz: the quarter-arc anchors of a 1e308 contour overflowed
    (a RuntimeWarning line) before Shape refused the coordinates."""
    import warnings

    p = tmp_path / "big.txt"
    ring = "\n".join(f"{np.cos(t):.17g} {np.sin(t):.17g}" for t in np.linspace(0, 2 * np.pi, 8, endpoint=False)[1:])
    p.write_text("0 1e308\n" + ring + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(InvalidShape, match="too large"):
            read(str(p))

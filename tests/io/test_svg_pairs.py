"""Issue 26: read what the user meant (an SVG of two figures is the pair), and the fit follows the figures
(a tessellation file records its silhouettes, so optimize and run fit to them as tessellate did)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from auxfab import cli, io
from auxfab.core.errors import InputFormatError
from auxfab.core.model import Shape, Tessellation
from auxfab.core.records import OptimizeOptions
from auxfab.io import jsonfmt, limits

SQUARE = '<rect x="0" y="0" width="100" height="100"/>'
TRIANGLE = '<polygon points="150,100 250,100 200,10"/>'
DISC = '<circle cx="400" cy="50" r="45"/>'

# the paper authors' export: each contour a chain of <line> segments, a small <circle> on each anchor
A = [(0, 0), (60, -10), (120, 0), (130, 60), (120, 120), (60, 110), (0, 120), (-10, 60)]
B = [(200, 0), (320, 20), (310, 70), (320, 120), (200, 120), (210, 60)]
A_ANCHORS = [A[0], A[2], A[4], A[6]]
B_ANCHORS = [B[0], B[1], B[3], B[4]]


def _chain(points) -> str:
    return "".join(f'<line x1="{a[0]}" y1="{a[1]}" x2="{b[0]}" y2="{b[1]}" stroke="black"/>'
                   for a, b in zip(points, points[1:] + points[:1]))


def _dots(points) -> str:
    return "".join(f'<circle cx="{x}" cy="{y}" r="3" fill="red"/>' for x, y in points)


AUTHORS_PAIR = _chain(A) + _chain(B) + _dots(A_ANCHORS) + _dots(B_ANCHORS)


def _svg(tmp_path, body: str, name: str = "d.svg") -> str:
    p = tmp_path / name
    p.write_text(f'<svg xmlns="http://www.w3.org/2000/svg">{body}</svg>')
    return str(p)


def _up(points) -> np.ndarray:
    return np.array(points, float) * [1.0, -1.0]  # SVG y runs down, auxfab's up


def test_authors_export_is_the_pair_with_its_anchors(tmp_path):
    t = io.read(_svg(tmp_path, AUTHORS_PAIR, "pair.svg"))
    assert isinstance(t, Tessellation)
    assert (t.t1.name, t.t2.name) == ("pair-1", "pair-2")
    for shape, anchors in ((t.t1, A_ANCHORS), (t.t2, B_ANCHORS)):
        got = shape.anchor_points
        assert got[0].tolist() == _up(anchors)[0].tolist()  # P0: the first marker in document order
        assert {tuple(p) for p in got.tolist()} == {tuple(p) for p in _up(anchors).tolist()}
    # the outline is the chain of lines: every drawn vertex is a point of the shape
    assert {tuple(p) for p in _up(A).tolist()} <= {tuple(p) for p in t.t1.points.tolist()}
    assert t.t1.area == pytest.approx(_shoelace(_up(A)), rel=1e-9)


def _shoelace(p: np.ndarray) -> float:
    x, y = p.T
    return abs(0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


def test_authors_export_resolves_as_a_tessellation_input_not_a_search(tmp_path):
    from auxfab.inputs import resolve

    source = resolve(_svg(tmp_path, AUTHORS_PAIR, "pair.svg"))
    assert source.tessellated is None  # read as it is, as from auxfab's JSON
    assert source.tessellation.t2.anchor_points[0].tolist() == _up(B_ANCHORS)[0].tolist()


def test_a_square_and_a_triangle_are_the_pair(tmp_path):
    outlines = io.read_outlines(_svg(tmp_path, SQUARE + TRIANGLE, "st.svg"))
    assert [name for name, _ in outlines] == ["st-1", "st-2"]
    assert [len(c) for _, c in outlines] == [4, 3]  # the square first: document order
    assert _shoelace(outlines[1][1]) == pytest.approx(0.5 * 100 * 90)
    t = io.read(_svg(tmp_path, SQUARE + TRIANGLE, "st.svg"))
    assert isinstance(t, Tessellation)  # unmarked: provisional anchors, as for any silhouette


def test_specks_holes_and_markers_are_not_figures(tmp_path):
    body = (SQUARE + '<rect x="40" y="40" width="20" height="20"/>'  # a hole drawn inside
            + '<rect x="200" y="0" width="15" height="15"/>'  # a speck: 2% of the square's area
            + SQUARE + _dots([(0, 0), (100, 0), (100, 100), (0, 100)]))  # a copy drawn over it, and markers
    (name, contour), = io.read_outlines(_svg(tmp_path, body))
    assert _shoelace(contour) == pytest.approx(100 * 100)
    shape = io.read(_svg(tmp_path, body))
    assert isinstance(shape, Shape)
    assert {tuple(p) for p in shape.anchor_points.tolist()} == {(0.0, 0.0), (100.0, 0.0), (100.0, -100.0),
                                                              (0.0, -100.0)}


def test_three_figures_are_refused_with_their_count_and_pick_chooses(tmp_path):
    path = _svg(tmp_path, SQUARE + TRIANGLE + DISC)
    with pytest.raises(InputFormatError, match=r"holds 3 figures.*--pick"):
        io.read_outlines(path)
    picked = io.read_outlines(path, pick=(1, 3))
    assert [name for name, _ in picked] == ["d-1", "d-3"]
    assert _shoelace(picked[1][1]) == pytest.approx(np.pi * 45**2, rel=1e-2)
    with pytest.raises(InputFormatError, match="pick among 1..3"):
        io.read_outlines(path, pick=(1, 4))


def test_markers_must_be_four_on_every_figure(tmp_path):
    body = _chain(A) + _chain(B) + _dots(A_ANCHORS) + _dots(B_ANCHORS[:3])
    with pytest.raises(InputFormatError, match="figure 1 has 4, figure 2 has 3"):
        io.read(_svg(tmp_path, body))


def test_pick_is_for_one_svg(tmp_path):
    with pytest.raises(InputFormatError, match="--pick chooses figures of one SVG"):
        io.read("example:", pick=(1,))


def test_cli_three_figures_exit_2_then_pick_resolves(tmp_path, capsys):
    path = _svg(tmp_path, SQUARE + TRIANGLE + DISC)
    code = cli.main(["optimize", path])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert "holds 3 figures" in err and "--pick" in err
    code = cli.main(["optimize", path, "--pick", "1,3", "--fit", "none"])
    out = capsys.readouterr().out
    assert code == 0
    assert "CDD" in out and "IoU" in out


def test_cli_pick_refuses_nonsense(capsys):
    assert cli.main(["optimize", "example:", "--pick", "1,1"]) == 2
    assert "not one or two different figure numbers" in capsys.readouterr().err
    assert cli.main(["optimize", "example:", "--pick", "1"]) == 2
    assert "--pick chooses figures of one SVG" in capsys.readouterr().err


# -- the silhouettes travel with the tessellation file -----------------------------------------------------

def _with_silhouettes(tess: Tessellation) -> Tessellation:
    return tess.replace(metadata={**tess.metadata, "silhouettes": (tess.t1.points, tess.t2.points)})


def test_silhouettes_round_trip_and_older_files_read_as_before():
    tess = io.read("example:")
    doc = jsonfmt.to_document(_with_silhouettes(tess))
    assert [s["name"] for s in doc["silhouettes"]] == [tess.t1.name, tess.t2.name]
    back = jsonfmt.loads(json.dumps(doc))
    s1, s2 = back.metadata["silhouettes"]
    assert np.array_equal(s1, tess.t1.points) and np.array_equal(s2, tess.t2.points)
    old = jsonfmt.loads(jsonfmt.dumps(tess))
    assert "silhouettes" not in old.metadata and "silhouettes" not in jsonfmt.to_document(old)
    single = jsonfmt.loads(jsonfmt.dumps(tess.replace(metadata={"silhouettes": (tess.t1.points,)})))
    (only,) = single.metadata["silhouettes"]  # a single figure and its dual: one figure, S1's
    assert np.array_equal(only, tess.t1.points)


@pytest.mark.parametrize("bad, match", [
    ([{"points": [[0, 0], [1, 0], [0, 1]]}] * 3, "one figure"),
    ([], "one figure"),
    ([{"points": [[0, 0], [1, 0]]}, {"points": [[0, 0], [1, 0], [0, 1]]}], "2 points"),
    ([{"points": [[0, 0], [1, 0], [0, None]]}, {"points": [[0, 0], [1, 0], [0, 1]]}], "finite"),
    ([{"points": [[0, 0], [1, 0], [0, "x"]]}, {"points": [[0, 0], [1, 0], [0, 1]]}], "numbers"),
    ([{"points": [[0, 0], [1, 0], [0, 1e300]]}, {"points": [[0, 0], [1, 0], [0, 1]]}], "finite"),
    ([{"points": [[0, 0], [1, 1], [1, 0], [0, 1]]}, {"points": [[0, 0], [1, 0], [0, 1]]}], "crosses itself"),
    ([{"points": "many"}, {"points": [[0, 0], [1, 0], [0, 1]]}], "no 'points' list"),
])
def test_silhouettes_are_checked_as_untrusted_input(bad, match):
    doc = jsonfmt.to_document(io.read("example:"))
    doc["silhouettes"] = bad
    with pytest.raises(InputFormatError, match=match):
        jsonfmt.loads(json.dumps(doc), "t.json")


def test_silhouettes_point_caps(monkeypatch):
    doc = jsonfmt.to_document(io.read("example:"))
    turn = np.linspace(0, 2 * np.pi, 150, endpoint=False)
    ring = np.c_[np.cos(turn), np.sin(turn)]
    doc["silhouettes"] = [{"points": ring.tolist()}, {"points": ring.tolist()}]
    monkeypatch.setattr(limits, "MAX_POINTS", 40)
    s1, _ = jsonfmt.loads(json.dumps(doc)).metadata["silhouettes"]
    assert len(s1) == 40  # resampled down to what auxfab computes with
    monkeypatch.setattr(limits, "MAX_READ_POINTS", 120)  # the shapes (100 points) pass
    with pytest.raises(InputFormatError, match="150 points"):
        jsonfmt.loads(json.dumps(doc))


def test_fit_auto_follows_recorded_silhouettes():
    from auxfab.design.optimization import optimize_stages

    tess = io.read("example:")
    assert optimize_stages(tess).report.fit == "none"  # a drawn tessellation: no figures known
    assert optimize_stages(_with_silhouettes(tess)).report.fit == "inputs"
    assert optimize_stages(_with_silhouettes(tess), OptimizeOptions(fit="none")).report.fit == "none"


def test_the_sweep_cache_tells_a_file_with_silhouettes_from_one_without():
    from auxfab.sweep.cache import input_hash

    tess = io.read("example:")
    assert input_hash(tess) != input_hash(_with_silhouettes(tess))
    other = (tess.t1.points * 1.01, tess.t2.points)
    assert input_hash(_with_silhouettes(tess)) != input_hash(tess.replace(metadata={"silhouettes": other}))


@pytest.mark.slow  # the anchor search and a run: about a minute
def test_tessellate_iou_is_what_optimize_and_run_report_on_its_file(tmp_path, capsys):
    """The documented path: tessellate a pair, then optimize and run its file; all three fit, the same IoU."""
    import re

    out = tmp_path / "t.json"
    figures = _svg(tmp_path, SQUARE + TRIANGLE, "st.svg")
    assert cli.main(["tessellate", figures, "-o", str(out)]) == 0
    said = capsys.readouterr().out
    iou_tessellate = [float(x) for x in re.search(r"IoU (\S+) (\S+)", said).groups()]
    t = io.read(out)
    assert len(t.metadata["silhouettes"]) == 2
    assert cli.main(["optimize", str(out)]) == 0
    iou_optimize = [float(x) for x in re.search(r"IoU (\S+) (\S+)", capsys.readouterr().out).groups()]
    assert iou_optimize == iou_tessellate
    assert cli.main(["run", str(out), "-o", str(tmp_path / "run"), "--quiet", "--grid", "2x2"]) == 0
    capsys.readouterr()
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    report = manifest["report"]
    assert report["fit"] == "inputs"
    assert [round(x, 3) for x in report["iou"]] == iou_tessellate

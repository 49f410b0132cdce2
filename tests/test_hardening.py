"""Bad input across the CLI (issue 7, docs/errors.md "Bad input").

Every case runs the real CLI (``cli.main`` in-process; a representative subset
as a subprocess to prove no traceback reaches the user) and checks that:

- the exit code is 2;
- stderr is exactly one line, ``auxfab: error: ...``, naming what to fix;
- nothing new is left in the output folder or next to the inputs (no partial
  files, no temporary files, no empty folders).

Valid shapes at a weird scale (1e9, 1e-9) are not bad input: they are checked
to give the same answers as at unit scale.
"""

from __future__ import annotations

import ctypes
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auxfab import cli, io
from auxfab.core.model import Shape
from auxfab.core.tiling import dual_error, dual_tessellation
from auxfab.design.metric import cdd, fdd, opposite
from conftest import run_main, run_process

ROOT = Path(__file__).resolve().parents[1]
SNAP_RING = (ROOT / "joints" / "snap-ring.toml").read_text()


# -- helpers ------------------------------------------------------------------------

def snapshot(*folders: Path) -> dict[str, int]:
    """Every file and folder below ``folders`` (hidden ones included), with file sizes."""
    out = {}
    for folder in folders:
        for p in sorted(Path(folder).rglob("*")):
            out[str(p)] = p.stat().st_size if p.is_file() else -1
    return out


def check_refused(code: int, err: str, words: tuple[str, ...]) -> None:
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("auxfab: error: ") and "Traceback" not in err
    for w in words:
        assert w.lower() in lines[0].lower(), (w, lines[0])


# -- bad input files ----------------------------------------------------------------------

def _circle(n=24, r=1.0):
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


def _one_shape(points, anchors) -> str:
    doc = {"format": "auxfab.tessellation/1", "shapes": [{"name": "S1", "points": np.asarray(points).tolist(),
                                                           "anchors": list(anchors)}]}
    return json.dumps(doc)


def _edit(doc: dict, change) -> str:
    d = json.loads(json.dumps(doc))
    change(d)
    return json.dumps(d)


def _set(d, path, value):
    for key in path[:-1]:
        d = d[key]
    d[path[-1]] = value


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    """The bad (and a few good) input files, written once, in their own folder."""
    from PIL import Image

    folder = tmp_path_factory.mktemp("inputs")
    ex = io.read("example:")
    good = json.loads(io.jsonfmt.dumps(ex))
    a0 = good["shapes"][0]["anchors"]
    png = folder / "drawing.png"
    img = np.full((60, 60), 255, np.uint8)
    img[15:45, 12:48] = 0
    Image.fromarray(img).save(png)
    thin = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [3, 1e-9], [2, 1e-9], [1, 1e-9], [0, 1e-9]], float)
    texts = {
        "example.json": json.dumps(good),
        "empty.json": "",
        "blank.txt": "  \n\n",
        "truncated.json": json.dumps(good)[:700],
        "truncated.txt": io.txtfmt.dumps(ex)[:300],
        "geojson.json": json.dumps({"type": "FeatureCollection", "features": []}),
        "list.json": "[1, 2, 3]",
        "no-shapes.json": json.dumps({"format": "auxfab.tessellation/1", "shapes": []}),
        "nan.json": _edit(good, lambda d: _set(d, ["shapes", 0, "points", 3, 0], float("nan"))),
        "inf.json": _edit(good, lambda d: _set(d, ["shapes", 1, "points", 5, 1], float("inf"))),
        "nan.txt": _nan_txt(io.txtfmt.dumps(ex)),
        "anchors3.json": _edit(good, lambda d: _set(d, ["shapes", 0, "anchors"], a0[:3])),
        "anchors5.json": _edit(good, lambda d: _set(d, ["shapes", 0, "anchors"], a0 + [a0[0] + 1])),
        "anchors-order.json": _edit(good, lambda d: _set(d, ["shapes", 0, "anchors"], [a0[0], a0[2], a0[1], a0[3]])),
        "anchors-range.json": _edit(good, lambda d: _set(d, ["shapes", 0, "anchors"], a0[:3] + [10_000])),
        "anchors-repeated.json": _edit(good, lambda d: _set(d, ["shapes", 0, "anchors"], a0[:3] + [a0[0]])),
        "anchors-float.json": _edit(good, lambda d: _set(d, ["shapes", 0, "anchors"], a0[:3] + [2.5])),
        "rotation.json": _edit(good, lambda d: _set(d, ["rotation"], "sideways")),
        "self-intersecting.json": _one_shape([[0, 0], [2, 2], [2, 0], [0, 2], [0, 1.5], [0, 1.2], [0, 0.8], [0, 0.4]],
                                             [0, 1, 2, 3]),
        "zero-area.json": _one_shape([[i, 2 * i] for i in range(8)], [0, 2, 4, 6]),
        "thin.json": _one_shape(thin, [0, 3, 4, 7]),
        "overflow.json": _one_shape(_circle() * 1e300, [0, 6, 12, 18]),
        "blank.svg": '<svg xmlns="http://www.w3.org/2000/svg"></svg>',
        "broken.svg": '<svg xmlns="http://www.w3.org/2000/svg"><path d="M 0 0 L',
    }
    for name, text in texts.items():
        (folder / name).write_text(text)
    (folder / "binary.json").write_bytes(bytes(np.random.default_rng(7).integers(0, 256, 3000, dtype=np.uint8)))
    (folder / "png.json").write_bytes(png.read_bytes())  # a PNG named .json
    (folder / "json.png").write_bytes((folder / "example.json").read_bytes())  # and the reverse
    (folder / "truncated.png").write_bytes(png.read_bytes()[: len(png.read_bytes()) // 2])
    Image.fromarray(np.full((40, 40), 255, np.uint8)).save(folder / "white.png")
    (folder / "a-folder").mkdir()
    # an exact tessellation (deploy input), an exact but extremely thin one, huge and tiny copies of the example
    io.write(dual_tessellation(Shape(_square_tile(), (0, 4, 8, 12), "T1")), folder / "exact.json")
    h, x, y = 1e-6, np.linspace(0, 3, 5), np.linspace(0, 1e-6, 3)
    edges = [np.column_stack([x, 0 * x]), np.column_stack([3 + 0 * y, y]),
             np.column_stack([x[::-1], h + 0 * x]), np.column_stack([0 * y, y[::-1]])]
    io.write(dual_tessellation(Shape.from_edges(edges, "T1")), folder / "thin-exact.json")
    for name, s in (("huge", 1e9), ("tiny", 1e-9)):
        io.write(_scaled(ex, s), folder / f"{name}.json")
    return {p.name: p for p in folder.iterdir()}


def _nan_txt(text: str) -> str:
    lines = text.splitlines()
    lines[4] = "nan " + lines[4].split()[1]  # point 2 of S1
    return "\n".join(lines) + "\n"


def _square_tile():
    t = np.linspace(0.0, 1.0, 5)[:-1]
    return np.vstack([np.column_stack([t, 0 * t]), np.column_stack([1 + 0 * t, t]),
                      np.column_stack([1 - t, 1 + 0 * t]), np.column_stack([0 * t, 1 - t])])


def _scaled(tess, s):
    return tess.replace(t1=Shape(tess.t1.points * s, tess.t1.anchors, tess.t1.name),
                        t2=Shape(tess.t2.points * s, tess.t2.anchors, tess.t2.name))


@pytest.fixture
def work(tmp_path, inputs):
    """An empty working folder for outputs; yields it and checks that inputs and outputs are as before."""
    before = snapshot(tmp_path, inputs["example.json"].parent)
    yield tmp_path
    assert snapshot(tmp_path, inputs["example.json"].parent) == before


# name, expected words in the message; used with every reading command below
BAD_FILES = [
    ("missing.json", ("missing.json", "no such file")),
    ("empty.json", ("empty",)),
    ("blank.txt", ("empty",)),
    ("truncated.json", ("not valid JSON",)),
    ("truncated.txt", ("truncated",)),
    ("binary.json", ("binary",)),
    ("png.json", ("binary",)),
    ("geojson.json", ("format", "auxfab.tessellation/1")),
    ("list.json", ("expected a JSON object",)),
    ("no-shapes.json", ("shapes",)),
    ("a-folder", ("folder",)),
    ("nan.json", ("nan.json", "non-finite")),
    ("inf.json", ("non-finite",)),
    ("nan.txt", ("nan.txt", "non-finite")),
    ("anchors3.json", ("3 anchors", "exactly 4")),
    ("anchors5.json", ("5 anchors", "exactly 4")),
    ("anchors-order.json", ("cyclic order",)),
    ("anchors-range.json", ("out of range",)),
    ("anchors-repeated.json", ("repeated anchor",)),
    ("anchors-float.json", ("not an integer",)),
    ("rotation.json", ("rotation", "ccw")),
    ("self-intersecting.json", ("intersects itself",)),
    ("zero-area.json", ("zero area",)),
    ("overflow.json", ("rescale",)),
]


def _path(inputs, name) -> Path:
    return inputs.get(name, inputs["example.json"].parent / name)


@pytest.mark.parametrize("name, words", BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_metric_refuses_bad_files(name, words, inputs, work, capsys):
    code, out, err = run_main(capsys, *["metric", _path(inputs, name), "--json"])
    check_refused(code, err, words)
    assert out == ""


@pytest.mark.parametrize("name, words", BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_optimize_refuses_bad_files_and_writes_nothing(name, words, inputs, work, capsys):
    code, _, err = run_main(capsys, *["optimize", _path(inputs, name), "-o", work / "out.json",
                                     "--plot", work / "stages.png"])
    check_refused(code, err, words)


@pytest.mark.parametrize("name, words", BAD_FILES[::3], ids=[b[0] for b in BAD_FILES[::3]])
def test_deploy_refuses_bad_files_and_writes_nothing(name, words, inputs, work, capsys):
    code, _, err = run_main(capsys, *["deploy", _path(inputs, name), "--out", work / "pictures"])
    check_refused(code, err, words)


@pytest.mark.parametrize("name, words", BAD_FILES[1::3], ids=[b[0] for b in BAD_FILES[1::3]])
def test_run_refuses_bad_files_and_writes_nothing(name, words, inputs, work, capsys):
    code, _, err = run_main(capsys, *["run", _path(inputs, name), "--grid", "2x2", "-o", work / "out", "--quiet"])
    check_refused(code, err, words)


SILHOUETTES = [
    ("truncated.png", ("not a readable image",)),
    ("json.png", ("not a readable image",)),
    ("white.png", ("blank",)),
    ("blank.svg", ("no closed shape",)),
    ("broken.svg", ("not a readable SVG",)),
    ("missing.svg", ("no such file",)),
    ("self-intersecting.json", ("intersects itself",)),
]


@pytest.mark.parametrize("name, words", SILHOUETTES, ids=[s[0] for s in SILHOUETTES])
def test_tessellate_refuses_bad_drawings(name, words, inputs, work, capsys):
    code, _, err = run_main(capsys, *["tessellate", _path(inputs, name), "-o", work / "t.json"])
    check_refused(code, err, words)


@pytest.mark.parametrize("argv, words", [
    (["glyph:A@no-such-font-xyz"], ("not installed",)),
    (["glyph:AB@DejaVu Sans"], ("one character",)),
    (["drawing.png", "drawing.png", "drawing.png"], ("one or two shapes", "not 3")),
])
def test_tessellate_refuses_bad_specs(argv, words, inputs, work, capsys):
    argv = [str(_path(inputs, a)) if a.endswith(".png") else a for a in argv]
    code, _, err = run_main(capsys, *["tessellate", *argv, "-o", work / "t.json"])
    check_refused(code, err, words)


# -- thin contours and weird scales ------------------------------------------------------

def test_extremely_thin_contours(inputs, work, capsys):
    """A 3 x 1e-9 rectangle is a valid polygon: metric measures it (a rectangle frame, nothing to
    deploy wrongly), but there is no tile to build from it: optimize, tessellate and run refuse."""
    code, out, err = run_main(capsys, *["metric", inputs["thin.json"], "--json"])
    assert code == 0 and err == ""
    s = json.loads(out)["results"][0]["shapes"][0]
    assert s["frame"] == "rectangle" and s["fdd"]["rectangle"] < 1e-12 and s["cdd"] == 0.0
    for argv, words in (
        (["optimize", inputs["thin.json"], "-o", work / "o.json"], ("too thin",)),
        (["optimize", inputs["thin-exact.json"], "-o", work / "o.json"], ("degenerate", "too thin")),
        (["tessellate", inputs["thin.json"], "-o", work / "t.json"], ("too thin",)),
        (["run", inputs["thin-exact.json"], "--grid", "2x2", "-o", work / "out", "--quiet"], ("too thin",)),
    ):
        code, _, err = run_main(capsys, *argv)
        check_refused(code, err, words)


@pytest.mark.parametrize("scale", [1e9, 1e-9])
def test_huge_and_tiny_coordinates_are_handled_like_unit_ones(scale, inputs, work, capsys):
    """FDD and CDD are ratios: the 1e9 and 1e-9 copies of the example have its metric; optimize makes
    them exact and deployable, with the unit-scale geometry (to the solvers' tolerance)."""
    name = "huge.json" if scale > 1 else "tiny.json"
    code, out, err = run_main(capsys, *["metric", inputs[name], inputs["example.json"], "--json"])
    assert code == 0 and err == ""
    a, b = sorted(json.loads(out)["results"], key=lambda r: r["input"] == str(inputs["example.json"]))
    for sa, sb in zip(a["shapes"], b["shapes"]):
        assert sa["frame"] == sb["frame"]
        assert sa["fdd"] == pytest.approx(sb["fdd"], rel=1e-9)
        assert sa["cdd_edges"] == pytest.approx(sb["cdd_edges"], rel=1e-9, abs=1e-12)
    target, unit_target = work / "opt.json", work / "unit.json"
    for src, dst in ((inputs[name], target), (inputs["example.json"], unit_target)):
        code, _, err = run_main(capsys, *["optimize", src, "-o", dst])
        assert code == 0 and err == ""
    big, unit = io.read(target), io.read(unit_target)
    t1, t2 = big.t1, big.t2
    size = float(np.ptp(t1.points, axis=0).max())
    assert size == pytest.approx(scale * np.ptp(unit.t1.points, axis=0).max(), rel=1e-2)
    assert dual_error(t1, t2) <= 1e-9 * size
    assert cdd(t1, big.rotation) == 0.0 and cdd(t2, opposite(big.rotation)) == 0.0
    assert fdd(t1, big.frame.family) <= 1e-9
    assert np.abs(t1.points / scale - unit.t1.points).max() <= 1e-3 * size / scale
    target.unlink()
    unit_target.unlink()


def test_issue_7_huge_coordinates_mesh_in_time():
    """Triangle read the area switch 'a1.2e+18' as 1.2: the ARAP mesh of a 1e9-scale contour never
    finished.  Meshing is now done at unit scale: the same mesh at every power-of-two scale."""
    from auxfab.design.deform import bbox_mesh

    p = io.read("example:", points=100).t1.points
    base = bbox_mesh(p)
    for s in (2.0**30, 2.0**-30, 1e9, 1e-9):
        m = bbox_mesh(p * s)
        assert np.array_equal(m.vertices[: len(p)], p * s)
        assert abs(len(m.vertices) - len(base.vertices)) <= 0.05 * len(base.vertices)
        if s in (2.0**30, 2.0**-30):
            assert np.array_equal(m.vertices / s, base.vertices) and np.array_equal(m.triangles, base.triangles)


def test_issue_7_far_from_origin_fdd_stays_nested():
    """A small frame far from the origin lost its digits in the parallelogram fit (FDD 0.081 against the
    rectangle's 0.076, found by the fuzz): FDD is translation-invariant and computed centred."""
    p = _circle(8) * 1e-3
    anchors = (0, 2, 4, 6)
    ref = fdd(Shape(p, anchors))
    for offset in (1e3, 1e6, 1e9):
        f = fdd(Shape(p + offset, anchors))
        assert f["parallelogram"] <= f["rectangle"] + 1e-12 and f["rhombus"] <= f["square"] + 1e-12
        assert f == pytest.approx(ref, rel=1e-4, abs=1e-9)


def test_issue_7_overflowing_coordinates_are_refused():
    """1e300 coordinates made the area NaN and the shape was accepted; 1e-300 looked like zero area."""
    from auxfab.core.errors import InvalidShape

    for s in (1e300, 1e-300):
        with pytest.raises(InvalidShape, match="rescale"):
            Shape(_circle() * s, (0, 6, 12, 18))
    for s in (1e90, 1e-90):  # still fine
        assert Shape(_circle() * s, (0, 6, 12, 18)).area > 0


# -- parameters ---------------------------------------------------------------------

def _preset(folder: Path, **changes) -> Path:
    lines = []
    for line in SNAP_RING.splitlines():
        key = line.split("=")[0].strip()
        lines.append(f"{key} = {changes.pop(key)}" if key in changes and not line.startswith("#") else line)
    lines += [f"{k} = {v}" for k, v in changes.items()]  # keys the preset does not have
    path = folder / "joint.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("preset, extra, words", [
    ({"clearence_mm": 0.2}, [], ("unknown key 'clearence_mm'", "known keys", "clearance_mm")),
    ({"clearance_mm": -0.1}, [], ("clearance_mm = -0.1", "out of range")),
    ({"ring_height_mm": 0}, [], ("ring_height_mm", "out of range")),
    ({"pin_radius_mm": -2}, [], ("pin_radius_mm", "out of range")),
    ({"segments": 12.5}, [], ("segments", "whole number")),
    ({"clearance_mm": '"loose"'}, [], ("clearance_mm", "must be a number")),
    ({"ring_height_mm": 3.5}, [], ("ring",)),                           # taller than h/2 = 3 mm
    ({"ring_height_mm": 2.6}, ["--height", "5"], ("ring",)),              # taller than h/2 = 2.5 mm
    ({"kind": '"hinge"'}, [], ("kind 'hinge' is unknown",)),
    ({"clearance_mm": "0.3 0.4"}, [], ("not valid TOML",)),
], ids=["typo-key", "clearance<0", "ring-height-0", "pin<0", "segments-float", "string", "ring>h/2",
        "ring>h/2-height", "kind", "toml-syntax"])
def test_run_refuses_bad_joint_presets(preset, extra, words, work, capsys):
    joint = _preset(work, **preset)
    before = snapshot(work)
    code, _, err = run_main(capsys, *["run", "--joint", joint, "--grid", "2x2", *extra, "-o", work / "out", "--quiet"])
    check_refused(code, err, words)
    assert snapshot(work) == before
    joint.unlink()


@pytest.mark.parametrize("argv, words", [
    (["run", "--cell", "-5"], ("--cell -5", "positive")),
    (["run", "--height", "0"], ("--height 0", "positive")),
    (["run", "--cell", "nan"], ("finite",)),
    (["run", "--kerf", "-0.1"], ("--kerf",)),
    (["run", "--angle", "95"], ("--angle 95",)),
    (["run", "--bed", "-10x200"], ("--bed",)),
    (["run", "--grid", "0x3"], ("grid '0x3' is out of range",)),
    (["run", "--grid", "4by4"], ("RxC",)),
    (["run", "--joint", "snap-rign"], ("snap-rign", "unknown", "snap-ring")),
    (["run", "--points", "0"], ("positive integer",)),
    (["run", "--frame", "hexagon"], ("hexagon",)),
    (["metric", "example:", "--tolerance", "inf"], ("finite",)),
    (["metric", "example:", "--points", "5"], ("at least 8",)),
    (["metric", "example:nope"], ("unknown example",)),
    (["optimize", "example:", "--target-angle", "95"], ("target angle 95",)),
    (["optimize", "example:", "--points", "-3"], ("positive integer",)),
    (["optimize", "a.json", "b.json", "c.json"], ("not 3",)),
    (["deploy", "EXACT", "--grid", "0x0"], ("grid",)),
    (["deploy", "EXACT", "--max-angle", "-1"], ("--max-angle -1",)),
    (["deploy", "example:"], ("optimize",)),  # not an exact pair: says which command makes one
    (["frobnicate"], ("invalid choice",)),
])
def test_bad_parameters(argv, words, inputs, work, capsys):
    argv = [inputs["exact.json"] if a == "EXACT" else a for a in argv]
    out_opt = ["-o", work / "out"] if argv[0] == "run" else []
    code, out, err = run_main(capsys, *[*argv, *out_opt, *(["--quiet"] if argv[0] == "run" else [])])
    check_refused(code, err, words)
    assert out == ""


@pytest.mark.parametrize("argv, flag, reason", [
    (["metric", "example:", "--points", "0"], "--points", "'0' must be a positive integer"),
    (["metric", "example:", "--points", "zero"], "--points", "'zero' is not an integer"),
    (["optimize", "example:", "--points", "-3"], "--points", "'-3' must be a positive integer"),
    (["tessellate", "example:", "--candidates", "0"], "--candidates", "'0' must be a positive integer"),
    (["run", "--grid", "0x4"], "--grid", "grid '0x4' is out of range"),
    (["run", "--grid", "4by4"], "--grid", "grid '4by4' is not of the form RxC"),
    (["run", "--bed", "3"], "--bed", "'3' is not of the form WxH"),
    (["run", "--cell", "nan"], "--cell", "'nan' must be a finite number"),
    (["run", "--angle", "ten"], "--angle", "'ten' is not a number"),
    (["deploy", "EXACT", "--grid", "0x4"], "--grid", "grid '0x4' is out of range"),
    (["deploy", "EXACT", "--max-angle", "inf"], "--max-angle", "'inf' must be a finite number"),
    (["sweep", "--vary", "clearance_mm=0.2", "--grid", "0x4"], "--grid", "grid '0x4' is out of range"),
    (["sweep", "--vary", "clearance_mm=0.2", "--workers", "0"], "--workers", "'0' must be a positive integer"),
])
def test_issue_7_argument_errors_name_the_flag(argv, flag, reason, inputs, work, capsys):
    """argparse type errors said only the reason, or "invalid _grid value": they name the flag and the reason."""
    argv = [inputs["exact.json"] if a == "EXACT" else a for a in argv]
    out_opt = ["-o", work / "out"] if argv[0] in ("run", "sweep") else []
    code, out, err = run_main(capsys, *[*argv, *out_opt])
    check_refused(code, err, ())
    assert err.startswith(f"auxfab: error: argument {flag}: {reason}"), err
    assert "invalid" not in err and "_value" not in err, err
    assert out == ""


# -- output folders ----------------------------------------------------------------------

@pytest.mark.parametrize("command", ["run", "optimize", "deploy", "tessellate", "plot", "sweep"])
@pytest.mark.parametrize("where", ["file", "under-file"])
def test_output_that_is_a_file(command, where, inputs, work, capsys):
    blocker = work / "blocker"
    blocker.write_text("not a folder\n")
    target = blocker if where == "file" else blocker / "sub"
    argv = {
        "run": ["run", "--grid", "2x2", "-o", target, "--quiet"],
        "optimize": ["optimize", "example:", "-o", target / "o.json"],
        "deploy": ["deploy", inputs["exact.json"], "--grid", "2x2", "--out", target],
        "tessellate": ["tessellate", inputs["drawing.png"], "-o", target / "t.json"],
        "plot": ["optimize", "example:", "--plot", target / "p.png"],
        "sweep": ["sweep", "--vary", "clearance_mm=0.2,0.3", "--grid", "2x2", "-o", target],
    }[command]
    before = snapshot(work)
    code, _, err = run_main(capsys, *argv)
    check_refused(code, err, ("blocker",))
    assert any(w in err for w in ("is a file", "Not a directory")), err
    assert snapshot(work) == before
    blocker.unlink()


def test_output_under_a_system_folder_that_cannot_be_created(inputs, work, capsys):
    """/sys refuses new entries even to root: a real "cannot create" path."""
    target = Path("/sys/auxfab-test-output")
    if not Path("/sys").is_dir() or _can_mkdir(target):
        pytest.skip("/sys accepts new folders here")
    for argv in (["run", "--grid", "2x2", "-o", target, "--quiet"],
                 ["deploy", inputs["exact.json"], "--grid", "2x2", "--out", target],
                 ["optimize", "example:", "-o", target / "o.json"]):
        code, _, err = run_main(capsys, *argv)
        check_refused(code, err, ("cannot create output folder", str(target)))
    assert not target.exists()


def _can_mkdir(p: Path) -> bool:
    try:
        p.mkdir()
    except OSError:
        return False
    p.rmdir()
    return True


def _drop_root_file_powers() -> None:  # pragma: no cover - runs in the child
    """preexec_fn: drop CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH and CAP_FOWNER from the bounding set,
    so that a root child obeys permission bits (root keeps only the owner's bits)."""
    libc = ctypes.CDLL(None, use_errno=True)
    for cap in (1, 2, 3):
        if libc.prctl(24, cap, 0, 0, 0) != 0:  # PR_CAPBSET_DROP
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP) failed")


@pytest.fixture
def read_only(tmp_path):
    """A read-only folder and the preexec_fn under which the CLI really cannot write to it.

    As root, chmod alone blocks nothing: the child drops the capabilities that let root ignore
    permission bits.  Skips only when that is impossible (no CAP_SETPCAP).
    """
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    pre = _drop_root_file_powers if os.geteuid() == 0 else None
    probe = subprocess.run([sys.executable, "-c", f"open({str(ro / 'probe')!r}, 'w')"], capture_output=True,
                           preexec_fn=pre)
    if probe.returncode == 0:
        (ro / "probe").unlink()
        ro.chmod(0o755)
        pytest.skip("cannot make a folder read-only for this user here (root without CAP_SETPCAP)")
    yield ro, pre
    ro.chmod(0o755)


@pytest.mark.parametrize("command", ["run", "run-sub", "optimize", "deploy", "tessellate", "sweep"])
def test_read_only_output_folder(command, read_only, inputs, tmp_path):
    ro, pre = read_only
    argv = {
        "run": ["run", "--grid", "2x2", "-o", ro, "--quiet"],
        "run-sub": ["run", "--grid", "2x2", "-o", ro / "out", "--quiet"],
        "optimize": ["optimize", "example:", "-o", ro / "o.json"],
        "deploy": ["deploy", inputs["exact.json"], "--grid", "2x2", "--out", ro],
        "tessellate": ["tessellate", inputs["drawing.png"], "-o", ro / "t.json"],
        "sweep": ["sweep", "--vary", "clearance_mm=0.2,0.3", "--grid", "2x2", "-o", ro],
    }[command]
    before = snapshot(tmp_path)
    r = run_process(*argv, cwd=tmp_path, preexec_fn=pre)
    check_refused(r.returncode, r.stderr, ("ro",))
    assert any(w in r.stderr for w in ("not writable", "Permission denied")), r.stderr
    assert snapshot(tmp_path) == before  # nothing in ro, no .ro.old-*/.tmp-* beside it


def test_issue_7_failed_replace_leaves_no_old_folder(tmp_path, monkeypatch):
    """A move that fails half way through a rerun leaves no .<out>.old-* folder, loses no user file,
    and leaves every auxfab file recognised as auxfab's (the marker accepts old and new versions)."""
    from auxfab import pipeline
    from auxfab.io.ownership import read_marker, survey

    out = tmp_path / "out"
    assert cli.main(["run", "--grid", "1x2", "-o", str(out), "--quiet"]) == 0
    (out / "notes.txt").write_text("mine")
    real = os.replace
    moved = []

    def refuse(src, dst):
        if Path(dst).parent in (out, out / "parts") and Path(dst).name != ".auxfab.json":
            moved.append(dst)
            if len(moved) == 3:
                raise PermissionError(13, "Permission denied", str(dst))
        return real(src, dst)

    monkeypatch.setattr(pipeline.os, "replace", refuse)
    with pytest.raises(PermissionError):
        pipeline.run(pipeline.RunConfig.of(grid=(2, 2), output=str(out), progress=False))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    owned, foreign = survey(out, read_marker(out))
    assert foreign == ["notes.txt"] and "manifest.json" in owned
    monkeypatch.setattr(pipeline.os, "replace", real)
    assert cli.main(["run", "--grid", "2x2", "-o", str(out), "--quiet"]) == 0
    assert (out / "notes.txt").read_text() == "mine"
    assert json.loads((out / "manifest.json").read_text())["grid"] == [2, 2]


# -- sweep ---------------------------------------------------------------------------

@pytest.mark.parametrize("varies, extra, words", [
    (["clearance_mm=1:0:0.1"], [], ("range is empty",)),
    (["clearance_mm=0:1:0"], [], ("clearance_mm=0:1:0",)),
    (["clearance_mm=0:10000:0.5", "ring_height_mm=1:3:0.1"], [], ("points", "10000", "--yes")),
    (["clearence_mm=0.1,0.2"], [], ("clearence_mm", "clearance_mm")),
    (["clearance_mm="], [], ("no values",)),
    (["clearance_mm=0.1,,0.2"], [], ("empty value",)),
    (["clearance_mm=nan"], [], ("finite",)),
    (["clearance_mm=0.1", "clearance_mm=0.2"], [], ("more than once",)),
    (["clearance_mm"], [], ("KEY=",)),
    (["clearance_mm=0.2"], ["--joint", "snap-rign"], ("snap-rign",)),
    (["clearance_mm=0.2"], ["--workers", "0"], ("positive integer",)),
    (["clearance_mm=0:100000:0.5"], ["--yes"], ("200001 values", "larger STEP")),
    # values no point could run with are refused up front, not recorded as failed points
    (["clearance_mm=a,b"], [], ("clearance_mm=a", "must be a number")),
    (["clearance_mm=-1,0.2"], [], ("clearance_mm=-1", "out of range")),
    (["cell_mm=-5"], [], ("--vary cell_mm -5 mm", "positive")),
    (["height_mm=0,6"], [], ("--vary height_mm 0 mm", "positive")),
    (["kerf_mm=5"], [], ("--vary kerf_mm 5", "[0, 5)")),
])
def test_sweep_refuses_bad_grids_and_writes_nothing(varies, extra, words, work, capsys):
    argv = ["sweep", *[a for v in varies for a in ("--vary", v)], *extra, "--grid", "2x2", "-o", work / "sweep"]
    code, _, err = run_main(capsys, *argv)
    check_refused(code, err, words)


def test_sweep_too_large_is_refused_quickly_even_with_big_ranges(work, capsys):
    """The 420,021-point grid is counted, not built, before anything is written."""
    import time

    t = time.perf_counter()
    code, _, err = run_main(capsys, *["sweep", "--vary", "clearance_mm=0:10000:0.5", "--vary",
                                     "ring_height_mm=1:3:0.1", "-o", work / "sweep"])
    check_refused(code, err, ("420021",))
    assert time.perf_counter() - t < 30


# -- as a real process: no traceback reaches the user ---------------------------------------

@pytest.mark.parametrize("argv, words", [
    (["metric", "IN/missing.json"], ("no such file",)),
    (["metric", "IN/png.json"], ("binary",)),
    (["optimize", "IN/nan.json", "-o", "OUT/o.json"], ("non-finite",)),
    (["optimize", "IN/anchors5.json", "-o", "OUT/o.json"], ("5 anchors",)),
    (["deploy", "IN/truncated.json", "--out", "OUT"], ("not valid JSON",)),
    (["tessellate", "IN/truncated.png", "-o", "OUT/t.json"], ("not a readable image",)),
    (["run", "IN/self-intersecting.json", "-o", "OUT", "--quiet"], ("intersects itself",)),
    (["run", "--cell", "-5", "-o", "OUT", "--quiet"], ("--cell",)),
    (["sweep", "--vary", "clearance_mm=0:10000:0.5", "--vary", "ring_height_mm=1:3:0.1", "-o", "OUT"],
     ("--yes",)),
], ids=["missing", "png-as-json", "nan", "5-anchors", "truncated", "truncated-png", "self-intersecting",
        "negative-cell", "sweep-too-large"])
def test_as_a_subprocess(argv, words, inputs, work):
    folder = inputs["example.json"].parent
    argv = [a.replace("IN/", f"{folder}/").replace("OUT", str(work / "out")) for a in argv]
    r = run_process(*argv, cwd=work)
    check_refused(r.returncode, r.stderr, words)
    assert r.stdout == ""


@pytest.mark.parametrize("name", ["missing.json", "nan.json"])
def test_sweep_refuses_a_bad_input_before_running(name, inputs, work, capsys):
    code, _, err = run_main(capsys, *["sweep", _path(inputs, name), "--vary", "clearance_mm=0.2", "--grid", "2x2",
                                     "-o", work / "sweep"])
    try:
        check_refused(code, err, (name,))
    finally:
        import shutil

        shutil.rmtree(work / "sweep", ignore_errors=True)  # what the sweep wrote, so the folder check passes


# -- issue 11: resource limits, the readers' own checks, hostile files ----------------------
#
# Each case runs the CLI as a child process limited to 1 GiB of address space and 10 s of CPU
# (``resource.setrlimit``); its peak RSS is read back with ``os.wait4``.  A case passes when the
# child exits 2 with one ``auxfab: error:`` line, prints nothing on stdout, and the folder holding
# the input, a user's file and the output target is exactly as before (nothing written, nothing
# touched).  ISSUE_CASES are the ones issue 11 lists; OWN_CASES are more of the same kind (each a
# row of the "Bad input" table in docs/errors.md).

LIMIT_BYTES, LIMIT_CPU_S = 2**30, 10


def _limits() -> None:  # pragma: no cover - runs in the child
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (LIMIT_BYTES, LIMIT_BYTES))
    resource.setrlimit(resource.RLIMIT_CPU, (LIMIT_CPU_S, LIMIT_CPU_S))


def run_limited(argv, cwd: Path) -> tuple[int, str, str, int]:
    """``(exit code, stdout, stderr, peak RSS in bytes)`` of ``auxfab ARGV`` under :func:`_limits`.

    A child that blocks without using CPU (reading a FIFO) is killed after 60 s of wall time.
    """
    import tempfile
    import time

    env = dict(os.environ, MPLBACKEND="Agg", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        p = subprocess.Popen([sys.executable, "-m", "auxfab", *map(str, argv)], cwd=cwd, stdout=out, stderr=err,
                             stdin=subprocess.DEVNULL, env=env, preexec_fn=_limits)
        start = time.monotonic()
        # the child's own peak (VmHWM of its post-exec memory): wait4's ru_maxrss keeps the forking worker's
        # resident size across exec, which says nothing about auxfab
        peak = 0
        while True:
            try:
                with open(f"/proc/{p.pid}/status") as f:
                    peak = max(peak, next(int(x.split()[1]) * 1024 for x in f if x.startswith("VmHWM:")))
            except (OSError, StopIteration):
                pass
            pid, status, usage = os.wait4(p.pid, os.WNOHANG)
            if pid:
                break
            if time.monotonic() - start > 60:
                p.kill()
                os.wait4(p.pid, 0)
                p.returncode = -9
                pytest.fail(f"auxfab {argv} hung (no exit after 60 s)")
            time.sleep(0.02)
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return p.returncode, out.read().decode(errors="replace"), err.read().decode(errors="replace"), peak


def fingerprint(folder: Path) -> dict[str, tuple]:
    """Every entry below ``folder``: kind, size, mtime and (small regular files) the content.

    Never opens anything but small regular files (a FIFO would block, a sparse file is 10 GiB).
    A folder's own mtime is left out: ``run`` probes that its output folder is writable.
    """
    import hashlib
    import stat as st

    out = {}
    for p in sorted(folder.rglob("*")):
        s = p.lstat()
        digest = None
        if st.S_ISREG(s.st_mode) and s.st_size <= 2**22:
            digest = hashlib.sha256(p.read_bytes()).hexdigest()
        out[str(p)] = (st.S_IFMT(s.st_mode),) if st.S_ISDIR(s.st_mode) else (st.S_IFMT(s.st_mode), s.st_size,
                                                                               s.st_mtime_ns, digest)
    return out


def _svg(body: str, head: str = "") -> str:
    return (f'{head}<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
            f'width="300" height="300">{body}</svg>')


def _use_bomb(depth: int, fan: int) -> str:
    parts = ['<defs><g id="a0"><circle cx="5" cy="5" r="4"/></g>']
    for i in range(1, depth):
        parts.append(f'<g id="a{i}">' + f'<use xlink:href="#a{i - 1}"/>' * fan + "</g>")
    return _svg("".join(parts) + f'</defs><use xlink:href="#a{depth - 1}"/>')


def _png(width: int, height: int, rows: bytes | None = None) -> bytes:
    """A 1-bit grey PNG; ``rows`` (the raw scanlines) default to white, compressed to almost nothing."""
    import struct
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    if rows is None:
        rows = (b"\x00" + b"\xff" * ((width + 7) // 8)) * height
    ihdr = struct.pack(">IIBBBBB", width, height, 1, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(rows, 9))
            + chunk(b"IEND", b""))


def _small_image(fmt: str) -> bytes:
    import io as bio

    from PIL import Image

    a = np.full((20, 20), 255, np.uint8)
    a[5:15, 5:15] = 0
    buf = bio.BytesIO()
    Image.fromarray(a).save(buf, fmt)
    return buf.getvalue()


def _patched(data: bytes, at: int, value: bytes) -> bytes:
    return data[:at] + value + data[at + len(value):]


def _toml(line: str) -> str:
    return f'kind = "snap-ring"\n{line}\n'


def _write(folder: Path, name: str, content) -> Path:
    p = folder / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content)
    return p


def _fifo(folder: Path, name: str) -> Path:
    p = folder / name
    os.mkfifo(p)
    return p


def _socket(folder: Path, name: str) -> Path:
    import socket

    p = folder / name
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(p))
    return p


def _sparse(folder: Path, name: str, size: int = 10 * 2**30) -> Path:
    p = folder / name
    with open(p, "wb") as f:
        f.truncate(size)  # no blocks written: a 10 GiB file that takes no space
    return p


def _circle_json(n: int = 24, extra: str = "") -> str:
    pts = ", ".join(f"[{float(np.cos(t))!r}, {float(np.sin(t))!r}]" for t in np.linspace(0, 2 * np.pi, n,
                                                                                           endpoint=False))
    head = '{"format": "auxfab.tessellation/1", "shapes": [{"name": "S1", "points": ['
    return head + pts + '], "anchors": [0, 6, 12, 18]' + extra + "}]}"


def _font(folder: Path, name: str, keep: int | None) -> Path:
    from auxfab.io.glyph import resolve_font

    path, _ = resolve_font("DejaVu Sans")
    data = Path(path).read_bytes()
    return _write(folder, name, data[:keep] if keep else bytes(np.random.default_rng(3).integers(0, 256, 2000,
                                                                                               dtype=np.uint8)))


def _tess(f):
    return ["tessellate", f, "-o", "out.json"]


def _run_joint(f):
    return ["run", "--joint", f, "--grid", "2x2", "-o", "out", "--quiet"]


# id -> (argv builder taking the user's folder, words the one line must hold)
ISSUE_CASES = {
    "use-depth-30": (lambda d: _tess(_write(d, "bomb.svg", _use_bomb(30, 2))), ("<use>", "30 deep")),
    "use-fan-1e6": (lambda d: _tess(_write(d, "bomb.svg", _use_bomb(7, 10))), ("expands to over 10000",)),
    "png-claims-60000x60000": (lambda d: _tess(_write(d, "claims.png", _png(60000, 60000, b"\x00"))),
                               ("megapixels",)),
    "png-100-megapixels": (lambda d: _tess(_write(d, "big.png", _png(10000, 10000))),
                           ("10000 x 10000", "at most 36 megapixels")),
    "dev-zero": (lambda d: ["metric", "/dev/zero"], ("/dev/zero", "device")),
    "fifo-input": (lambda d: ["metric", _fifo(d, "in.json")], ("FIFO", "not a regular file")),
    "fifo-drawing": (lambda d: _tess(_fifo(d, "in.svg")), ("FIFO",)),
    "points-unbounded": (lambda d: ["run", "--points", "1000000", "-o", "out", "--quiet"],
                         ("--points", "at most 10000")),
    "json-long-number": (lambda d: ["metric", _write(d, "long.json", _circle_json(extra=', "x": ' + "1" * 5000))],
                         ("absurdly long",)),
    "json-out-of-float-range": (lambda d: ["metric", _write(d, "big.json", _circle_json().replace("[1.0,", "[1e999,"))],
                                ("outside the floating-point range",)),
    "json-int-out-of-float-range": (lambda d: ["metric", _write(d, "big.json", _circle_json(
        extra=', "x": ' + "9" * 320))], ("outside the floating-point range",)),
    "json-deeply-nested": (lambda d: ["metric", _write(d, "deep.json", "[" * 100_000 + "]" * 100_000)],
                           ("nested too deeply",)),
    "svg-long-number": (lambda d: _tess(_write(d, "long.svg", _svg(f'<rect width="{"1" * 5000}" height="5"/>'))),
                        ("absurdly long",)),
    "svg-out-of-float-range": (lambda d: _tess(_write(d, "big.svg", _svg('<rect width="1e999" height="5"/>'))),
                               ("overflows",)),
    "svg-arc-overflow": (lambda d: _tess(_write(d, "arc.svg", _svg(
        '<path d="M0 0 A 1e308 1e308 0 1 1 1e308 1 Z"/>'))), ("overflows",)),
    "svg-transform-overflow": (lambda d: _tess(_write(d, "tr.svg", _svg(
        '<g transform="scale(1e200)"><g transform="scale(1e200)"><rect width="10" height="10"/></g></g>'))),
                               ("<rect>", "overflows")),
    "toml-long-number": (lambda d: _run_joint(_write(d, "j.toml", _toml("segments = " + "1" * 5000))),
                         ("absurdly long",)),
    "toml-long-float": (lambda d: _run_joint(_write(d, "j.toml", _toml("clearance_mm = 0." + "1" * 500))),
                        ("absurdly long",)),
    "toml-out-of-float-range": (lambda d: _run_joint(_write(d, "j.toml", _toml("clearance_mm = 1e999"))),
                                ("outside the floating-point range",)),
    "preset-wrong-type": (lambda d: _run_joint(_write(d, "j.toml", _toml("segments = [48, 64]"))),
                          ("segments", "must be a number")),
    "preset-infinite-int": (lambda d: _run_joint(_write(d, "j.toml", _toml("segments = inf"))),
                            ("segments", "must be finite")),
    "preset-nan": (lambda d: _run_joint(_write(d, "j.toml", _toml("clearance_mm = nan"))),
                   ("clearance_mm", "must be finite")),
    "font-truncated": (lambda d: ["tessellate", f"glyph:A@{_font(d, 'cut.ttf', 300_000)}", "-o", "out.json"],
                       ("truncated or damaged",)),
    "svg-lines-that-do-not-close-and-markers": (lambda d: _tess(_write(d, "m.svg", _svg(
        '<line x1="20" y1="20" x2="280" y2="20"/><line x1="280" y1="20" x2="250" y2="280"/>'
        '<circle cx="20" cy="20" r="4"/><circle cx="280" cy="20" r="4"/><circle cx="250" cy="280" r="4"/>'))),
        ("marker-sized", "<line>")),
}

OWN_CASES = {
    "sparse-10-GiB-json": (lambda d: ["metric", _sparse(d, "huge.json")], ("10 GiB", "at most 64 MiB")),
    "sparse-10-GiB-png": (lambda d: _tess(_sparse(d, "huge.png")), ("10 GiB",)),
    "sparse-10-GiB-preset": (lambda d: _run_joint(_sparse(d, "huge.toml")), ("10 GiB",)),
    "fifo-preset": (lambda d: _run_joint(_fifo(d, "j.toml")), ("FIFO",)),
    "socket-input": (lambda d: ["metric", _socket(d, "s.json")], ("socket",)),
    "symlink-loop": (lambda d: ["metric", _symlink_loop(d)], ("symbolic link",)),
    "font-dev-zero": (lambda d: ["tessellate", "glyph:A@/dev/zero", "-o", "out.json"], ("device",)),
    "font-random-bytes": (lambda d: ["tessellate", f"glyph:A@{_font(d, 'junk.ttf', None)}", "-o", "out.json"],
                          ("truncated or damaged",)),
    "svg-use-cycle": (lambda d: _tess(_write(d, "c.svg", _svg('<g id="a"><circle r="50"/><use href="#a"/></g>'))),
                      ("refers to an element that contains it",)),
    "svg-use-wide": (lambda d: _tess(_write(d, "w.svg", _svg(
        '<defs><g id="g">' + '<circle cx="5" cy="5" r="4"/>' * 200 + "</g></defs>" + '<use href="#g"/>' * 100))),
                     ("expands to over",)),
    "svg-nesting-5000": (lambda d: _tess(_write(d, "n.svg", _svg("<g>" * 5000 + "</g>" * 5000))),
                         ("nested more than 100",)),
    "svg-billion-laughs": (lambda d: _tess(_write(d, "l.svg", _svg("<text>&f;</text>", head=_LAUGHS))),
                           ("not a readable SVG", "amplification")),
    "svg-200k-segments": (lambda d: _tess(_write(d, "s.svg", _svg(
        '<path d="M0 0 ' + "L1 1 " * 200_000 + 'Z"/>'))), ("50000 path segments",)),
    "svg-html-page": (lambda d: _tess(_write(d, "page.svg",
                                             '<html xmlns="http://www.w3.org/1999/xhtml"><body/></html>')),
                      ("no <svg> root",)),
    "svg-gzipped": (lambda d: _tess(_write(d, "z.svg", _gzip(_svg('<rect width="9" height="9"/>')))),
                    ("not a readable SVG",)),
    "svg-branching-lines": (lambda d: _tess(_write(d, "t.svg", _svg(
        '<line x1="0" y1="0" x2="100" y2="0"/><line x1="50" y1="0" x2="50" y2="100"/>'
        '<line x1="0" y1="0" x2="50" y2="100"/>'))), ("do not join into a closed loop",)),
    "svg-path-without-moveto": (lambda d: _tess(_write(d, "p.svg", _svg('<path d="A 1 1 0 0 0 2 2 Z"/>'))),
                                ("must begin with M",)),
    "svg-image-of-dev-zero": (lambda d: _tess(_write(d, "i.svg", _svg(
        '<image xlink:href="/dev/zero" width="10" height="10"/>'))), ("no closed shape",)),
    "gif-header-65535x65535": (lambda d: _tess(_write(d, "g.gif", _patched(_small_image("GIF"), 6,
                                                                            b"\xff\xff\xff\xff"))),
                               ("megapixels",)),
    "bmp-header-30000x30000": (lambda d: _tess(_write(d, "b.bmp", _patched(_small_image("BMP"), 18,
                                                                            (30000).to_bytes(4, "little") * 2))),
                               ("megapixels",)),
    "postscript-named-png": (lambda d: _tess(_write(d, "ps.png", "%!PS-Adobe-3.0 EPSF-3.0\n%%BoundingBox: 0 0 9 9\n"
                                                  "0 0 moveto 9 0 lineto 9 9 lineto closepath fill\n")),
                             ("not PNG, JPEG, BMP, GIF or TIFF data",)),
    "png-1x1": (lambda d: _tess(_write(d, "dot.png", _png(1, 1))), ("blank",)),
    "json-anchor-1e300": (lambda d: ["metric", _write(d, "a.json", _circle_json().replace("[0, 6, 12, 18]",
                                                                                          "[0, 6, 12, 1" + "0" * 300
                                                                                          + "]"))],
                          ("out of range",)),
    "json-utf16": (lambda d: ["metric", _write(d, "u.json", _circle_json().encode("utf-16"))], ("binary",)),
    "txt-announces-1e12-points": (lambda d: ["metric", _write(d, "n.txt", "1000000000000\n0 1 2 3\n0 0\n")],
                                  ("reads at most 1000000",)),
    "txt-one-shape-without-anchors-in-a-pair": (lambda d: ["metric", _write(d, "m.txt", _mixed_txt())],
                                                ("anchors of both shapes",)),
    "preset-kind-is-a-list": (lambda d: _run_joint(_write(d, "j.toml", 'kind = ["snap-ring"]\n')),
                              ("kind", "unknown")),
    "preset-date": (lambda d: _run_joint(_write(d, "j.toml", _toml("clearance_mm = 1979-05-27"))),
                    ("clearance_mm", "must be a number")),
    "preset-4000-digit-int": (lambda d: _run_joint(_write(d, "j.toml", _toml("segments = 1" + "0" * 4000))),
                              ("segments", "out of range")),
    "candidates-1e9": (lambda d: ["tessellate", "example:", "--candidates", "1000000000", "-o", "out.json"],
                       ("--candidates", "at most 100")),
    "points-1e30-optimize": (lambda d: ["optimize", "example:", "--points", "1" + "0" * 30, "-o", "out.json"],
                             ("--points", "at most 10000")),
}

_LAUGHS = '<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa">' + "".join(
    f'<!ENTITY {b} "{("&" + a + ";") * 20}">' for a, b in zip("abcde", "bcdef")) + "]>"


def _gzip(text: str) -> bytes:
    import gzip

    return gzip.compress(text.encode())


def _symlink_loop(folder: Path) -> Path:
    p = folder / "loop.json"
    p.symlink_to(p.name)
    return p


def _mixed_txt() -> str:
    t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    pts = "\n".join(f"{float(np.cos(a))!r} {float(np.sin(a))!r}" for a in t)
    return f"12\n0 3 6 9\n{pts}\n12\n{pts}\n"


def _hostile_setup(case: str, tmp_path: Path) -> tuple[Path, list, tuple[str, ...]]:
    build, words = ISSUE_CASES.get(case) or OWN_CASES[case]
    folder = tmp_path / "user"
    folder.mkdir()
    (folder / "notes.txt").write_text("the user's own file\n")
    return folder, [str(a) for a in build(folder)], words


@pytest.mark.parametrize("case", [*ISSUE_CASES, *OWN_CASES])
def test_issue_11_hostile_input(case, tmp_path, monkeypatch, capsys):
    """In-process (fast lane): exit 2, one line, nothing written or touched."""
    folder, argv, words = _hostile_setup(case, tmp_path)
    monkeypatch.chdir(folder)
    before = fingerprint(tmp_path)
    code, out, err = run_main(capsys, *argv)
    check_refused(code, err, words)
    assert out == ""
    assert fingerprint(tmp_path) == before


@pytest.mark.slow
@pytest.mark.parametrize("case", [*ISSUE_CASES, *OWN_CASES])
def test_issue_11_hostile_input_as_a_limited_process(case, tmp_path):
    """The same as a child process held to 1 GiB of address space and 10 s of CPU; peak RSS measured."""
    folder, argv, words = _hostile_setup(case, tmp_path)
    before = fingerprint(tmp_path)
    code, out, err, rss = run_limited(argv, folder)
    check_refused(code, err, words)
    assert out == ""
    assert fingerprint(tmp_path) == before
    assert rss < LIMIT_BYTES


def test_commands_run_with_fewer_full_collections_and_leave_the_collector_as_it_was(monkeypatch):
    import gc

    import auxfab.commands.metric as metric
    from auxfab.cli import FULL_COLLECTION_EVERY, main

    seen = []
    monkeypatch.setattr(metric, "run", lambda args: seen.append(gc.get_threshold()) or 0)
    before = gc.get_threshold()
    assert before[2] < FULL_COLLECTION_EVERY  # CPython's default, 10: the command changes it
    assert main(["metric", "example:"]) == 0
    assert seen == [(before[0], before[1], FULL_COLLECTION_EVERY)]
    assert gc.get_threshold() == before

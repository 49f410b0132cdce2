"""Silhouettes to tessellations: anchor search, then optimize (issue 6 acceptance)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from auxfab.cli import main
from auxfab.core.errors import AuxfabError
from auxfab.core.records import SearchOptions
from auxfab.core.tiling import dual_error, patch_polygons
from auxfab.design.metric import cdd, fdd, opposite
from auxfab.design.tessellate import Outline, best_fit_iou
from auxfab.design.tessellate.batch import _apply
from auxfab.inputs import tessellate
from auxfab.io import read_outline

GLYPHS = [f"glyph:{c}@DejaVu Sans" for c in "♞✈☂♥♣❄✿★"]


@pytest.fixture(scope="module")
def drawings(tmp_path_factory):
    from PIL import Image, ImageDraw

    d = tmp_path_factory.mktemp("drawings")
    svg = d / "fish.svg"
    svg.write_text('<svg xmlns="http://www.w3.org/2000/svg" width="300" height="200"><g transform="rotate(8)">'
                   '<path d="M 20 100 C 60 20 180 20 220 100 L 280 40 L 270 160 L 220 100 C 180 180 60 180 20 100 Z"/>'
                   '</g></svg>')
    png = d / "bird.png"
    im = Image.new("RGB", (240, 200), "white")
    dr = ImageDraw.Draw(im)
    dr.ellipse([40, 60, 180, 150], fill="black")
    dr.ellipse([140, 30, 200, 90], fill="black")
    dr.polygon([(195, 55), (235, 65), (195, 75)], fill="black")
    dr.polygon([(40, 100), (5, 70), (10, 130)], fill="black")
    im.save(png)
    return [str(svg), str(png)]


def _finish(tess):
    from auxfab.design.optimization import optimize

    return optimize(tess, frame="auto", rotation=tess.rotation)


def _check_exact(out):
    fam = out.frame.family
    assert fdd(out.t1, fam) <= 1e-9 and fdd(out.t2, fam) <= 1e-9
    assert dual_error(out.t1, out.t2) <= 1e-9
    assert cdd(out.t1, out.rotation) == 0.0 and cdd(out.t2, opposite(out.rotation)) == 0.0
    import shapely

    polys = [shapely.Polygon(p) for _, p in patch_polygons(out, 4, 4)]
    total = sum(p.area for p in polys)
    assert all(p.is_valid for p in polys)
    assert abs(shapely.union_all(polys).area - total) <= 1e-9 * total


def _contour(spec):
    """The outline the search worked on (CCW)."""
    return Outline(*read_outline(spec)).contour


def _ious(specs, tess, out):
    info = tess.metadata["tessellate"]
    a = _contour(specs[0])
    res = [best_fit_iou(a, out.t1.points)]
    if len(specs) == 2:
        sb = info["similarity_b"]
        z = sb["scale"] * np.exp(1j * np.deg2rad(sb["angle_deg"]))
        b = _apply(np.array([z]), np.array([complex(*sb["offset"])]), _contour(specs[1])[None])[0]
        res.append(best_fit_iou(b, out.t2.points))
    return res


@pytest.fixture(scope="module")
def results(drawings):
    singles = [[s] for s in GLYPHS + drawings]
    everything = GLYPHS + drawings
    pairs = [[everything[i], everything[i + 1]] for i in range(0, len(everything), 2)]
    out = {}
    for specs in singles + pairs:
        tess = tessellate(specs, SearchOptions(candidates=2)).tessellation
        out[tuple(specs)] = (tess, _finish(tess))
    return out


@pytest.mark.slow
def test_every_single_shape_and_pair_gives_an_exact_deployable_tessellation(results):
    assert len(results) == 10 + 5
    for tess, out in results.values():
        info = tess.metadata["tessellate"]
        assert info["e_sim"] is not None and 0.0 < info["e_sim"] <= 3.0
        assert len(info["anchors"]) == 2 and all(len(a) == 4 for a in info["anchors"])
        _check_exact(out)


@pytest.mark.slow
def test_tiles_stay_close_to_the_inputs(results, capsys):
    values = []
    for specs, (tess, out) in results.items():
        values += _ious(list(specs), tess, out)
    med, worst = float(np.median(values)), float(np.min(values))
    with capsys.disabled():
        print(f"\nIoU input vs final tile over {len(values)} inputs: median {med:.3f}, worst {worst:.3f}")
    assert med >= 0.65


def test_cli_writes_a_tessellation_that_optimize_reads(tmp_path, capsys):
    out = tmp_path / "t.json"
    assert main(["tessellate", "glyph:♥@DejaVu Sans", "glyph:★@DejaVu Sans", "-o", str(out),
                 "--candidates", "1"]) == 0
    text = capsys.readouterr().out
    assert "E_sim" in text and "anchors" in text
    doc = json.loads(out.read_text())
    assert doc["format"] == "auxfab.tessellation/1" and len(doc["shapes"]) == 2
    assert doc["report"]["tessellate"]["e_sim"] > 0
    from auxfab.io import read

    _check_exact(_finish(read(out)))


def test_single_shape_json_input(tmp_path):
    from auxfab.io import read_contour, write
    from auxfab.io.contour import provisional_shape

    src = tmp_path / "one.json"
    write(provisional_shape(read_contour("glyph:♠@DejaVu Sans"), "spade"), src)
    tess = tessellate([str(src)], SearchOptions(candidates=1)).tessellation
    _check_exact(_finish(tess))


@pytest.mark.parametrize("body, match", [
    ('<polyline points="0,0 10,0 10,10"/>', "no closed shape"),
    ('<rect x="0" y="0" width="400" height="3"/>', "too thin"),
])
def test_bad_drawings_exit_2_with_one_line(tmp_path, capsys, body, match):
    p = tmp_path / "bad.svg"
    p.write_text(f'<svg xmlns="http://www.w3.org/2000/svg">{body}</svg>')
    assert main(["tessellate", str(p), "-o", str(tmp_path / "o.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("auxfab: error:") and match in err and "\n" not in err
    assert not (tmp_path / "o.json").exists()


@pytest.mark.parametrize("spec, match", [("glyph:ഐ@DejaVu Sans", "has no glyph"), ("white.png", "blank")])
def test_bad_inputs_exit_2(tmp_path, capsys, spec, match):
    from PIL import Image

    Image.new("RGB", (40, 40), "white").save(tmp_path / "white.png")
    spec = str(tmp_path / spec) if spec.endswith(".png") else spec
    assert main(["tessellate", spec, "-o", str(tmp_path / "o.json")]) == 2
    assert match in capsys.readouterr().err


def test_thin_shape_raises_a_clear_error():
    from auxfab.design.tessellate import Outline, tessellate_one

    sliver = np.array([[0, 0], [100, 0], [100, 1], [0, 1]], float)
    from auxfab.core.geometry import resample_polyline

    o = Outline("sliver", resample_polyline(np.vstack([sliver, sliver[:1]]), 81)[:-1])
    with pytest.raises(AuxfabError, match="too thin"):
        tessellate_one(o)


@pytest.mark.parametrize("frame, rotation, hint", [
    ("auto", "ccw", "try --frame parallelogram, --rotation cw or a simpler drawing"),
    ("square", "cw", "try --frame parallelogram, --rotation ccw or a simpler drawing"),
    ("parallelogram", "ccw", "try --rotation cw or a simpler drawing"),
    ("parallelogram", "auto", "try a simpler drawing"),
])
def test_issue_11_no_candidate_message_names_only_accepted_options(frame, rotation, hint, monkeypatch, tmp_path):
    """'try --rotation auto' was given to run and optimize, whose --rotation takes only ccw and cw."""
    from auxfab.core.errors import OptimizationError
    from auxfab.design.tessellate import search as tmod

    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    disc = tmp_path / "disc.json"
    disc.write_text(json.dumps({"format": "auxfab.tessellation/1", "shapes": [
        {"points": np.column_stack([np.cos(t), np.sin(t)]).tolist(), "anchors": [0, 10, 20, 30]}]}))
    monkeypatch.setattr(tmod, "tessellate_one", lambda *a, **k: [])  # no anchor placement survives
    with pytest.raises(OptimizationError) as info:
        # without a partner figure: a library partner would pair the disc (the default, --partner auto)
        tessellate([str(disc)], SearchOptions(frame=frame, rotation=rotation, partner="none"))
    assert str(info.value).endswith(hint) and "auto" not in str(info.value)

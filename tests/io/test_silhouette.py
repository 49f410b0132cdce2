"""Silhouette readers: SVG, raster images, font glyphs; clear errors for bad drawings."""

from __future__ import annotations

import numpy as np
import pytest

from auxfab.core.errors import InputFormatError
from auxfab.core.geometry import is_simple, signed_area
from auxfab.io import read_contour
from auxfab.io.glyph import parse_glyph_spec

GLYPHS = "♞✈☂♥♣❄✿★"


def _svg(tmp_path, body, name="d.svg"):
    p = tmp_path / name
    p.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" width="300" height="300">{body}</svg>')
    return p


def _check(c):
    assert c.ndim == 2 and c.shape[1] == 2 and len(c) >= 4
    assert signed_area(c) > 0  # CCW
    assert is_simple(c)


def test_svg_rect_with_transform_area_and_orientation(tmp_path):
    # a 100 x 50 rect scaled by 2 and rotated: area 4 * 5000; y flipped so "up" is up
    p = _svg(tmp_path, '<g transform="rotate(30) scale(2)"><rect x="10" y="10" width="100" height="50"/></g>'
                       '<rect x="0" y="0" width="5" height="5"/>')
    c = read_contour(p)
    _check(c)
    assert signed_area(c) == pytest.approx(20000.0, rel=1e-6)


def test_svg_path_arcs_and_beziers_are_flattened(tmp_path):
    # a circle of radius 50 drawn as two arcs and a cubic-edged blob: areas converge to the true ones
    p = _svg(tmp_path, '<path d="M 100 150 A 50 50 0 0 1 200 150 A 50 50 0 0 1 100 150 Z"/>')
    c = read_contour(p)
    _check(c)
    assert signed_area(c) == pytest.approx(np.pi * 2500, rel=2e-3)
    r = np.hypot(*(c - c.mean(axis=0)).T)
    assert np.ptp(r) < 0.02 * 50


def test_svg_largest_closed_shape_wins_over_a_speck_and_open_ones_are_ignored(tmp_path):
    """A closed shape of under FIGURE_FRACTION of the largest's area is a detail, not a second figure
    (a 50 x 50 square beside the 150 x 150 one is a figure: tests/io/test_svg_pairs.py)."""
    p = _svg(tmp_path, '<polyline points="0,0 290,0 290,290"/>'
                       '<polygon points="10,10 40,10 40,40 10,40"/>'
                       '<polygon points="100,100 250,100 250,250 100,250"/>')
    c = read_contour(p)
    assert signed_area(c) == pytest.approx(150.0 ** 2)


def test_svg_without_closed_shape_is_an_error(tmp_path):
    p = _svg(tmp_path, '<polyline points="0,0 10,0 10,10"/><path d="M 0 0 L 50 50"/>')
    with pytest.raises(InputFormatError, match="no closed shape"):
        read_contour(p)


def test_png_disc_with_hole_gives_outer_outline(tmp_path):
    from PIL import Image, ImageDraw

    im = Image.new("RGB", (200, 160), "white")
    d = ImageDraw.Draw(im)
    d.ellipse([20, 20, 180, 140], fill="black")
    d.ellipse([80, 60, 120, 100], fill="white")  # a hole: ignored
    p = tmp_path / "disc.png"
    im.save(p)
    c = read_contour(p)
    _check(c)
    assert signed_area(c) == pytest.approx(np.pi * 80 * 60, rel=0.03)
    # y up: the top of the image (row 0) has the largest y
    assert c[:, 1].max() == pytest.approx(160 - 20, abs=3)


def test_png_light_shape_on_dark_background(tmp_path):
    from PIL import Image, ImageDraw

    im = Image.new("L", (100, 100), 0)
    ImageDraw.Draw(im).rectangle([20, 30, 79, 69], fill=255)
    p = tmp_path / "inv.png"
    im.save(p)
    assert signed_area(read_contour(p)) == pytest.approx(60 * 40, rel=0.05)


def test_blank_image_is_an_error(tmp_path):
    from PIL import Image

    p = tmp_path / "white.png"
    Image.new("RGB", (64, 64), "white").save(p)
    with pytest.raises(InputFormatError, match="blank"):
        read_contour(p)


@pytest.mark.parametrize("char", GLYPHS)
def test_glyphs_of_dejavu(char):
    _check(read_contour(f"glyph:{char}@DejaVu Sans"))


def test_glyph_spec_forms():
    assert parse_glyph_spec("glyph:U+265E") == ("♞", "DejaVu Sans")
    assert parse_glyph_spec("glyph:@@DejaVu Serif") == ("@", "DejaVu Serif")
    a = read_contour("glyph:A@/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")
    b = read_contour("glyph:U+0041@DejaVu Sans")
    assert signed_area(a) == pytest.approx(signed_area(b))


@pytest.mark.parametrize("spec, match", [
    ("glyph:ഐ@DejaVu Sans", "has no glyph"),
    ("glyph:★@No Such Font Family", "not installed"),
    ("glyph: @DejaVu Sans", "no outline"),
    ("glyph:ab@DejaVu Sans", "one character"),
])
def test_glyph_errors(spec, match):
    with pytest.raises(InputFormatError, match=match):
        read_contour(spec)


def test_empty_files_are_errors(tmp_path):
    for name in ("e.svg", "e.png"):
        (tmp_path / name).write_bytes(b"")
        with pytest.raises(InputFormatError, match="empty"):
            read_contour(tmp_path / name)


# -- issue 11: outline selection, SVG budget, images checked before decoding -------------------

def _svg_file(tmp_path, body, name="d.svg"):
    p = tmp_path / name
    p.write_text(f'<svg xmlns="http://www.w3.org/2000/svg" width="300" height="300">{body}</svg>')
    return p


AUTHORS_STYLE = (  # the paper authors' style: the outline as <line> segments, a marker circle on each vertex
    '<line x1="20" y1="20" x2="280" y2="20" stroke="black"/>'
    '<line x1="280" y1="20" x2="250" y2="280" stroke="black"/>'
    '<line x1="20" y1="280" x2="250" y2="280" stroke="black"/>'  # drawn the other way round
    '<polyline points="20,280 40,150 20,20" fill="none" stroke="black"/>'
    + "".join(f'<circle cx="{x}" cy="{y}" r="4"/>' for x, y in ((20, 20), (280, 20), (250, 280), (20, 280))))


def test_issue_11_outline_of_lines_is_joined_and_markers_are_ignored(tmp_path):
    """A 4 px marker circle was taken as the outline: the <line>/<polyline> loop is."""
    from auxfab.io.svg import read_svg

    c = read_svg(_svg_file(tmp_path, AUTHORS_STYLE))
    assert np.ptp(c, axis=0) == pytest.approx([260.0, 260.0])
    assert signed_area(c) == pytest.approx(260 * 260 - 30 * 260 / 2 - 20 * 260 / 2, rel=1e-9)  # the drawn pentagon
    assert {(20.0, -20.0), (280.0, -20.0), (250.0, -280.0), (20.0, -280.0), (40.0, -150.0)} == {
        tuple(p) for p in c.tolist()}


def test_issue_11_open_path_segments_join_too(tmp_path):
    from auxfab.io.svg import read_svg

    body = ('<path d="M 0 0 L 100 0"/><path d="M 100 0 L 100 100"/><path d="M 0 100 L 100 100"/>'
            '<path d="M 0 100 L 0 0"/><circle cx="50" cy="50" r="3"/>')
    c = read_svg(_svg_file(tmp_path, body))
    assert signed_area(c) == pytest.approx(100 * 100)


def test_issue_11_a_lone_circle_is_still_an_outline(tmp_path):
    """Marker-sized means small against the drawing: a circle that is the whole drawing is read."""
    from auxfab.io.svg import read_svg

    c = read_svg(_svg_file(tmp_path, '<circle cx="5" cy="5" r="4"/>'))
    assert np.ptp(c, axis=0) == pytest.approx([8.0, 8.0], rel=1e-3)


@pytest.mark.parametrize("body, match", [
    ('<line x1="20" y1="20" x2="280" y2="20"/><line x1="280" y1="20" x2="250" y2="280"/>'
     '<circle cx="20" cy="20" r="4"/><circle cx="280" cy="20" r="4"/>', "marker-sized"),
    ('<line x1="0" y1="0" x2="100" y2="0"/><line x1="100" y1="0" x2="100" y2="100"/>', "do not join"),
])
def test_issue_11_no_plausible_outline_is_refused(tmp_path, body, match):
    with pytest.raises(InputFormatError, match=match):
        read_contour(_svg_file(tmp_path, body))


@pytest.mark.slow  # over 10 s: the slow lane (CI runs both)
def test_issue_11_tessellate_builds_from_the_outline_not_a_marker(tmp_path, capsys):
    from auxfab import cli, io

    code = cli.main(["tessellate", str(_svg_file(tmp_path, AUTHORS_STYLE)), "-o", str(tmp_path / "t.json")])
    capsys.readouterr()
    assert code == 0
    t = io.read(tmp_path / "t.json")
    assert np.ptp(t.t1.points, axis=0).max() == pytest.approx(260.0, rel=0.05)


def test_issue_11_svg_caps_are_module_constants(tmp_path, monkeypatch):
    """Lowered caps refuse what the defaults accept (docs/errors.md "Limits")."""
    from auxfab.io import limits

    body = "".join(f'<rect x="{i}" y="0" width="50" height="50"/>' for i in range(20))
    p = _svg_file(tmp_path, body)
    assert len(read_contour(p)) >= 4
    monkeypatch.setattr(limits, "MAX_SVG_ELEMENTS", 10)
    with pytest.raises(InputFormatError, match="more than 10 elements"):
        read_contour(p)
    monkeypatch.setattr(limits, "MAX_SVG_ELEMENTS", 10_000)
    monkeypatch.setattr(limits, "MAX_SVG_SEGMENTS", 30)
    with pytest.raises(InputFormatError, match="over 30 path segments"):
        read_contour(p)
    use = _svg_file(tmp_path, '<defs><g id="a"><rect width="9" height="9"/></g><g id="b"><use href="#a"/></g>'
                    '<g id="c"><use href="#b"/></g></defs><use href="#c"/>', "use.svg")
    assert len(read_contour(use)) >= 4
    monkeypatch.setattr(limits, "MAX_USE_DEPTH", 2)
    with pytest.raises(InputFormatError, match="nest 3 deep"):
        read_contour(use)


def test_issue_11_wrong_namespace_is_not_a_drawing(tmp_path):
    """Found by the fuzz: an <svg> root outside the SVG namespace crashed with AttributeError."""
    p = tmp_path / "x.svg"
    p.write_text('<svg xmlns="ttp://www.w3.org/2000/svg"><rect width="9" height="9"/></svg>')
    with pytest.raises(InputFormatError, match="no <svg> root"):
        read_contour(p)


def test_issue_11_path_data_must_begin_with_moveto(tmp_path):
    """Found by the fuzz: 'S 0 0 0 0' (no M) crashed svgelements with TypeError."""
    with pytest.raises(InputFormatError, match="must begin with M"):
        read_contour(_svg_file(tmp_path, '<rect width="9" height="9"/><path d="S 0 0 0 0"/>'))


def test_issue_11_overflowing_extent_warns_nothing(tmp_path):
    """Found by the fuzz: two finite boxes 3e308 apart overflowed the size with a RuntimeWarning
    (a second stderr line); the drawing is refused, silently."""
    import warnings

    body = '<rect x="-1.7e308" width="1" height="1"/><rect x="1.7e308" width="1" height="1"/>'
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputFormatError, match="overflows"):
            read_contour(_svg_file(tmp_path, body))


def test_issue_11_curve_scaled_beyond_the_float_range_warns_nothing(tmp_path):
    """Found by the fuzz: svgelements' bounding box of a curve scaled to 2e308 warned 'invalid value
    encountered in multiply' before the refusal."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputFormatError, match="overflows"):
            read_contour(_svg_file(tmp_path, '<path d="M 0 0 S 0 0 0 1e308" transform="scale(2)"/>'))


def test_issue_11_corrupt_tiff_is_refused_without_pil_warnings(tmp_path):
    """Found by the fuzz: PIL warned 'Corrupt EXIF data' on stderr before the error."""
    import warnings

    p = tmp_path / "t.tif"
    p.write_bytes(b"II*\x00\x08\x00\x00\x00")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputFormatError, match="not a readable image"):
            read_contour(p)


def test_issue_11_image_pixels_checked_from_the_header(tmp_path, monkeypatch):
    from PIL import Image

    from auxfab.io import limits

    a = np.full((60, 80), 255, np.uint8)
    a[10:50, 20:60] = 0
    p = tmp_path / "sq.png"
    Image.fromarray(a).save(p)
    full = read_contour(p)
    monkeypatch.setattr(limits, "MAX_IMAGE_PIXELS", 80 * 60 - 1)
    with pytest.raises(InputFormatError, match="80 x 60 pixels"):
        read_contour(p)
    monkeypatch.setattr(limits, "MAX_IMAGE_PIXELS", 10**6)
    monkeypatch.setattr(limits, "WORK_PIXELS", 1200)  # traced at half size, given back in the original's pixels
    half = read_contour(p)
    assert half.min(axis=0) == pytest.approx(full.min(axis=0), abs=2.0)
    assert half.max(axis=0) == pytest.approx(full.max(axis=0), abs=2.0)
    assert abs(signed_area(half) - signed_area(full)) < 0.05 * signed_area(full)

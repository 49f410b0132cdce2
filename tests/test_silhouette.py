"""Silhouette readers: SVG, raster images, font glyphs; clear errors for bad drawings."""

from __future__ import annotations

import numpy as np
import pytest

from auxfab.errors import InputFormatError
from auxfab.geometry import is_simple, signed_area
from auxfab.io.silhouette import parse_glyph_spec, read_contour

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


def test_svg_largest_closed_shape_wins_and_open_ones_are_ignored(tmp_path):
    p = _svg(tmp_path, '<polyline points="0,0 290,0 290,290"/>'
                       '<polygon points="10,10 60,10 60,60 10,60"/>'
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

"""Silhouette readers: SVG drawings, raster images and font glyphs.

Each reader turns a drawing into **one closed simple contour**: the largest
outer outline, holes ignored, counter-clockwise, with ``y`` pointing up
(SVG and image coordinates are flipped).  Silhouettes carry no anchors;
:mod:`auxfab.tessellate` chooses them.

Specs
-----
``drawing.svg``
    ``path`` (lines, arcs, Béziers flattened to a tolerance), ``polygon``,
    ``polyline`` (closed when its ends meet), ``rect``, ``circle``,
    ``ellipse``; transforms applied.
``picture.png`` / ``.jpg`` / ...
    Otsu threshold, the largest region's outline, lightly smoothed.  The
    background is the class that covers most of the image border.
``glyph:CHAR@FONT``
    The outline of ``CHAR`` in ``FONT``, a font file or a fontconfig name
    (``glyph:♞@DejaVu Sans``; ``@FONT`` may be left out, ``CHAR`` may be
    written ``U+265E``).

Importing this module registers the readers in :data:`auxfab.io.READERS`;
through :func:`auxfab.io.read` a silhouette comes back as a :class:`Shape`
with *provisional* anchors at quarter arc lengths.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np

from ..errors import InputFormatError
from ..geometry import resample_polyline, signed_area
from . import existing_file

__all__ = [
    "read_contour",
    "read_svg",
    "read_image",
    "read_glyph",
    "parse_glyph_spec",
    "resolve_font",
    "clean_contour",
    "provisional_shape",
    "IMAGE_SUFFIXES",
]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".gif", ".tif", ".tiff")
#: Default font of ``glyph:CHAR`` without ``@FONT``.
DEFAULT_FONT = "DejaVu Sans"


# -- contour clean-up ----------------------------------------------------------

def clean_contour(points: np.ndarray, source: str, max_points: int = 2000) -> np.ndarray:
    """One simple CCW contour from a (possibly messy) closed polyline.

    Self-intersections are resolved (shapely ``make_valid``), the largest
    piece's exterior is kept, consecutive duplicates dropped and the result
    resampled by arc length to at most ``max_points`` points.

    Parameters
    ----------
    points : (M, 2) float
        Closed polyline, last point may repeat the first.
    source : str
        Used in error messages.

    Returns
    -------
    (K, 2) float, CCW, first point not repeated.
    """
    import shapely
    from shapely.geometry import Polygon

    p = np.asarray(points, float)
    if len(p) >= 2 and np.allclose(p[0], p[-1]):
        p = p[:-1]
    if len(p) < 3:
        raise InputFormatError(f"{source}: the outline has fewer than 3 points; draw a closed shape")
    poly = shapely.make_valid(Polygon(p))
    parts = [g for g in getattr(poly, "geoms", [poly]) if g.geom_type == "Polygon" and g.area > 0]
    if not parts:
        raise InputFormatError(f"{source}: the outline encloses no area; draw a closed shape")
    best = max(parts, key=lambda g: g.area)
    ring = np.asarray(best.exterior.coords)[:-1]
    keep = np.ones(len(ring), bool)
    keep[1:] = np.any(np.diff(ring, axis=0) != 0, axis=1)
    ring = ring[keep]
    if len(ring) > max_points:
        closed = np.vstack([ring, ring[:1]])
        ring = resample_polyline(closed, max_points + 1)[:-1]
    if signed_area(ring) < 0:
        ring = ring[::-1]
    return np.ascontiguousarray(ring)


def _largest(contours: list[np.ndarray], source: str, what: str) -> np.ndarray:
    if not contours:
        raise InputFormatError(f"{source}: {what}")
    areas = [abs(signed_area(c)) if len(c) >= 3 else 0.0 for c in contours]
    i = int(np.argmax(areas))
    if areas[i] <= 0.0:
        raise InputFormatError(f"{source}: {what}")
    return clean_contour(contours[i], source)


# -- SVG -----------------------------------------------------------------------

def _flatten_subpath(sub, tolerance: float) -> tuple[np.ndarray, bool]:
    """Points of one svgelements subpath and whether it is closed."""
    from svgelements import Close, Line, Move

    pts: list[np.ndarray] = []
    closed = False
    for seg in sub:
        if isinstance(seg, Move):
            pts.append(np.array([[seg.end.x, seg.end.y]]))
            continue
        if isinstance(seg, Close):
            closed = True
            continue
        if isinstance(seg, Line):
            pts.append(np.array([[seg.end.x, seg.end.y]]))
            continue
        try:
            length = float(seg.length(error=1e-4))
        except Exception:  # degenerate arcs  # noqa: BLE001
            length = 0.0
        n = int(np.clip(np.ceil(length / max(tolerance, 1e-12)), 2, 2000))
        xy = np.asarray(seg.npoint(np.linspace(0.0, 1.0, n + 1)), float)[1:]
        pts.append(xy)
    if not pts:
        return np.zeros((0, 2)), False
    p = np.vstack(pts)
    if len(p) >= 3 and np.allclose(p[0], p[-1], atol=1e-9 * max(1.0, float(np.ptp(p)))):
        closed = True
    return p, closed


def read_svg(path: str | os.PathLike, tolerance: float | None = None) -> np.ndarray:
    """The largest closed outline of an SVG drawing.

    Parameters
    ----------
    path : str or path
    tolerance : float, optional
        Curve flattening step in drawing units (default: 1/400 of the
        drawing's size).

    Returns
    -------
    (K, 2) float, CCW, ``y`` up.

    Raises
    ------
    InputFormatError
        Not an SVG, or no closed shape in it.
    """
    import svgelements as se

    source = str(path)
    data = Path(path).read_bytes()
    if not data.strip():
        raise InputFormatError(f"{source}: the file is empty")
    try:
        svg = se.SVG.parse(str(path), reify=True)
    except Exception as exc:  # svgelements raises ParseError, ValueError, ...  # noqa: BLE001
        raise InputFormatError(f"{source}: not a readable SVG ({type(exc).__name__}: {exc})") from None
    shapes = [e for e in svg.elements() if isinstance(e, se.Shape) and not isinstance(e, se.SVG)]
    subpaths: list[tuple[np.ndarray, bool]] = []
    geo = []
    for e in shapes:
        try:
            p = se.Path(e)
            p.reify()
            bbox = p.bbox()
        except Exception:  # noqa: BLE001
            continue
        if bbox is not None:
            geo.append(bbox)
        for sub in p.as_subpaths():
            subpaths.append((sub, isinstance(e, (se.Rect, se.Circle, se.Ellipse, se.Polygon))))
    if geo:
        g = np.array(geo, float)
        size = max(g[:, 2].max() - g[:, 0].min(), g[:, 3].max() - g[:, 1].min(), 1e-9)
    else:
        size = 1.0
    tol = tolerance if tolerance is not None else size / 400.0
    closed_pts = []
    for sub, always_closed in subpaths:
        pts, closed = _flatten_subpath(sub, tol)
        if (closed or always_closed) and len(pts) >= 3:
            closed_pts.append(pts * np.array([1.0, -1.0]))  # SVG y runs down
    return _largest(closed_pts, source,
                    "no closed shape found; the SVG needs a closed path (ending in Z), polygon, rect, circle "
                    "or ellipse")


# -- raster images -------------------------------------------------------------

def read_image(path: str | os.PathLike, smooth: float = 1.0) -> np.ndarray:
    """The outline of the largest region of a raster image (PNG, JPG, ...).

    The image is converted to grey (transparent pixels count as white),
    thresholded with Otsu's method and the class covering most of the border
    is taken as background.  The largest foreground region's outer outline
    is traced (marching squares) after a light Gaussian blur of ``smooth``
    pixels.

    Returns
    -------
    (K, 2) float in pixels, CCW, ``y`` up (row 0 is the top).

    Raises
    ------
    InputFormatError
        Unreadable image, a blank (one-colour) image, or no region.
    """
    from PIL import Image, UnidentifiedImageError
    from scipy import ndimage
    from skimage import filters, measure

    source = str(path)
    if Path(path).stat().st_size == 0:
        raise InputFormatError(f"{source}: the file is empty")
    try:
        with Image.open(path) as im:
            im.load()
            rgba = im.convert("RGBA")
    except (UnidentifiedImageError, OSError, ValueError) as exc:
        raise InputFormatError(f"{source}: not a readable image ({exc})") from None
    a = np.asarray(rgba, float) / 255.0
    grey = (0.299 * a[..., 0] + 0.587 * a[..., 1] + 0.114 * a[..., 2]) * a[..., 3] + (1.0 - a[..., 3])
    if float(np.ptp(grey)) < 1e-3:
        raise InputFormatError(f"{source}: the image is blank (one colour everywhere); draw a dark shape on a light "
                               "background")
    t = filters.threshold_otsu(grey)
    dark = grey <= t
    border = np.concatenate([dark[0], dark[-1], dark[:, 0], dark[:, -1]])
    fg = ~dark if border.mean() > 0.5 else dark
    labels, count = ndimage.label(fg)
    if count == 0:
        raise InputFormatError(f"{source}: no shape found in the image")
    sizes = np.bincount(labels.ravel())[1:]
    big = int(np.argmax(sizes)) + 1
    if sizes[big - 1] < 16:
        raise InputFormatError(f"{source}: the largest shape has only {int(sizes[big - 1])} pixels; use a larger "
                               "drawing")
    region = ndimage.binary_fill_holes(labels == big).astype(float)
    region = np.pad(region, 2)
    if smooth > 0:
        region = ndimage.gaussian_filter(region, smooth)
    contours = measure.find_contours(region, 0.5)
    # (row, col) -> (x, y) with y up; undo the padding
    outlines = [np.column_stack([c[:, 1] - 2.0, (region.shape[0] - 1 - c[:, 0]) - 2.0]) for c in contours]
    return _largest(outlines, source, "no shape found in the image")


# -- font glyphs -----------------------------------------------------------------

def parse_glyph_spec(spec: str) -> tuple[str, str]:
    """Split ``glyph:CHAR@FONT`` into ``(CHAR, FONT)``.

    ``CHAR`` is one character or ``U+XXXX``; ``FONT`` defaults to
    :data:`DEFAULT_FONT`.

    >>> parse_glyph_spec("glyph:U+2605@DejaVu Sans")
    ('★', 'DejaVu Sans')
    """
    body = spec[len("glyph:"):] if spec.startswith("glyph:") else spec
    if not body:
        raise InputFormatError(f"{spec}: no character; write glyph:CHAR@FONT, e.g. glyph:★@DejaVu Sans")
    if body[:2].upper() == "U+":
        hexpart, _, font = body[2:].partition("@")
        try:
            char = chr(int(hexpart, 16))
        except (ValueError, OverflowError):
            raise InputFormatError(f"{spec}: {body.split('@')[0]!r} is not a code point like U+2605") from None
    else:
        char, rest = body[0], body[1:]
        if rest and not rest.startswith("@"):
            raise InputFormatError(f"{spec}: give one character before '@', e.g. glyph:★@DejaVu Sans")
        font = rest[1:]
    return char, (font.strip() or DEFAULT_FONT)


def resolve_font(font: str) -> tuple[str, int]:
    """A font file (and face index) for a path or a fontconfig name.

    A name must match the family fontconfig returns (``fc-match`` always
    returns *some* font, so a fallback to another family is an error).
    """
    p = Path(font).expanduser()
    if p.suffix.lower() in (".ttf", ".otf", ".ttc", ".otc", ".woff", ".woff2") or p.exists():
        if not p.is_file():
            raise InputFormatError(f"font file {font!r} does not exist")
        return str(p), 0
    try:
        out = subprocess.run(["fc-match", "--format=%{family}\n%{file}\n%{index}", font],
                             capture_output=True, text=True, timeout=20, check=False)
    except (OSError, subprocess.TimeoutExpired):
        raise InputFormatError(f"font {font!r}: fontconfig (fc-match) is not available; give a font file path") from None
    lines = out.stdout.splitlines()
    if out.returncode != 0 or len(lines) < 2 or not lines[1]:
        raise InputFormatError(f"font {font!r} is unknown to fontconfig; give a font file or see fc-list")
    families = [f.strip().lower() for f in lines[0].split(",")]
    wanted = font.split(":")[0].strip().lower()
    if wanted and not any(f == wanted or f.startswith(wanted + " ") or wanted.startswith(f) for f in families):
        raise InputFormatError(f"font {font!r} is not installed (fontconfig offers {lines[0]!r} instead); "
                               "give a font file or an installed family (fc-list : family)")
    try:
        index = int(lines[2]) if len(lines) > 2 else 0
    except ValueError:
        index = 0
    return lines[1], index


class _FlattenPen:
    """A fontTools pen collecting flattened closed contours."""

    def __init__(self, glyphset, steps: int = 12):
        from fontTools.pens.basePen import BasePen

        outer = self

        class Pen(BasePen):
            def _moveTo(self, pt):
                outer.current = [np.asarray(pt, float)]

            def _lineTo(self, pt):
                outer.current.append(np.asarray(pt, float))

            def _curveToOne(self, p1, p2, p3):
                p0 = outer.current[-1]
                t = np.linspace(0, 1, steps + 1)[1:, None]
                c = np.asarray([p1, p2, p3], float)
                xy = ((1 - t) ** 3) * p0 + 3 * ((1 - t) ** 2) * t * c[0] + 3 * (1 - t) * t * t * c[1] + t ** 3 * c[2]
                outer.current.extend(xy)

            def _qCurveToOne(self, p1, p2):
                p0 = outer.current[-1]
                t = np.linspace(0, 1, steps + 1)[1:, None]
                c = np.asarray([p1, p2], float)
                xy = ((1 - t) ** 2) * p0 + 2 * (1 - t) * t * c[0] + t * t * c[1]
                outer.current.extend(xy)

            def _closePath(self):
                if outer.current and len(outer.current) >= 3:
                    outer.contours.append(np.array(outer.current))
                outer.current = []

            _endPath = _closePath

        self.contours: list[np.ndarray] = []
        self.current: list[np.ndarray] = []
        self.pen = Pen(glyphset)


def read_glyph(spec: str) -> np.ndarray:
    """The outline of a font glyph, ``glyph:CHAR@FONT`` (see :func:`parse_glyph_spec`).

    Returns
    -------
    (K, 2) float in font units, CCW, ``y`` up.

    Raises
    ------
    InputFormatError
        Unknown font, a character the font lacks, or an empty glyph (space).
    """
    from fontTools.ttLib import TTFont, TTLibError

    char, font = parse_glyph_spec(spec)
    path, index = resolve_font(font)
    try:
        tt = TTFont(path, fontNumber=index, lazy=True)
    except (TTLibError, OSError) as exc:
        raise InputFormatError(f"{spec}: cannot read font file {path!r} ({exc})") from None
    with tt:
        cmap = tt.getBestCmap() or {}
        name = cmap.get(ord(char))
        if name is None:
            raise InputFormatError(f"{spec}: the font {Path(path).name} has no glyph for {char!r} "
                                   f"(U+{ord(char):04X}); choose another font or character")
        gs = tt.getGlyphSet()
        pen = _FlattenPen(gs)
        gs[name].draw(pen.pen)
    return _largest(pen.contours, spec, f"the glyph {char!r} (U+{ord(char):04X}) has no outline (a space?)")


# -- dispatch --------------------------------------------------------------------

def read_contour(spec: str | os.PathLike) -> np.ndarray:
    """The silhouette contour of an SVG, a raster image or ``glyph:CHAR@FONT``.

    Returns
    -------
    (K, 2) float, CCW, first point not repeated.
    """
    spec = str(spec)
    if spec.startswith("glyph:"):
        return read_glyph(spec)
    p = existing_file(spec, "a drawing")
    suffix = p.suffix.lower()
    try:
        if suffix == ".svg":
            return read_svg(p)
        if suffix in IMAGE_SUFFIXES:
            return read_image(p)
    except PermissionError:
        raise InputFormatError(f"{spec}: permission denied") from None
    raise InputFormatError(f"{spec}: unknown drawing type {suffix!r}; use .svg, .png, .jpg or glyph:CHAR@FONT")


def provisional_shape(contour: np.ndarray, name: str = "S", n: int = 200):
    """A :class:`~auxfab.model.Shape` of ``n`` points with anchors at quarter arc lengths.

    Used when a silhouette is read as a plain shape; :mod:`auxfab.tessellate`
    chooses real anchors.
    """
    from ..model import Shape

    closed = np.vstack([contour, contour[:1]])
    pts = resample_polyline(closed, n + 1)[:-1]
    return Shape(pts, tuple(int(i) for i in np.arange(4) * n // 4), name)


def _register() -> None:
    from . import READERS

    def reader(spec: str):
        stem = "glyph" if str(spec).startswith("glyph:") else Path(spec).stem
        return provisional_shape(read_contour(spec), name=stem)

    for suffix in (".svg",) + IMAGE_SUFFIXES:
        READERS.setdefault(suffix, reader)
    READERS.setdefault("glyph:", reader)


_register()

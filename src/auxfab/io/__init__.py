"""Readers and writers of files, looked up by suffix in static tables.

``read("x.json")``, ``read("x.txt")``, ``read("x.svg")``, ``read("example:")``,
``read("glyph:♞")``: a :class:`~auxfab.core.model.Tessellation` or a
:class:`~auxfab.core.model.Shape` (a silhouette gets provisional anchors; an SVG
of two figures is a tessellation, with the anchors marked on them).
:func:`read_outlines` gives the outlines of one input (an SVG may hold a
pair) as arrays, which is what :mod:`auxfab.design.tessellate` takes.  Composing reading
with tessellating and optimizing is :mod:`auxfab.inputs`' job, not this
package's.

The readers live in their own modules: :mod:`.jsonfmt`, :mod:`.txtfmt`,
:mod:`.svg`, :mod:`.image`, :mod:`.glyph` (with :mod:`.contour`, what the
silhouette readers share); :mod:`.files` and :mod:`.limits` hold the checks
every reader makes, :mod:`.atomic` the atomic writes.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..core.errors import ExportError, InputFormatError, InvalidShape, InvalidTessellation
from ..core.model import Shape, Tessellation, resample
from . import jsonfmt, limits, txtfmt
from .atomic import atomic_path, atomic_write_text, ensure_dir
from .contour import anchored_shape, provisional_shape
from .files import existing_file, read_text_file
from .glyph import parse_glyph_spec, read_glyph
from .image import IMAGE_SUFFIXES, read_image
from .svg import SvgFigure, read_svg, read_svg_figures

__all__ = ["read", "read_text", "read_contour", "read_outline", "read_outlines", "read_marked", "is_silhouette",
           "SILHOUETTE_SUFFIXES", "write", "READERS", "CONTOUR_READERS", "atomic_path", "atomic_write_text",
           "ensure_dir", "existing_file", "input_label", "limits", "check_pick"]

Reader = Callable[[str], "Tessellation | Shape"]


def _json(path: str) -> Tessellation | Shape:
    p = Path(path)
    return jsonfmt.loads(read_text_file(p), str(p))


def _txt(path: str) -> Tessellation | Shape:
    p = Path(path)
    text = read_text_file(p)
    if text.lstrip().startswith("{"):
        return jsonfmt.loads(text, str(p))
    return txtfmt.loads(text, str(p))


def _drawing(spec: str) -> Shape | Tessellation:
    """A silhouette as a :class:`Shape` with provisional anchors at quarter arc lengths; an SVG as
    :func:`read_marked` reads it, or with provisional anchors on each figure when none are marked."""
    if _is_svg(spec):
        return _svg_drawing(spec)
    stem = "glyph" if spec.startswith("glyph:") else Path(spec).stem
    return provisional_shape(read_contour(spec), name=stem)


def _is_svg(spec: str) -> bool:
    return not spec.startswith(("glyph:", "example:")) and Path(spec).suffix.lower() == ".svg"


def _named_figures(spec: str, pick: tuple[int, ...] | None) -> list[tuple[str, SvgFigure]]:
    """The figures of an SVG with their names: the file's stem for one figure, ``stem-K`` (K its number in
    document order) for each of a pair or a pick."""
    figures = read_svg_figures(existing_file(spec, "a drawing"), pick=pick)
    stem = Path(spec).stem or "shape"
    if len(figures) == 1 and pick is None:
        return [(stem, figures[0])]
    return [(f"{stem}-{f.number}", f) for f in figures]


def _svg_drawing(spec: str, pick: tuple[int, ...] | None = None) -> Shape | Tessellation:
    marked = read_marked(spec, pick)
    if marked is not None:
        return marked
    shapes = [provisional_shape(f.contour, name=name) for name, f in _named_figures(spec, pick)]
    return shapes[0] if len(shapes) == 1 else Tessellation(shapes[0], shapes[1])


def read_marked(spec: str | os.PathLike, pick: tuple[int, ...] | None = None) -> Shape | Tessellation | None:
    """An SVG whose figures carry their anchors as marker dots: a :class:`Shape` for one figure, a
    :class:`Tessellation` (S1 and S2 in document order) for two, as if read from a tessellation file.

    Each figure needs exactly 4 markers on its outline (``P0`` the first in
    document order, the others counter-clockwise after it,
    :func:`~auxfab.io.contour.anchored_shape`), or none on every figure.

    Returns
    -------
    Shape, Tessellation or None
        None when no figure carries markers (a silhouette: the anchor search
        chooses them) or ``spec`` is not an SVG.

    Raises
    ------
    InputFormatError
        A figure with markers but not 4, or marked figures beside unmarked ones.
    """
    spec = str(spec)
    if not _is_svg(spec):
        return None
    named = _named_figures(spec, pick)
    counts = [len(f.markers) for _, f in named]
    if not any(counts):
        return None
    if any(c != 4 for c in counts):
        told = ", ".join(f"figure {f.number} has {c}" for (_, f), c in zip(named, counts))
        raise InputFormatError(f"{spec}: anchor markers on the outlines: {told}; mark exactly 4 anchors (P0..P3, "
                               "small circles on the outline) on every figure, or none (auxfab then chooses them)")
    try:
        shapes = [anchored_shape(f.contour, f.markers, name) for name, f in named]
    except InvalidShape as exc:
        raise InputFormatError(f"{spec}: the anchor markers do not make a shape ({exc}); put the 4 markers on "
                               "4 different points of the outline") from None
    if len(shapes) == 1:
        return shapes[0]
    return Tessellation(shapes[0], shapes[1], metadata={"anchors": "marked"})


def check_pick(specs: list[str], pick: tuple[int, ...] | None) -> None:
    """Refuse ``--pick`` unless the inputs are one SVG drawing (its figures are what it picks)."""
    if pick is not None and not (len(specs) == 1 and _is_svg(str(specs[0]))):
        raise InputFormatError("--pick chooses figures of one SVG drawing by their order in it; give one .svg "
                               "input, or leave --pick out")


def read_outlines(spec: str | os.PathLike, pick: tuple[int, ...] | None = None) -> list[tuple[str, np.ndarray]]:
    """The outlines of one input: one, or the pair an SVG of two figures holds (document order).

    ``pick`` chooses figures of an SVG (numbered from 1 in document order); an
    SVG of more than two figures needs it.  Marker dots are not part of an
    outline.  Otherwise as :func:`read_outline`.

    Returns
    -------
    list of 1 or 2 (name, (K, 2) float)
    """
    spec = str(spec)
    check_pick([spec], pick)
    if _is_svg(spec):
        return [(name, f.contour) for name, f in _named_figures(spec, pick)]
    return [read_outline(spec)]


#: suffix -> reader of a silhouette drawing, ``(path) -> (K, 2)`` CCW contour; ``glyph:`` is a prefix.
CONTOUR_READERS: dict[str, Callable[[Path], np.ndarray]] = {
    ".svg": read_svg,
    **{suffix: read_image for suffix in IMAGE_SUFFIXES},
}

#: Suffixes of silhouette drawings (no anchors): they go through ``auxfab.design.tessellate``.
SILHOUETTE_SUFFIXES = tuple(CONTOUR_READERS)

#: suffix -> reader of a tessellation or shape file; any other suffix is read as text.
READERS: dict[str, Reader] = {
    ".json": _json,
    ".txt": _txt,
    ".dat": _txt,
    ".contour": _txt,
    **{suffix: _drawing for suffix in SILHOUETTE_SUFFIXES},
}


def read_text(path: str) -> str:
    """The text of a contour or tessellation file (checked like every input file)."""
    return read_text_file(Path(path))


def read(spec: str | os.PathLike, points: int | None = None,
         pick: tuple[int, ...] | None = None) -> Tessellation | Shape:
    """Read a tessellation or single shape from a file, ``example:NAME`` or ``glyph:CHAR@FONT``.

    Parameters
    ----------
    spec : str or path
        A file (picked by suffix in :data:`READERS`), ``example:`` for the
        built-in example, or a glyph.  An SVG of two figures is a
        tessellation (see :func:`read_marked`).
    points : int, optional
        Resample every shape to this many points (at most
        :data:`limits.MAX_POINTS`).  Without it, a shape of more than
        ``MAX_POINTS`` points is resampled down to ``MAX_POINTS``.
    pick : tuple of int, optional
        The figures of an SVG to read (one or two, numbered from 1 in document order).
    """
    spec = str(spec)
    check_pick([spec], pick)
    obj = _svg_drawing(spec, pick) if pick is not None else _read_one(spec)
    if points is not None:
        if points > limits.MAX_POINTS:
            raise InvalidShape(f"cannot resample to {points} points; auxfab computes with at most "
                               f"{limits.MAX_POINTS} per contour")
        obj = _resample(obj, points)
    else:
        shapes = [obj] if isinstance(obj, Shape) else [obj.t1, obj.t2]
        if any(s.n > limits.MAX_POINTS for s in shapes):
            obj = _resample(obj, limits.MAX_POINTS, only_longer=True)
    return obj


def _read_one(spec: str) -> Tessellation | Shape:
    if spec.startswith("example:"):
        from ..core.examples import example

        return example(spec.split(":", 1)[1])
    if spec.startswith("glyph:"):
        return _drawing(spec)
    p = existing_file(spec, "a tessellation file")
    reader = READERS.get(p.suffix.lower(), _txt)
    try:
        return reader(spec)
    except PermissionError:
        raise InputFormatError(f"{spec}: permission denied") from None
    except (InvalidShape, InvalidTessellation) as exc:
        if spec in str(exc):
            raise
        raise type(exc)(f"{spec}: {exc}") from None  # which file, when several are given


def _resample(obj: Tessellation | Shape, points: int, only_longer: bool = False) -> Tessellation | Shape:
    def one(s: Shape) -> Shape:
        return s if only_longer and s.n <= points else resample(s, points)

    if isinstance(obj, Shape):
        return one(obj)
    return obj.replace(t1=one(obj.t1), t2=one(obj.t2))


def is_silhouette(spec: str) -> bool:
    """True for a drawing without anchors (SVG, raster image, ``glyph:``)."""
    spec = str(spec)
    return spec.startswith("glyph:") or Path(spec).suffix.lower() in SILHOUETTE_SUFFIXES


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
    reader = CONTOUR_READERS.get(suffix)
    if reader is None:
        raise InputFormatError(f"{spec}: unknown drawing type {suffix!r}; use .svg, .png, .jpg or glyph:CHAR@FONT")
    try:
        return reader(p)
    except PermissionError:
        raise InputFormatError(f"{spec}: permission denied") from None


def read_outline(spec: str) -> tuple[str, np.ndarray]:
    """The outline of one silhouette (SVG, image, ``glyph:``) or one-shape JSON/TXT, and its name.

    Returns
    -------
    name : str
        ``U+265E`` for a glyph, the file's stem for a drawing, the shape's
        name for a shape file.
    contour : (K, 2) float
        Closed, first point not repeated.

    Raises
    ------
    InputFormatError
        Unreadable, or a tessellation (two shapes) where one shape is wanted.
    """
    if is_silhouette(spec):
        return _label(spec), read_contour(spec)
    obj = read(spec)
    if isinstance(obj, Tessellation):
        raise InputFormatError(f"{spec}: is a tessellation (two shapes); give single shapes or silhouettes")
    return obj.name, obj.points


def _label(spec: str) -> str:
    if spec.startswith("glyph:"):
        ch, _ = parse_glyph_spec(spec)
        return f"U+{ord(ch):04X}"
    return Path(spec).stem or "shape"


def input_label(spec: str | os.PathLike | list) -> str:
    """A short name for output folders.

    ``example:`` -> ``example``, ``a/fish.json`` -> ``fish``, ``glyph:♞@DejaVu Sans`` ->
    ``glyph-U265E``; several inputs are joined with ``+``.

    >>> input_label(["glyph:♞", "shapes/bird.svg"])
    'glyph-U265E+bird'
    """
    if isinstance(spec, (list, tuple)):
        return "+".join(input_label(s) for s in spec) or "input"
    spec = str(spec)
    if spec.startswith("example:"):
        name = spec.split(":", 1)[1]
        return "example" + ("-" + name if name else "")
    if spec.startswith("glyph:"):
        char = spec[6:].split("@", 1)[0]
        if char[:2].upper() == "U+" and len(char) > 2:
            code = "U" + char[2:].upper()
        else:
            code = "".join(ch if ch.isascii() and ch.isalnum() else f"U{ord(ch):04X}" for ch in char)
        return "glyph-" + (code[:40] or "glyph")
    return Path(spec).stem or "input"


def write(obj: Tessellation | Shape, path: str | os.PathLike, report: dict | None = None) -> Path:
    """Write ``obj`` as ``.json`` (auxfab.tessellation/1) or ``.txt``, atomically."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".json":
        text = jsonfmt.dumps(obj, report)
    elif suffix in (".txt", ".dat", ".contour"):
        text = txtfmt.dumps(obj)
    else:
        raise ExportError(f"{p}: unknown suffix {suffix!r} for a tessellation; use .json or .txt")
    return atomic_write_text(p, text)

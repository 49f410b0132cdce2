"""Font glyphs, ``glyph:CHAR@FONT``, to one silhouette contour.

The outline of ``CHAR`` in ``FONT``, a font file or a fontconfig name
(``glyph:♞@DejaVu Sans``; ``@FONT`` may be left out, ``CHAR`` may be written
``U+265E``).
"""

from __future__ import annotations

import os
import stat
import struct
import subprocess
from pathlib import Path

import numpy as np

from ..core.errors import InputFormatError
from . import limits
from .contour import largest_contour

__all__ = ["read_glyph", "parse_glyph_spec", "resolve_font", "DEFAULT_FONT"]

#: Default font of ``glyph:CHAR`` without ``@FONT``.
DEFAULT_FONT = "DejaVu Sans"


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
        if not p.exists():
            raise InputFormatError(f"font file {font!r} does not exist")
        if not stat.S_ISREG(p.stat().st_mode):  # not /dev/zero or a FIFO
            limits.check_regular(p.stat(), f"font file {font!r}")
        return str(p), 0
    try:
        out = subprocess.run(["fc-match", "--format=%{family}\n%{file}\n%{index}", font],
                             capture_output=True, text=True, timeout=20, check=False)
    except (OSError, subprocess.TimeoutExpired):
        raise InputFormatError(f"font {font!r}: fontconfig (fc-match) is not available; "
                               "give a font file path") from None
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
        st = os.stat(path)
    except OSError as exc:
        raise InputFormatError(f"{spec}: cannot read font file {path!r} ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):  # fontconfig's answer is a file; a given path may be /dev/zero
        limits.check_regular(st, f"font file {path!r}")
    # no size cap: fontTools reads only the tables it needs (a CJK collection is over 64 MiB).
    # It reads them when asked: a truncated or damaged font fails in any of these steps, with
    # the errors its binary parsers raise on short or inconsistent data
    try:
        with TTFont(path, fontNumber=index, lazy=True) as tt:
            cmap = tt.getBestCmap() or {}
            name = cmap.get(ord(char))
            if name is None:
                raise InputFormatError(f"{spec}: the font {Path(path).name} has no glyph for {char!r} "
                                       f"(U+{ord(char):04X}); choose another font or character")
            gs = tt.getGlyphSet()
            pen = _FlattenPen(gs)
            gs[name].draw(pen.pen)
    except InputFormatError:
        raise
    except (TTLibError, OSError, struct.error, EOFError, KeyError, IndexError, ValueError, TypeError,
            AssertionError, ArithmeticError) as exc:
        raise InputFormatError(f"{spec}: cannot read font file {path!r}: it is truncated or damaged "
                               f"({type(exc).__name__}: {str(exc)[:80]})") from None
    return largest_contour(pen.contours, spec, f"the glyph {char!r} (U+{ord(char):04X}) has no outline (a space?)")



"""The plain-text contour format of earlier dihedral-tessellation research code.

One block per shape: a line with the point count N, a line with the four
anchor indices, then N lines ``x y`` (comma or space separated).  Two blocks
make a tessellation, one block a single shape.  Blank lines and ``#``
comments are ignored.

A single contour may come without anchors: ``N`` then ``N`` lines ``x y``
(no anchor line), or only the ``x y`` lines.  It is read as a silhouette:
provisional anchors at quarter arc lengths, which :mod:`auxfab.design.tessellate`
replaces with the ones it chooses.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.errors import InputFormatError, InvalidShape
from ..core.geometry import resample_polyline
from ..core.model import MAX_COORDINATE, Shape, Tessellation
from . import limits

__all__ = ["loads", "dumps", "quarter_anchors"]


def _numbers(line: str, lineno: int, source: str) -> list[float]:
    parts = line.replace(",", " ").replace(";", " ").split()
    try:
        values = [float(x) for x in parts]
    except ValueError:
        bad = next(x for x in parts if not _isfloat(x))
        raise InputFormatError(f"{source}, line {lineno}: {bad[:40]!r} is not a number") from None
    if len(line) > limits.MAX_NUMBER_CHARS:  # only a long line can hold a long number
        long = next((x for x in parts if len(x) > limits.MAX_NUMBER_CHARS), None)
        if long is not None:
            raise InputFormatError(f"{source}, line {lineno}: a number of {len(long)} characters is absurdly long; "
                                   f"write at most {limits.MAX_NUMBER_CHARS} characters")
    if math.inf in values or -math.inf in values:
        x = next(x for x, v in zip(parts, values) if math.isinf(v))
        if "inf" not in x.lower():  # 1e999 is read as inf: say why
            raise InputFormatError(f"{source}, line {lineno}: the number {x[:40]} is outside the floating-point "
                                   "range (about 1.8e308); rescale the coordinates")
    return values


def _isfloat(x: str) -> bool:
    try:
        float(x)
        return True
    except ValueError:
        return False


def quarter_anchors(points: np.ndarray) -> tuple[int, int, int, int]:
    """Indices of the points nearest to the quarters of the closed contour's arc length.

    Parameters
    ----------
    points : (N, 2) float, ``N >= 4``
    """
    closed = np.vstack([points, points[:1]])
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(closed, axis=0).T))])
    target = cum[-1] * np.arange(4) / 4.0
    idx = np.minimum(np.searchsorted(cum[:-1], target), len(points) - 1)
    before = np.maximum(idx - 1, 0)
    idx = np.where(np.abs(cum[before] - target) < np.abs(cum[idx] - target), before, idx)  # the nearer point
    if len(set(idx.tolist())) < 4 or not np.all(np.diff(idx) > 0):  # lengths too uneven: by count
        idx = np.arange(4) * len(points) // 4
    a0, a1, a2, a3 = (int(i) for i in idx)
    return a0, a1, a2, a3


def _anchorless(pts, source: str, lineno: int) -> Shape:
    p = np.array(pts, float).reshape(-1, 2)
    if len(p) < 3:
        raise InputFormatError(f"{source}, line {lineno}: a contour needs at least 3 points, got {len(p)}")
    if not np.isfinite(p).all():
        bad = int(np.flatnonzero(~np.isfinite(p).all(axis=1))[0])
        raise InvalidShape(f"shape 'S1' ({source}): point {bad} has a non-finite coordinate (NaN or inf); fix or "
                           "remove it")
    if np.abs(p).max() > MAX_COORDINATE:  # the arc lengths below would overflow; Shape says what to do
        return Shape(p, (0, 1, 2, 3), "S1")
    if len(p) < 8:  # a polygon given by its corners: more points so that it has four edges
        p = resample_polyline(np.vstack([p, p[:1]]), 4 * len(p) + 1)[:-1]
    return Shape(p, quarter_anchors(p), "S1")


def _points(body, source: str) -> list[list[float]] | np.ndarray:
    rows = [ln.replace(",", " ").replace(";", " ").split() for _, ln in body]
    if all(len(r) == 2 for r in rows) and max((len(ln) for _, ln in body), default=0) <= limits.MAX_NUMBER_CHARS:
        try:  # numpy parses a million lines at once; anything odd takes the line-by-line path below
            parsed: np.ndarray | None = np.array(rows, dtype=float).reshape(-1, 2)
        except ValueError:
            parsed = None
        if parsed is not None and not np.isinf(parsed).any():
            return parsed
    pts: list[list[float]] = []
    for blineno, bln in body:
        xy = _numbers(bln, blineno, source)
        if len(xy) != 2:
            raise InputFormatError(f"{source}, line {blineno}: expected two numbers x y, got {bln[:60]!r}")
        pts.append(xy)
    return pts


def _block(lines, pos: int, index: int, source: str) -> tuple[Shape, int, bool]:
    """The shape starting at ``lines[pos]``, the position after it, and whether it had anchors."""
    lineno, ln = lines[pos]
    head = _numbers(ln, lineno, source)
    name = f"S{index + 1}"
    if len(head) == 2 and pos == 0:  # only x y lines: one contour without count or anchors
        if len(lines) > limits.MAX_READ_POINTS:
            raise InputFormatError(f"{source}: {len(lines)} points; auxfab reads at most {limits.MAX_READ_POINTS} "
                                   "per contour")
        return _anchorless(_points(lines, source), source, lineno), len(lines), False
    if len(head) != 1 or not head[0].is_integer() or head[0] < 1:
        raise InputFormatError(f"{source}, line {lineno}: expected the point count N of a shape, got {ln[:60]!r}")
    if head[0] > limits.MAX_READ_POINTS:
        raise InputFormatError(f"{source}, line {lineno}: shape {name!r} announces {head[0]:.0f} points; auxfab "
                               f"reads at most {limits.MAX_READ_POINTS} per contour")
    n = int(head[0])
    if pos + 1 >= len(lines):
        raise InputFormatError(f"{source}: truncated after line {lineno}; expected the anchor indices")
    alineno, aln = lines[pos + 1]
    anchors = _numbers(aln, alineno, source)
    if len(anchors) == 2:  # no anchor line: the points start right away
        body = lines[pos + 1: pos + 1 + n]
        after = lines[pos + 1 + n] if pos + 1 + n < len(lines) else None
        if after is not None and len(_numbers(after[1], after[0], source)) == 2:
            # one x y line too many: line 2 was an anchor line with 2 indices, not a point
            raise InvalidShape(f"shape {name!r} ({source}, line {alineno}): 2 anchors given; exactly 4 are needed "
                               "(or leave the anchor line out to have them chosen)")
        if len(body) < n:
            raise InputFormatError(f"{source}: truncated; shape {name!r} announces {n} points but has {len(body)}")
        return _anchorless(_points(body, source), source, lineno), pos + 1 + n, False
    if len(anchors) != 4:
        raise InvalidShape(f"shape {name!r} ({source}, line {alineno}): {len(anchors)} anchors given; exactly 4 are "
                           "needed (or leave the anchor line out to have them chosen)")
    body = lines[pos + 2: pos + 2 + n]
    if len(body) < n:
        raise InputFormatError(f"{source}: truncated; shape {name!r} announces {n} points but has {len(body)}")
    pts = _points(body, source)
    if not all(a.is_integer() for a in anchors):
        raise InvalidShape(f"shape {name!r} ({source}, line {alineno}): anchors must be integer indices")
    a0, a1, a2, a3 = (int(a) for a in anchors)
    return Shape(np.asarray(pts, float), (a0, a1, a2, a3), name), pos + 2 + n, True


def loads(text: str, source: str = "<txt>") -> Tessellation | Shape:
    if "\x00" in text:
        raise InputFormatError(f"{source}: binary data, not a text contour file")
    lines = [(i + 1, ln.split("#", 1)[0].strip()) for i, ln in enumerate(text.splitlines())]
    lines = [(i, ln) for i, ln in lines if ln]
    if not lines:
        raise InputFormatError(f"{source}: the file is empty; expected N, four anchor indices, then N lines of x y")
    shapes: list[Shape] = []
    anchored: list[bool] = []
    pos = 0
    while pos < len(lines):
        shape, pos, has = _block(lines, pos, len(shapes), source)
        shapes.append(shape)
        anchored.append(has)
        if len(shapes) > 2:
            raise InputFormatError(f"{source}: more than two shapes; a tessellation has two (S1 and S2)")
    if len(shapes) == 1:
        return shapes[0]
    if not all(anchored):
        raise InputFormatError(f"{source}: a tessellation file needs the four anchors of both shapes; give each "
                               "contour without anchors in its own file (auxfab tessellate a.txt b.txt)")
    return Tessellation(shapes[0], shapes[1])


def dumps(obj: Tessellation | Shape) -> str:
    shapes = [obj] if isinstance(obj, Shape) else [obj.t1, obj.t2]
    out = []
    for s in shapes:
        out.append(str(s.n))
        out.append(" ".join(str(a) for a in s.anchors))
        out.extend(f"{x!r} {y!r}" for x, y in s.points.tolist())
    return "\n".join(out) + "\n"

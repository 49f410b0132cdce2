"""The plain-text contour format of earlier dihedral-tessellation research code.

One block per shape: a line with the point count N, a line with the four
anchor indices, then N lines ``x y`` (comma or space separated).  Two blocks
make a tessellation, one block a single shape.  Blank lines and ``#``
comments are ignored.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputFormatError, InvalidShape
from ..model import Shape, Tessellation

__all__ = ["loads", "dumps"]


def _numbers(line: str, lineno: int, source: str) -> list[float]:
    parts = line.replace(",", " ").replace(";", " ").split()
    try:
        return [float(x) for x in parts]
    except ValueError:
        bad = next(x for x in parts if not _isfloat(x))
        raise InputFormatError(f"{source}, line {lineno}: {bad!r} is not a number") from None


def _isfloat(x: str) -> bool:
    try:
        float(x)
        return True
    except ValueError:
        return False


def loads(text: str, source: str = "<txt>") -> Tessellation | Shape:
    if "\x00" in text:
        raise InputFormatError(f"{source}: binary data, not a text contour file")
    lines = [(i + 1, ln.split("#", 1)[0].strip()) for i, ln in enumerate(text.splitlines())]
    lines = [(i, ln) for i, ln in lines if ln]
    if not lines:
        raise InputFormatError(f"{source}: the file is empty; expected N, four anchor indices, then N lines of x y")
    shapes, pos = [], 0
    while pos < len(lines):
        lineno, ln = lines[pos]
        head = _numbers(ln, lineno, source)
        if len(head) != 1 or not head[0].is_integer() or head[0] < 1:
            raise InputFormatError(f"{source}, line {lineno}: expected the point count N of a shape, got {ln!r}")
        n = int(head[0])
        if pos + 1 >= len(lines):
            raise InputFormatError(f"{source}: truncated after line {lineno}; expected the anchor indices")
        alineno, aln = lines[pos + 1]
        anchors = _numbers(aln, alineno, source)
        name = f"S{len(shapes) + 1}"
        if len(anchors) != 4:
            raise InvalidShape(f"shape {name!r} ({source}, line {alineno}): {len(anchors)} anchors given; exactly 4 are needed")
        body = lines[pos + 2: pos + 2 + n]
        if len(body) < n:
            raise InputFormatError(f"{source}: truncated; shape {name!r} announces {n} points but has {len(body)}")
        pts = []
        for blineno, bln in body:
            xy = _numbers(bln, blineno, source)
            if len(xy) != 2:
                raise InputFormatError(f"{source}, line {blineno}: expected two numbers x y, got {bln!r}")
            pts.append(xy)
        if not all(a.is_integer() for a in anchors):
            raise InvalidShape(f"shape {name!r} ({source}, line {alineno}): anchors must be integer indices")
        shapes.append(Shape(np.array(pts), tuple(int(a) for a in anchors), name))
        pos += 2 + n
        if len(shapes) > 2:
            raise InputFormatError(f"{source}: more than two shapes; a tessellation has two (S1 and S2)")
    if len(shapes) == 1:
        return shapes[0]
    return Tessellation(shapes[0], shapes[1])


def dumps(obj: Tessellation | Shape) -> str:
    shapes = [obj] if isinstance(obj, Shape) else [obj.t1, obj.t2]
    out = []
    for s in shapes:
        out.append(str(s.n))
        out.append(" ".join(str(a) for a in s.anchors))
        out.extend(f"{x!r} {y!r}" for x, y in s.points.tolist())
    return "\n".join(out) + "\n"

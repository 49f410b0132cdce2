"""The ``auxfab.tessellation/1`` JSON format (read and write, round-trip exact).

A tessellation that ``tessellate`` built also carries ``"silhouettes"``: the
figures it should read as (two, or one for a single shape and its dual),
``[{"name": ..., "points": [[x, y], ...]}, ...]``
(``metadata["silhouettes"]`` in memory), so that optimizing the file fits it
to them.  The key is optional: files without it (older ones, drawn
tessellations) read as before, and readers that do not know it ignore it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..core.errors import InputFormatError
from ..core.model import Frame, Shape, Tessellation
from . import limits

__all__ = ["FORMAT", "loads", "dumps", "to_document", "from_document", "json_safe"]

FORMAT = "auxfab.tessellation/1"


def _shape(doc: Any, index: int, source: str) -> Shape:
    if not isinstance(doc, dict):
        raise InputFormatError(f"{source}: shapes[{index}] must be an object with points and anchors")
    name = str(doc.get("name", f"S{index + 1}"))
    if "points" not in doc or "anchors" not in doc:
        raise InputFormatError(f"{source}: shape {name!r} needs 'points' and 'anchors'")
    if isinstance(doc["points"], list) and len(doc["points"]) > limits.MAX_READ_POINTS:
        raise InputFormatError(f"{source}: shape {name!r} has {len(doc['points'])} points; auxfab reads at most "
                               f"{limits.MAX_READ_POINTS} per contour")
    try:
        pts = np.array(doc["points"], dtype=float)
    except (TypeError, ValueError):
        raise InputFormatError(f"{source}: shape {name!r} points must be a list of [x, y] numbers") from None
    anchors = doc["anchors"]
    numbers = isinstance(anchors, list) and all(isinstance(a, (int, float)) and not isinstance(a, bool)
                                                for a in anchors)
    if not numbers:
        raise InputFormatError(f"{source}: shape {name!r} anchors must be a list of 4 integers")
    return Shape(pts, tuple(anchors), name)


def from_document(doc: Any, source: str = "<json>") -> Tessellation | Shape:
    """Build a tessellation (two shapes) or a single shape from a parsed document."""
    if not isinstance(doc, dict):
        raise InputFormatError(f"{source}: expected a JSON object with \"format\": \"{FORMAT}\"")
    fmt = doc.get("format")
    if fmt != FORMAT:
        raise InputFormatError(f"{source}: format is {fmt!r}, expected {FORMAT!r}")
    shapes = doc.get("shapes")
    if not isinstance(shapes, list) or len(shapes) not in (1, 2):
        raise InputFormatError(f"{source}: 'shapes' must list one shape or two (S1 and S2)")
    parsed = [_shape(s, i, source) for i, s in enumerate(shapes)]
    if len(parsed) == 1:
        return parsed[0]
    frame = None
    if doc.get("frame") is not None:
        f = doc["frame"]
        try:
            frame = Frame(str(f["family"]), np.array(f["u"], float), np.array(f["v"], float))
        except (KeyError, TypeError, ValueError):
            raise InputFormatError(f"{source}: 'frame' needs family, u [x, y] and v [x, y]") from None
    report = _report(doc.get("report"), source)
    meta: dict[str, Any] = {"report": report} if report else {}
    if doc.get("silhouettes") is not None:
        meta["silhouettes"] = _silhouettes(doc["silhouettes"], source)
    rotation = doc.get("rotation", "ccw")
    return Tessellation(parsed[0], parsed[1], rotation=rotation, frame=frame, metadata=meta,
                        units=str(doc.get("units", "px")))


#: How deep a report may nest: auxfab's own reports nest 4 levels (report, iou, each input, its figures).
MAX_REPORT_DEPTH = 16


def _report(value: Any, source: str) -> dict:
    """The ``report`` of a document: an object (or absent) nesting at most :data:`MAX_REPORT_DEPTH` levels."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise InputFormatError(f"{source}: 'report' must be an object (what optimize wrote), not "
                               f"{type(value).__name__}; remove it or give {{}}")
    level = 0
    stack: list[Any] = [value]
    while stack:  # breadth first, without recursion: a hostile report may nest hundreds deep
        level += 1
        if level > MAX_REPORT_DEPTH:
            raise InputFormatError(f"{source}: 'report' nests more than {MAX_REPORT_DEPTH} levels; auxfab's "
                                   "reports nest 4, remove it")
        stack = [v for item in stack for v in (item.values() if isinstance(item, dict) else item)
                 if isinstance(v, (dict, list))]
    return value


def _silhouettes(doc: Any, source: str) -> tuple[np.ndarray, ...]:
    """The silhouettes of a document, checked as untrusted input: ``((K1, 2), (K2, 2))`` read-only, or
    ``((K1, 2),)`` for a single figure (T2 its dual).

    Each needs 3 to :data:`limits.MAX_READ_POINTS` finite points within the
    coordinate range, enclosing area without crossing itself; one of more
    than :data:`limits.MAX_POINTS` points is resampled down to that many.
    """
    from ..core.geometry import is_simple, resample_polyline, signed_area
    from ..core.model import MAX_COORDINATE

    fix = "fix it, or delete 'silhouettes' (optimize then fits only with --fit inputs)"
    if not isinstance(doc, list) or len(doc) not in (1, 2):
        raise InputFormatError(f"{source}: 'silhouettes' must list one figure (S1's) or two (S1's and S2's); "
                               f"{fix}")
    out = []
    for i, item in enumerate(doc):
        pts = item.get("points") if isinstance(item, dict) else None
        if not isinstance(pts, list) or not 3 <= len(pts) <= limits.MAX_READ_POINTS:
            count = f"{len(pts)} points" if isinstance(pts, list) else "no 'points' list"
            raise InputFormatError(f"{source}: silhouettes[{i}] has {count}; a silhouette needs 3 to "
                                   f"{limits.MAX_READ_POINTS} [x, y] points; {fix}")
        try:
            p = np.array(pts, dtype=float)
        except (TypeError, ValueError):
            raise InputFormatError(f"{source}: silhouettes[{i}] points must be [x, y] numbers; {fix}") from None
        if p.ndim != 2 or p.shape[1] != 2 or not np.isfinite(p).all() or np.abs(p).max() > MAX_COORDINATE:
            raise InputFormatError(f"{source}: silhouettes[{i}] points must be finite [x, y] pairs within "
                                   f"|x|, |y| <= {MAX_COORDINATE:g}; {fix}")
        if abs(signed_area(p)) <= 0.0 or not is_simple(p):
            raise InputFormatError(f"{source}: silhouettes[{i}] encloses no area or crosses itself; {fix}")
        if len(p) > limits.MAX_POINTS:  # what auxfab computes with, as for the shapes
            p = resample_polyline(np.vstack([p, p[:1]]), limits.MAX_POINTS + 1)[:-1]
        p.setflags(write=False)
        out.append(p)
    return tuple(out)


class _NumberError(Exception):
    """A number the JSON parser hooks refuse; turned into an InputFormatError with the file name."""


def _number(text: str, kind: type) -> float | int:
    if len(text) > limits.MAX_NUMBER_CHARS:
        raise _NumberError(f"a number of {len(text)} characters ({text[:20]}...) is absurdly long; write at most "
                           f"{limits.MAX_NUMBER_CHARS} characters (17 significant digits are exact)")
    try:
        value = float(text)  # an int beyond the float range raises OverflowError here
    except OverflowError:
        value = math.inf
    if math.isinf(value):
        raise _NumberError(f"the number {text[:40]} is outside the floating-point range (about 1.8e308); "
                           "rescale the coordinates")
    return int(text) if kind is int else value


def _parse_int(text: str) -> int:
    return int(_number(text, int))


def _parse_float(text: str) -> float:
    return _number(text, float)


def loads(text: str, source: str = "<json>") -> Tessellation | Shape:
    """Parse an ``auxfab.tessellation/1`` document.

    Numbers longer than :data:`limits.MAX_NUMBER_CHARS` or outside the float
    range, and documents nested too deeply for the parser, are refused
    (:class:`InputFormatError`); ``NaN`` and ``Infinity`` are read and left to
    the shape checks, which name the point.
    """
    try:
        doc = json.loads(text, parse_int=_parse_int, parse_float=_parse_float)
    except json.JSONDecodeError as exc:
        raise InputFormatError(f"{source}: not valid JSON ({exc.msg} at line {exc.lineno})") from None
    except _NumberError as exc:
        raise InputFormatError(f"{source}: {exc}") from None
    except RecursionError:  # the C scanner recurses once per [ or {
        raise InputFormatError(f"{source}: the JSON is nested too deeply; a tessellation file nests 4 levels") from None
    return from_document(doc, source)


def json_safe(value: Any) -> Any:
    """Make a report JSON-serialisable: numpy scalars and arrays to Python, tuples to
    lists, NaN/inf to None, anything else unknown to its ``str``."""
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, (str, int)) or value is None:
        return value
    return str(value)


def to_document(obj: Tessellation | Shape, report: dict | None = None) -> dict:
    """The JSON document of a tessellation or a single shape."""
    if isinstance(obj, Shape):
        shapes, rotation, units, frame = [obj], "ccw", "px", None
        rep = report or {}
    else:
        shapes, rotation, units, frame = [obj.t1, obj.t2], obj.rotation, obj.units, obj.frame
        rep = report if report is not None else dict(obj.metadata.get("report", {}))
        for key in ("tessellate", "repair"):  # what earlier stages recorded travels with the file
            if key in obj.metadata and key not in rep:
                rep[key] = obj.metadata[key]
    doc: dict[str, Any] = {
        "format": FORMAT,
        "rotation": rotation,
        "units": units,
        "shapes": [{"name": s.name, "points": s.points.tolist(), "anchors": list(s.anchors)} for s in shapes],
    }
    if frame is not None:
        doc["frame"] = {"family": frame.family, "u": frame.u.tolist(), "v": frame.v.tolist()}
    figures = obj.metadata.get("silhouettes") if isinstance(obj, Tessellation) else None
    if figures is not None:  # beside the shapes, not in the report: the sweep cache's input hash counts it
        doc["silhouettes"] = [{"name": s.name, "points": np.asarray(f, float).tolist()}
                              for s, f in zip(shapes, figures)]
    doc["report"] = json_safe(rep)
    return doc


def dumps(obj: Tessellation | Shape, report: dict | None = None) -> str:
    """Serialize; floats are written with ``repr`` precision so reading back is exact."""
    return json.dumps(to_document(obj, report), indent=1)


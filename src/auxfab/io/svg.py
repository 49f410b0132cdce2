"""SVG drawings to one silhouette contour.

``path`` (lines, arcs, Béziers flattened to a tolerance), ``polygon``,
``polyline`` (closed when its ends meet), ``rect``, ``circle``, ``ellipse``;
transforms applied.  ``<line>``, ``<polyline>`` and open path segments whose
ends meet are joined into loops; shapes under :data:`MARKER_FRACTION` of the
drawing (vertex markers) are never the outline.  The caps of
:mod:`auxfab.io.limits` (file size and kind, SVG elements, ``<use>`` depth
and segments) are checked before decoding.
"""

from __future__ import annotations

import os
from xml.etree import ElementTree

import numpy as np

from ..errors import InputFormatError
from . import limits
from .contour import largest_contour

__all__ = ["read_svg", "MARKER_FRACTION", "JOIN_TOLERANCE"]


#: A closed shape less than this fraction of the drawing across is a marker (a dot on a vertex),
#: never the outline.
MARKER_FRACTION = 0.1
#: Ends of ``<line>``/``<polyline>``/open path segments closer than this fraction of the drawing
#: are joined.
JOIN_TOLERANCE = 1e-3

_XLINK_HREF = "{http://www.w3.org/1999/xlink}href"
_GEOMETRY_ATTRS = ("d", "points", "x", "y", "x1", "y1", "x2", "y2", "cx", "cy", "r", "rx", "ry", "width", "height",
                   "transform", "viewBox")


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _own_segments(tag: str, attrib) -> int:
    """An upper bound of the segments (or vertices) one element draws."""
    import re

    if tag == "path":
        return len(re.findall(r"[-+]?(?:\d*\.\d+|\d+\.?)(?:[eE][-+]?\d+)?", attrib.get("d", ""))) // 2 + 1
    if tag in ("polyline", "polygon"):
        return len(attrib.get("points", "").replace(",", " ").split()) // 2 + 1
    return 4 if tag in ("rect", "circle", "ellipse", "line") else 0


def _scan_svg(data: bytes, source: str) -> list[tuple[list[int], int | None, int]]:
    """Parse the XML once, cheaply: per element its children, the element a ``<use>`` refers to
    and its own segment count.  Refuses deep nesting and absurdly long numbers."""
    import re
    import xml.etree.ElementTree as ET
    from io import BytesIO

    long_number = re.compile(r"[\d.]{" + str(limits.MAX_NUMBER_CHARS + 1) + ",}")
    nodes: list[list] = []  # [children, href, segments]
    ids: dict[str, int] = {}
    stack: list[int] = []
    try:
        for event, elem in ET.iterparse(BytesIO(data), events=("start", "end")):
            if event == "end":
                stack.pop()
                continue
            if len(stack) >= limits.MAX_SVG_NESTING:
                raise InputFormatError(f"{source}: elements are nested more than {limits.MAX_SVG_NESTING} deep; "
                                       "auxfab reads flatter drawings")
            if len(nodes) >= limits.MAX_SVG_ELEMENTS:
                raise InputFormatError(f"{source}: more than {limits.MAX_SVG_ELEMENTS} elements; simplify the "
                                       "drawing (auxfab needs one outline)")
            tag, attrib = _local(elem.tag), elem.attrib
            for key in _GEOMETRY_ATTRS:
                if long_number.search(attrib.get(key, "")):
                    raise InputFormatError(f"{source}: a <{tag}> {key}= holds an absurdly long number (over "
                                           f"{limits.MAX_NUMBER_CHARS} digits)")
            d = attrib.get("d", "").lstrip(" \t\r\n,") if tag == "path" else ""
            if d and d[0] not in "Mm":  # the SVG spec: path data begins with a moveto
                raise InputFormatError(f"{source}: a <path> d= starts with {d[:12]!r}; path data must begin "
                                       "with M (moveto)")
            href = attrib.get("href", attrib.get(_XLINK_HREF)) if tag == "use" else None
            if stack:
                nodes[stack[-1]][0].append(len(nodes))
            if "id" in attrib:
                ids.setdefault(attrib["id"], len(nodes))
            nodes.append([[], href, _own_segments(tag, attrib)])
            stack.append(len(nodes) - 1)
    except ET.ParseError as exc:
        raise InputFormatError(f"{source}: not a readable SVG (ParseError: {exc})") from None
    for node in nodes:  # "#id" -> index; external or missing references draw nothing
        href = node[1]
        node[1] = ids.get(href[1:]) if isinstance(href, str) and href.startswith("#") else None
    return [tuple(n) for n in nodes]


#: How svgelements fails on a malformed file: the XML parser's ParseError, and the errors of its value
#: parsing (a bad number, a missing attribute or reference, a degenerate transform).  Any other exception is
#: a bug and goes up as one.
_PARSE_ERRORS = (ElementTree.ParseError, ValueError, TypeError, LookupError, AttributeError, ArithmeticError,
                 RecursionError)


def _svg_budget(data: bytes, source: str) -> None:
    """Refuse an SVG whose ``<use>`` expansion is too deep, cyclic or too large, before it is built.

    Counts are those after expansion (a ``<use>`` draws a copy of what it
    refers to), computed over the element graph without expanding it.
    """
    nodes = _scan_svg(data, source)
    if not nodes:
        return
    cap = max(limits.MAX_SVG_ELEMENTS, limits.MAX_SVG_SEGMENTS) + 1
    done: dict[int, tuple[int, int, int]] = {}  # index -> (elements, segments, use depth)
    active: set[int] = set()
    stack = [0]
    while stack:  # iterative post-order: a chain of <use> must not exhaust Python's stack
        i = stack[-1]
        children, ref, own = nodes[i]
        deps = children + ([ref] if ref is not None else [])
        todo = [d for d in deps if d not in done]
        if todo:
            if i in active:
                raise InputFormatError(f"{source}: a <use> refers to an element that contains it; remove the loop")
            active.add(i)
            for d in todo:
                if d in active:
                    raise InputFormatError(f"{source}: a <use> refers to an element that contains it; remove the "
                                           "loop")
            stack.extend(todo)
            continue
        stack.pop()
        active.discard(i)
        elems = min(cap, 1 + sum(done[c][0] for c in deps))
        segs = min(cap, own + sum(done[c][1] for c in deps))
        depth = max([done[c][2] for c in children] + ([done[ref][2] + 1] if ref is not None else [0]))
        done[i] = (elems, segs, depth)
    elems, segs, depth = done[0]
    if depth > limits.MAX_USE_DEPTH:
        raise InputFormatError(f"{source}: <use> elements nest {depth} deep (at most {limits.MAX_USE_DEPTH}); "
                               "flatten the drawing")
    if elems > limits.MAX_SVG_ELEMENTS:
        raise InputFormatError(f"{source}: the drawing expands to over {limits.MAX_SVG_ELEMENTS} elements (with "
                               "<use> copies); simplify it")
    if segs > limits.MAX_SVG_SEGMENTS:
        raise InputFormatError(f"{source}: the drawing has over {limits.MAX_SVG_SEGMENTS} path segments and "
                               "vertices (with <use> copies); simplify it")


def _overflow(source: str, tag: str, detail: str = "") -> InputFormatError:
    from ..model import MAX_COORDINATE

    what = "the drawing's geometry" if tag == "svg" else f"the <{tag}> element's geometry"
    return InputFormatError(f"{source}: {what} overflows{detail} (coordinates beyond "
                            f"{MAX_COORDINATE:g} after its arcs and transforms); rescale the drawing")


def _flatten_subpath(sub, tolerance: float, max_per_curve: int = 2000) -> tuple[np.ndarray, bool]:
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
        except (ArithmeticError, ValueError):  # a degenerate arc: sampled at the minimum
            length = 0.0
        if not np.isfinite(length):
            length = 0.0
        n = int(np.clip(np.ceil(length / max(tolerance, 1e-12)), 2, max(2, max_per_curve)))
        xy = np.asarray(seg.npoint(np.linspace(0.0, 1.0, n + 1)), float)[1:]
        pts.append(xy)
    if not pts:
        return np.zeros((0, 2)), False
    p = np.vstack(pts)
    if len(p) >= 3 and np.allclose(p[0], p[-1], atol=1e-9 * max(1.0, float(np.ptp(p)))):
        closed = True
    return p, closed


def _svg_paths(svg, source: str) -> tuple[list, list]:
    """``(subpaths, bboxes)``: each subpath with its tag and whether its element is always closed."""
    import svgelements as se

    subpaths: list[tuple] = []
    geo: list = []
    for e in svg.elements():
        if not isinstance(e, se.Shape) or isinstance(e, se.SVG):
            continue
        tag = type(e).__name__.lower().replace("simpleline", "line")
        try:
            p = se.Path(e)
            p.reify()
            bbox = p.bbox()
        except (ArithmeticError, ValueError) as exc:  # math range/domain errors of huge arcs and matrices
            raise _overflow(source, tag, f" ({type(exc).__name__})") from None
        if bbox is None:
            continue  # draws nothing
        if not np.all(np.isfinite(bbox)):
            raise _overflow(source, tag)
        geo.append(bbox)
        always = isinstance(e, (se.Rect, se.Circle, se.Ellipse, se.Polygon))
        subpaths.extend((sub, tag, always) for sub in p.as_subpaths())
    return subpaths, geo


def _join_chains(chains: list[np.ndarray], tol: float) -> list[np.ndarray]:
    """Closed loops made of open polylines whose ends meet (within ``tol``).

    Only components in which every junction joins exactly two ends form a
    loop; branching or open chains are left out.
    """
    from scipy.spatial import cKDTree

    chains = [c for c in chains if len(c) >= 2]
    if not chains:
        return []
    ends = np.array([c[i] for c in chains for i in (0, -1)])
    parent = list(range(len(ends)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j in cKDTree(ends).query_pairs(tol):
        parent[root(i)] = root(j)
    node = [root(i) for i in range(len(ends))]
    at: dict[int, list[int]] = {}
    for k, nd in enumerate(node):
        at.setdefault(nd, []).append(k)
    used = np.zeros(len(chains), bool)
    loops = []
    for start in range(len(chains)):
        if used[start]:
            continue
        parts, k, ok = [], 2 * start, True  # walk from the chain's first end to its last, then on
        while True:
            c = k // 2
            if used[c]:
                ok = c == start and k == 2 * start
                break
            used[c] = True
            parts.append(chains[c] if k % 2 == 0 else chains[c][::-1])
            out = k ^ 1  # the chain's other end
            nxt = [m for m in at[node[out]] if m != out]
            if len(at[node[out]]) != 2 or len(nxt) != 1:
                ok = False
                break
            k = nxt[0]
        if ok and len(parts) >= 1:
            loop = np.vstack([q[:-1] for q in parts])
            if len(loop) >= 3:
                loops.append(loop)
    return loops


def _extent(p: np.ndarray) -> float:
    return float(np.ptp(p, axis=0).max()) if len(p) else 0.0


def _pick_outline(closed: list[np.ndarray], chains: list[np.ndarray], size: float, source: str) -> np.ndarray:
    """The drawing's outline: the largest closed shape or joined loop that is not marker-sized."""
    loops = _join_chains(chains, JOIN_TOLERANCE * size)
    cands = closed + loops
    big = [c for c in cands if _extent(c) >= MARKER_FRACTION * size]
    if big:
        return largest_contour(big, source, "no closed shape found")
    if cands:
        raise InputFormatError(
            f"{source}: no outline found: only {len(cands)} marker-sized shape(s), at most "
            f"{max(_extent(c) for c in cands):.3g} across in a drawing {size:.3g} across; draw the outline as a "
            "closed path, polygon or <line>/<polyline> segments whose ends meet")
    if chains:
        raise InputFormatError(f"{source}: no closed shape found: the {len(chains)} open line(s) and path(s) do not "
                               "join into a closed loop; make their ends meet or close the path (Z)")
    raise InputFormatError(f"{source}: no closed shape found; the SVG needs a closed path (ending in Z), polygon, "
                           "rect, circle or ellipse")


def read_svg(path: str | os.PathLike, tolerance: float | None = None) -> np.ndarray:
    """The outline of an SVG drawing.

    The outline is the largest closed element, or loop of ``<line>``,
    ``<polyline>`` and open path segments whose ends meet, that is at least
    :data:`MARKER_FRACTION` of the drawing across: vertex markers (small
    circles) are never taken.  Size caps (:mod:`auxfab.io.limits`) are
    checked on the XML before the drawing is built.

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
        Not an SVG, too large, geometry that overflows, or no plausible outline.
    """
    from io import BytesIO

    import svgelements as se

    from ..model import MAX_COORDINATE

    source = str(path)
    data = limits.read_bytes(path, source)
    if not data.strip():
        raise InputFormatError(f"{source}: the file is empty")
    _svg_budget(data, source)
    try:
        svg = se.SVG.parse(BytesIO(data), reify=True)
    except _PARSE_ERRORS as exc:
        raise InputFormatError(f"{source}: not a readable SVG ({type(exc).__name__}: {exc})") from None
    if not isinstance(svg, se.SVG):  # no <svg> root in the SVG namespace (an HTML page, a typo in xmlns)
        raise InputFormatError(f"{source}: not an SVG drawing: no <svg> root element in the SVG namespace "
                               "(xmlns=\"http://www.w3.org/2000/svg\")")
    with np.errstate(all="ignore"):  # svgelements computes inf/nan quietly: refused below, with no warning line
        subpaths, geo = _svg_paths(svg, source)
    if geo:
        g = np.array(geo, float)
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused just below
            size = max(g[:, 2].max() - g[:, 0].min(), g[:, 3].max() - g[:, 1].min(), 1e-9)
    else:
        size = 1.0
    if not np.isfinite(size) or size > MAX_COORDINATE:
        raise _overflow(source, "svg")
    tol = tolerance if tolerance is not None else size / 400.0
    per_curve = limits.MAX_FLATTEN_POINTS // max(1, sum(len(sub) for sub, _, _ in subpaths))
    closed_pts, chains = [], []
    for sub, tag, always_closed in subpaths:
        try:
            with np.errstate(all="ignore"):
                pts, closed = _flatten_subpath(sub, tol, min(2000, per_curve))
        except (ArithmeticError, ValueError) as exc:
            raise _overflow(source, tag, f" ({type(exc).__name__})") from None
        if len(pts) and not (np.isfinite(pts).all() and np.abs(pts).max() <= MAX_COORDINATE):
            raise _overflow(source, tag)
        pts = pts * np.array([1.0, -1.0])  # SVG y runs down
        if (closed or always_closed) and len(pts) >= 3:
            closed_pts.append(pts)
        elif len(pts) >= 2:
            chains.append(pts)
    return _pick_outline(closed_pts, chains, size, source)



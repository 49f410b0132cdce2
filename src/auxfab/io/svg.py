"""SVG drawings to their figures: one silhouette, or a pair, with the anchors marked on them.

``path`` (lines, arcs, Béziers flattened to a tolerance), ``polygon``,
``polyline`` (closed when its ends meet), ``rect``, ``circle``, ``ellipse``;
transforms applied.  ``<line>``, ``<polyline>`` and open path segments whose
ends meet are joined into loops; shapes under :data:`MARKER_FRACTION` of the
drawing are markers, never an outline, and a marker on an outline is one of
its anchors.  Outlines of at least :data:`FIGURE_FRACTION` of the largest's
area that overlap no larger one are the figures (:func:`read_svg_figures`);
a drawing of more than two is refused unless the figures are picked, so that
none is dropped unseen.  The caps of
:mod:`auxfab.io.limits` (file size and kind, SVG elements, ``<use>`` depth
and segments) are checked before decoding.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import NoReturn
from xml.etree import ElementTree

import numpy as np

from ..core.errors import InputFormatError
from . import limits

__all__ = ["read_svg", "read_svg_figures", "SvgFigure", "pick_figures", "describe_figures", "MARKER_FRACTION",
           "FIGURE_FRACTION", "OVERLAP", "JOIN_TOLERANCE"]


#: A closed shape less than this fraction of the drawing across is a marker (a dot on a vertex),
#: never the outline.
MARKER_FRACTION = 0.1
#: An outline is a figure when its area is at least this fraction of the largest outline's (a figure a
#: quarter as wide as the largest is one; specks, eyes and other details are not).
FIGURE_FRACTION = 0.05
#: An outline that shares more than this fraction of its area with a larger figure is part of it (a hole,
#: a detail drawn inside, a copy drawn over it, overlapping parts of one silhouette).
OVERLAP = 0.01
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
    from ..core.model import MAX_COORDINATE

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


def _join_chains(chains: list[np.ndarray], tol: float) -> list[tuple[int, np.ndarray]]:
    """Closed loops made of open polylines whose ends meet (within ``tol``), each with the index of its
    first chain in ``chains`` (its place in document order).

    Only components in which every junction joins exactly two ends form a
    loop; branching or open chains are left out.
    """
    from scipy.spatial import cKDTree

    keep = [i for i, c in enumerate(chains) if len(c) >= 2]
    chains = [chains[i] for i in keep]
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
                loops.append((keep[start], loop))  # start is the loop's first chain in document order
    return loops


def _extent(p: np.ndarray) -> float:
    return float(np.ptp(p, axis=0).max()) if len(p) else 0.0


@dataclass(frozen=True, eq=False)
class SvgFigure:
    """One figure of an SVG drawing (see :func:`read_svg_figures`).

    Attributes
    ----------
    contour : (K, 2) float
        The outline, CCW, ``y`` up, first point not repeated.
    markers : (M, 2) float
        Centres of the marker dots that sit on the outline, in document order
        (the authors' export draws one ``<circle>`` on each anchor).
    number : int
        The outline's place among the drawing's figures in document order (1 first), as
        ``--pick`` counts them.
    """

    contour: np.ndarray
    markers: np.ndarray
    number: int

    def __post_init__(self) -> None:
        for name in ("contour", "markers"):
            a = np.array(getattr(self, name), float).reshape(-1, 2)
            a.setflags(write=False)
            object.__setattr__(self, name, a)


def _figure_outlines(big: list[tuple[int, np.ndarray]], source: str) -> list[tuple[int, np.ndarray]]:
    """The figure-sized outlines of ``big`` (``(document index, closed polyline)``), in document order.

    An outline is a figure when its area is at least :data:`FIGURE_FRACTION` of the largest's and it does
    not overlap a larger figure (a hole, a detail drawn inside, a copy drawn over it, overlapping parts
    of one silhouette: the larger outline stands for them, as before).
    """
    import shapely
    from shapely.strtree import STRtree

    from ..core.geometry import signed_area
    from .contour import clean_contour

    areas = np.array([abs(signed_area(p)) if len(p) >= 3 else 0.0 for _, p in big])
    if not len(areas) or areas.max() <= 0.0:
        raise InputFormatError(f"{source}: no closed shape found; the SVG needs a closed path (ending in Z), "
                               "polygon, rect, circle or ellipse")
    ranked = [int(i) for i in np.argsort(-areas, kind="stable") if areas[i] >= FIGURE_FRACTION * areas.max()]
    contours = [clean_contour(big[i][1], source) for i in ranked]
    polygons = [shapely.Polygon(c) for c in contours]
    tree = STRtree(polygons)
    kept: list[int] = []  # positions in ranked, largest first
    for k, poly in enumerate(polygons):
        near = [int(j) for j in tree.query(poly) if j < k and int(j) in kept]
        if not any(poly.intersection(polygons[j]).area > OVERLAP * poly.area for j in near):
            kept.append(k)
    return sorted((big[ranked[k]][0], contours[k]) for k in kept)


def _markers_on(contour: np.ndarray, markers: list[tuple[int, np.ndarray]], tol: float) -> np.ndarray:
    """``(M, 2)``: the centres of ``markers`` (document order) that sit on ``contour``'s outline."""
    import shapely

    ring = shapely.LinearRing(contour)
    on = []
    for _, m in markers:
        centre = 0.5 * (m.min(axis=0) + m.max(axis=0))
        if ring.distance(shapely.Point(centre)) <= max(0.5 * _extent(m), tol):
            on.append(centre)
    return np.array(on, float).reshape(-1, 2)


def _figures(closed: list[tuple[int, np.ndarray]], chains: list[tuple[int, np.ndarray]], size: float,
             source: str) -> list[SvgFigure]:
    """The drawing's figures in document order, with the markers on each (see :func:`read_svg_figures`)."""
    order = [i for i, _ in chains]
    loops = [(order[i], loop) for i, loop in _join_chains([c for _, c in chains], JOIN_TOLERANCE * size)]
    cands = sorted(closed + loops, key=lambda c: c[0])
    big = [c for c in cands if _extent(c[1]) >= MARKER_FRACTION * size]
    if not big:
        _no_outline(cands, chains, size, source)
    markers = [c for c in cands if _extent(c[1]) < MARKER_FRACTION * size]
    outlines = _figure_outlines(big, source)
    return [SvgFigure(c, _markers_on(c, markers, JOIN_TOLERANCE * size), k + 1) for k, (_, c) in enumerate(outlines)]


def _no_outline(cands: list, chains: list, size: float, source: str) -> NoReturn:
    """Refuse a drawing without a figure-sized outline, saying what it holds instead."""
    if cands:
        raise InputFormatError(
            f"{source}: no outline found: only {len(cands)} marker-sized shape(s), at most "
            f"{max(_extent(c) for _, c in cands):.3g} across in a drawing {size:.3g} across; draw the outline as "
            "a closed path, polygon or <line>/<polyline> segments whose ends meet")
    if chains:
        raise InputFormatError(f"{source}: no closed shape found: the {len(chains)} open line(s) and path(s) do not "
                               "join into a closed loop; make their ends meet or close the path (Z)")
    raise InputFormatError(f"{source}: no closed shape found; the SVG needs a closed path (ending in Z), polygon, "
                           "rect, circle or ellipse")


def describe_figures(figures: list[SvgFigure] | tuple[SvgFigure, ...]) -> str:
    """``1 (120 across at 60, -60), 2 (...)``: the figures as an error message lists them."""
    out = []
    for f in figures:
        lo, hi = f.contour.min(axis=0), f.contour.max(axis=0)
        mid = 0.5 * (lo + hi)
        out.append(f"{f.number} ({float(np.max(hi - lo)):.3g} across at {mid[0]:.4g}, {-mid[1]:.4g})")
    return ", ".join(out)


def pick_figures(figures: list[SvgFigure], pick: tuple[int, ...] | None, source: str) -> tuple[SvgFigure, ...]:
    """The one or two figures a drawing gives: all of them, or those ``pick`` names (1-based, document order).

    Raises
    ------
    InputFormatError
        More than two figures and no ``pick``; a ``pick`` that names a figure the drawing lacks, names one
        twice, or names more than two.
    """
    if pick is None:
        if len(figures) > 2:
            raise InputFormatError(
                f"{source}: the drawing holds {len(figures)} figures (outlines of at least "
                f"{FIGURE_FRACTION:.0%} of the largest's area): {describe_figures(figures)}; auxfab reads one "
                "figure or a pair (S1, S2); choose them with --pick, e.g. --pick 1,2 (document order), or save "
                "one file per figure")
        return tuple(figures)
    picked = tuple(int(k) for k in pick)
    if not 1 <= len(picked) <= 2 or len(set(picked)) != len(picked):
        raise InputFormatError(f"{source}: --pick {','.join(map(str, picked))} must name one figure or two "
                               "different ones (S1, S2), e.g. --pick 1,3")
    bad = [k for k in picked if not 1 <= k <= len(figures)]
    if bad:
        raise InputFormatError(f"{source}: --pick {bad[0]}: the drawing holds {len(figures)} figure(s) "
                               f"({describe_figures(figures)}); pick among 1..{len(figures)}")
    return tuple(figures[k - 1] for k in picked)


def _parsed(path: str | os.PathLike, tolerance: float | None) -> tuple[list, list, float, str]:
    """``(closed, chains, size, source)``: the drawing's closed polylines and open ones, each with its
    place in document order, and the drawing's size.  Size caps are checked on the XML first."""
    from io import BytesIO

    import svgelements as se

    from ..core.model import MAX_COORDINATE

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
    for order, (sub, tag, always_closed) in enumerate(subpaths):
        try:
            with np.errstate(all="ignore"):
                pts, closed = _flatten_subpath(sub, tol, min(2000, per_curve))
        except (ArithmeticError, ValueError) as exc:
            raise _overflow(source, tag, f" ({type(exc).__name__})") from None
        if len(pts) and not (np.isfinite(pts).all() and np.abs(pts).max() <= MAX_COORDINATE):
            raise _overflow(source, tag)
        pts = pts * np.array([1.0, -1.0])  # SVG y runs down
        if (closed or always_closed) and len(pts) >= 3:
            closed_pts.append((order, pts))
        elif len(pts) >= 2:
            chains.append((order, pts))
    return closed_pts, chains, float(size), source


def read_svg_figures(path: str | os.PathLike, tolerance: float | None = None,
                     pick: tuple[int, ...] | None = None) -> tuple[SvgFigure, ...]:
    """The figures of an SVG drawing, in document order, with the marker dots on each.

    An *outline* is a closed element, or a loop of ``<line>``, ``<polyline>``
    and open path segments whose ends meet (within :data:`JOIN_TOLERANCE` of
    the drawing), that is at least :data:`MARKER_FRACTION` of the drawing
    across; smaller closed shapes are *markers*.  An outline is a *figure*
    when its area is at least :data:`FIGURE_FRACTION` of the largest
    outline's and it does not overlap a larger figure (holes, details drawn
    inside, copies drawn over it count as part of the larger one).  The
    markers whose centre lies on a figure's outline are its anchors (the
    paper authors' export draws a ``<circle>`` on each).  Size caps
    (:mod:`auxfab.io.limits`) are checked on the XML before the drawing is
    built.

    Parameters
    ----------
    path : str or path
    tolerance : float, optional
        Curve flattening step in drawing units (default: 1/400 of the
        drawing's size).
    pick : tuple of int, optional
        The figures to keep (one or two, numbered from 1 in document order);
        needed when the drawing holds more than two.

    Returns
    -------
    tuple of 1 or 2 SvgFigure

    Raises
    ------
    InputFormatError
        Not an SVG, too large, geometry that overflows, no plausible outline,
        more than two figures without ``pick``, or a ``pick`` the drawing
        cannot satisfy.
    """
    closed, chains, size, source = _parsed(path, tolerance)
    return pick_figures(_figures(closed, chains, size, source), pick, source)


def read_svg(path: str | os.PathLike, tolerance: float | None = None) -> np.ndarray:
    """The outline of an SVG drawing of one figure (see :func:`read_svg_figures`).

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
        As :func:`read_svg_figures`, and a drawing of two figures (a pair, which
        :func:`auxfab.io.read_outlines` reads).
    """
    figures = read_svg_figures(path, tolerance)
    if len(figures) != 1:
        raise InputFormatError(f"{path}: the drawing holds {len(figures)} figures ({describe_figures(figures)}), "
                               "here one is wanted; choose it with --pick, e.g. --pick 1, or save one file per "
                               "figure")
    return figures[0].contour

"""Wall thickness of printed solids: the thinnest wall over horizontal and vertical sections.

A wall is measured on a section (a ``manifold3d.CrossSection`` from
:func:`auxfab.fab.solids.section`) as the largest width ``r`` whose erosion by
``r / 2`` keeps the section's pieces and holes (:func:`section_wall`).
:func:`part_wall` takes the thinnest over a solid's horizontal sections,
:func:`vertical_wall` over vertical planes through given points (a floor under
a relief is seen only there), and a :class:`WallMemo` shares the measurements
of alike pieces between the solids of one build.  The sections and their
erosion come from the manifold3d adapter, :mod:`auxfab.fab.solids`.

>>> from auxfab.fab.solids import box
>>> width, z = part_wall(box((0, 0, 0), (10, 1.5, 2)))  # a lower bound within the bisection's 0.005 mm
>>> round(width, 2), z
(1.49, 0.001)
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..core.geometry import ring_area
from .solids import bounds, cylinder, erode, mesh_arrays, section, to_affine3x4

__all__ = ["section_topology", "section_wall", "WallMemo", "part_wall", "vertical_wall"]


def section_topology(cs, min_area: float = 0.01) -> tuple[int, int]:
    """``(pieces, holes)`` of a CrossSection, ignoring pieces and holes under ``min_area`` mm².

    Such pieces and holes are numerical dust: offsets in manifold3d 4.x can
    leave zero-area slivers that 3.x did not, and they are not material.
    """
    pieces = holes = 0
    for c in cs.decompose():
        if c.area() < min_area:
            continue
        pieces += 1
        areas = sorted((ring_area(r) for r in c.to_polygons()), reverse=True)
        holes += sum(a >= min_area for a in areas[1:])
    return pieces, holes


def section_wall(cs, *, cap: float = 5.0, tol: float = 0.005, min_area: float = 0.01,
                 step: float | None = None) -> float:
    """Wall width (mm) of a cross section: the largest ``r`` whose erosion by ``r / 2`` keeps its topology.

    Parameters
    ----------
    cs : manifold3d.CrossSection
    cap : float
        Widths above ``cap`` are reported as ``cap``.
    tol : float
        Bisection tolerance (mm); the result is a lower bound within ``tol``.
    min_area : float
        Pieces smaller than this (mm²) are numerical dust, not material.
    step : float, optional
        Scan the widths in steps of ``step`` for the first change before
        bisecting: slower, and right where a plain bisection is fooled
        because the topology changes and then comes back.

    >>> from auxfab.fab.solids import cross_section
    >>> ring = cross_section(_disc(3.0, 256)) - cross_section(_disc(2.0, 256))
    >>> round(section_wall(ring), 2)
    1.0
    """
    if cs.is_empty():
        return cap
    base = section_topology(cs, min_area)
    if step is not None:
        # the topology can come back as erosion goes on (a piece splits off, then vanishes): scan up from
        # zero for its first change, then bisect below it
        r = float(step)
        while r < cap and section_topology(erode(cs, r / 2), min_area) == base:
            r += step
        lo, hi = max(r - step, 0.0), min(r, float(cap))
        if r >= cap:
            return float(cap)
    elif section_topology(erode(cs, cap / 2), min_area) == base:
        return float(cap)
    else:
        lo, hi = 0.0, float(cap)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if section_topology(erode(cs, mid / 2), min_area) == base:
            lo = mid
        else:
            hi = mid
    return float(lo)


def _disc(radius: float, segments: int) -> np.ndarray:
    t = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    return radius * np.column_stack([np.cos(t), np.sin(t)])


class WallMemo:
    """Wall measurements shared by the solids of one build, keyed by piece (see :func:`part_wall`).

    The parts of a panel share their hinge kits: every T1 part's pins, rings
    and reliefs give the same section pieces.  Passed to :func:`part_wall`
    and :func:`vertical_wall`, a memo answers each question asked of such a
    piece (its wall, or whether it keeps its topology at a width) once for
    all the parts; the answers, and so the results, are those of measuring
    every part on its own.

    >>> memo = WallMemo()
    >>> from auxfab.fab.solids import cross_section
    >>> ring = cross_section(_disc(3.0, 256)) - cross_section(_disc(2.0, 256))
    >>> memo.wall(ring, cap=5.0), memo.wall(ring.translate((9.0, 0.0)), cap=5.0) == memo.wall(ring, cap=5.0)
    (0.99609375, True)
    >>> len(memo.walls)
    1
    """

    def __init__(self) -> None:
        self.walls: dict[tuple, float] = {}
        self.keeps: dict[tuple, bool] = {}

    def wall(self, cs, *, cap: float, step: float | None = None) -> float:
        """:func:`section_wall` of ``cs``, measured once per piece key."""
        key = (_piece_key(cs), cap, step)
        if key not in self.walls:
            self.walls[key] = section_wall(cs, cap=cap, step=step)
        return self.walls[key]

    def keeps_topology(self, cs, width: float) -> bool:
        """:func:`_keeps_topology` of ``cs`` at ``width``, computed once per piece key and width."""
        key = (_piece_key(cs), width)
        if key not in self.keeps:
            self.keeps[key] = _keeps_topology(cs, width)
        return self.keeps[key]


def _piece_key(cs) -> tuple:
    """What identifies a section piece wherever it lies: its area, vertex count and extents (1e-4 mm)."""
    lo_x, lo_y, hi_x, hi_y = cs.bounds()  # a wall does not depend on where the piece is
    return round(cs.area(), 4), cs.num_vert(), round(hi_x - lo_x, 4), round(hi_y - lo_y, 4)


def part_wall(solid, *, cap: float = 5.0, above: float | None = None,
              memo: WallMemo | None = None) -> tuple[float, float]:
    """Thinnest wall ``(width, z)`` of a solid over its horizontal sections (mm, part coordinates).

    The solid is sliced ``min(1e-3, gap / 4)`` above and below each height
    where it has vertices, so every prismatic stretch and both ends of every
    cone are seen.  Each section is measured piece by piece (the pieces of
    a section erode apart, so its wall is its thinnest piece's), and a piece
    met before (the same area, vertex count and extents, anywhere) is
    measured once: a tile's body is one piece through all the heights of a
    pin's lip, and the pins of every hinge are alike.  ``above`` skips the
    sections below that height (e.g. lettering cut into the bed face).
    ``memo`` (a :class:`WallMemo`) shares the measurements with the other
    solids of a build; the result is the same without it.
    """
    memo = memo if memo is not None else WallMemo()
    z = np.unique(np.round(mesh_arrays(solid)[0][:, 2], 4))
    if above is not None:
        z = np.concatenate([[above], z[z > above]])
    best, seen = (float(cap), float(z[0]) if len(z) else 0.0), set()
    for a, b in zip(z[:-1], z[1:]):
        if b - a < 1e-3:
            continue
        d = min(1e-3, (b - a) / 4)
        for h in (a + d, b - d):
            for piece in section(solid, float(h)).decompose():
                key = _piece_key(piece)
                if piece.area() < 0.01 or key in seen:  # dust (see section_topology), or measured
                    continue
                seen.add(key)
                # only a piece thinner than the thinnest so far can change the answer: one erosion by half
                # of that width tells; where the topology changes once as the width grows (what
                # section_wall's bisection assumes), the result is the same as measuring every section
                if best[0] < cap and memo.keeps_topology(piece, best[0]):
                    continue
                best = min(best, (memo.wall(piece, cap=cap), float(h)))
    return best


def _keeps_topology(cs, width: float, min_area: float = 0.01) -> bool:
    """True when eroding ``cs`` by ``width / 2`` keeps its pieces and holes: its wall is at least ``width``."""
    if cs.is_empty():
        return True
    return section_topology(erode(cs, width / 2), min_area) == section_topology(cs, min_area)


def _vertical_plane(point: Sequence[float], angle: float) -> np.ndarray:
    """``(4, 4)`` transform taking the vertical plane through ``point`` at ``angle`` (rad) to ``z = 0``.

    The plane's horizontal direction becomes ``x`` and the part's ``z``
    becomes ``-y`` of the section.
    """
    c, s = math.cos(angle), math.sin(angle)
    move = np.eye(4)
    move[:2, 3] = -np.asarray(point, float)[:2]
    turn = np.array([[c, s, 0, 0], [-s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], float)
    tilt = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], float)  # y -> z
    return tilt @ turn @ move


def vertical_wall(solid, points: Sequence[Sequence[float]], radius: float, *,
                  angles: Sequence[float] = (0.0, math.pi / 2), cap: float = 5.0,
                  offset: float = 1e-3, memo: WallMemo | None = None) -> tuple[float, tuple[float, float, float]]:
    """Thinnest wall ``(width, (x, y, angle))`` of a solid over vertical sections (mm, rad).

    Each section is the vertical plane through one of ``points`` (part
    coordinates, ``(P, 2)``) at each of ``angles`` about ``z``, moved by
    ``offset`` so that it does not hold a symmetry face, and kept within
    ``radius`` of the point: a plane that grazes a far, oblique face would
    show a sliver of the plane's own making.  Its wall width is
    :func:`section_wall`'s, as for the horizontal sections of
    :func:`part_wall`: a floor under a relief, for example, is seen only here.  ``memo`` shares the
    measurements with the other solids of a build, as for :func:`part_wall`.
    """
    memo = memo if memo is not None else WallMemo()
    best: tuple[float, tuple[float, float, float]] = (float(cap), (0.0, 0.0, 0.0))
    lo, hi = bounds(solid)[2] - 1.0, bounds(solid)[5] + 1.0
    for q in points:
        near = solid ^ cylinder(radius, lo, hi, center=q, segments=96)
        for a in angles:
            m = _vertical_plane(q, a)
            cs = section(near.transform(to_affine3x4(m)), float(offset))
            best = min(best, (memo.wall(cs, cap=cap, step=0.1), (float(q[0]), float(q[1]), float(a))))
    return best


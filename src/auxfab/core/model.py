"""Frozen value types: :class:`Shape`, :class:`Frame`, :class:`Tessellation`.

Conventions (``shared/CONVENTIONS.md``): a shape is a simple CCW polygon with
four anchors in CCW cyclic order; ``anchors[k]`` is frame corner ``P_k``; edge
``k`` runs CCW from ``P_k`` to ``P_{k+1}``, both ends included.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import InvalidShape, InvalidTessellation
from .geometry import allocate, is_simple, perimeter, resample_polyline, signed_area

__all__ = ["Shape", "Frame", "Tessellation", "FAMILIES", "ROTATIONS", "resample"]

#: Frame template families, most regular first.
FAMILIES = ("square", "rectangle", "rhombus", "parallelogram")
#: Rotation direction of T1 when deploying (T2 turns the other way).
ROTATIONS = ("ccw", "cw")
#: Largest coordinate magnitude and smallest contour size a shape may have: squares of
#: lengths (areas, least-squares fits) must neither overflow nor underflow.
MAX_COORDINATE = 1e100
MIN_EXTENT = 1e-100


def _short(value: Any) -> str:
    """``repr(value)`` for a message, a 300-digit integer as ``1e+300``."""
    text = repr(value)
    if len(text) <= 24:
        return text
    try:
        return f"{float(value):.3g}"
    except (TypeError, ValueError, OverflowError):
        return text[:21] + "..."


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Shape:
    """A closed contour with four anchors.

    Parameters
    ----------
    points : (N, 2) float
        Contour vertices, first point not repeated, ``N >= 8``.  A clockwise
        contour is reversed; the anchors keep their physical points and ``P0``
        stays ``P0`` (the corner order becomes ``P0, P3, P2, P1``).
    anchors : sequence of 4 int
        Indices of the frame corners ``P0..P3`` in cyclic order along the
        contour as given.
    name : str
        Used in messages and files.

    >>> sq = [[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]]
    >>> Shape(np.array(sq, float), (0, 2, 4, 6)).anchor_points.tolist()
    [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]]
    """

    points: np.ndarray
    anchors: tuple[int, int, int, int]
    name: str = "shape"

    def __post_init__(self) -> None:
        label = f"shape {self.name!r}"
        try:
            pts = np.asarray(self.points, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidShape(f"{label}: points are not numbers ({exc}); give N rows of x y") from None
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise InvalidShape(f"{label}: points must be an (N, 2) array of x y, got shape {pts.shape}")
        if not np.all(np.isfinite(pts)):
            bad = int(np.flatnonzero(~np.isfinite(pts).all(axis=1))[0])
            raise InvalidShape(f"{label}: point {bad} has a non-finite coordinate (NaN or inf); fix or remove it")
        # areas and squared distances must stay finite and non-zero in floating point
        big = float(np.abs(pts).max()) if pts.size else 0.0
        extent = float(np.ptp(pts, axis=0).max()) if pts.size else 0.0
        if big > MAX_COORDINATE:
            raise InvalidShape(f"{label}: coordinates up to {big:.3g} are too large (auxfab computes with "
                               f"|x|, |y| <= {MAX_COORDINATE:g}); rescale the coordinates")
        if 0.0 < extent < MIN_EXTENT:
            raise InvalidShape(f"{label}: the contour is only {extent:.3g} across (auxfab needs at least "
                               f"{MIN_EXTENT:g}); rescale the coordinates")
        n = len(pts)
        if n < 8:
            raise InvalidShape(f"{label}: {n} points is too few; a shape needs at least 8 (two per edge)")
        try:
            anchors: tuple = tuple(self.anchors)
        except TypeError:
            raise InvalidShape(f"{label}: anchors must be a list of 4 indices") from None
        if len(anchors) != 4:
            raise InvalidShape(f"{label}: {len(anchors)} anchors given; exactly 4 are needed "
                               "(the frame corners P0..P3)")
        ints = []
        for a in anchors:
            try:
                ok = not isinstance(a, (bool, np.bool_)) and float(a).is_integer()
            except (TypeError, ValueError, OverflowError):
                ok = False
            if not ok:
                raise InvalidShape(f"{label}: anchor {_short(a)} is not an integer point index")
            ints.append(int(a))
        for a in ints:
            if not 0 <= a < n:
                raise InvalidShape(f"{label}: anchor {_short(a)} is out of range; indices run from 0 to {n - 1}")
        if len(set(ints)) != 4:
            raise InvalidShape(f"{label}: repeated anchor in {ints}; the four anchors must be different points")
        d = np.diff(np.vstack([pts, pts[:1]]), axis=0)
        dup = np.flatnonzero(np.all(d == 0.0, axis=1))
        if len(dup):
            i = int(dup[0])
            raise InvalidShape(f"{label}: points {i} and {(i + 1) % n} are the same; "
                               "remove duplicate consecutive points")
        area = signed_area(pts)
        scale = max(float(np.ptp(pts, axis=0).max()), 1e-300)
        if abs(area) <= 1e-12 * scale * scale:
            # a figure-eight has zero signed area too: call it what it is
            spread = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
            if spread[-1] > 1e-9 * scale and not is_simple(pts):
                raise InvalidShape(f"{label}: the contour intersects itself; give a simple (non-crossing) outline")
            raise InvalidShape(f"{label}: the contour has zero area; give a closed outline, not a line")
        steps = [(ints[(k + 1) % 4] - ints[k]) % n for k in range(4)]
        if sum(steps) != n:
            raise InvalidShape(
                f"{label}: anchors {ints} are not in cyclic order along the contour; list them as P0, P1, P2, P3 "
                "in the order the contour passes them"
            )
        if not is_simple(pts):
            raise InvalidShape(f"{label}: the contour intersects itself; give a simple (non-crossing) outline")
        if area < 0:
            pts = pts[::-1]
            ints = [n - 1 - ints[0], n - 1 - ints[3], n - 1 - ints[2], n - 1 - ints[1]]
        object.__setattr__(self, "points", _readonly(pts))
        object.__setattr__(self, "anchors", tuple(ints))

    # -- derived quantities -------------------------------------------------
    @property
    def n(self) -> int:
        """Number of contour points."""
        return len(self.points)

    @property
    def anchor_points(self) -> np.ndarray:
        """``(4, 2)`` frame corners ``P0..P3``."""
        return self.points[list(self.anchors)]

    @property
    def area(self) -> float:
        """Enclosed area (positive)."""
        return signed_area(self.points)

    def edge_indices(self, k: int) -> np.ndarray:
        """Point indices of edge ``k`` from ``P_k`` to ``P_{k+1}``, both included."""
        a, b = self.anchors[k % 4], self.anchors[(k + 1) % 4]
        return np.arange(a, a + (b - a) % self.n + 1) % self.n

    def edge(self, k: int) -> np.ndarray:
        """``(M, 2)`` points of edge ``k`` (CCW, both anchors included)."""
        return self.points[self.edge_indices(k)]

    def edges(self) -> list[np.ndarray]:
        """The four edges, see :meth:`edge`."""
        return [self.edge(k) for k in range(4)]

    @property
    def frame_perimeter(self) -> float:
        """Perimeter of the anchor frame ``P0 P1 P2 P3``."""
        return perimeter(self.anchor_points)

    # -- new values ---------------------------------------------------------
    def with_points(self, points: np.ndarray, name: str | None = None) -> Shape:
        """Same anchors and name, new coordinates ``(N, 2)``."""
        return Shape(points, self.anchors, self.name if name is None else name)

    def renamed(self, name: str) -> Shape:
        return Shape(self.points, self.anchors, name)

    def transformed(self, matrix: np.ndarray, offset: ArrayLike = (0.0, 0.0)) -> Shape:
        """Apply ``x -> matrix @ x + offset``; ``matrix`` is ``(2, 2)``, a reflection reverses orientation."""
        pts = self.points @ np.asarray(matrix, float).T + np.asarray(offset, float)
        return Shape(pts, self.anchors, self.name)

    @classmethod
    def from_edges(cls, edges: list[np.ndarray], name: str = "shape") -> Shape:
        """Build a shape from four edges ``(M_k, 2)`` that meet end to start."""
        if len(edges) != 4:
            raise InvalidShape(f"{name}: {len(edges)} edges given; a shape has exactly 4")
        parts, starts, i = [], [], 0
        for e in edges:
            e = np.asarray(e, float)
            starts.append(i)
            parts.append(e[:-1])
            i += len(e) - 1
        return cls(np.vstack(parts), (starts[0], starts[1], starts[2], starts[3]), name)

    def isclose(self, other: Shape, atol: float = 1e-9) -> bool:
        """Same anchors and points within ``atol``."""
        return (
            isinstance(other, Shape)
            and self.anchors == other.anchors
            and self.points.shape == other.points.shape
            and bool(np.allclose(self.points, other.points, rtol=0.0, atol=atol))
        )

    def __repr__(self) -> str:
        return f"Shape(name={self.name!r}, n={self.n}, anchors={self.anchors})"


@dataclass(frozen=True, eq=False)
class Frame:
    """An anchor frame template: family and the vectors ``u = P1 - P0``, ``v = P3 - P0``."""

    family: str
    u: np.ndarray
    v: np.ndarray

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise InvalidTessellation(f"frame family {self.family!r} is unknown; use one of {', '.join(FAMILIES)}")
        u, v = np.asarray(self.u, float), np.asarray(self.v, float)
        if u.shape != (2,) or v.shape != (2,) or not (np.isfinite(u).all() and np.isfinite(v).all()):
            raise InvalidTessellation("frame u and v must be two finite [x, y] vectors")
        if abs(u[0] * v[1] - u[1] * v[0]) <= 1e-12 * max(np.dot(u, u), np.dot(v, v), 1e-300):
            raise InvalidTessellation("frame u and v are parallel; the anchor frame is degenerate")
        object.__setattr__(self, "u", _readonly(u))
        object.__setattr__(self, "v", _readonly(v))

    def isclose(self, other: Frame, atol: float = 1e-9) -> bool:
        return (
            self.family == other.family
            and np.allclose(self.u, other.u, rtol=0, atol=atol)
            and np.allclose(self.v, other.v, rtol=0, atol=atol)
        )


@dataclass(frozen=True, eq=False)
class Tessellation:
    """Two shapes that tile the plane as a checkerboard (T1 at even cells).

    Parameters
    ----------
    t1, t2 : Shape
        The two tiles (S1/S2 before optimization, T1/T2 after).
    rotation : {"ccw", "cw"}
        Direction in which T1 turns when deploying; T2 turns the other way.
    frame : Frame or None
        The template frame, when known (after optimization).
    metadata : mapping
        Free-form data carried along (e.g. the optimize report, units).
    units : str
        Units of the coordinates (``"px"`` for drawings, ``"mm"`` after scaling).
    """

    t1: Shape
    t2: Shape
    rotation: str = "ccw"
    frame: Frame | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)
    units: str = "px"

    def __post_init__(self) -> None:
        if not isinstance(self.t1, Shape) or not isinstance(self.t2, Shape):
            raise InvalidTessellation("a tessellation needs two Shape values")
        if self.rotation not in ROTATIONS:
            raise InvalidTessellation(f"rotation {self.rotation!r} is unknown; use 'ccw' or 'cw'")
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    def __reduce__(self):
        # a mappingproxy does not pickle: the metadata travels as a dict, and __post_init__ freezes it again
        # (worker processes of a build receive the tessellation this way)
        return (type(self), (self.t1, self.t2, self.rotation, self.frame, dict(self.metadata), self.units))

    @property
    def shapes(self) -> tuple[Shape, Shape]:
        return (self.t1, self.t2)

    @property
    def u(self) -> np.ndarray:
        """``(2,)`` frame vector ``P1 - P0`` of T1 (or of the template frame)."""
        if self.frame is not None:
            return self.frame.u
        p = self.t1.anchor_points
        return p[1] - p[0]

    @property
    def v(self) -> np.ndarray:
        """``(2,)`` frame vector ``P3 - P0`` of T1 (or of the template frame)."""
        if self.frame is not None:
            return self.frame.v
        p = self.t1.anchor_points
        return p[3] - p[0]

    def replace(self, **changes: Any) -> Tessellation:
        """A copy with some fields changed."""
        kw: dict[str, Any] = dict(t1=self.t1, t2=self.t2, rotation=self.rotation, frame=self.frame,
                                  metadata=dict(self.metadata), units=self.units)
        kw.update(changes)
        return Tessellation(**kw)

    def isclose(self, other: Tessellation, atol: float = 1e-9) -> bool:
        return (
            self.rotation == other.rotation
            and self.t1.isclose(other.t1, atol)
            and self.t2.isclose(other.t2, atol)
            and ((self.frame is None) == (other.frame is None))
            and (self.frame is None or other.frame is None or self.frame.isclose(other.frame, atol))
        )


def resample(shape: Shape, n: int = 100) -> Shape:
    """Resample ``shape`` to ``n`` points.

    Each edge is resampled by arc length with a point count in proportion to
    its length; anchors stay exactly where they are and the new ``P0`` is
    point 0.

    Parameters
    ----------
    shape : Shape
        ``N`` points, four anchors.
    n : int
        Points of the result, at least 8.

    Returns
    -------
    Shape
        ``(n, 2)`` points, same name.

    Raises
    ------
    InvalidShape
        When ``n < 8`` or when the resampled contour would self-intersect
        (narrow features need more points).
    """
    if int(n) != n or n < 8:
        raise InvalidShape(f"cannot resample shape {shape.name!r} to {n} points; use at least 8")
    edges = shape.edges()
    lengths = np.array([perimeter(e, closed=False) for e in edges])
    counts = allocate(lengths, int(n))
    parts = [resample_polyline(e, c + 1)[:-1] for e, c in zip(edges, counts)]
    pts = np.vstack(parts)
    a1, a2, a3 = (int(a) for a in np.cumsum(counts)[:-1])
    anchors = (0, a1, a2, a3)
    if not is_simple(pts):
        raise InvalidShape(
            f"shape {shape.name!r}: resampling to {n} points makes the contour cross itself; use more points (--points)"
        )
    return dataclasses.replace(shape, points=pts, anchors=anchors)

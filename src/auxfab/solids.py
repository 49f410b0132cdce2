"""Real-size solids: scaling to millimetres, extrusion and checks with manifold3d.

Every function here is pure: it takes polygons (shapely or ``(N, 2)``
arrays, in mm) and returns new :class:`manifold3d.Manifold` values or plain
arrays.  The exporters use :func:`mesh_arrays` and :func:`to_trimesh` to turn
solids into triangle meshes.

>>> import numpy as np
>>> m = extrude(np.array([[0, 0], [10, 0], [10, 5], [0, 5]], float), 2.0)
>>> round(m.volume(), 6)
100.0
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

from .errors import FabricationError, InvalidTessellation
from .model import Frame, Tessellation

__all__ = [
    "to_mm",
    "cross_section",
    "extrude",
    "cylinder",
    "revolve_profile",
    "union_all",
    "subtract_all",
    "mesh_arrays",
    "to_trimesh",
    "SolidCheck",
    "check_solid",
    "planar_to_3d",
    "to_affine3x4",
    "polygon_rings",
]


# -- units ---------------------------------------------------------------------
def to_mm(tess: Tessellation, cell_mm: float) -> Tessellation:
    """Scale a tessellation so that the frame vector ``u`` is ``cell_mm`` long.

    The scaling is about the origin; the result has ``units == "mm"`` and
    keeps the rotation, frame family and metadata (plus ``"scale"``, the
    factor applied, in mm per input unit).

    Parameters
    ----------
    tess : Tessellation
    cell_mm : float
        Physical length of ``u`` in millimetres (``> 0``).

    >>> from auxfab.tiling import dual_tessellation
    >>> from auxfab.model import Shape
    >>> sq = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]], float)
    >>> t = to_mm(dual_tessellation(Shape(sq, (0, 2, 4, 6))), 40.0)
    >>> float(np.hypot(*t.u)), t.units
    (40.0, 'mm')
    """
    cell_mm = float(cell_mm)
    if not np.isfinite(cell_mm) or cell_mm <= 0:
        raise FabricationError(f"cell size {cell_mm!r} mm must be a positive number of millimetres (e.g. --cell 40)")
    length = float(np.hypot(*np.asarray(tess.u, float)))
    if length <= 0:
        raise InvalidTessellation("frame vector u has zero length; the tessellation cannot be scaled")
    s = cell_mm / length
    frame = None if tess.frame is None else Frame(tess.frame.family, tess.frame.u * s, tess.frame.v * s)
    meta = dict(tess.metadata)
    meta["scale"] = s * float(meta.get("scale", 1.0)) if tess.units == "mm" else s
    return tess.replace(t1=tess.t1.with_points(tess.t1.points * s), t2=tess.t2.with_points(tess.t2.points * s),
                        frame=frame, metadata=meta, units="mm")


# -- 2D -> 3D --------------------------------------------------------------------
def polygon_rings(polygon: Any) -> list[np.ndarray]:
    """Closed rings ``(N, 2)`` (first point not repeated) of a polygon-like value.

    Accepts a shapely ``Polygon`` / ``MultiPolygon`` / ``GeometryCollection``,
    an ``(N, 2)`` array, or a list of such arrays.  Outer rings come out CCW
    and holes CW, as manifold3d's positive fill rule expects.
    """
    import shapely
    from shapely.geometry.polygon import orient

    if isinstance(polygon, np.ndarray) or (isinstance(polygon, (list, tuple)) and len(polygon)
                                           and np.ndim(polygon[0]) == 1):
        polygon = shapely.Polygon(np.asarray(polygon, float))
    if isinstance(polygon, (list, tuple)):
        return [r for p in polygon for r in polygon_rings(p)]
    rings: list[np.ndarray] = []
    for g in getattr(polygon, "geoms", [polygon]):
        if g.geom_type == "Polygon" and not g.is_empty:
            g = orient(g, 1.0)
            rings.append(np.asarray(g.exterior.coords, float)[:-1])
            rings.extend(np.asarray(h.coords, float)[:-1] for h in g.interiors)
        elif g.geom_type in ("MultiPolygon", "GeometryCollection"):
            rings.extend(polygon_rings(g))
    return rings


def cross_section(polygon: Any):
    """A :class:`manifold3d.CrossSection` of a polygon (mm), holes included."""
    from manifold3d import CrossSection, FillRule

    rings = polygon_rings(polygon)
    return CrossSection([np.ascontiguousarray(r, dtype=np.float64) for r in rings], FillRule.Positive)


def extrude(polygon: Any, height: float, z0: float = 0.0):
    """Extrude a polygon from ``z0`` to ``z0 + height``.

    Parameters
    ----------
    polygon : shapely geometry or (N, 2) float
    height : float
        Positive thickness in mm.

    Returns
    -------
    manifold3d.Manifold
    """
    from manifold3d import Manifold

    if not height > 0:
        raise FabricationError(f"extrusion height {height!r} mm must be positive")
    m = Manifold.extrude(cross_section(polygon), float(height))
    return m.translate((0.0, 0.0, float(z0))) if z0 else m


def cylinder(radius: float, z0: float, z1: float, center: Sequence[float] = (0.0, 0.0), segments: int = 48):
    """A vertical cylinder of ``radius`` from ``z0`` to ``z1`` about ``center`` (its polygon is inscribed)."""
    from manifold3d import Manifold

    m = Manifold.cylinder(float(z1 - z0), float(radius), float(radius), int(segments))
    return m.translate((float(center[0]), float(center[1]), float(z0)))


def revolve_profile(profile: np.ndarray, segments: int = 48):
    """Solid of revolution about the z axis of a ``(N, 2)`` profile of ``(r, z)`` points (CCW, ``r >= 0``)."""
    from manifold3d import CrossSection, FillRule, Manifold

    p = np.ascontiguousarray(profile, dtype=np.float64)
    return Manifold.revolve(CrossSection([p], FillRule.Positive), int(segments))


def union_all(solids: Iterable):
    """Union of many solids in one batch (``None`` for an empty list)."""
    from manifold3d import Manifold, OpType

    items = list(solids)
    if not items:
        return None
    return items[0] if len(items) == 1 else Manifold.batch_boolean(items, OpType.Add)


def subtract_all(solid, cutters: Iterable):
    """``solid`` minus every cutter, in one batch."""
    from manifold3d import Manifold, OpType

    items = list(cutters)
    if not items:
        return solid
    return Manifold.batch_boolean([solid, *items], OpType.Subtract)


# -- transforms ------------------------------------------------------------------
def planar_to_3d(matrix: np.ndarray) -> np.ndarray:
    """``(4, 4)`` transform of a ``(3, 3)`` planar homogeneous one (z unchanged)."""
    m = np.asarray(matrix, float)
    out = np.eye(4)
    out[:2, :2] = m[:2, :2]
    out[:2, 3] = m[:2, 2]
    return out


def to_affine3x4(matrix: np.ndarray) -> np.ndarray:
    """The ``(3, 4)`` affine part of a ``(4, 4)`` transform, as manifold3d wants."""
    return np.ascontiguousarray(np.asarray(matrix, float)[:3, :4])


# -- meshes ----------------------------------------------------------------------
def mesh_arrays(solid) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh of a solid.

    Returns
    -------
    vertices : (V, 3) float64
        Positions in mm.
    faces : (F, 3) int64
        Vertex indices, counter-clockwise seen from outside.
    """
    mesh = solid.to_mesh64()
    verts = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    faces = np.asarray(mesh.tri_verts, dtype=np.int64).reshape(-1, 3)
    return np.ascontiguousarray(verts), faces


def to_trimesh(solid, transform: np.ndarray | None = None):
    """A :class:`trimesh.Trimesh` of a solid, optionally moved by a ``(4, 4)`` transform."""
    import trimesh

    v, f = mesh_arrays(solid)
    if transform is not None:
        t = np.asarray(transform, float)
        v = v @ t[:3, :3].T + t[:3, 3]
    return trimesh.Trimesh(vertices=v, faces=f, process=False)


@dataclass(frozen=True)
class SolidCheck:
    """Result of :func:`check_solid`.

    Attributes
    ----------
    ok : bool
        Every check passed.
    status : str
        manifold3d's ``status()`` name (``"NoError"`` when valid).
    watertight : bool
        Every edge has exactly two faces with opposite orientations (trimesh).
    volume : float
        In mm³.
    genus : int
    components : int
        Connected components.
    problems : tuple of str
        Human-readable reasons when ``ok`` is false.
    """

    ok: bool
    status: str
    watertight: bool
    volume: float
    genus: int
    components: int
    problems: tuple[str, ...] = ()


def check_solid(solid, *, name: str = "part", expected_volume: float | None = None, rtol: float = 1e-6,
                components: int | None = 1) -> SolidCheck:
    """Check that a solid is printable: valid, watertight, positive and expected volume.

    Parameters
    ----------
    solid : manifold3d.Manifold
    name : str
        Used in the problem messages.
    expected_volume : float, optional
        Compared with the solid's volume within ``rtol`` (e.g. area x height
        for a plain extrusion).
    components : int or None
        Expected number of connected components (``None``: do not check).
    """
    from manifold3d import Error

    problems = []
    status = solid.status()
    status_name = getattr(status, "name", str(status))
    if status != Error.NoError:
        problems.append(f"{name}: manifold status {status_name}")
    volume = float(solid.volume())
    if not volume > 0:
        problems.append(f"{name}: volume {volume:.6g} mm^3 is not positive")
    if expected_volume is not None and abs(volume - expected_volume) > rtol * max(abs(expected_volume), 1e-12):
        problems.append(f"{name}: volume {volume:.6g} mm^3 differs from the expected {expected_volume:.6g} mm^3")
    watertight = False
    ncomp = 0
    if not solid.is_empty():
        tm = to_trimesh(solid)
        # vertices that single-precision files (STL, 3MF) would merge must not exist
        v32 = np.unique(np.asarray(tm.vertices, dtype=np.float32), axis=0)
        if len(v32) != len(tm.vertices):
            problems.append(f"{name}: {len(tm.vertices) - len(v32)} vertices coincide in single precision")
        tm.merge_vertices()
        watertight = bool(tm.is_watertight) and bool(tm.is_winding_consistent)
        ncomp = len(solid.decompose())
    if not watertight:
        problems.append(f"{name}: mesh is not watertight")
    if components is not None and ncomp != components:
        problems.append(f"{name}: {ncomp} connected components, expected {components}")
    return SolidCheck(not problems, status_name, watertight, volume, int(solid.genus()), ncomp, tuple(problems))

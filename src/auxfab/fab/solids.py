"""Real-size solids: the one adapter between auxfab and manifold3d.

No other module imports manifold3d (``tests/fab/test_solids.py`` checks it), so a
new manifold3d release is a change to this file alone.  Every function here is
pure: it takes polygons (shapely or ``(N, 2)`` arrays, in mm) or solids and
returns new :class:`manifold3d.Manifold` / ``CrossSection`` values or plain
arrays.  Solids support manifold3d's value algebra (``a + b``, ``a - b``,
``a ^ b``, ``translate``, ``transform``), which is the same in every supported
release (3.2 to 4.x); what differs between releases is wrapped here:

* the fill rule of a new ``CrossSection`` (``FillRule.Positive`` in 3.x, the
  default and the only constructor in 4.x);
* ``Manifold.compose`` (gone in 4.0): :func:`compose` joins disjoint solids by
  concatenating their meshes, which both releases accept;
* an invalid solid raises ``ManifoldError`` when evaluated in 4.x and only
  reports ``status()`` in 3.x: :func:`check_solid` handles both.

What is measured on the solids beyond their own queries lives elsewhere: the
wall thickness in :mod:`auxfab.fab.walls` (on this module's sections and
:func:`erode`), the scaling to millimetres in :mod:`auxfab.fab.units`.

>>> import numpy as np
>>> m = extrude(np.array([[0, 0], [10, 0], [10, 5], [0, 5]], float), 2.0)
>>> round(volume(m), 6), bounds(m).tolist()
(100.0, [0.0, 0.0, 0.0, 10.0, 5.0, 2.0])
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from ..core.errors import FabricationError
from ..core.geometry import ring_area

__all__ = [
    "cross_section",
    "extrude",
    "cylinder",
    "box",
    "revolve_profile",
    "union_all",
    "subtract_all",
    "compose",
    "volume",
    "surface_area",
    "bounds",
    "component_count",
    "simplify",
    "is_valid",
    "section",
    "erode",
    "footprint",
    "section_polygons",
    "mesh_arrays",
    "to_record",
    "from_record",
    "to_trimesh",
    "SolidCheck",
    "check_solid",
    "planar_to_3d",
    "to_affine3x4",
    "polygon_rings",
    "manifold_version",
]


@lru_cache(maxsize=1)
def manifold_version() -> tuple[int, ...]:
    """The installed manifold3d release as a tuple, e.g. ``(4, 0, 0)``."""
    from importlib.metadata import version

    return tuple(int(p) for p in version("manifold3d").split(".")[:3] if p.isdigit())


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


def _positive_section(rings: Sequence[np.ndarray]):
    """A CrossSection of rings under the positive fill rule (CCW adds, CW cuts)."""
    import manifold3d

    contours = [np.ascontiguousarray(r, dtype=np.float64) for r in rings]
    fill_rule = getattr(manifold3d, "FillRule", None)
    if fill_rule is None:  # 4.x: the positive rule is the constructor's only rule
        return manifold3d.CrossSection(contours)
    return manifold3d.CrossSection(contours, fill_rule.Positive)


def cross_section(polygon: Any):
    """A :class:`manifold3d.CrossSection` of a polygon (mm), holes included.

    >>> cs = cross_section(np.array([[0, 0], [4, 0], [4, 3], [0, 3]], float))
    >>> round(cs.area(), 9)
    12.0
    """
    return _positive_section(polygon_rings(polygon))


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


def box(lo: Sequence[float], hi: Sequence[float]):
    """The axis-aligned box between corners ``lo`` and ``hi`` (each ``(3,)``, mm).

    >>> bounds(box((0, 0, 1), (2, 3, 4))).tolist()
    [0.0, 0.0, 1.0, 2.0, 3.0, 4.0]
    """
    from manifold3d import Manifold

    lo_, hi_ = np.asarray(lo, float), np.asarray(hi, float)
    return Manifold.cube(tuple(map(float, hi_ - lo_)), False).translate(tuple(map(float, lo_)))


def revolve_profile(profile: np.ndarray, segments: int = 48):
    """Solid of revolution about the z axis of a ``(N, 2)`` profile of ``(r, z)`` points (CCW, ``r >= 0``)."""
    from manifold3d import Manifold

    return Manifold.revolve(_positive_section([profile]), int(segments))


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


#: The fields of a manifold3d mesh that a solid's trip between processes keeps: beside the vertices and
#: triangles, the runs and face IDs that tell later booleans which triangles came from one face
#: (manifold3d 3.x cuts a rebuilt solid without them differently).
_MESH_FIELDS = ("vert_properties", "tri_verts", "merge_from_vert", "merge_to_vert", "run_index",
                "run_original_id", "run_transform", "face_id")


def to_record(solid) -> dict[str, np.ndarray]:
    """A solid as plain arrays (they pickle; manifold3d solids do not): :func:`from_record` undoes it.

    >>> b = box((0, 0, 0), (1, 2, 3))
    >>> round(volume(from_record(to_record(b))), 9)
    6.0
    """
    mesh = solid.to_mesh64()
    return {f: np.array(getattr(mesh, f)) for f in _MESH_FIELDS}


def from_record(record: dict[str, np.ndarray]):
    """The solid of :func:`to_record`'s arrays."""
    from manifold3d import Manifold, Mesh64

    # writable C-ordered copies (manifold3d 3.x refuses read-only views); empty optional fields left out
    return Manifold(Mesh64(**{f: np.array(v, order="C") for f, v in record.items() if np.size(v)}))


def compose(solids: Sequence):
    """One solid of several that are known to be disjoint, without a boolean.

    Their meshes are concatenated (what ``Manifold.compose`` did before
    manifold3d 4.0).  Overlapping inputs give an invalid solid: only use it
    for parts that are apart.

    >>> a, b = box((0, 0, 0), (1, 1, 1)), box((2, 0, 0), (3, 1, 1))
    >>> round(volume(compose([a, b])), 9), component_count(compose([a, b]))
    (2.0, 2)
    """
    from manifold3d import Manifold, Mesh64

    items = [s for s in solids if not s.is_empty()]
    if not items:
        return Manifold()
    if len(items) == 1:
        return items[0]
    verts, tris, offset = [], [], 0
    for s in items:
        v, f = mesh_arrays(s)
        verts.append(v)
        tris.append(f + offset)
        offset += len(v)
    mesh = Mesh64(vert_properties=np.ascontiguousarray(np.concatenate(verts)),
                  tri_verts=np.ascontiguousarray(np.concatenate(tris), dtype=np.uint64))
    return Manifold(mesh)


# -- measurements ------------------------------------------------------------------
def volume(solid) -> float:
    """Volume in mm³ (``0.0`` for an empty solid)."""
    return float(solid.volume())


def surface_area(solid) -> float:
    """Surface area in mm²."""
    return float(solid.surface_area())


def bounds(solid) -> np.ndarray:
    """Axis-aligned bounds ``(6,)``: ``xmin, ymin, zmin, xmax, ymax, zmax`` (mm)."""
    return np.asarray(solid.bounding_box(), dtype=float).reshape(6)


def component_count(solid) -> int:
    """Number of connected components (shells enclosing voids count with their shell)."""
    return 0 if solid.is_empty() else len(solid.decompose())


def simplify(solid, tolerance: float):
    """Collapse edges shorter than ``tolerance`` (mm) that do not change the shape beyond it."""
    return solid.simplify(float(tolerance))


def _status_name(solid) -> str:
    status = solid.status()
    return str(getattr(status, "name", status))


def _manifold_error() -> type[Exception] | tuple[()]:
    """manifold3d's ``ManifoldError`` (4.x raises it where 3.x reported a status); ``()`` where there is none."""
    import manifold3d

    return getattr(manifold3d, "ManifoldError", ())


def is_valid(solid) -> bool:
    """True when manifold3d reports no error for the solid."""
    try:
        return _status_name(solid) == "NoError"
    except _manifold_error():  # 4.x raises where 3.x reported a status
        return False


def section(solid, z: float):
    """The horizontal cross section of a solid at height ``z`` (a CrossSection)."""
    return solid.slice(float(z))


def erode(cs, distance: float):
    """A CrossSection shrunk by ``distance`` mm with round joins (what the wall measurement erodes by)."""
    from manifold3d import JoinType

    return cs.offset(-float(distance), JoinType.Round)


def footprint(solid):
    """The solid's shadow on the xy plane as a shapely geometry, its holes filled (a superset: for pruning).

    >>> round(footprint(box((0, 0, 0), (2, 1, 1))).area, 9)
    2.0
    """
    import shapely

    rings = [np.asarray(r, float) for r in solid.project().to_polygons()]
    outer = [shapely.Polygon(r) for r in rings if len(r) >= 3 and ring_area(r) > 0]
    return shapely.union_all(outer) if outer else shapely.Polygon()


def section_polygons(solid, z: float) -> list[np.ndarray]:
    """The rings ``(N, 2)`` of the solid's horizontal section at ``z`` (outlines and holes)."""
    return [np.asarray(r, float) for r in section(solid, float(z)).to_polygons()]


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
    """Triangle mesh of a solid (or of anything with ``vertices`` and ``faces``, such as a trimesh).

    Returns
    -------
    vertices : (V, 3) float64
        Positions in mm.
    faces : (F, 3) int64
        Vertex indices, counter-clockwise seen from outside.
    """
    if not hasattr(solid, "to_mesh64"):
        return np.asarray(solid.vertices, np.float64), np.asarray(solid.faces, np.int64)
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


def _invalid(name: str, status: str) -> SolidCheck:
    return SolidCheck(False, status, False, 0.0, 0, 0, (f"{name}: manifold status {status}",))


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
    if not is_valid(solid):
        try:
            return _invalid(name, _status_name(solid))
        except _manifold_error():  # 4.x: evaluating an invalid solid raises
            return _invalid(name, "ManifoldError")
    problems = []
    vol = volume(solid)
    if not vol > 0:
        problems.append(f"{name}: volume {vol:.6g} mm^3 is not positive")
    if expected_volume is not None and abs(vol - expected_volume) > rtol * max(abs(expected_volume), 1e-12):
        problems.append(f"{name}: volume {vol:.6g} mm^3 differs from the expected {expected_volume:.6g} mm^3")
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
        ncomp = component_count(solid)
    if not watertight:
        problems.append(f"{name}: mesh is not watertight")
    if components is not None and ncomp != components:
        problems.append(f"{name}: {ncomp} connected components, expected {components}")
    return SolidCheck(not problems, "NoError", watertight, vol, int(solid.genus()), ncomp, tuple(problems))

"""What an exporter writes: parts with the transforms that place them.

A :class:`Layout` is the common input of every writer.  It is picked from a
:class:`~auxfab.fab.parts.Fabrication` (the deployed assembly, or one print
plate) or a single :class:`~auxfab.fab.parts.Part` by :func:`layout`.  Helpers
here move meshes, outlines, holes and marks into layout coordinates; they
are pure and touch no file.

Cut drawings of stacked parts
-----------------------------
Snap-ring parts are two-layer parts: at every hinge one tile's ring disc
lies under its neighbour's ring.  Their deployed footprints overlap there, so
a deployed cut drawing would cut each stacked disc twice and no laser cutter
or CNC could cut it.  When the deployed footprints of a fabrication overlap,
its layout carries :attr:`Layout.flat`: the parts laid flat as on the print
plates (each footprint whole, 5 mm apart, the plates side by side along x),
and the cut drawings (DXF, SVG) use that arrangement; the 3MF, STL and PNG
of the assembly keep the deployed one.  A maker cuts or routes each part's
full footprint once (a blank or a template of the printed part) and
assembles them as ``assembly.3mf`` shows.  Fabrications whose deployed
footprints do not overlap (a bridged sheet, flat tiles) are drawn deployed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...core.errors import ExportError
from ..parts import Fabrication, Part, Plate
from ..solids import mesh_arrays

#: Space between plates laid side by side in a flat cut drawing (mm).
PLATE_SPACING_MM = 10.0

__all__ = ["Layout", "layout", "overlapping_pairs", "PLATE_SPACING_MM", "placed_mesh", "placed_vertices",
           "placed_outline", "placed_points", "affine2d"]


@dataclass(frozen=True, eq=False)
class Layout:
    """Parts placed in one coordinate system (mm).

    Attributes
    ----------
    items : tuple of (Part, (4, 4) float)
        Each part with its part-to-layout transform.
    name : str
        ``"assembly"``, ``"plate1"``, a part name, ... (titles, 3MF metadata).
    bed : (float, float) or None
        Print bed size of a plate layout, else None.
    deployed : bool
        True when the parts sit where they are in the deployed assembly.
    flat : tuple of (Part, (4, 4) float), optional
        For a deployed layout whose footprints overlap (stacked snap-ring
        discs): the same parts laid flat without overlap, as on the print
        plates side by side.  Cut drawings use it (see the module docstring).
    """

    items: tuple[tuple[Part, np.ndarray], ...]
    name: str
    bed: tuple[float, float] | None = None
    deployed: bool = False
    flat: tuple[tuple[Part, np.ndarray], ...] | None = None

    @property
    def parts(self) -> tuple[Part, ...]:
        return tuple(p for p, _ in self.items)

    @property
    def cut_items(self) -> tuple[tuple[Part, np.ndarray], ...]:
        """What a cut drawing draws: :attr:`flat` when set, else :attr:`items`."""
        return self.items if self.flat is None else self.flat


def layout(obj: Any, *, plate: int | None = None) -> Layout:
    """The :class:`Layout` of a fabrication, a plate of it, or one part.

    Parameters
    ----------
    obj : Fabrication, Part or Layout
        A fabrication is laid out in the deployed state (each part at its
        ``placement``) unless ``plate`` is given; a part sits in its own
        coordinates.
    plate : int, optional
        Index (from 0) of a print plate of ``obj.plates``.
    """
    if isinstance(obj, Layout):
        if plate is not None:
            raise ExportError("plate= selects a plate of a Fabrication, not of a Layout")
        return obj
    if isinstance(obj, Part):
        if plate is not None:
            raise ExportError(f"plate= selects a plate of a Fabrication; {obj.name!r} is a single part")
        return Layout(((obj, np.eye(4)),), obj.name, None, False)
    if isinstance(obj, Fabrication):
        if not obj.parts:
            raise ExportError("the fabrication has no parts to export")
        if plate is None:
            items = tuple((p, _matrix(p.placement)) for p in obj.parts)
            flat = None
            if obj.plates and overlapping_pairs(items):
                flat = _plates_side_by_side(obj)
            return Layout(items, "assembly", None, True, flat)
        if isinstance(plate, bool) or not isinstance(plate, (int, np.integer)):
            raise ExportError(f"plate must be a plate index, not {plate!r}")
        if not 0 <= plate < len(obj.plates):
            raise ExportError(f"plate {plate} does not exist; the fabrication has {len(obj.plates)} plate(s) "
                              f"(0 to {len(obj.plates) - 1})")
        pl: Plate = obj.plates[plate]
        placed: list[tuple[Part, np.ndarray]] = []
        for index, m in pl.items:
            if not 0 <= index < len(obj.parts):
                raise ExportError(f"plate {plate} refers to part {index}, but there are {len(obj.parts)} parts")
            placed.append((obj.parts[index], _matrix(m)))
        return Layout(tuple(placed), f"plate{plate + 1}", (float(pl.size[0]), float(pl.size[1])), False)
    raise ExportError(f"cannot export a {type(obj).__name__}; give a Fabrication, a Part or a Layout")


def overlapping_pairs(items, *, tol: float = 1e-6) -> list[tuple[int, int, float]]:
    """Pairs of placed footprints that overlap by more than ``tol`` mm², with the overlap area.

    Parameters
    ----------
    items : sequence of (Part, (4, 4) float)

    Returns
    -------
    list of (i, j, area)
        ``i < j`` index ``items``.
    """
    import shapely

    polys = [placed_outline(p, m) for p, m in items]
    tree = shapely.STRtree(polys)
    out = []
    for i, j in zip(*tree.query(polys, predicate="intersects")):
        if i < j:
            area = float(polys[i].intersection(polys[j]).area)
            if area > tol:
                out.append((int(i), int(j), area))
    return out


def _plates_side_by_side(fab: Fabrication) -> tuple[tuple[Part, np.ndarray], ...]:
    """Every part at its print-plate transform, plate ``k`` moved ``k`` bed widths (plus spacing) along x."""
    items, x = [], 0.0
    for k, pl in enumerate(fab.plates):
        for index, m in pl.items:
            if not 0 <= index < len(fab.parts):
                raise ExportError(f"plate {k} refers to part {index}, but there are {len(fab.parts)} parts")
            t = _matrix(m).copy()
            t[0, 3] += x
            items.append((fab.parts[index], t))
        x += float(pl.size[0]) + PLATE_SPACING_MM
    if sorted(id(p) for p, _ in items) != sorted(id(p) for p in fab.parts):
        raise ExportError("the print plates do not hold every part once; cannot lay the cut drawing out flat")
    return tuple(items)


def _matrix(m: Any) -> np.ndarray:
    a = np.asarray(m, dtype=float)
    if a.shape != (4, 4) or not np.isfinite(a).all():
        raise ExportError(f"a part transform must be a finite (4, 4) matrix, got shape {a.shape}")
    return a


def placed_mesh(part: Part, matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The part's triangle mesh in layout coordinates: vertices ``(V, 3)`` and triangles ``(F, 3)``.

    A mirroring transform turns the faces inside out, so their order is
    reversed to keep them counter-clockwise seen from outside.
    """
    v, f = mesh_arrays(part.mesh)
    if np.linalg.det(np.asarray(matrix, float)[:3, :3]) < 0:
        f = f[:, ::-1]
    return placed_vertices(v, matrix), f


def placed_vertices(vertices: np.ndarray, matrix: np.ndarray) -> np.ndarray:
    """Apply a ``(4, 4)`` transform to ``(V, 3)`` points."""
    m = np.asarray(matrix, float)
    return np.asarray(vertices, float) @ m[:3, :3].T + m[:3, 3]


def affine2d(matrix: np.ndarray) -> list[float]:
    """The plan (x, y) part of a ``(4, 4)`` transform as shapely's ``[a, b, d, e, xoff, yoff]``.

    Only meaningful for transforms that map the z axis to ``±z`` (parts laid
    flat or flipped), which is what layouts use.
    """
    m = np.asarray(matrix, float)
    return [m[0, 0], m[0, 1], m[1, 0], m[1, 1], m[0, 3], m[1, 3]]


def placed_outline(part: Part, matrix: np.ndarray):
    """The part's footprint (shapely Polygon/MultiPolygon) in layout coordinates."""
    from shapely import affinity

    return affinity.affine_transform(part.outline, affine2d(matrix))


def placed_points(xy: ArrayLike, matrix: np.ndarray) -> np.ndarray:
    """Map ``(M, 2)`` plan points with the plan part of a ``(4, 4)`` transform."""
    m = np.asarray(matrix, float)
    p = np.asarray(xy, float).reshape(-1, 2)
    return p @ m[:2, :2].T + m[:2, 3]

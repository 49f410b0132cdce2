"""Value types shared by the fabrication stage and the exporters.

A :class:`Part` is one printable or cuttable piece in millimetres, in its own
coordinates, with the transform that places it in the deployed assembly.  A
:class:`Fabrication` is everything the exporters need: the parts, the
print plates, and (for bridged sheets) the one-body sheet.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..core.records import FabricationReport

__all__ = ["Part", "Plate", "Fabrication", "GuideTile", "AssemblyGuide",
           "T_COLORS", "geometry_hash", "PartFile", "part_files", "PlateFile",
           "plate_files"]

#: Display colours (RGBA, 0-255) of T1 and T2 parts.
T_COLORS = ((231, 111, 81, 255), (42, 157, 143, 255))


@dataclass(frozen=True, eq=False)
class Part:
    """One solid part.

    Attributes
    ----------
    name : str
        e.g. ``"T1_r0c1"`` (tile kind, row, column) or ``"sheet"``.
    kind : int
        0 for T1, 1 for T2, -1 for a sheet that holds both.
    mesh : manifold3d.Manifold
        The solid in part coordinates (mm), bottom at ``z = 0``.
    outline : shapely.Polygon or shapely.MultiPolygon
        The footprint to cut (mm, part coordinates), holes included.
    placement : (4, 4) float
        Part-to-assembly transform in the deployed state.
    holes : tuple of (x, y, r)
        Circular holes (pins) for the ``HOLES`` layer, part coordinates.
    marks : tuple of (x, y, text) or (x, y, text, height)
        Labels and hinge marks for the ``MARK`` layer, part coordinates; a
        mark with a height is a tile label placed clear of the cuts, for the
        ``LABEL`` layer.
    variant : str
        The part variant (``"T1-A"``, ``"pin"``) whose instances are the same
        solid, often one shared ``mesh``; empty when not classified.  Files
        hold one solid per variant (``parts/``, 3MF mesh resources).
    """

    name: str
    kind: int
    mesh: Any
    outline: Any
    placement: np.ndarray = field(default_factory=lambda: np.eye(4))
    holes: tuple = ()
    marks: tuple = ()
    variant: str = ""

    @property
    def color(self) -> tuple[int, int, int, int]:
        return T_COLORS[self.kind] if self.kind in (0, 1) else (200, 200, 200, 255)


@dataclass(frozen=True, eq=False)
class Plate:
    """A print bed: parts laid flat without overlap.

    ``items`` are ``(part index, (4, 4) transform part -> bed)``; ``size`` the
    bed in mm.
    """

    items: tuple[tuple[int, np.ndarray], ...]
    size: tuple[float, float]


@dataclass(frozen=True, eq=False)
class Fabrication:
    """Parts of a panel, ready to export.

    Attributes
    ----------
    kind : str
        The joint kind's name (:mod:`auxfab.fab.joints.registry`; ``"snap-ring"`` and ``"bridge"`` ship).
    parts : tuple of Part
        For snap rings, one part per tile; for bridges, the single sheet.
    plates : tuple of Plate
    angle_deg : float
        Per-tile deployed angle of the layout (assembly or fabrication angle).
    report : FabricationReport or None
        What was built: resolved joint parameters, angle range, true
        thickness, kerf, the checks measured on the solids, warnings.
    """

    kind: str
    parts: tuple[Part, ...]
    plates: tuple[Plate, ...] = ()
    angle_deg: float = 0.0
    report: FabricationReport | None = None

    @property
    def info(self) -> dict[str, Any]:
        """:attr:`report` as plain values (``{}`` without a report)."""
        return self.report.to_dict() if self.report is not None else {}


def geometry_hash(parts: Sequence[Part]) -> str:
    """SHA-1 of every part's name, mesh vertices and triangles: equal hashes, identical geometry."""
    import hashlib

    from .solids import mesh_arrays

    h = hashlib.sha1()
    for p in parts:
        v, f = mesh_arrays(p.mesh)
        h.update(p.name.encode())
        h.update(np.ascontiguousarray(v, dtype="<f4").tobytes())
        h.update(np.ascontiguousarray(f, dtype="<u4").tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class PartFile:
    """One file of ``parts/``: a variant's solid, written once, and the parts that are it.

    ``name`` is ``<variant>_x<count>.stl`` (``T1-A_x24.stl``) for a variant of
    several parts, ``<variant or part>.stl`` for one.
    """

    name: str
    variant: str
    parts: tuple[str, ...]
    index: int  # of the representative part in the fabrication's parts

    @property
    def count(self) -> int:
        return len(self.parts)


def part_files(parts: Sequence[Part]) -> tuple[PartFile, ...]:
    """The files of ``parts/``: one per variant (:attr:`Part.variant`), or per part when unclassified.

    >>> import numpy as np
    >>> mesh = object()
    >>> ps = [Part(f"T1_r0c{i}", 0, mesh, None, variant="T1-A") for i in range(3)] + [Part("sheet", -1, None, None)]
    >>> [(f.name, f.count) for f in part_files(ps)]
    [('T1-A_x3.stl', 3), ('sheet.stl', 1)]
    """
    groups: dict[str, list[int]] = {}
    for i, p in enumerate(parts):
        groups.setdefault(p.variant or p.name, []).append(i)
    out = []
    for key, members in groups.items():
        name = f"{key}_x{len(members)}.stl" if len(members) > 1 else f"{key}.stl"
        out.append(PartFile(name, key, tuple(parts[i].name for i in members), members[0]))
    # T1 variants, then T2, pins, sheets; T1-B before T1-AA
    return tuple(sorted(out, key=lambda f: (parts[f.index].kind % 3, len(f.variant), f.variant)))


@dataclass(frozen=True)
class PlateFile:
    """One print plate written once for every plate with the same content (the same variants, placed alike).

    ``stem`` is ``plate<k>`` or, for ``n`` identical plates, ``plate<k>_x<n>``
    (print it ``n`` times); ``plates`` are the indices of those plates.
    """

    stem: str
    plates: tuple[int, ...]

    @property
    def count(self) -> int:
        return len(self.plates)


def plate_files(fab: Fabrication) -> tuple[PlateFile, ...]:
    """The plates to write: identical plates (a large panel's many plates of ``T1-A``) once, with their count."""
    groups: dict[tuple, list[int]] = {}
    for k, plate in enumerate(fab.plates):
        key = tuple(sorted((fab.parts[i].variant or fab.parts[i].name, tuple(np.round(np.asarray(m, float), 6).ravel()))
                           for i, m in plate.items)) + (tuple(plate.size),)  # what lies where, not which part
        groups.setdefault(key, []).append(k)
    out = []
    for n, members in enumerate(groups.values(), start=1):
        out.append(PlateFile(f"plate{n}_x{len(members)}" if len(members) > 1 else f"plate{n}", tuple(members)))
    return tuple(out)


@dataclass(frozen=True, eq=False)
class GuideTile:
    """One tile of the guide: its part, variant ID, kind (0 = T1) and deployed footprint (shapely, mm)."""

    part: str
    id: str
    kind: int
    outline: object


@dataclass(frozen=True, eq=False)
class AssemblyGuide:
    """What ``assembly.svg`` and ``assembly.png`` show.

    Attributes
    ----------
    tiles : tuple of GuideTile
        T1 tiles first (step 1 lays them out), then T2.
    angle_deg : float
        The assembly angle per tile.
    angle_range_deg : (2,) float
        The free range the panel moves in once assembled.
    steps : tuple of str
        The numbered steps, in order.
    counts : tuple of (str, int)
        Each variant ID with its count.
    """

    tiles: tuple[GuideTile, ...]
    angle_deg: float
    angle_range_deg: tuple[float, float]
    steps: tuple[str, ...]
    counts: tuple[tuple[str, int], ...]

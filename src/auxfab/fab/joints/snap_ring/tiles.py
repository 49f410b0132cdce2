"""The snap ring's tile parts: each tile's section with its neighbours' swept rings cut away and every
sub-minimum feature repaired, its solid with the hinge kits, built once per neighbourhood class
(in up to ``jobs`` processes) and instanced for the other cells of its class.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ....core.errors import FabricationError
from ...parts import Part
from ...solids import (
    SolidCheck,
    check_solid,
    extrude,
    from_record,
    simplify,
    subtract_all,
    to_affine3x4,
    to_record,
    union_all,
)
from ...walls import WallMemo, part_wall, vertical_wall
from ..neighbourhood import motion, neighbourhoods, sweep_region
from ..patch import PatchGeometry, corner_width
from .pins import _HingeKits
from .ring import FLIP_T2, RingDims

__all__: list[str] = []


@dataclass(frozen=True, eq=False)
class _Tile:
    """One tile's part and what was measured while building it."""

    part: Part
    origin: np.ndarray
    check: SolidCheck
    wall: float
    wall_z: float
    wall_h: float  # thinnest over horizontal sections
    wall_v: float  # thinnest over vertical sections through the hinge axes
    corner_min: float
    repairs: tuple[dict, ...]  # features under min_wall that the sections' opening removed (_tile_section)
    problems: tuple[str, ...]


def _build_tiles(geom: PatchGeometry, dims: RingDims, kits: _HingeKits, rng: tuple[float, float],
                 share: bool, jobs: int = 1):
    """Every cell's :class:`_Tile`: built once per neighbourhood class (every cell when not ``share``).

    The classes are built in up to ``jobs`` processes (:func:`_build_classes`).
    """
    lo, hi = np.deg2rad(rng[0]), np.deg2rad(rng[1])
    moved = motion(geom, lo, hi)
    hood = neighbourhoods(geom, moved, dims.r_cut)
    first: dict[int, int] = {}  # class -> its first cell, the one that is built
    for i in range(len(geom.cells)):
        first.setdefault(hood.classes[i] if share else -1 - i, i)
    todo = [(c, i, sweep_region(geom, i, hood, moved, dims.r_cut)) for c, i in first.items()]
    built = _build_classes(geom, dims, kits, todo, jobs)
    tiles = []
    for i in range(len(geom.cells)):
        c = hood.classes[i] if share else -1 - i
        tiles.append(built[c] if first[c] == i else _instance(built[c], geom, i, dims))
    problems = [q for t in built.values() for q in t.problems]
    if problems:
        raise FabricationError("snap-ring solids failed their checks: " + "; ".join(problems[:4]))
    return tiles, hood


def _build_classes(geom: PatchGeometry, dims: RingDims, kits: _HingeKits, todo: list[tuple[int, int, Any]],
                   jobs: int) -> dict[int, _Tile]:
    """``{class: tile}`` of ``todo`` = ``[(class, cell, sweep region)]``, in up to ``jobs`` processes.

    Each worker builds its share of the classes dealt round (a tile's cost
    hardly depends on its class) with hinge kits of its own, and sends the
    solids back as arrays (:func:`~auxfab.fab.solids.to_record`: manifold3d
    solids do not pickle).  A serial build's solids go through the same
    arrays: manifold3d sorts the mesh it is built from, so the solids, and
    the files written from them, are the same bytes for any ``jobs``.  Two
    classes per job at least, or the pool costs more than it saves.
    """
    from ....core.parallel import map_jobs

    chunks = [todo[k::jobs] for k in range(jobs)] if jobs > 1 and len(todo) >= 2 * jobs else [todo]
    if len(chunks) == 1:
        memo = WallMemo()  # the parts share their hinge kits' section pieces: each measured once
        return {c: _received(_sent(_tile_part(geom, i, dims, sweep, kits, memo)))
                for c, i, sweep in todo}
    done = map_jobs(_tile_chunk, [(geom, dims, chunk) for chunk in chunks], jobs=jobs,
                    preload=[__name__])
    return {c: _received(t) for res in done for c, t in res}


def _sent(t: _Tile) -> _Tile:
    """``t`` with its part's solid as :func:`to_record` arrays, as a worker sends it."""
    return replace(t, part=replace(t.part, mesh=to_record(t.part.mesh)))


def _received(t: _Tile) -> _Tile:
    """:func:`_sent` undone: the part's solid built again from the arrays."""
    return replace(t, part=replace(t.part, mesh=from_record(t.part.mesh)))


def _tile_chunk(task) -> list[tuple[int, _Tile]]:
    """A worker's share of :func:`_build_classes`: its tiles, each part's solid as :func:`to_record` arrays."""
    geom, dims, chunk = task
    kits, memo = _HingeKits(dims), WallMemo()
    return [(c, _sent(_tile_part(geom, i, dims, sweep, kits, memo))) for c, i, sweep in chunk]


def _part_frame(geom: PatchGeometry, k: int, dims: RingDims) -> np.ndarray:
    """``(4, 4)`` tile-to-part (print) transform of kind ``k``: origin at P0, T2 upside down."""
    to_part = np.eye(4)
    to_part[:2, 3] = -np.asarray(geom.origins[k], float)
    return FLIP_T2(dims.h) @ to_part if k == 1 else to_part


def _hinge_marks(geom: PatchGeometry, i: int, dims: RingDims) -> tuple:
    """Cell ``i``'s hinge marks ``(x, y, "h<index>")`` in part coordinates."""
    m = _part_frame(geom, geom.cells[i][2], dims)
    return tuple((*map(float, m[:2, :2] @ np.asarray(q) + m[:2, 3]), f"h{hg.index}") for hg, q in geom.tile_hinges(i))


def _instance(rep: _Tile, geom: PatchGeometry, i: int, dims: RingDims) -> _Tile:
    """Cell ``i`` as a copy of ``rep``, a tile of its neighbourhood class: the same mesh, its own name and marks."""
    r, c, k = geom.cells[i]
    name = f"T{k + 1}_r{r}c{c}"
    marks = ((*rep.part.marks[0][:2], name),) + _hinge_marks(geom, i, dims)
    return replace(rep, part=replace(rep.part, name=name, marks=marks))


def _tile_part(geom: PatchGeometry, i: int, dims: RingDims, sweep, kits: _HingeKits,
               memo: WallMemo | None = None) -> _Tile:
    """Cell ``i``'s part: its 2D section (:func:`_tile_section`), solid, print pose and checks.

    ``memo`` shares the wall measurements with the build's other parts (the same walls as without it).
    """
    r, c, k = geom.cells[i]
    name = f"T{k + 1}_r{r}c{c}"
    origin = np.asarray(geom.origins[k], float)
    own = geom.tile_hinges(i)
    centres = [np.asarray(pt) for _, pt in own]
    sec = _tile_section(geom.polygons[k], name, origin, centres, dims, sweep)
    body, footprint, holes = _tile_solid(sec, k, centres, dims, kits)
    # -- to part (print) coordinates: origin at P0, T2 upside down -----------
    to_part = _part_frame(geom, k, dims)
    # booleans can leave vertices microns apart; collapse them so that
    # single-precision files (STL, 3MF) keep the solid watertight
    mesh = simplify(body.transform(to_affine3x4(to_part)), 1e-4)
    a, b = to_part[:2, :2], to_part[:2, 3]
    from shapely import affinity

    outline = affinity.affine_transform(footprint, [a[0, 0], a[0, 1], a[1, 0], a[1, 1], b[0], b[1]])
    holes = tuple((*(a @ np.array(hh[:2]) + b), hh[2]) for hh in holes)
    label_at = outline.representative_point()
    marks = ((float(label_at.x), float(label_at.y), name),) + _hinge_marks(geom, i, dims)
    wall_h, wall_z = part_wall(mesh, memo=memo)
    # vertical sections through every hinge axis, along and across the slot: the floor under the pin
    # relief and the ring walls' profiles are seen only there
    axes = [tuple(map(float, a @ q + b)) for q in centres]  # hinge axes in part coordinates
    wall_v, _ = vertical_wall(mesh, axes, dims.R - 0.01, memo=memo)
    wall = min(wall_h, wall_v)
    chk = check_solid(mesh, name=name, components=1)
    problems = list(chk.problems)
    expected_genus = 0 if k == 0 and dims.style == "printed" else len(centres)  # one through-bore per hinge
    if chk.genus != expected_genus:
        problems.append(f"{name}: genus {chk.genus}, expected {expected_genus}")
    part = Part(name, k, mesh, outline, np.eye(4), holes, marks)
    return _Tile(part, origin, chk, wall, wall_z if k == 0 else dims.h - wall_z,  # z in the assembled tile
                 wall_h, wall_v, sec.corner_min, sec.repairs, tuple(problems))


@dataclass(frozen=True, eq=False)
class _Section:
    """A tile's plan after the neighbours' cuts (tile coordinates)."""

    body: Any          # shapely Polygon: the tile minus the swept discs, opened by min_wall (no thinner feature)
    layer_thin: Any    # features thinner than min_wall next to the ring discs in the ring's layer, or None
    corner_min: float  # narrowest tile corner that holds a ring (mm)
    repairs: tuple[dict, ...]  # what the opening removed: part, at, width_mm, area_mm2, minimum_mm


def _tile_section(poly, name: str, origin: np.ndarray, centres: list[np.ndarray], dims: RingDims,
                  sweep) -> _Section:
    """The tile's section with its neighbours' swept rings cut away and every sub-minimum feature repaired.

    The process minimum is ``min_wall_mm`` (two nozzle widths by default, never
    under one: the preset's validation).  Both sections the solid is extruded
    from, the whole-thickness body and the layer beside the rings, are opened
    by it (:func:`_opened`): strands, whiskers, slivers and islands narrower
    than ``min_wall_mm`` are removed, nothing else moves.  What cannot be
    repaired is refused (:class:`FabricationError`): a tile cut apart, a
    neighbour's ring through this one's.  Narrow corners are measured and
    warned (:func:`_corners`).
    """
    import shapely

    where = _Where(name, origin, dims.min_wall)
    body2d = poly if sweep is None else poly.difference(sweep)
    # the opening's own polygon facets leave no piece over 1e-4 of the area; anything larger was material
    # the ring discs themselves: a needle corner reaches into them, a strand beside the ring does not
    seats = shapely.union_all([shapely.Point(q).buffer(dims.R, quad_segs=16) for q in centres])
    body2d, _, repairs = _opened(body2d, dims.min_wall, where, poly.area, "the neighbours' rings", keep=seats)
    if sweep is not None and any(shapely.distance(shapely.Point(q), sweep) < dims.R - 1e-6 for q in centres):
        raise FabricationError(f"{name}: a neighbouring ring passes through this tile's ring; use a larger cell_mm",
                               fields=("cell_mm",))
    corner_min = _corners(body2d, centres, dims)
    discs = shapely.union_all([shapely.Point(q).buffer(dims.r_cut, quad_segs=16) for q in centres])
    layer = body2d.difference(discs)  # upper (T1) or lower (T2) section next to the rings
    # only the features are cut from the layer: its corners are the opened body's, or blunt where it meets a cut
    _, thin, more = _opened(layer, dims.min_wall, where, poly.area, "the ring cuts", split_ok=True, keep=seats)
    return _Section(body2d, shapely.union_all(thin) if thin else None, corner_min, tuple(repairs + more))


@dataclass(frozen=True)
class _Where:
    """Whose section is repaired: the part's name, its tile origin (for the figures) and the minimum."""

    name: str
    origin: np.ndarray
    minimum: float

    def at(self, g) -> str:
        c = g.representative_point()
        return f"({c.x - self.origin[0]:.1f}, {c.y - self.origin[1]:.1f}) mm"


def _opened(section, w: float, where: _Where, tile_area: float, cause: str, split_ok: bool = False, keep=None):
    """``(opened, features, repairs)``: ``section`` with every feature narrower than ``w`` removed, the rest unmoved.

    A morphological opening (erode by ``w / 2``, dilate back) keeps exactly
    the points covered by a disc of diameter ``w`` inside the section.  Each
    piece it removes that reaches more than ``w / 2`` past what it keeps (a
    strand, whisker pillar, sliver or island, not the rounding of an ordinary
    corner) is one of ``features`` and one record of ``repairs`` (where, its
    width, its area); ``opened`` is the section less the features (0.02 mm
    past their roots), so it lies inside the section (removing material
    creates no interference) and is the section itself when there are none.
    Unless ``split_ok`` (the layer beside the rings, whose pieces stand on the
    body), the largest piece is kept; the others must be under 1 % of the tile
    or the tile is refused as cut apart.  A piece that touches ``keep`` (the
    seats of the tile's own rings) stays: it is what carries a ring where the
    tile meets its anchor in a needle, and removing it would leave the ring
    a separate solid.
    """
    import shapely

    opened = section.buffer(-w / 2, quad_segs=8).buffer(w / 2, quad_segs=8)
    pieces = sorted((g for g in shapely.get_parts(opened) if g.geom_type == "Polygon" and g.area > 1e-9),
                    key=lambda g: g.area, reverse=True)
    if not split_ok:
        if not pieces or sum(g.area for g in pieces[1:]) > 0.01 * tile_area:
            gone = section.difference(shapely.union_all(pieces[:1]))
            raise FabricationError(
                f"{where.name}: {cause} leave the tile joined by material narrower than min_wall_mm "
                f"{w:g} mm near {where.at(gone)}; removing it would cut the tile apart: use a larger "
                "cell_mm or a smaller ring", fields=("cell_mm",))
        pieces = pieces[:1]
    kept = shapely.union_all(pieces) if pieces else shapely.Polygon()
    features, repairs = [], []
    for g in shapely.get_parts(section.difference(kept)):
        if g.geom_type != "Polygon" or g.area < 1e-6 or (keep is not None and g.intersects(keep)):
            continue
        reach = g.hausdorff_distance(g.intersection(kept.buffer(1e-6))) if g.intersects(kept) else math.inf
        if reach > w / 2:  # a 60-degree tip or sharper; the rounding of a blunter corner reaches less
            width = 2 * shapely.maximum_inscribed_circle(g, tolerance=0.002).length
            features.append(g)
            repairs.append({"part": where.name, "at": where.at(g), "width_mm": round(float(width), 3),
                            "area_mm2": round(float(g.area), 4), "minimum_mm": w})
    if not split_ok:
        # only the features go (0.02 mm past their root, so no face is left on the cut): ordinary corners keep
        # their points, and a section without features is the section itself
        kept = section.difference(shapely.union_all(features).buffer(0.02)) if features else section
        kept = max(shapely.get_parts(kept), key=lambda g: g.area)
    return kept, features, repairs


def _corners(body2d, centres: list[np.ndarray], dims: RingDims) -> float:
    """Narrowest tile corner that carries a ring (mm), warned when under ``min_corner_mm`` (:func:`_corner_warnings`).

    Material cannot be added to a corner without moving the neighbours' cuts,
    and a tile that meets its anchor in a needle keeps it at every cell (the
    width does not grow with the cell), so a narrow corner is neither repaired
    nor refused here: the optimizer has to keep a hinge neighbourhood (a
    constraint it does not have yet).
    """
    widths = [corner_width(body2d, q, np.linspace(dims.r_cut, dims.r_cut + 2 * dims.min_wall, 5), 32)
              for q in centres]
    return min(widths, default=math.inf)


def _corner_warnings(tiles, min_corner: float) -> list[str]:
    """One warning line when a corner carrying a ring is narrower than ``min_corner_mm`` (it prints, but is weak)."""
    narrow = sorted((t.corner_min, t.part.name) for t in tiles if t.corner_min < min_corner - 1e-9)
    if not narrow:
        return []
    names = ", ".join(n for _, n in narrow[:4]) + (", ..." if len(narrow) > 4 else "")
    return [f"{len(narrow)} part(s) carry a ring on a tile corner narrower than min_corner_mm {min_corner:g} "
            f"(narrowest {narrow[0][0]:.2f} mm: {names}): the corner is the weak point; a larger cell_mm widens "
            "it where the neighbours' rings narrow it"]


def _tile_solid(sec: _Section, k: int, centres: list[np.ndarray], dims: RingDims, kits: _HingeKits):
    """``(solid, footprint, holes)`` of a tile in tile coordinates (assembled orientation).

    The tile is extruded with its ring discs included, the hinge kits are
    cut (and for T1 the pins added) at every own hinge.
    """
    import shapely

    ring_discs = shapely.union_all([shapely.Point(q).buffer(dims.R, quad_segs=kits.quad) for q in centres])
    footprint = _closed(shapely.union_all([sec.body, ring_discs]), dims.min_wall)
    body = extrude(footprint, dims.h)
    moves = [(float(q[0]), float(q[1]), 0.0) for q in centres]
    extra = []  # thin tips the ring cut leaves in its layer
    if sec.layer_thin is not None:
        # 0.05 mm past the layer's face, so no face of this cut is coplanar with the ring cut's
        z0, z1 = (dims.ring_h - 0.05, dims.h + 1.0) if k == 0 else (-1.0, dims.h - dims.ring_h + 0.05)
        keep = shapely.union_all([shapely.Point(q).buffer(dims.R + 0.5 * dims.c + 1e-3, quad_segs=16)
                                  for q in centres])
        tip = sec.layer_thin.buffer(0.02).intersection(sec.body.buffer(0.1)).difference(keep)
        extra = [extrude(tip, z1 - z0, z0)] if tip.area > 0 else []
    if k == 0:
        body = subtract_all(body, [kits.t1_cut.translate(m) for m in moves]
                            + [kits.t1_relief.translate(m) for m in moves] + extra)
        if kits.t1_pin is not None:
            return union_all([body] + [kits.t1_pin.translate(m) for m in moves]), footprint, ()
        r = dims.t1_hole_r  # a socket or hardware bore through the T1 ring, cut like T2's
        footprint = footprint.difference(shapely.union_all([shapely.Point(q).buffer(r, quad_segs=kits.quad)
                                                            for q in centres]))
        return body, footprint, tuple((float(q[0]), float(q[1]), r) for q in centres)
    body = subtract_all(body, [kits.t2_cut.translate(m) for m in moves] + [kits.t2_bore.translate(m) for m in moves]
                        + extra)
    footprint = footprint.difference(shapely.union_all([shapely.Point(q).buffer(dims.r_bore, quad_segs=kits.quad)
                                                        for q in centres]))
    return body, footprint, tuple((float(q[0]), float(q[1]), dims.r_bore) for q in centres)


def _closed(footprint, minimum: float):
    """``footprint`` with its holes narrower than ``minimum`` filled.

    Where a ring disc spans the mouth of a narrow notch in the tile's outline, the union encloses the
    notch's bottom: a hole no nozzle can leave open (the slicer closes it), which would make the part a
    solid with a tunnel from its bed face to the ring cut.
    """
    import shapely

    if footprint.geom_type != "Polygon" or not footprint.interiors:
        return footprint
    keep = [r for r in footprint.interiors
            if 2 * shapely.maximum_inscribed_circle(shapely.Polygon(r), tolerance=0.01).length >= minimum]
    return shapely.Polygon(footprint.exterior, keep)


def _repairs(tiles: list[_Tile]) -> list[dict]:
    """The features under min_wall_mm removed from the distinct parts (a class shares its part and records)."""
    seen, out = set(), []
    for t in tiles:
        if id(t.part.mesh) not in seen:
            seen.add(id(t.part.mesh))
            out += list(t.repairs)
    return out

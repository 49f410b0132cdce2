"""The bridged sheet's geometry: the tiles trimmed at every hinge, the neck that joins them (straight, or
bent where no straight line lands in both corners), the root fillets, the one-body sheet and its labels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ....core.errors import FabricationError
from ....core.geometry import close_cracks
from ...parts import Part
from ...solids import SolidCheck, check_solid, extrude
from ..patch import PatchGeometry, corner_width, longest_arc

__all__ = ["label_box", "label_spots", "LABEL_CLEARANCE_MM"]


def _arc_interval(poly, centre: np.ndarray, radius: float, quad: int) -> tuple[float, float, float] | None:
    """Angular interval ``(a0, a1)`` of the longest arc of the circle about ``centre`` inside ``poly``, and its
    length."""
    arc = longest_arc(poly, centre, radius, quad)
    if arc is None:
        return None
    pts = np.asarray(arc.coords) - centre
    ang = np.unwrap(np.arctan2(pts[:, 1], pts[:, 0]))
    return float(min(ang[0], ang[-1])), float(max(ang[0], ang[-1])), float(arc.length)


def _neck_direction(ia: tuple[float, float], ib: tuple[float, float]) -> tuple[float, float]:
    """Direction ``phi`` (rad) as deep as possible in tile a's interval with ``phi + pi`` in tile b's.

    Returns ``(phi, margin)``: the smaller angular distance of the two ends to
    their interval's sides, negative when no straight neck lands in both.
    """
    phi = np.linspace(-math.pi, math.pi, 1441)

    def margin(x, lo, hi):
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        off = np.abs((x - mid + math.pi) % (2 * math.pi) - math.pi)
        return half - off

    m = np.minimum(margin(phi, *ia), margin(phi + math.pi, *ib))
    k = int(np.argmax(m))
    return float(phi[k]), float(m[k])


@dataclass(frozen=True, eq=False)
class _Necks:
    """The tiles trimmed at every hinge and the necks that join them (shapely, sheet coordinates)."""

    trimmed: list
    necks: list
    min_corner: float  # narrowest tile corner at a neck root (mm)
    narrow: list       # hinges whose corner is narrower than the neck
    kinked: list       # hinges whose neck bends at the hinge
    roots: list        # (2, 2) per hinge: where the neck's middle line meets tile t1's and t2's trim circle
    axes: list         # per hinge: the straight neck's direction (rad), None for a bent neck


def _neck_layout(geom: PatchGeometry, tiles: list, hp: np.ndarray, w: float, length: float, quad: int) -> _Necks:
    """Trim both tiles at every hinge to a circle of diameter ``length`` and join them by a neck of width ``w``."""
    import shapely
    from shapely import affinity

    r_trim = 0.5 * length
    need = math.asin(min(1.0, w / length))  # half the angle the neck spans at its root
    trimmed = list(tiles)
    necks, narrow, kinked, roots, axes = [], [], [], [], []
    for j, h in enumerate(geom.hinge_list):
        c = hp[j]
        ia = _arc_interval(tiles[h.t1], c, r_trim, quad)
        ib = _arc_interval(tiles[h.t2], c, r_trim, quad)
        if ia is None or ib is None:
            raise FabricationError(f"hinge {j}: a tile corner is narrower than the {length:g} mm neck's clearance; "
                                   "use a shorter neck or a larger cell_mm", fields=("cell_mm",))
        rect, bent, thin, arms = _neck_shape(ia, ib, w, r_trim + w, need, quad)
        roots.append(c + r_trim * np.array([[math.cos(a), math.sin(a)] for a in arms]))
        axes.append(None if bent else arms[0])
        if bent:
            kinked.append(j)
        if thin:
            narrow.append(j)
        rect = affinity.translate(rect, c[0], c[1])
        core = rect.intersection(shapely.Point(c).buffer(r_trim * 1.001, quad_segs=quad))
        ext = rect.intersection(shapely.union_all([tiles[h.t1], tiles[h.t2]]))
        necks.append(shapely.union_all([core, ext]))
        disc = shapely.Point(c).buffer(r_trim, quad_segs=quad)
        trimmed[h.t1] = trimmed[h.t1].difference(disc)
        trimmed[h.t2] = trimmed[h.t2].difference(disc)
    _fillet_roots(trimmed, necks, tiles, geom, hp, w, length, quad)
    corner_widths = [corner_width(trimmed[t], hp[j], np.linspace(r_trim * 1.02, r_trim + 2 * w, 4), quad)
                     for j, h in enumerate(geom.hinge_list) for t in (h.t1, h.t2)]  # on the final trimmed tiles
    return _Necks(trimmed, necks, float(min(corner_widths)), narrow, kinked, roots, axes)


def _fillet_roots(trimmed: list, necks: list, tiles: list, geom: PatchGeometry, hp: np.ndarray, w: float,
                  length: float, quad: int) -> None:
    """Round every concave corner near a neck's roots with a fillet of radius ``>= w / 2`` (in place).

    Each tile with the neck is closed morphologically (grown, then shrunk, by
    ``0.55 w``) in a disc about the hinge, and the material this adds within
    ``L / 2 + 3 w`` of the hinge and inside the tile's own (untrimmed)
    outline or the trim disc joins the tile: the neck's roots and any sharp
    notch of the tile within reach of them become arcs.  The trim disc
    counts because a neck's side can meet the trim arc outside the tile's
    outline (a tile's thin corner beside the neck): the acute notch left
    there is a crack tip whose FE strain does not converge (issue 26).  Tiles are closed one at a time, so no
    gap between two tiles is bridged; a bent neck's own inner corner is
    closed with the neck alone.
    """
    import shapely

    r = 0.55 * w
    for j, h in enumerate(geom.hinge_list):
        c = shapely.Point(*hp[j])
        necks[j] = necks[j].buffer(r, quad_segs=quad).buffer(-r, quad_segs=quad)
        reach = c.buffer(0.5 * length + 4.5 * w, quad_segs=quad)
        keep = c.buffer(0.5 * length + 3.0 * w, quad_segs=quad)
        disc = c.buffer(0.5 * length, quad_segs=quad)  # the trimmed disc holds only this hinge's two tiles and neck
        for t in (h.t1, h.t2):
            piece = shapely.union_all([trimmed[t], necks[j]]).intersection(reach)
            closed = piece.buffer(r, quad_segs=quad).buffer(-r, quad_segs=quad)
            # inside the tile, or inside the trim disc: a notch where the neck's side meets the trim arc outside
            # the tile's outline (a sliver outside both tiles) is filled too, else its tip is a crack (issue 26)
            add = closed.difference(piece).intersection(keep)
            inside = disc.buffer(1e-6 * length)
            near = reach.buffer(w, quad_segs=quad)  # only the tiles within a neck of the reach can come closer
            others = shapely.union_all([g for k, g in enumerate(trimmed) if k != t and g.intersects(near)])
            bits = [b for g in getattr(add, "geoms", [add]) for b in (  # a bit within the disc whole: cut, it'd corner
                [g] if g.within(inside) or _clear_of(g, others, w)
                else getattr(g.intersection(tiles[t]), "geoms", [g.intersection(tiles[t])]))]
            bits = [g for g in bits if g.geom_type == "Polygon" and g.area > 0.02 * w * w
                    and g.distance(piece) < 1e-6]  # fillets touch the tile; slivers of the buffers are dropped
            if bits:
                trimmed[t] = shapely.union_all([trimmed[t], *bits])


def _clear_of(bit, others, clearance: float) -> bool:
    """Whether the fillet ``bit`` stays ``clearance`` (a neck width) away from every other tile.

    A notch just outside the trim disc, where a neck's end meets the tile's
    edge outside its outline, is filled only where that leaves the gap to
    the neighbours wider than a neck (seed 200014 of the joint suite: a sharp
    corner 0.3 mm past the disc measured 3.2 times the beam strain).
    """
    return bool(others.is_empty or bit.distance(others) >= clearance)


def _neck_shape(ia, ib, w: float, half: float, need: float, quad: int):
    """``(polygon about the origin, bent, narrow, arm directions)``: straight through the hinge if both roots land
    in their corners.

    The arm directions (rad) point from the hinge to the roots in tile a and tile b.

    Otherwise the neck is bent: two arms from a bend point to roots on the
    middle of each corner, with a disc of diameter ``w`` rounding the bend.
    The bend point is placed so that the neck's elastic centre (the centroid
    of its middle line) is the hinge (:func:`_elastic_bend`): turning the
    tiles about the hinge then loads the neck by a pure moment, as it does a
    straight neck centred on its hinge, instead of stretching one arm by the
    other's swing.
    """
    import shapely
    from shapely import affinity

    phi, margin = _neck_direction(ia[:2], ib[:2])
    if margin >= -need:  # straight, its roots partly over a corner's side if need be (the FE checks the corner)
        return affinity.rotate(shapely.box(-half, -w / 2, half, w / 2), phi, origin=(0, 0), use_radians=True), \
            False, False, (phi, phi + math.pi)
    dirs = tuple(0.5 * (iv[0] + iv[1]) for iv in (ia, ib))
    unit = [np.array([math.cos(a), math.sin(a)]) for a in dirs]
    roots = [(half - w) * d for d in unit]
    bend = _elastic_bend(*roots)
    arms = [shapely.LineString([bend, r + w * d]).buffer(w / 2, cap_style="flat", quad_segs=quad)
            for r, d in zip(roots, unit)]
    rect = shapely.union_all(arms + [shapely.Point(*bend).buffer(w / 2, quad_segs=quad)])
    return rect, True, min(ia[1] - ia[0], ib[1] - ib[0]) < 2 * need, dirs


def _elastic_bend(root_a: np.ndarray, root_b: np.ndarray) -> np.ndarray:
    """The bend point ``B`` of a two-arm neck whose middle line ``R_a B R_b`` has its centroid at the origin.

    The centroid of the two segments is ``B / 2 + (l_a R_a + l_b R_b) / (2 (l_a + l_b))`` with ``l`` their
    lengths; a few fixed-point steps of ``B = -(l_a R_a + l_b R_b) / (l_a + l_b)`` solve it.  A neck whose
    elastic centre is the hinge is loaded by a pure moment when the tiles turn about the hinge, instead of
    one arm being stretched by the other's swing.

    >>> b = _elastic_bend(np.array([4.0, 0.0]), np.array([0.0, 4.0]))
    >>> bool(np.allclose(b, [-2.0, -2.0]))
    True
    """
    bend = np.zeros(2)
    for _ in range(20):
        la, lb = np.hypot(*(root_a - bend)), np.hypot(*(root_b - bend))
        bend = -(la * root_a + lb * root_b) / (la + lb)
    return bend


def _neck_warnings(necks: _Necks, hinges: int, w: float, corner_factor: float) -> list[str]:
    warnings = []
    if necks.narrow:
        n = necks.narrow
        warnings.append(f"{len(n)} of {hinges} necks meet a tile corner narrower than the neck "
                        f"at its root (hinges {', '.join(map(str, n[:6]))}{', ...' if len(n) > 6 else ''})")
    if necks.min_corner < corner_factor * w:
        warnings.append(f"a tile corner is only {necks.min_corner:.2f} mm wide at a neck root "
                        f"(< {corner_factor:g} x {w:g} mm): the tip, not the neck, may fail first")
    return warnings


def _min_gap(geom: PatchGeometry, tiles: list, necks: _Necks, length: float) -> float:
    """Narrowest gap between bodies: tiles of different cells, and necks against other tiles."""
    min_gap = math.inf
    for a, b in geom.nearby_pairs(1):
        min_gap = min(min_gap, necks.trimmed[a].distance(necks.trimmed[b]))
    for j, h in enumerate(geom.hinge_list):
        for i in range(len(tiles)):
            if i not in (h.t1, h.t2) and necks.necks[j].distance(tiles[i]) < 3 * length:
                min_gap = min(min_gap, necks.necks[j].distance(necks.trimmed[i]))
    return float(min_gap)


def _sheet_polygon(necks: _Necks, minimum: float = 0.0):
    """The one-body sheet polygon (trimmed tiles and necks), small slivers of holes dropped, without the
    spikes thinner than the process ``minimum`` (mm: the nozzle or the kerf; :func:`_without_spikes`)."""
    import shapely

    sheet = close_cracks(shapely.union_all(necks.trimmed + necks.necks))  # no zero-width slits to cut
    if minimum > 0:
        sheet = _without_spikes(sheet, minimum)
    if sheet.geom_type == "MultiPolygon":
        # crumbs are dropped: slivers of the buffers, and the bits of a tile's outline that a trim circle cuts
        # off where the outline leaves the circle and comes back (they would fall out of the sheet); a
        # tile cut loose is larger than a hundredth of the smallest tile
        crumb = 0.01 * min(t.area for t in necks.trimmed)
        pieces = [g for g in sheet.geoms if g.area > max(crumb, 1e-3)]
        sheet = pieces[0] if len(pieces) == 1 else sheet
    if sheet.geom_type != "Polygon":
        n = len(getattr(sheet, "geoms", []))
        raise FabricationError(f"the bridged sheet falls apart into {n} pieces (the tile corners do not face each "
                               "other across a hinge); use a shorter neck (length_mm) or a larger cell_mm",
                               fields=("cell_mm",))
    sheet = shapely.Polygon(sheet.exterior, [r for r in sheet.interiors if shapely.Polygon(r).area > 1e-6])
    # vertices closer than a micrometre (where fillets meet trim arcs) would coincide in the solid's single precision
    return sheet.simplify(1e-3, preserve_topology=True)


def _without_spikes(sheet, minimum: float):
    """``sheet`` less every spike, sliver or island thinner than ``minimum``; the rest unmoved.

    An opening by ``minimum`` (erode by half of it, dilate back) keeps what a
    disc of that diameter covers.  Each piece it takes off that reaches more
    than half of ``minimum`` past what it keeps (a tip sharper than about 60
    degrees: a figure's sharp tip, the cusp where a trim arc meets a tile's
    edge at a glancing angle) is removed, 0.02 mm past its root; the rounding
    of a blunter corner reaches less and stays, and so does every other
    point: the necks and their fillets keep their exact shape for the
    finite-element check.
    """
    import shapely

    opened = sheet.buffer(-minimum / 2, quad_segs=8).buffer(minimum / 2, quad_segs=8)
    spikes = []
    for g in shapely.get_parts(sheet.difference(opened)):
        if g.geom_type != "Polygon" or g.area < 1e-6:
            continue
        reach = g.hausdorff_distance(g.intersection(opened.buffer(1e-6))) if g.intersects(opened) else math.inf
        if reach > minimum / 2:
            spikes.append(g)
    return sheet.difference(shapely.union_all(spikes).buffer(0.02)) if spikes else sheet


def _sheet_part(geom: PatchGeometry, necks: _Necks, hp: np.ndarray, thickness: float,
                sheet: Any) -> tuple[Part, SolidCheck]:
    """The one-body sheet extruded to ``thickness``, checked, with its tile labels (:func:`label_spots`)."""
    mesh = extrude(sheet, thickness)
    chk = check_solid(mesh, name="sheet", expected_volume=sheet.area * thickness, rtol=1e-6, components=1)
    if not chk.ok:
        raise FabricationError("the bridged sheet failed its checks: " + "; ".join(chk.problems))
    names = [f"T{k + 1}_r{r}c{c_}" for r, c_, k in geom.cells]
    marks = label_spots(necks.trimmed, names, sheet)
    return Part("sheet", -1, mesh, sheet, np.eye(4), (), tuple(marks)), chk


#: Clearance (mm) of a label's box from every cut.
LABEL_CLEARANCE_MM = 2.0


def label_box(x: float, y: float, height: float, text: str):
    """The box (shapely) a centred label of ``height`` mm takes: DejaVu Sans is about 0.62 h per character."""
    import shapely

    half_w, half_h = 0.31 * height * len(text), 0.5 * height
    return shapely.box(x - half_w, y - half_h, x + half_w, y + half_h)


def label_spots(tiles: list, names: list[str], sheet: Any, heights: tuple[float, ...] = (3.0, 2.0, 1.5)) -> list:
    """``(x, y, text, height)`` of each tile's label: inside its own tile, its box 2 mm clear of every cut.

    The spot is the pole of inaccessibility of the tile shrunk by the
    clearance and half the box; a tile too small even for a 1.5 mm label
    gets none.
    """
    from shapely.ops import polylabel

    marks = []
    for poly, name in zip(tiles, names):
        body = poly.intersection(sheet)
        for h in heights:
            half = label_box(0.0, 0.0, h, name).bounds[2]
            inner = body.buffer(-(LABEL_CLEARANCE_MM + 0.5 * h), quad_segs=4)
            inner = max(getattr(inner, "geoms", [inner]), key=lambda g: g.area) if not inner.is_empty else inner
            if inner.is_empty:
                continue
            pt = polylabel(inner, tolerance=0.05)
            box = label_box(pt.x, pt.y, h, name)
            if body.buffer(-LABEL_CLEARANCE_MM + 1e-6, quad_segs=4).contains(box) and half > 0:
                marks.append((float(pt.x), float(pt.y), name, h))
                break
    return marks

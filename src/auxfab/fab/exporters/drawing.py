"""The 2D cut drawing shared by the DXF and SVG writers.

A :class:`Drawing` lists what a laser cutter does, in the order it should do
it: engrave the marks, cut the pin holes, cut every inner contour, and only
then the outer contours, so that no part falls out of the sheet before its
inner cuts are done.

Each cut is drawn once:

- a pin hole or bore that a part lists in ``holes`` is a circle on the
  HOLES layer only; the matching inner ring of its outline is not drawn again
  on CUT;
- parts whose deployed footprints overlap (snap-ring parts, whose ring discs
  stack at every hinge) are drawn laid flat as on their print plates
  (:attr:`~auxfab.fab.exporters.layout.Layout.flat`), each footprint whole and
  apart from the others, with a note on the MARK layer saying so.  A
  deployed drawing of them would cut every stacked disc twice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .layout import Layout, affine2d, placed_points

__all__ = ["Drawing", "drawing", "label_height", "MARK_SIZE", "FLAT_NOTE"]

#: Half the arm length (mm) of a hinge cross on the MARK layer.
MARK_SIZE = 1.0

#: MARK-layer note of a drawing laid out flat instead of deployed.
FLAT_NOTE = "parts laid flat as on the print plates (deployed, their ring discs stack); assemble as assembly.3mf"


@dataclass(frozen=True, eq=False)
class Drawing:
    """Contours and marks of a layout, in mm, in cutting order.

    Attributes
    ----------
    inner : tuple of (M, 2) float
        Inner cut contours (holes of a part or of the sheet), clockwise.
    outer : tuple of (M, 2) float
        Outer cut contours, counter-clockwise; one per connected body.
    holes : tuple of (x, y, r)
        Pin holes (cut path radius, kerf included).
    texts : tuple of (x, y, height, text)
        Part labels.
    crosses : tuple of (x, y)
        Hinge marks, drawn as small crosses.
    bounds : (4,) float
        ``minx, miny, maxx, maxy`` of the outer contours.
    labels : tuple of (x, y, height, text)
        Tile labels of a sheet for the LABEL layer: marks that carry their
        own height, placed by the builder inside their tile, clear of every
        cut (:func:`auxfab.fab.joints.bridge.label_spots`).
    """

    inner: tuple[np.ndarray, ...]
    outer: tuple[np.ndarray, ...]
    holes: tuple[tuple[float, float, float], ...]
    texts: tuple[tuple[float, float, float, str], ...]
    crosses: tuple[tuple[float, float], ...]
    bounds: np.ndarray
    labels: tuple[tuple[float, float, float, str], ...] = ()


def label_height(outline) -> float:
    """Text height (mm) that fits a part label inside ``outline``."""
    return float(np.clip(0.12 * np.sqrt(max(outline.area, 1e-9)), 1.5, 5.0))


def _polygons(geom):
    return list(geom.geoms) if hasattr(geom, "geoms") else [geom]


def _without_listed_holes(outline, holes):
    """``outline`` without the inner rings that are its listed circular holes (those go on HOLES)."""
    import shapely

    if not holes:
        return outline
    circles = [shapely.Point(x, y).buffer(r * 1.02 + 1e-3, quad_segs=32) for x, y, r in holes]
    areas = [np.pi * r * r for _, _, r in holes]
    out = []
    for poly in _polygons(outline):
        if poly.geom_type != "Polygon":
            out.append(poly)
            continue
        keep = []
        for ring in poly.interiors:
            hole = shapely.Polygon(ring)
            if not any(c.contains(hole) and hole.area >= 0.8 * a for c, a in zip(circles, areas)):
                keep.append(ring)
        out.append(shapely.Polygon(poly.exterior, keep))
    return out[0] if len(out) == 1 else shapely.MultiPolygon(out)


def _marks(part, m: np.ndarray, labels: bool, texts: list, crosses: list, tile_labels: list) -> bool:
    """Add ``part``'s marks placed by ``m`` to the lists; whether it has a text label of its own."""
    named = False
    h = label_height(part.outline)
    for x, y, text, *size in part.marks:
        (px, py), = placed_points([[x, y]], m)
        if size:  # a placed tile label (LABEL layer)
            named = True
            if labels:
                tile_labels.append((float(px), float(py), float(size[0]), str(text)))
        elif str(text).strip():
            named = True
            if labels or str(text) != part.name:
                texts.append((float(px), float(py), min(h, 3.0) if str(text) != part.name else h, str(text)))
        else:
            crosses.append((float(px), float(py)))
    return named


def drawing(lay: Layout, *, kerf_mm: float = 0.0, labels: bool = True) -> Drawing:
    """The cut drawing of a layout.

    Parameters
    ----------
    lay : Layout
    kerf_mm : float
        Laser kerf width.  Cut paths move outward by ``kerf_mm / 2`` (outer
        contours grow, inner contours and pin holes shrink) so the parts come
        out at nominal size.
    labels : bool
        Add each part's name on the MARK layer, and a sheet's tile labels on
        the LABEL layer.

    Notes
    -----
    The parts are drawn at :attr:`Layout.cut_items` (laid flat when their
    deployed footprints overlap).  A listed hole is a HOLES circle, never
    also a CUT contour.  Marks whose text is empty become hinge crosses; the
    others are texts.
    A part without any text mark gets its name at its pole of
    inaccessibility (a sheet that labels its tiles is not labelled again).
    """
    import shapely
    from shapely import affinity
    from shapely.ops import polylabel

    from ...core.errors import ExportError

    if not np.isfinite(kerf_mm) or kerf_mm < 0:
        raise ExportError(f"kerf {kerf_mm!r} mm is invalid; give a kerf width >= 0 (e.g. 0.15)")
    half = 0.5 * float(kerf_mm)
    inner: list = []
    outer: list = []
    holes: list = []
    texts: list = []
    crosses: list = []
    tile_labels: list = []
    for part, m in lay.cut_items:
        if part.outline.is_empty:
            raise ExportError(f"part {part.name!r} has an empty outline; nothing to cut")
        geom = affinity.affine_transform(_without_listed_holes(part.outline, part.holes), affine2d(m))
        if half > 0:
            geom = geom.buffer(half, join_style="round", quad_segs=8)
        geom = shapely.make_valid(geom) if not geom.is_valid else geom
        for poly in _polygons(geom):
            if poly.geom_type != "Polygon" or poly.is_empty:
                continue
            poly = shapely.geometry.polygon.orient(poly, 1.0)
            outer.append(np.asarray(poly.exterior.coords)[:-1])
            inner.extend(np.asarray(r.coords)[:-1] for r in poly.interiors)
        for x, y, r in part.holes:
            (px, py), = placed_points([[x, y]], m)
            if r - half <= 0:
                raise ExportError(f"part {part.name!r}: pin hole radius {r} mm is not larger than half the kerf "
                                  f"{half} mm")
            holes.append((float(px), float(py), float(r) - half))
        named = _marks(part, m, labels, texts, crosses, tile_labels)
        h = label_height(part.outline)
        if labels and not named and part.kind != -1:  # a sheet's name would land anywhere, necks included
            polys = _polygons(part.outline)
            for poly in polys:
                if poly.area >= 0.5 * part.outline.area / max(1, len(polys)):
                    c = polylabel(poly, tolerance=0.1)
                    (px, py), = placed_points([[c.x, c.y]], m)
                    texts.append((float(px), float(py), h, part.name))
                    break
    pts = np.vstack(outer) if outer else np.zeros((1, 2))
    bounds = np.array([*pts.min(axis=0), *pts.max(axis=0)])
    if lay.flat is not None:  # say why the drawing is not the deployed panel, below the parts
        texts.append((float(0.5 * (bounds[0] + bounds[2])), float(bounds[1] - 4.0), 3.0, FLAT_NOTE))
    return Drawing(tuple(inner), tuple(outer), tuple(holes), tuple(texts), tuple(crosses), bounds,
                   tuple(tile_labels))

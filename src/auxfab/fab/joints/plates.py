"""Print plates: footprints laid flat on a bed without overlap (shelf packing).

Each footprint is turned to its minimum-area bounding rectangle (long side
along x), then placed left to right in shelves of decreasing height, with
``gap`` mm between parts and from the bed edge; a new plate starts when a
shelf does not fit.
"""

from __future__ import annotations

import math

import numpy as np

from ...core.errors import FabricationError
from ..parts import Plate

__all__ = ["pack_plates", "footprint_on_plate", "check_sheet_fits", "SheetTooLarge", "PartTooLarge"]


def _best_turn(poly) -> float:
    """Angle (rad) that turns ``poly`` to its minimum-area bounding rectangle, long side along x."""
    rect = np.asarray(poly.minimum_rotated_rectangle.exterior.coords)[:4]
    e = rect[1] - rect[0]
    f = rect[2] - rect[1]
    long = e if np.hypot(*e) >= np.hypot(*f) else f
    return -math.atan2(long[1], long[0])


def _turned(poly, angle: float):
    from shapely import affinity

    return affinity.rotate(poly, angle, origin=(0.0, 0.0), use_radians=True)


def pack_plates(outlines, *, bed: tuple[float, float], gap: float = 5.0) -> list[Plate]:
    """Lay footprints flat on as many plates as needed.

    Parameters
    ----------
    outlines : sequence of shapely polygons
        Part footprints in part coordinates (mm).
    bed : (2,) float
        Bed width and depth (mm), e.g. ``FabricationSpec.bed_mm``.
    gap : float
        Distance kept between parts and from the bed edge (mm).

    Returns
    -------
    list of Plate
        ``items`` hold ``(part index, (4, 4) part -> bed transform)``; the
        transforms only turn about z and translate.

    Raises
    ------
    FabricationError
        When one footprint does not fit on the bed.
    """
    bw, bd = map(float, bed)
    if not (bw > 2 * gap and bd > 2 * gap):
        raise FabricationError(f"bed {bw:g}x{bd:g} mm is too small for {gap:g} mm margins")
    boxes = []
    for i, poly in enumerate(outlines):
        a = _best_turn(poly)
        x0, y0, x1, y1 = _turned(poly, a).bounds
        if x1 - x0 > bw - 2 * gap and y1 - y0 <= bw - 2 * gap and x1 - x0 <= bd - 2 * gap:
            a += math.pi / 2
            x0, y0, x1, y1 = _turned(poly, a).bounds
        if x1 - x0 > bw - 2 * gap + 1e-9 or y1 - y0 > bd - 2 * gap + 1e-9:
            w, d = x1 - x0, y1 - y0
            fit = max(min((bw - 2 * gap) / a, (bd - 2 * gap) / b) for a, b in ((w, d), (d, w)))
            raise PartTooLarge(fit, f"part {i} ({w:.0f}x{d:.0f} mm) does not fit on the {bw:g}x{bd:g} mm bed "
                                    f"with {gap:g} mm margins; use a smaller cell_mm or a larger bed_mm",
                               fields=("cell_mm", "bed_mm"))
        boxes.append((i, a, x0, y0, x1 - x0, y1 - y0))
    boxes.sort(key=lambda b: (-b[5], -b[4], b[0]))
    plates: list[list[tuple[int, np.ndarray]]] = [[]]
    x, y, shelf = gap, gap, 0.0
    for i, a, x0, y0, w, d in boxes:
        if x + w > bw - gap + 1e-9:  # next shelf
            x, y, shelf = gap, y + shelf + gap, 0.0
        if y + d > bd - gap + 1e-9:  # next plate
            plates.append([])
            x, y, shelf = gap, gap, 0.0
        c, s = math.cos(a), math.sin(a)
        t = np.eye(4)
        t[:2, :2] = [[c, -s], [s, c]]
        t[:2, 3] = (x - x0, y - y0)
        plates[-1].append((i, t))
        x += w + gap
        shelf = max(shelf, d)
    return [Plate(tuple(items), (bw, bd)) for items in plates if items]


def footprint_on_plate(poly, transform: np.ndarray):
    """A footprint moved by a plate item's ``(4, 4)`` transform (for previews and checks)."""
    from shapely import affinity

    t = np.asarray(transform, float)
    return affinity.affine_transform(poly, [t[0, 0], t[0, 1], t[1, 0], t[1, 1], t[0, 3], t[1, 3]])


def check_sheet_fits(outline, process: str, spec, gap: float, grid: tuple[int, int]) -> None:
    """Refuse a one-piece sheet larger than its bed: the print bed (``spec.bed_mm``, ``gap`` margins) or the
    laser bed (``spec.sheet_mm``; not checked when None).

    Raises
    ------
    FabricationError
        Naming ``--grid``, ``cell_mm`` and the bed's field (the CLI prints their flags).
    """
    cut = process == "cut"
    bed = spec.sheet_mm if cut else spec.bed_mm
    if bed is None:
        return
    x0, y0, x1, y1 = _turned(outline, _best_turn(outline)).bounds
    w, d = x1 - x0, y1 - y0
    margin = 0.0 if cut else gap
    if any(a <= bed[0] - 2 * margin + 1e-9 and b <= bed[1] - 2 * margin + 1e-9 for a, b in ((w, d), (d, w))):
        return
    what, field = ("laser bed", "sheet_mm") if cut else ("print bed", "bed_mm")
    edge = "" if cut else f" with {gap:g} mm margins"
    rows, cols = grid
    fit = max(min((bed[0] - 2 * margin) / a, (bed[1] - 2 * margin) / b) for a, b in ((w, d), (d, w)))
    raise SheetTooLarge(fit, f"the {rows}x{cols} sheet is {w:.0f} x {d:.0f} mm, larger than the {bed[0]:g} x "
                           f"{bed[1]:g} mm {what}{edge}; use fewer tiles (--grid), a smaller cell_mm or a "
                           f"larger {field}", fields=("cell_mm", field))


class SheetTooLarge(FabricationError):
    """A one-piece sheet larger than its bed; ``fit`` is the factor (< 1) that would make it fit."""

    def __init__(self, fit: float, message: str, *, fields: tuple[str, ...] = ()) -> None:
        super().__init__(message, fields=fields)
        self.fit = float(fit)



class PartTooLarge(SheetTooLarge):
    """One part larger than the print bed; ``fit`` is the factor (< 1) that would make it fit."""

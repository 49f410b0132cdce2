"""The bridge's neck sizing: the beam estimate of the strain, the allowable strain, and the finite-element
sizing of every distinct neck over the deployment range, narrowing the range where no neck holds.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ....core.errors import CellTooSmall, FabricationError, JointError
from .. import JointPreset
from ..neck_check import NeckLoad
from ..patch import PatchGeometry
from .necks import _neck_layout, _Necks, _sheet_polygon

__all__ = ["neck_strain", "choose_neck", "allowable_strain", "MIN_USEFUL_RANGE_DEG"]


def neck_strain(width: float, length: float, rotation: float) -> float:
    """Peak bending strain ``w |D| / (2 L)`` of a neck bent by ``rotation`` radians.

    >>> round(neck_strain(0.8, 10.0, math.radians(30)), 5)
    0.02094
    """
    return float(width * abs(rotation) / (2.0 * length))


def choose_neck(preset: JointPreset, *, thickness: float, kerf: float, rotation: float, fab_angle: float,
                max_length: float) -> tuple[float, float, list[str]]:
    """Neck width and length ``(w, L, warnings)`` within the strain and process limits.

    Parameters
    ----------
    rotation : float
        Largest relative rotation ``D`` (rad) of neighbours away from the
        fabrication angle over the deployment range.
    fab_angle : float
        Per-tile fabrication angle (rad); the gap beside a neck is about
        ``L sin(fab_angle)`` wide.
    max_length : float
        Longest neck the cell allows (mm).
    """
    p = preset.params
    warnings: list[str] = []
    process = p["process"]
    w_min = 2 * p["nozzle_mm"] if process == "print" else thickness
    limit = "two nozzle widths" if process == "print" else "the material thickness"
    where = f"joint preset {preset.name!r}"
    if p["width_mm"] == "auto":
        w = w_min
    else:
        w = float(p["width_mm"])
        if w < w_min - 1e-9:
            raise JointError(f"{where}: width_mm {w:g} is below {limit} ({w_min:g} mm) for a {process} neck")
    eps = allowable_strain(p)
    need = [w * rotation / (2 * eps), 2 * w]  # strain, and a neck at least twice as long as wide
    if process == "cut" and kerf > 0:
        need.append(2 * kerf / max(math.sin(fab_angle), 1e-6))
    if 2 * w > max_length + 1e-9:
        raise CellTooSmall(f"the cell is too small for the joint: a {w:g} mm neck needs at least {2 * w:g} mm of "
                               f"length but the cell allows {max_length:.2f} mm; use a larger cell_mm",
                               fields=("cell_mm",), scale=2 * w / max_length)
    if p["length_mm"] == "auto":
        length = math.ceil(max(need) * 100) / 100
        if length > max_length + 1e-9:
            length = math.floor(max_length * 100) / 100
            warnings.append(
                f"no neck keeps the strain within {eps:g}: a {w:g} mm wide neck needs L >= {max(need):.2f} mm but "
                f"the cell allows {length:.2f} mm, so the peak strain is {neck_strain(w, length, rotation):.4f}; "
                f"use a larger cell_mm, a narrower deployment range (max_angle_deg) or a more flexible material")
    else:
        length = float(p["length_mm"])
        if length > max_length + 1e-9:
            raise FabricationError(f"{where}: length_mm {length:g} is longer than the cell allows "
                                   f"({max_length:.2f} mm, max_length_fraction of the shortest side)")
        strain = neck_strain(w, length, rotation)
        if strain > eps:
            warnings.append(f"neck strain {strain:.4f} exceeds the allowable {eps:g}; lengthen the neck to "
                            f"{need[0]:.2f} mm or narrow the range")
    return w, length, warnings


def allowable_strain(p: Mapping[str, Any]) -> float:
    """The allowable strain of a bridge preset: its number, or its material's ``service`` value.

    ``allowable_strain = "auto"`` takes ``materials.<material>.<service>_strain``
    from the preset's materials table (``service`` is ``"few-cycles"`` or
    ``"cyclic"``).
    """
    value = p["allowable_strain"]
    if value != "auto":
        return float(value)
    table = p["materials"]
    material = p["material"]
    if material not in table:
        known = ", ".join(sorted(table)) or "none"
        raise JointError(f"material {material!r} is not in the preset's materials table (it has {known}); "
                         "add it with its allowable strains, or give allowable_strain as a number")
    key = p["service"].replace("-", "_") + "_strain"
    return float(table[material][key])


#: The narrowest deployment range (per-tile degrees) worth building: auxfab narrows a preset's range no further.
MIN_USEFUL_RANGE_DEG = 10.0


def _relative_rotations(geom: PatchGeometry, lo: float, hi: float, angle_deg: float) -> tuple[float, float]:
    """Rotation (rad) of a hinge's second tile relative to its first, from the fabrication angle to ``lo``, ``hi``."""
    h = geom.hinge_list[0]

    def rel(deg: float) -> float:
        m = geom.matrices(math.radians(deg))
        return math.atan2(m[h.t2, 1, 0], m[h.t2, 0, 0]) - math.atan2(m[h.t1, 1, 0], m[h.t1, 0, 0])

    base = rel(angle_deg)
    return tuple(float((rel(x) - base + math.pi) % (2 * math.pi) - math.pi) for x in (lo, hi))  # type: ignore


def _larger_cell(cell: float, factor: float) -> float:
    """A cell ``factor`` (and 15 %) larger, rounded up to 5 mm.

    >>> _larger_cell(40.0, 1.6)
    75.0
    """
    return float(5 * math.ceil(cell * factor * 1.15 / 5))


def _size_in_range(geom: PatchGeometry, preset: JointPreset, tiles: list, hp: np.ndarray, rng: tuple[float, float],
                   angle_deg: float, *, cut: tuple[float, float], cell: float):
    """``(sized, range, rotations, warnings, choice)``: the FE-sized necks, the range narrowed if they must be.

    ``cut`` is the sheet's ``(thickness, kerf)`` (mm), ``cell`` the cell size.

    When no neck the cell allows keeps the strain within the allowable over
    ``rng``, the range is narrowed about the fabrication angle in proportion
    to the excess (bending strain is about linear in the rotation), down to
    :data:`MIN_USEFUL_RANGE_DEG`; below that the refusal names the cell that
    would do.  ``choice`` is ``("strain", warning)`` when narrowed, else None.
    """
    p = preset.params
    allowable = allowable_strain(p)
    max_length = p["max_length_fraction"] * geom.shortest_side
    quad = max(3, int(p["segments"]) // 4)
    lo, hi = rng
    thickness, kerf = cut
    for _ in range(4):
        rotations = _relative_rotations(geom, lo, hi, angle_deg)
        w, length, warns = choose_neck(preset, thickness=thickness, kerf=kerf, rotation=max(abs(r) for r in rotations),
                                       fab_angle=math.radians(angle_deg), max_length=max_length)
        try:
            sized = _size_necks(geom, preset, tiles, hp, (w, length), NeckLoad(rotations, allowable), max_length, quad)
        except _NeckRefusal as exc:
            width = hi - lo
            if p["length_mm"] != "auto":  # the preset's own neck: the auto length is the fix that is known to work
                raise FabricationError(f"{exc}; use length_mm = \"auto\" (the preset fixes L), or a narrower "
                                       "deployment range (max_angle_deg in the preset)", fields=("cell_mm",)) from None
            if width <= MIN_USEFUL_RANGE_DEG + 1e-6:
                raise FabricationError(f"{exc}; {_strain_fix(exc, cell, allowable, width)}",
                                       fields=("cell_mm",)) from None
            width = max(MIN_USEFUL_RANGE_DEG, width * min(0.9, 0.95 * allowable / max(exc.peak, 1e-9)))
            lo, hi = _about(angle_deg, width, rng)
            continue
        choice = None if (lo, hi) == tuple(rng) else ("strain", (
            f"deployment range narrowed from [{rng[0]:g}, {rng[1]:g}] to [{lo:g}, {hi:g}] degrees: over the full range "
            f"no {p['material']} neck the cell allows (L <= {max_length:.2f} mm) keeps the strain within "
            f"{100 * allowable:g}%"))
        return sized, (lo, hi), rotations, warns, choice
    raise FabricationError("internal error: the range narrowing did not end")  # pragma: no cover


def _about(angle: float, width: float, rng: tuple[float, float]) -> tuple[float, float]:
    """A range of ``width`` degrees about ``angle`` inside ``rng``, rounded to 0.01 degree."""
    lo = max(rng[0], angle - width / 2)
    hi = min(rng[1], lo + width)
    return round(max(rng[0], hi - width), 2), round(hi, 2)


def _strain_fix(exc: _NeckRefusal, cell: float, allowable: float, width: float) -> str:
    """The fix of a neck refused over a range of ``width`` degrees: a cell whose necks are long enough."""
    return (f"even over {width:g} degrees; use --cell {_larger_cell(cell, exc.peak / allowable):g} "
            "(the neck may grow with the cell)")


class _NeckRefusal(FabricationError):
    """A neck refused by its FE check; ``peak`` is its strain."""

    def __init__(self, message: str, peak: float) -> None:
        super().__init__(message, fields=("cell_mm",))
        self.peak = peak


@dataclass(frozen=True, eq=False)
class _Sized:
    """Necks sized by the finite-element check."""

    width: float
    length: float
    necks: _Necks
    sheet: Any
    checks: list       # NeckCheck per hinge (congruent necks share one)
    field: Any         # the worst neck's NeckField
    steps: int


def _size_necks(geom: PatchGeometry, preset: JointPreset, tiles: list, hp: np.ndarray, neck: tuple[float, float],
                load: NeckLoad, max_length: float, quad: int) -> _Sized:
    """Lengthen (then widen) the necks, starting at ``neck`` = ``(w, L)``, until every one passes its FE check.

    Bending strain falls about as ``1 / L``, the forced shortening
    ``D^2 / 12`` does not, so the length is scaled by the ratio of the
    bending part to what the allowable leaves of it;
    a straight neck that would buckle is widened (Euler's strain grows as
    ``w^2``), within ``w <= L / 3``.  The tile corners must hold the neck
    (``corner_width_factor``), as before.
    """
    p = preset.params
    (w, length), allowable = neck, load.allowable
    auto_l, auto_w = p["length_mm"] == "auto", p["width_mm"] == "auto"
    rotation = max(abs(r) for r in load.rotations)
    forced = rotation ** 2 / 12  # the shortening of a straight neck: it does not fall with L
    if auto_l:
        length = _start_length(w, length, rotation, allowable, max_length)
    for step in range(12):
        necks = _neck_layout(geom, tiles, hp, w, length, quad)
        while auto_l and necks.min_corner < p["corner_width_factor"] * w and length * 1.1 <= max_length:
            length = math.ceil(length * 110) / 100
            necks = _neck_layout(geom, tiles, hp, w, length, quad)
        sheet = _sheet_polygon(necks, p["nozzle_mm"] if p["process"] == "print" else p["kerf_mm"])
        checks, field = _fe_checks(geom, tiles, necks, hp, sheet, w, length, load)
        worst = max(checks, key=lambda c: c.peak_strain)
        buckle = min(checks, key=lambda c: math.inf if c.buckling_safety is None else c.buckling_safety)
        over = worst.peak_strain / allowable
        buckles = buckle.buckling_safety is not None and buckle.buckling_safety < 1.0
        if over <= 1.0 and not buckles:
            return _Sized(w, length, necks, sheet, checks, field, step)
        if over > 1.0 and auto_l and length < max_length - 1e-6:
            bend = max(worst.peak_strain - forced, 0.5 * worst.peak_strain)  # the part that falls as 1 / L
            scale = bend / max(allowable - (worst.peak_strain - bend), 0.25 * allowable)
            length = min(math.floor(max_length * 100) / 100, math.ceil(length * max(scale, 1.02) * 1.02 * 100) / 100)
            continue
        if buckles and auto_w and w < length / 3 - 1e-6:
            w = min(length / 3, math.ceil(w * 1.05 / math.sqrt(buckle.buckling_safety) * 100) / 100)
            continue
        break
    raise _refusal(worst if over > 1.0 else buckle, w, length, max_length, allowable, p)


def _start_length(w: float, length: float, rotation: float, allowable: float, max_length: float) -> float:
    """A first neck length near the FE answer: bending takes what the shortening ``D^2 / 12`` leaves (x 1.3)."""
    room = max(allowable - rotation ** 2 / 12, 0.25 * allowable)
    return min(math.floor(max_length * 100) / 100, max(length, math.ceil(130 * w * rotation / (2 * room)) / 100))


def _refusal(check: Any, w: float, length: float, max_length: float, allowable: float,
             p: Mapping[str, Any]) -> _NeckRefusal:
    """The error of a neck that no size within the process limits and the cell lets survive."""
    sizes = f"w = {w:g} mm, L = {length:g} mm (the cell allows L <= {max_length:.2f} mm)"
    if check.peak_strain > allowable:
        what = (f"the neck at hinge {check.hinge} reaches {100 * check.peak_strain:.2f}% strain (finite elements) "
                f"against the {p['material']} allowable {100 * allowable:g}% at {sizes}")
    else:
        what = (f"the straight neck at hinge {check.hinge} shortens by {100 * check.compression:.2f}% at the end of "
                f"the range, beyond its Euler buckling strain {100 * check.buckling_strain:.2f}%, at {sizes}")
    return _NeckRefusal(what, check.peak_strain if check.peak_strain > allowable else allowable * 1.5)


#: Triangle edges across a neck in the FE model (the strain at a filleted root converges to ~2 % at 4).
MESH_PER_WIDTH = 4.0


def _fe_checks(geom: PatchGeometry, tiles: list, necks: _Necks, hp: np.ndarray, sheet: Any, w: float,
               length: float, load: NeckLoad) -> tuple[list, Any]:
    """The FE check of every hinge's neck, each distinct neck (:func:`..neck_check.neck_key`) solved once."""
    from ....core.records import NeckField
    from ..neck_check import NeckShape, check_neck, neck_key, neck_model

    cache: dict[tuple, Any] = {}
    checks = []
    worst = None
    for j, h in enumerate(geom.hinge_list):
        region = neck_model(sheet, hp[j], tiles[h.t1], tiles[h.t2], width=w, length=length)[0]
        axis = necks.axes[j]
        key = (neck_key(region, hp[j]), axis is None)
        if key not in cache:
            shape = NeckShape(w, length, axis is not None,
                              None if axis is None else (math.cos(axis), math.sin(axis)), necks.roots[j])
            chk, field = check_neck(sheet, j, hp[j], tiles[h.t1], tiles[h.t2], shape, load,
                                    mesh_per_width=MESH_PER_WIDTH)
            cache[key] = chk
            if worst is None or chk.peak_strain > worst.peak:
                worst = NeckField(j, region, field.points, field.strain, field.peak, tuple(field.at), load.allowable,
                                  axis is None)
        checks.append(cache[key])
    return checks, worst


def _fe_record(sized: _Sized, allowable: float) -> dict[str, Any]:
    """The FE figures of the report: the peak, the safety factors, and one record per hinge."""
    peak = max(c.peak_strain for c in sized.checks)
    buckling = [c.buckling_safety for c in sized.checks if c.buckling_safety is not None]
    return {
        "peak_strain": peak, "allowable_strain": allowable, "safety_factor": allowable / peak if peak else math.inf,
        "min_buckling_safety_factor": min(buckling) if buckling else None,
        "distinct_necks": len({c.hinge for c in sized.checks}), "resize_steps": sized.steps,
        "necks": [{**c.to_dict(), "hinge": j, "same_as": c.hinge, "bent": c.buckling_strain is None}
                  for j, c in enumerate(sized.checks)],
    }

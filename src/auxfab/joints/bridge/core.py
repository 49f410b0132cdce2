"""Thin bridges: the tiles of a sheet joined directly at each hinge by a neck.

The sheet is laid out deployed at the fabrication angle ``theta_f``.  At
every hinge ``H`` both tiles are trimmed back to a circle of radius ``L / 2``
about ``H`` and a straight neck of width ``w`` crosses the circle through
``H``; its free length is ``L`` and its middle, the bending centre, stays on
the hinge, so the sheet deploys with the tessellation's kinematics.

The neck's direction is chosen so both ends land as deep inside their tile
corners as possible.  Where no straight line through ``H`` puts both roots
inside their corners (the neck would hang over a corner's side, so the tip,
not the neck, would be the weakest section), the neck is bent at ``H``: each
arm runs along the middle of its own corner and a disc of diameter ``w``
rounds the bend.  Its free length is still ``L`` and its moment under the
relative rotation is uniform along it, so the strain below holds for both
shapes; the report's ``details["bridge"]["bent_necks"]`` counts the bent ones and
``narrow_necks`` those whose corner is narrower than the neck even so.  Moving away from
``theta_f`` the neighbours turn by
``D = 2 |theta - theta_f|`` relative to each other; a beam of length ``L``
bent by ``D`` has curvature ``D / L``, so the peak surface strain is
``w D / (2 L)`` (Euler-Bernoulli, the neck bends in its plane).  Laying the
sheet out mid-range halves ``D``.

``w`` and ``L`` are chosen (``"auto"``) as the narrowest neck the process
allows (print: two nozzle widths; cut: the material thickness) and the
shortest length that keeps the strain within the allowable strain and every
gap of a laser-cut sheet at least two kerfs wide.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import CellTooSmall, FabricationError, JointError
from ...geometry import close_cracks
from ...parts import Part
from ...records import Checks, FabricationReport, FabricationSpec, RangeChoice
from ...solids import SolidCheck, check_solid, extrude, part_wall
from .. import JointPreset
from ..patch import PatchGeometry, corner_width, longest_arc

__all__ = ["build_bridge", "neck_strain", "choose_neck"]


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


def build_bridge(geom: PatchGeometry, preset: JointPreset,
                 spec: FabricationSpec) -> tuple[tuple[Part], FabricationReport]:
    """One bridged sheet of the patch, laid out deployed at the fabrication angle.

    The steps: the range and fabrication angle (:func:`deploy_range`,
    :func:`_open_angle` when a gap would be too narrow), the beam-estimate
    neck (:func:`choose_neck`), the FE sizing of every distinct neck
    (:func:`_size_necks`), and the one-body sheet.

    Parameters
    ----------
    geom : PatchGeometry
        The patch in millimetres.
    preset : JointPreset
        A ``bridge`` preset.
    spec : FabricationSpec
        ``height_mm`` is the sheet's thickness unless the preset fixes
        ``thickness_mm``; ``kerf_mm`` None takes the preset's kerf.

    Returns
    -------
    parts : (Part,)
        A single part ``"sheet"`` (kind -1), one connected body with holes.
    report : FabricationReport
        ``details["bridge"]`` holds ``w``, ``L``, the angles, the FE peak
        strain and ``necks`` (one :class:`NeckCheck` record per hinge);
        ``strain_field`` the worst neck's field.

    Raises
    ------
    FabricationError
        No neck within the process limits and the cell survives, or a gap
        is too narrow at every fabrication angle; it says what to change.
    """
    p = preset.params
    thickness = spec.height_mm if p["thickness_mm"] == "auto" else float(p["thickness_mm"])
    kerf = float(p["kerf_mm"]) if spec.kerf_mm is None else spec.kerf_mm
    lo, hi, angle_deg = deploy_range(geom, p, spec.angle_deg)
    allowable = allowable_strain(p)
    requested = (lo, hi)
    angle_deg, warnings, (lo, hi), moved = _open_angle(
        geom, preset, thickness, kerf, (lo, hi), angle_deg, cell=spec.cell_mm,
        fixed=spec.angle_deg is not None or p["fabrication_angle_deg"] != "mid")
    theta_f = math.radians(angle_deg)
    tiles = geom.placed_polygons(theta_f)
    hp = geom.hinge_points(theta_f)
    _fits_bed(tiles, p, spec, (geom.rows, geom.cols))  # before the FE: a sheet too large is refused at once
    sized, (lo, hi), rotations, warns, narrowed = _size_in_range(
        geom, preset, tiles, hp, (lo, hi), angle_deg, thickness=thickness, kerf=kerf, cell=spec.cell_mm)
    rotation = max(abs(r) for r in rotations)
    why = narrowed or moved  # the preset's range could not be met: the one warning line, and the manifest's record
    choice = None if why is None else RangeChoice(requested, (lo, hi), angle_deg, why[0], why[1])
    if choice is not None:
        warnings.append(choice.detail)
    w, length, necks = sized.width, sized.length, sized.necks
    warnings += [x for x in warns if "no neck keeps" not in x and "exceeds the allowable" not in x] + \
        _neck_warnings(necks, len(geom.hinge_list), w, p["corner_width_factor"])
    min_gap = _min_gap(geom, tiles, necks, length)
    _check_gap(p, kerf, min_gap, angle_deg)
    part, chk = _sheet_part(geom, necks, hp, thickness, sized.sheet)
    bridge = {
        "width_mm": w, "length_mm": length, "material": p["material"], "process": p["process"],
        "thickness_mm": thickness, "kerf_mm": kerf,
        "fabrication_angle_deg": angle_deg, "deploy_range_deg": [lo, hi],
        "peak_relative_rotation_deg": math.degrees(rotation), "beam_strain": neck_strain(w, length, rotation),
        **_fe_record(sized, allowable),
        "min_corner_width_mm": necks.min_corner, "min_gap_mm": float(min_gap),
        "hinges": len(geom.hinge_list), "holes": len(part.outline.interiors),
        "bent_necks": len(necks.kinked), "narrow_necks": len(necks.narrow),
    }
    checks = Checks(  # measured on the sheet's solid: check_solid, and its thinnest section (the necks)
        watertight=chk.watertight, manifold=chk.status == "NoError", max_interference_mm3=None,
        min_wall_mm=part_wall(part.mesh, cap=max(5.0, 2 * w))[0], peak_bridge_strain=bridge["peak_strain"],
        extra={"components": chk.components, "strain_safety_factor": bridge["safety_factor"],
               "buckling_safety_factor": bridge["min_buckling_safety_factor"]})
    report = FabricationReport(
        "bridge", {**preset.as_dict(), **{k: v for k, v in bridge.items() if k != "necks"}}, (geom.rows, geom.cols),
        spec.cell_mm, thickness, kerf, (lo, hi), angle_deg, checks, tuple(warnings), {"bridge": bridge},
        strain_field=sized.field, range_choice=choice)
    return (part,), report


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


def _relative_rotations(geom: PatchGeometry, lo: float, hi: float, angle_deg: float) -> tuple[float, float]:
    """Rotation (rad) of a hinge's second tile relative to its first, from the fabrication angle to ``lo``, ``hi``."""
    h = geom.hinge_list[0]

    def rel(deg: float) -> float:
        m = geom.matrices(math.radians(deg))
        return math.atan2(m[h.t2, 1, 0], m[h.t2, 0, 0]) - math.atan2(m[h.t1, 1, 0], m[h.t1, 0, 0])

    base = rel(angle_deg)
    return tuple(float((rel(x) - base + math.pi) % (2 * math.pi) - math.pi) for x in (lo, hi))  # type: ignore


def _fits_bed(tiles: list, p: Mapping[str, Any], spec: FabricationSpec, grid: tuple[int, int]) -> None:
    """Refuse a sheet whose placed tiles are already larger than the print or laser bed."""
    import shapely

    from ..plates import check_sheet_fits

    check_sheet_fits(shapely.union_all(tiles).convex_hull, p["process"], spec, 5.0, grid)


def _check_gap(p: Mapping[str, Any], kerf: float, min_gap: float, angle_deg: float) -> None:
    """Refuse a sheet whose narrowest gap (after FE sizing) the process would close."""
    need, what = _gap_need(p, kerf)
    if min_gap < need - 1e-9:
        raise FabricationError(f"a gap of the sheet is {min_gap:.2f} mm, narrower than {what} ({need:g} mm), "
                               f"at the fabrication angle {angle_deg:g} degrees; use a larger --cell, another "
                               "--angle, or a shorter neck", fields=("cell_mm",))


def _gap_need(p: Mapping[str, Any], kerf: float) -> tuple[float, str]:
    """The narrowest gap between tiles the process keeps open, and its name."""
    if p["process"] == "print":
        return 2 * p["nozzle_mm"], "2 nozzle widths"
    return 2 * kerf, "2 x kerf"


#: The narrowest deployment range (per-tile degrees) worth building: auxfab narrows a preset's range no further.
MIN_USEFUL_RANGE_DEG = 10.0


def _layout_gap(geom: PatchGeometry, preset: JointPreset, thickness: float, kerf: float, rng: tuple[float, float],
                a: float) -> float:
    """The narrowest gap of the layout at fabrication angle ``a`` with the neck the FE sizing starts from."""
    p = preset.params
    quad = max(3, int(p["segments"]) // 4)
    max_length = p["max_length_fraction"] * geom.shortest_side
    rots = _relative_rotations(geom, rng[0], rng[1], a)
    w, length, _ = choose_neck(preset, thickness=thickness, kerf=kerf, rotation=max(abs(r) for r in rots),
                               fab_angle=math.radians(a), max_length=max_length)
    if p["length_mm"] == "auto":  # the gaps of the neck the FE sizing starts from
        length = _start_length(w, length, max(abs(r) for r in rots), allowable_strain(p), max_length)
    tiles = geom.placed_polygons(math.radians(a))
    necks = _neck_layout(geom, tiles, geom.hinge_points(math.radians(a)), w, length, quad)
    return _min_gap(geom, tiles, necks, length)


def _open_angle(geom: PatchGeometry, preset: JointPreset, thickness: float, kerf: float, rng: tuple[float, float],
                angle_deg: float, *, fixed: bool, cell: float) -> tuple[float, list[str], tuple[float, float], Any]:
    """``(angle, warnings, range, choice)``: the fabrication angle whose gaps stay open, and the range about it.

    ``angle_deg``, or the nearest angle of the range whose gaps stay open;
    when none does, the range keeps its width and moves up to the first
    angle (below the tessellation's own collisions and its fully open state)
    whose gaps are open, and ``choice`` is ``("gap", warning)``.  Gaps are
    measured on the layout with the beam-estimate neck (FE sizing only
    lengthens it).  A fixed angle (``--angle`` or the preset's) is kept; the
    caller then reports a narrow gap as an error.
    """
    need, what = _gap_need(preset.params, kerf)
    lo, hi = rng
    tried = []
    candidates = [angle_deg] if fixed else sorted(
        {round(float(a), 2) for a in np.arange(lo + 1.0, hi - 0.5, 1.0)} | {angle_deg},
        key=lambda a: abs(a - angle_deg))[:12]
    for a in candidates:
        tried.append((a, _layout_gap(geom, preset, thickness, kerf, rng, a)))
        if tried[-1][1] >= need - 1e-9:
            moved = [] if a == angle_deg else [
                f"fabrication angle moved from {angle_deg:g} to {a:g} degrees: at {angle_deg:g} a gap between "
                f"tiles is {tried[0][1]:.2f} mm, narrower than {what} ({need:g} mm)"]
            return a, moved, rng, None
    if fixed:
        raise FabricationError(f"a gap of the sheet is {tried[0][1]:.2f} mm, narrower than {what} ({need:g} mm), "
                               f"at the fabrication angle {angle_deg:g} degrees; use another --angle (or \"mid\" in "
                               "the preset) or a larger --cell", fields=("cell_mm",))
    top = math.floor(math.degrees(min(geom.open_angle(), geom.body_collision_angle(geom.open_angle()))) * 100) / 100
    width = hi - lo
    for a in np.arange(math.floor(hi) + 1.0, top - 0.5, 1.0):  # the preset's width, moved up to open gaps
        window = (max(0.0, min(a - width / 2, top - width)), min(top, max(a - width / 2, 0.0) + width))
        tried.append((float(a), _layout_gap(geom, preset, thickness, kerf, window, float(a))))
        if tried[-1][1] >= need - 1e-9:
            best = max(tried[:-1], key=lambda t: t[1])
            return float(a), [], window, ("gap", (
                f"deployment range moved from [{lo:g}, {hi:g}] to [{window[0]:g}, {window[1]:g}] degrees, laid out at "
                f"{a:g}: in [{lo:g}, {hi:g}] a gap between tiles is at best {best[1]:.2f} mm, narrower than {what} "
                f"({need:g} mm)"))
    best = max(tried, key=lambda t: t[1])
    fix = (f"use --cell {_larger_cell(cell, need / max(best[1], 1e-9)):g} (gaps grow with the cell)"
           if best[1] > 0.05 * need else "use --kerf 0 or another input (the tiles touch)")
    raise FabricationError(f"a gap between tiles is narrower than {what} ({need:g} mm) at every fabrication angle "
                           f"up to {top:g} degrees, where the tiles collide or the panel is fully open (at best "
                           f"{best[1]:.2f} mm at {best[0]:g}); {fix}", fields=("cell_mm",))


def _larger_cell(cell: float, factor: float) -> float:
    """A cell ``factor`` (and 15 %) larger, rounded up to 5 mm.

    >>> _larger_cell(40.0, 1.6)
    75.0
    """
    return float(5 * math.ceil(cell * factor * 1.15 / 5))


def _size_in_range(geom: PatchGeometry, preset: JointPreset, tiles: list, hp: np.ndarray, rng: tuple[float, float],
                   angle_deg: float, *, thickness: float, kerf: float, cell: float):
    """``(sized, range, rotations, warnings, choice)``: the FE-sized necks, the range narrowed if they must be.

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
    for _ in range(4):
        rotations = _relative_rotations(geom, lo, hi, angle_deg)
        w, length, warns = choose_neck(preset, thickness=thickness, kerf=kerf, rotation=max(abs(r) for r in rotations),
                                       fab_angle=math.radians(angle_deg), max_length=max_length)
        try:
            sized = _size_necks(geom, preset, tiles, hp, w, length, rotations, allowable, max_length, quad)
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


def _size_necks(geom: PatchGeometry, preset: JointPreset, tiles: list, hp: np.ndarray, w: float, length: float,
                rotations: tuple[float, float], allowable: float, max_length: float, quad: int) -> _Sized:
    """Lengthen (then widen) the necks until every one passes its FE check, or refuse.

    Bending strain falls about as ``1 / L``, the forced shortening
    ``D^2 / 12`` does not, so the length is scaled by the ratio of the
    bending part to what the allowable leaves of it;
    a straight neck that would buckle is widened (Euler's strain grows as
    ``w^2``), within ``w <= L / 3``.  The tile corners must hold the neck
    (``corner_width_factor``), as before.
    """
    p = preset.params
    auto_l, auto_w = p["length_mm"] == "auto", p["width_mm"] == "auto"
    rotation = max(abs(r) for r in rotations)
    forced = rotation ** 2 / 12  # the shortening of a straight neck: it does not fall with L
    if auto_l:
        length = _start_length(w, length, rotation, allowable, max_length)
    for step in range(12):
        necks = _neck_layout(geom, tiles, hp, w, length, quad)
        while auto_l and necks.min_corner < p["corner_width_factor"] * w and length * 1.1 <= max_length:
            length = math.ceil(length * 110) / 100
            necks = _neck_layout(geom, tiles, hp, w, length, quad)
        sheet = _sheet_polygon(necks)
        checks, field = _fe_checks(geom, tiles, necks, hp, sheet, w, length, rotations, allowable)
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
               length: float, rotations: tuple[float, float], allowable: float) -> tuple[list, Any]:
    """The FE check of every hinge's neck, each distinct neck (:func:`neck_key`) solved once."""
    from ...records import NeckField
    from ..neck_check import check_neck, neck_key, neck_model

    cache: dict[tuple, Any] = {}
    checks = []
    worst = None
    for j, h in enumerate(geom.hinge_list):
        region = neck_model(sheet, hp[j], tiles[h.t1], tiles[h.t2], width=w, length=length)[0]
        axis = necks.axes[j]
        key = (neck_key(region, hp[j]), axis is None)
        if key not in cache:
            chk, field = check_neck(sheet, j, hp[j], tiles[h.t1], tiles[h.t2], width=w, length=length,
                                    rotations=rotations, allowable=allowable, straight=axis is not None,
                                    direction=None if axis is None else (math.cos(axis), math.sin(axis)),
                                    roots=necks.roots[j], mesh_per_width=MESH_PER_WIDTH)
            cache[key] = chk
            if worst is None or chk.peak_strain > worst.peak:
                worst = NeckField(j, region, field.points, field.strain, field.peak, tuple(field.at), allowable,
                                  axis is None)
        checks.append(cache[key])
    return checks, worst


def deploy_range(geom: PatchGeometry, p: Mapping[str, Any], angle_deg: float | None) -> tuple[float, float, float]:
    """``(lo, hi, fabrication angle)`` in degrees: from ``min_angle_deg`` to the first collision or the cap."""
    lo = float(p["min_angle_deg"])
    cap = min(math.radians(p["max_angle_deg"]), geom.open_angle())
    hi = math.degrees(min(cap, geom.body_collision_angle(cap)))
    hi = math.floor(hi * 100) / 100
    if hi <= lo:
        raise FabricationError(f"the deployment range [{lo:g}, {hi:g}] degrees is empty: tiles collide before "
                               f"min_angle_deg; lower min_angle_deg")
    if angle_deg is None:
        angle_deg = 0.5 * (lo + hi) if p["fabrication_angle_deg"] == "mid" else float(p["fabrication_angle_deg"])
    angle_deg = float(angle_deg)
    if not lo < angle_deg <= hi:
        raise FabricationError(f"fabrication angle {angle_deg:g} degrees is outside the deployment range "
                               f"({lo:g}, {hi:g}]; tiles touch along their edges at 0")
    return lo, hi, angle_deg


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


def _sheet_polygon(necks: _Necks):
    """The one-body sheet polygon (trimmed tiles and necks), small slivers of holes dropped."""
    import shapely

    sheet = close_cracks(shapely.union_all(necks.trimmed + necks.necks))  # no zero-width slits to cut
    if sheet.geom_type == "MultiPolygon":  # slivers of the buffers (under 0.001 mm²) are dropped
        pieces = [g for g in sheet.geoms if g.area > 1e-3]
        sheet = pieces[0] if len(pieces) == 1 else sheet
    if sheet.geom_type != "Polygon":
        n = len(getattr(sheet, "geoms", []))
        raise FabricationError(f"the bridged sheet falls apart into {n} pieces (the tile corners do not face each "
                               "other across a hinge); use a shorter neck (length_mm) or a larger cell_mm",
                               fields=("cell_mm",))
    sheet = shapely.Polygon(sheet.exterior, [r for r in sheet.interiors if shapely.Polygon(r).area > 1e-6])
    # vertices closer than a micrometre (where fillets meet trim arcs) would coincide in the solid's single precision
    return sheet.simplify(1e-3, preserve_topology=True)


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

"""The bridge builder: the deployment range and fabrication angle, the gaps the process must keep open,
the sized necks and the one-body sheet with its report (:func:`build_bridge`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ....core.errors import FabricationError
from ....core.records import Checks, FabricationReport, FabricationSpec, RangeChoice
from ...parts import Part
from ...walls import part_wall
from .. import JointPreset
from ..patch import PatchGeometry
from .necks import _min_gap, _neck_layout, _neck_warnings, _sheet_part
from .sizing import (
    _fe_record,
    _larger_cell,
    _relative_rotations,
    _size_in_range,
    _start_length,
    allowable_strain,
    choose_neck,
    neck_strain,
)

__all__ = ["build_bridge", "deploy_range"]


def build_bridge(geom: PatchGeometry, preset: JointPreset,
                 spec: FabricationSpec) -> tuple[tuple[Part], FabricationReport]:
    """One bridged sheet of the patch, laid out deployed at the fabrication angle.

    The steps: the range and fabrication angle (:func:`deploy_range`,
    :func:`_open_angle` when a gap would be too narrow), the beam-estimate
    neck (:func:`choose_neck`), the FE sizing of every distinct neck
    (:func:`.sizing._size_necks`), and the one-body sheet.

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
        strain and ``necks`` (one :class:`~auxfab.fab.joints.neck_check.NeckCheck` record per hinge);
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
        geom, preset, tiles, hp, (lo, hi), angle_deg, cut=(thickness, kerf), cell=spec.cell_mm)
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

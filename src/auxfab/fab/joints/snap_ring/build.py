"""The snap-ring builder: the steps from a patch and a preset to the parts and their report.

:func:`build_snap_ring` resolves the pin (:func:`resolve_pin`), takes the free
range (:mod:`.checks`), builds the tiles (:mod:`.tiles`), narrows the range by
the 3D check, places the parts at the assembly angle, debosses the variant
IDs and reports.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ....core.errors import FabricationError
from ....core.records import FabricationReport, FabricationSpec
from ...parts import Part
from ...solids import check_solid
from .. import JointPreset
from ..neighbourhood import pair_classes
from ..part_ids import deboss_ids
from ..patch import PatchGeometry
from ..snapfit import require_insertion
from ..variants import part_variants
from .checks import _assembly_angle, _checks, _narrow_range, _require_walls, _ScanPlan, free_range, snap_check
from .loose_pin import pin_parts
from .pins import _HingeKits
from .ring import RingDims, assembly_matrices
from .tiles import _build_tiles, _corner_warnings, _repairs

__all__ = ["build_snap_ring", "resolve_pin"]


def resolve_pin(preset: JointPreset, height: float) -> tuple[JointPreset, str | None]:
    """``pin = "auto"`` made concrete: ``(preset, warning)``.

    The printed snap pin where it can be built at ``height`` and passes its
    insertion check (:func:`snap_check`); otherwise a steel dowel (a printed
    PLA pin in a 4 mm panel would strain its root far beyond the permissible
    strain), with a warning that says why.  Any other ``pin`` is returned as
    it is.
    """
    if preset.params["pin"] != "auto":
        return preset, None
    printed = preset.replace(pin="printed")
    dims = RingDims(printed, height)  # dimensions that cannot be built are the user's to fix: refused
    snap = snap_check(dims, _HingeKits(dims), printed.params["permissible_strain"])
    if snap.strain <= snap.permissible_strain + 1e-9:
        require_insertion(snap, preset.name)  # a lip that cannot pass or does not snap: refused, never swapped
        return printed, None
    # only a pin too short for its strain (a thin panel) falls back to the dowel
    dowel = preset.replace(pin="dowel")
    RingDims(dowel, height)  # a dowel that does not fit either is refused with its own reason
    return dowel, (f"pin = \"auto\" uses a {dowel.params['pin_diameter_mm']:g} mm steel dowel: a printed pin "
                   f"{snap.cantilever_mm:.2f} mm long would strain its root by {100 * snap.strain:.2f} % at "
                   f"insertion, above permissible_strain {100 * snap.permissible_strain:g} %; "
                   "raise --height for printed pins")


def build_snap_ring(geom: PatchGeometry, preset: JointPreset, spec: FabricationSpec, *,
                    check_interference: bool = True, share: bool = True,
                    free_range_deg: tuple[float, float] | None = None,
                    jobs: int = 1) -> tuple[tuple[Part, ...], FabricationReport]:
    """Snap-ring parts of a patch, laid out deployed.

    The steps, each a function of the package: the free range of the rings
    (:func:`.checks.free_range`), one solid per tile (:func:`.tiles._tile_part`), the 3D
    interference check that may narrow the range (:func:`.checks._narrow_range`), and
    the walls measured on the solids (:func:`.checks._require_walls`).

    Parameters
    ----------
    geom : PatchGeometry
        The patch in millimetres.
    preset : JointPreset
        A ``snap-ring`` preset.
    spec : FabricationSpec
        ``height_mm`` is the unit height ``h``; ``angle_deg`` the assembly
        angle per tile (None: the middle of the free range).
    check_interference : bool
        Run the 3D interference check over the range.
    share : bool
        Build each distinct part once (:mod:`auxfab.fab.joints.neighbourhood`) and check each
        class of neighbouring pairs once; ``False`` builds and checks every
        tile and pair (the reference the tests compare with).
    free_range_deg : (lo, hi), optional
        :func:`free_range` of this patch and joint, when the caller has it.
    jobs : int
        Processes that build the distinct parts (:mod:`auxfab.core.parallel`);
        the parts are the same for any number.

    Returns
    -------
    parts : tuple of Part
        One part per tile, named ``T1_r0c0`` ...; tiles of one neighbourhood
        share one mesh.
    report : FabricationReport
        The ring dimensions (``details``), angle range, checks measured on the
        solids and warnings.
    """
    preset, chosen = resolve_pin(preset, spec.height_mm)
    dims = RingDims(preset, spec.height_mm)
    p = preset.params
    lo, hi = free_range(geom, dims, p["max_angle_deg"]) if free_range_deg is None else free_range_deg
    angle_deg = _assembly_angle(lo, hi, spec.angle_deg)
    kits = _HingeKits(dims)
    snap = snap_check(dims, kits, p["permissible_strain"]) if dims.kit is None else None
    if snap is not None:
        require_insertion(snap, preset.name)
    tiles, hood = _build_tiles(geom, dims, kits, (lo, hi), share, jobs)
    parts = [t.part for t in tiles]
    variants = part_variants(parts)
    origins = [t.origin for t in tiles]
    warnings = ([chosen] if chosen else []) + _corner_warnings(tiles, p["min_corner_mm"])
    plan = _ScanPlan((lo, hi), p["angle_step_deg"], angle_deg, spec.angle_deg, check_interference)
    lo, hi, angle_deg, scan = _narrow_range(parts, geom, dims, origins, plan, warnings,
                                            pair_classes(geom, hood) if share else None)
    mats = assembly_matrices(geom, origins, [q.kind for q in parts], dims.h, np.deg2rad(angle_deg))
    parts = [dataclasses.replace(q, placement=m) for q, m in zip(parts, mats)]  # every field kept (variant too)
    # the IDs are cut last: they change neither the interference nor the walls measured above
    parts, ids = _mark_variants(parts, variants, dims, p["id_depth_mm"], warnings)
    if kits.loose is not None:  # one loose pin per hinge, after the tiles (whose order is the cells')
        parts += pin_parts([q for q in parts if q.kind == 0], dims, kits.loose)
    measured = {t.part.name: (t.wall, t.wall_z) for t in tiles}
    min_wall = _require_walls(measured, dims.min_wall, warnings)
    checks = _checks(dims, tiles, scan, snap, variants, min_wall)
    details = {"ring": dims.as_dict(), "walls_mm": dims.walls,
               "walls_measured_mm": {n: round(w, 4) for n, (w, _) in measured.items()},
               "walls_vertical_mm": {t.part.name: round(t.wall_v, 4) for t in tiles},
               "repairs": _repairs(tiles),
               "variants": [{**v.as_dict(), **_id_of(ids, v.id)} for v in variants],
               "print_orientation": {"T1": "upright", "T2": "upside down (rings on the bed)"},
               "bom": _bom(dims, len(geom.hinge_list))}
    kerf = 0.0 if spec.kerf_mm is None else spec.kerf_mm  # only the cut drawing uses it
    # the manifest's joint section shows the ring height as built ("auto" resolved)
    joint = {**preset.as_dict(), "ring_height_mm": dims.ring_h}
    report = FabricationReport("snap-ring", joint, (geom.rows, geom.cols), spec.cell_mm, dims.h, kerf,
                               (lo, hi), float(angle_deg), checks, tuple(warnings), details)
    return tuple(parts), report


def _mark_variants(parts: list[Part], variants, dims: RingDims, depth: float, warnings: list[str]):
    """Deboss the variant IDs (:mod:`auxfab.fab.joints.part_ids`) and check the marked solids again."""
    marked, ids, missing = deboss_ids(parts, variants, keepout=dims.r_cut, depth=depth)
    warnings.extend(missing)
    if depth > 0:
        distinct = {id(part.mesh): part for part in marked}.values()  # shared meshes are checked once
        problems = [q for part in distinct for q in check_solid(part.mesh, name=part.name).problems]
        if problems:
            raise FabricationError("snap-ring solids with their IDs failed their checks: " + "; ".join(problems[:4]))
    return list(marked), ids


def _bom(dims: RingDims, hinges: int) -> list[dict]:
    """What to buy or print besides the tiles: hardware, or loose pins."""
    if dims.kit is not None:
        return dims.kit.bom(hinges)
    if dims.style == "loose":
        return [{"item": f"loose snap pin (printed lying flat), {2 * dims.r_pin:g} x {dims.h:g} mm", "count": hinges,
                 "length_mm": dims.h, "printed": True}]
    return []


def _id_of(ids, vid: str) -> dict:
    """The ``deboss`` entry of variant ``vid``'s manifest record (empty when it has no ID)."""
    return next(({"deboss": m.as_dict()} for m in ids if m.id == vid), {})

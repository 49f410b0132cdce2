"""The fabricate stage: an exact tessellation -> real-size parts with joints.

The preset's joint kind (:func:`auxfab.fab.joints.registry.kind_of`: the snap
rings of :mod:`auxfab.fab.joints.snap_ring`, the bridges of
:mod:`auxfab.fab.joints.bridge`) builds the parts from ``(geometry, preset,
spec)`` with their :class:`~auxfab.core.records.FabricationReport` and lays them
out on print plates; this stage chooses the cell and the angle.

>>> import numpy as np
>>> from auxfab.core.model import Shape
>>> from auxfab.core.tiling import dual_tessellation
>>> sq = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]], float)
>>> fab = fabricate(dual_tessellation(Shape(sq, (0, 2, 4, 6))), joint="bridge-pla", grid=(2, 2))
>>> fab.kind, len(fab.parts), fab.parts[0].name, fab.report.height_mm
('bridge', 1, 'sheet', 6.0)
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from ..core.errors import FabricationError
from ..core.model import Tessellation
from ..core.parallel import resolve_jobs
from ..core.records import FabricationSpec
from .joints import JointPreset, load_preset
from .joints.patch import PatchGeometry
from .joints.registry import kind_of
from .parts import Fabrication
from .units import to_mm

__all__ = ["fabricate", "auxetic_angle", "joint_range"]


def fabricate(tess: Tessellation, *, joint: str | Path | JointPreset = "snap-ring", grid: tuple[int, int] = (4, 4),
              spec: FabricationSpec | None = None, gap_mm: float = 5.0, auxetic: bool = False,
              jobs: int | str = 1, cell_search: bool = True, **sizes: Any) -> Fabrication:
    """Build the parts of an ``R x C`` patch in millimetres and pack them on print plates.

    Parameters
    ----------
    tess : Tessellation
        Exact dual tessellation (T2 the edge swap of T1) with a parallelogram
        frame, in any units.
    joint : str, path or JointPreset
        Preset name (``"snap-ring"``, ``"bridge-pla"``, ``"bridge-leather"``)
        or path to a TOML preset.
    grid : (rows, cols)
    spec : FabricationSpec, optional
        Cell size, height, angle, kerf and bed.  Without it, ``sizes`` are
        its fields (``cell_mm=30.0, height_mm=5.0`` ...), defaults otherwise.
    gap_mm : float
        Distance between parts on a plate.
    auxetic : bool
        When ``spec.angle_deg`` is None: assemble (snap rings) or lay out
        (bridges) at the middle of the joint's range *within the auxetic
        range* (:func:`auxetic_angle`) instead of the middle of the joint's
        range.  ``auxfab run`` passes True.
    jobs : int or "auto"
        Processes that build the distinct snap-ring parts
        (:mod:`auxfab.core.parallel`; ``"auto"``: the CPUs this process may use).
        The result is the same for any number.
    cell_search : bool
        Whether another cell may be built when ``spec.cell_mm`` does not
        hold (a gap or neck the process cannot make, a part larger than the
        bed).  False for a cell the user gave: the build at another cell is
        then only the proof behind the refusal, which names that cell.

    Returns
    -------
    Fabrication
        ``report`` (a :class:`~auxfab.core.records.FabricationReport`) holds the
        resolved joint, the angle range, the true thickness, the kerf, the
        checks measured on the solids and the warnings.

    Raises
    ------
    JointError
        Unknown preset or bad parameters (e.g. a ring taller than h/2).
    FabricationError
        Sizes out of range, or sizes that cannot be built (e.g. a cell too
        small for the joint).
    """
    spec = FabricationSpec(**sizes) if spec is None else spec
    preset = joint if isinstance(joint, JointPreset) else load_preset(joint)
    rows, cols = (int(x) for x in grid)
    fab = _at_a_cell_that_holds(tess, preset, spec, (rows, cols), gap_mm, auxetic, jobs)
    choice = fab.report.cell_choice if fab.report is not None else None
    if choice is not None and not cell_search:
        raise FabricationError(f"{choice.detail.split(': ', 1)[1]}; the cell {choice.chosen_mm:g} mm holds it: "
                               f"use --cell {choice.chosen_mm:g}, or leave --cell out and auxfab chooses the cell",
                               fields=("cell_mm",))
    return fab


def _at_cell(tess: Tessellation, preset: JointPreset, spec: FabricationSpec, grid: tuple[int, int],
             gap_mm: float, auxetic: bool, jobs: int | str = 1) -> Fabrication:
    """The build at ``spec.cell_mm``: at the auxetic angle when ``auxetic`` and no angle is given, else as asked."""
    rows, cols = grid
    geom = PatchGeometry(to_mm(tess, spec.cell_mm), rows, cols)
    free, n = None, resolve_jobs(jobs)
    if auxetic and spec.angle_deg is None:
        free = joint_range(geom, preset, spec)
        angle = auxetic_angle(tess, free)
        if angle is not None:
            try:
                return _build(geom, preset, dataclasses.replace(spec, angle_deg=angle), gap_mm, free, n)
            except FabricationError:
                pass  # the 3D check narrowed the joint's range past the auxetic one: the joint's own middle
    return _build(geom, preset, spec, gap_mm, free, n)


#: Cells the search builds besides the requested one (each a full build: FE sizing of a sheet, or the parts).
CELL_TRIES = 3

#: Factor between the cells the search tries upward (gaps and neck lengths grow with the cell, not in proportion).
CELL_STEP = 1.4


def _at_a_cell_that_holds(tess: Tessellation, preset: JointPreset, spec: FabricationSpec, grid: tuple[int, int],
                          gap_mm: float, auxetic: bool, jobs: int | str = 1) -> Fabrication:
    """The build at the requested cell, else at the cell the search finds (:class:`~auxfab.core.records.CellChoice`).

    A sheet or a part larger than its bed is built again at the cell that
    fits (:class:`~auxfab.fab.joints.plates.SheetTooLarge` ``fit``, 1 % less; a
    part's rings do not scale with the cell, so this may take more than one
    build); a build refused on a cell-bound check (a bridged sheet's gap the
    process closes at every fabrication angle, no neck within the allowable
    strain even over :data:`~auxfab.fab.joints.bridge.MIN_USEFUL_RANGE_DEG`, a
    sheet that falls apart; a snap-ring tile its neighbours' rings cut apart)
    is built again at a cell :data:`CELL_STEP` larger, or halfway to a
    cell known to be too large for the bed; a cell too small for the joint
    at all (:class:`~auxfab.core.errors.CellTooSmall`: the narrowest neck, the
    rings) at least its ``scale`` larger; not when a bridge preset fixes the
    neck's length or width (the neck asked for is refused as it is), nor
    for a cell too small for the joint below one too large for the bed
    (the bed is what to change).  Every cell is built, so the
    one chosen is known to hold; the warning line and the report's
    ``cell_choice`` say why.  After :data:`CELL_TRIES` more builds, or when
    no cell is left between one too small and one too large, the first
    refusal is raised with the cells tried.
    """
    from ..core.errors import CellTooSmall
    from .joints.plates import SheetTooLarge

    fixed = kind_of(preset).fixes_size(preset)
    requested, cell = spec.cell_mm, spec.cell_mm
    small, large = 0.0, math.inf  # the largest cell refused on a check, the smallest too large for the bed
    tried: list[tuple[float, str]] = []
    first: FabricationError | None = None
    for _ in range(CELL_TRIES + 1):
        try:
            fab = _at_cell(tess, preset, dataclasses.replace(spec, cell_mm=cell), grid, gap_mm, auxetic, jobs)
        except SheetTooLarge as exc:
            large, first = min(large, cell), first or exc
            tried.append((cell, str(exc)))
            cell = math.floor(cell * exc.fit * 0.99 * 10) / 10
        except FabricationError as exc:
            too_small = isinstance(exc, CellTooSmall)
            if "cell_mm" not in exc.fields or fixed or (too_small and large < math.inf):
                if not tried:  # the cell asked for: not the cell's doing, or a fixed neck
                    raise
                tried.append((cell, str(exc)))  # a cell the bed made the search try: the bed is what to change
                break
            small, first = max(small, cell), first or exc
            tried.append((cell, str(exc)))
            up = float(round(cell * CELL_STEP))
            scale = exc.scale if isinstance(exc, CellTooSmall) else None
            if scale is not None:  # straight to the least cell that can hold the joint
                up = max(up, math.ceil(cell * scale * 1.01))
            cell = up if up < large else round(0.5 * (cell + large), 1)  # halfway to a cell too large for the bed
        else:
            return fab if cell == requested else _with_cell_choice(fab, requested, tried)
        if not small < cell < large or large - small < 1.0:
            break
    assert first is not None
    raise _cell_refusal(first, requested, tried, small, large, sheet=kind_of(preset).one_piece)


def _with_cell_choice(fab: Fabrication, requested: float, tried: list[tuple[float, str]]) -> Fabrication:
    """``fab`` with its report's :class:`~auxfab.core.records.CellChoice` and the one warning line that says it."""
    from ..core.records import CellChoice

    assert fab.report is not None  # a joint builder always reports
    cell = fab.report.cell_mm
    reason = "bed" if cell < requested else "gap-or-strain"
    why = tried[0][1].split(";")[0]  # the refusal at the requested cell, without its own fix
    fits = ", a cell that fits the bed" if reason == "bed" else ""
    detail = f"cell {requested:g} mm -> {cell:g} mm{fits}: at {requested:g} mm {why}"
    choice = CellChoice(requested, cell, reason, detail, tuple(tried))
    report = dataclasses.replace(fab.report, warnings=(detail, *fab.report.warnings), cell_choice=choice)
    return dataclasses.replace(fab, report=report)


def _cell_refusal(first: FabricationError, requested: float, tried: list[tuple[float, str]], small: float,
                  large: float, sheet: bool = True) -> FabricationError:
    """The refusal of a sheet that no cell the search built holds: each cell tried and why it failed."""
    why = "; ".join(f"at {c:g} mm {e.split(';')[0]}" for c, e in tried)  # each error without its own fix
    if large < math.inf:
        fewer = "fewer tiles (--grid), so that a larger cell fits the bed, or " if sheet else ""  # a part is one tile
        cells = f"between {small:g} and {large:g} mm" if small > 0 else "that fits the bed"
        bed = next((f for f in first.fields if f in ("bed_mm", "sheet_mm")), "bed_mm")  # the CLI names its flag
        fix = f"no cell {cells} holds it; use {fewer}a larger {bed}"
    else:  # gaps and necks do not grow in proportion to the cell: no larger cell is named that was not built
        fix = f"no cell from {requested:g} to {small:g} mm holds it"
    return FabricationError(f"{why}; {fix}", fields=first.fields)


def joint_range(geom: PatchGeometry, preset: JointPreset, spec: FabricationSpec) -> tuple[float, float]:
    """``(lo, hi)`` degrees: the per-tile angles the joint allows before its 3D checks (2D free range)."""
    return kind_of(preset).free_range(geom, preset, spec)


def auxetic_angle(tess: Tessellation, joint: tuple[float, float]) -> float | None:
    """The default assembly/fabrication angle of ``auxfab run`` (degrees), or None.

    The middle of the part of the joint's range ``joint = (lo, hi)`` in
    which the lattice widens in every direction
    (:func:`auxfab.mechanism.kinematics.auxetic_range`), rounded to 0.01 degree; None
    when the two do not overlap (the joint's own middle applies).  This is
    the one place where that choice is made.

    >>> import numpy as np
    >>> from auxfab.core.model import Shape
    >>> from auxfab.core.tiling import dual_tessellation
    >>> rect = np.array([[0, 0], [.8, 0], [1.6, 0], [1.6, .5], [1.6, 1], [.8, 1], [0, 1], [0, .5]])
    >>> auxetic_angle(dual_tessellation(Shape(rect, (0, 2, 4, 6))), (10.0, 45.0))  # auxetic up to 32.01
    21.0
    """
    from ..mechanism.kinematics import auxetic_range

    rng = auxetic_range(tess, max(joint[1], 1e-6))
    lo, hi = max(joint[0], rng.start_deg), min(joint[1], rng.end_deg)
    if rng.empty or hi - lo < 0.02:
        return None
    return round(0.5 * (lo + hi), 2)


def _build(geom: PatchGeometry, preset: JointPreset, spec: FabricationSpec, gap_mm: float,
           free: tuple[float, float] | None = None, jobs: int = 1) -> Fabrication:
    """The parts and plates; ``free`` is :func:`joint_range`'s answer when it is known already."""
    joint = kind_of(preset)
    parts, report = joint.build(geom, preset, spec, free=free, jobs=jobs)
    plates = joint.plates(tuple(parts), preset, spec, gap_mm, (geom.rows, geom.cols))
    return Fabrication(report.kind, tuple(parts), tuple(plates), report.angle_deg, report)

"""The fabricate stage: an exact tessellation -> real-size parts with joints.

>>> import numpy as np
>>> from auxfab.model import Shape
>>> from auxfab.tiling import dual_tessellation
>>> sq = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]], float)
>>> fab = fabricate(dual_tessellation(Shape(sq, (0, 2, 4, 6))), joint="bridge-pla", grid=(2, 2))
>>> fab.kind, len(fab.parts), fab.parts[0].name
('bridge', 1, 'sheet')
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import FabricationError
from .joints import JointPreset, load_preset
from .joints.patch import PatchGeometry
from .model import Tessellation
from .parts import Fabrication
from .solids import to_mm

__all__ = ["fabricate"]


def fabricate(tess: Tessellation, *, joint: str | Path | JointPreset = "snap-ring", grid: tuple[int, int] = (4, 4),
              cell_mm: float = 40.0, height_mm: float = 6.0, angle_deg: float | None = None, kerf_mm: float = 0.0,
              bed: tuple[float, float] = (256.0, 256.0), gap_mm: float = 5.0) -> Fabrication:
    """Build the parts of an ``R x C`` patch in millimetres.

    Parameters
    ----------
    tess : Tessellation
        Exact dual tessellation (T2 the edge swap of T1) with a parallelogram
        frame, in any units.
    joint : str, path or JointPreset
        Preset name (``"snap-ring"``, ``"bridge-pla"``, ``"bridge-leather"``)
        or path to a TOML preset.
    grid : (rows, cols)
    cell_mm : float
        Length of the frame vector ``u`` in mm.
    height_mm : float
        Unit height ``h`` (a cut preset uses its material thickness instead).
    angle_deg : float, optional
        Assembly angle (snap rings) or fabrication angle (bridges), per tile;
        default the middle of the range.
    kerf_mm : float
        Laser kerf; overrides a cut preset's ``kerf_mm`` when positive.  It is
        recorded in ``info["kerf_mm"]`` for the DXF exporter's compensation.
    bed : (2,) float
        Print bed (mm) for the plates; ``gap_mm`` between parts.

    Returns
    -------
    Fabrication
        ``info`` holds ``joint``, ``angle_range_deg``, ``checks`` and
        ``warnings``, plus ``grid``, ``cell_mm``, ``height_mm``, ``units``.

    Raises
    ------
    JointError
        Unknown preset or bad parameters (e.g. a ring taller than h/2).
    FabricationError
        Sizes that cannot be built (e.g. a cell too small for the joint).
    """
    preset = joint if isinstance(joint, JointPreset) else load_preset(joint)
    rows, cols = (int(x) for x in grid)
    if not (np.isfinite(height_mm) and height_mm > 0):
        raise FabricationError(f"--height {height_mm!r} mm must be a positive number")
    if not (np.isfinite(kerf_mm) and kerf_mm >= 0):
        raise FabricationError(f"--kerf {kerf_mm!r} mm must be a non-negative number")
    geom = PatchGeometry(to_mm(tess, cell_mm), rows, cols)
    if preset.kind == "snap-ring":
        from .joints.snap_ring import build_snap_ring

        fab = build_snap_ring(geom, preset, height_mm=float(height_mm), angle_deg=angle_deg, bed=bed, gap_mm=gap_mm)
    elif preset.kind == "bridge":
        from .joints.bridge import build_bridge

        fab = build_bridge(geom, preset, height_mm=float(height_mm), angle_deg=angle_deg, kerf_mm=float(kerf_mm),
                           bed=bed, gap_mm=gap_mm)
    else:  # pragma: no cover - the registry only knows these kinds
        raise FabricationError(f"joint kind {preset.kind!r} has no builder")
    info = dict(fab.info)
    info.update({"grid": [rows, cols], "cell_mm": float(cell_mm), "units": "mm",
                 "kerf_mm": float(info.get("kerf_mm", kerf_mm))})
    info.setdefault("height_mm", float(height_mm))
    return Fabrication(fab.kind, fab.parts, fab.plates, fab.angle_deg, info)

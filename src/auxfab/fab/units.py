"""Units: an input tessellation (no unit, often pixels) scaled to millimetres.

From :func:`to_mm` on, everything is in mm: the solids, the drawings and the
files written (DXF ``$INSUNITS = 4``, 3MF ``unit="millimeter"``, STL in mm by
convention).
"""

from __future__ import annotations

import numpy as np

from ..core.errors import FabricationError, InvalidTessellation
from ..core.model import Frame, Tessellation

__all__ = ["to_mm"]


def to_mm(tess: Tessellation, cell_mm: float) -> Tessellation:
    """Scale a tessellation so that the frame vector ``u`` is ``cell_mm`` long.

    The scaling is about the origin; the result has ``units == "mm"`` and
    keeps the rotation, frame family and metadata (plus ``"scale"``, the
    factor applied, in mm per input unit).

    Parameters
    ----------
    tess : Tessellation
    cell_mm : float
        Physical length of ``u`` in millimetres (``> 0``).

    >>> from auxfab.core.tiling import dual_tessellation
    >>> from auxfab.core.model import Shape
    >>> sq = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]], float)
    >>> t = to_mm(dual_tessellation(Shape(sq, (0, 2, 4, 6))), 40.0)
    >>> float(np.hypot(*t.u)), t.units
    (40.0, 'mm')
    """
    cell_mm = float(cell_mm)
    if not np.isfinite(cell_mm) or cell_mm <= 0:
        raise FabricationError(f"cell_mm {cell_mm!r} mm must be a positive number of millimetres (e.g. 40)",
                               fields=("cell_mm",))
    length = float(np.hypot(*np.asarray(tess.u, float)))
    if length <= 0:
        raise InvalidTessellation("frame vector u has zero length; the tessellation cannot be scaled")
    s = cell_mm / length
    frame = None if tess.frame is None else Frame(tess.frame.family, tess.frame.u * s, tess.frame.v * s)
    meta = dict(tess.metadata)
    meta["scale"] = s * float(meta.get("scale", 1.0)) if tess.units == "mm" else s
    return tess.replace(t1=tess.t1.with_points(tess.t1.points * s), t2=tess.t2.with_points(tess.t2.points * s),
                        frame=frame, metadata=meta, units="mm")


"""Snap-ring hinges: one printed part per tile, assembled in the deployed state.

Joint design (all radii about the hinge axis, ``h`` the unit height,
``c`` the clearance):

* **T1 side** (printed upright): a solid ring (disc) of outer radius ``R``
  in ``0 <= z <= ring_height`` and a pin of radius ``r_p`` up to ``z = h``.
  The pin ends in a snap lip, two 45-degree cones reaching ``r_p + lip``,
  and is split by a slot across its diameter; an annular relief of the slot's
  width around the pin, down to a floor of ``min_wall``, lets the halves
  flex over their full length.  The tile's upper part inside ``R + c`` is cut
  away (the T2 ring turns there).
* **T2 side** (printed upside down): a ring of outer radius ``R`` in
  ``h - ring_height <= z <= h`` with a bore ``r_b = r_p + c`` and a 45-degree
  countersink ``2 lip`` deep at the top that the lip snaps into.  The tile's
  lower part inside ``R + c`` is cut away (the T1 disc turns there).
* ``R = r_p + c + 2 lip + ring_wall``; each ring is at most ``h / 2`` high.

Every other tile is cut, through its whole thickness, wherever a
neighbouring hinge's rings and pin pass (the disc ``R + c`` swept along the
hinge's path over ``[theta_min, theta_max]``).  Both prints start every ring
on the bed and use only vertical walls and 45-degree cones: no supports.

At a frame vertex the two hinges coincide in the closed state; their rings
share a layer, so the range starts where the hinges are ``2 R + c`` apart:
``theta_min`` is as small as the ring size allows.  ``theta_max`` is the
first of: the preset's ``max_angle_deg``, the fully open state, a tile
collision, or hinges closing in again.

The thinnest wall (``checks["min_wall_mm"]``) is measured on the solids, not
taken from the preset: each part is sliced just above and below every height
where its section changes (so cone ends, such as the top of the countersink,
are seen at their thinnest), and the wall width of a section is the largest
``r`` such that eroding it by ``r / 2`` keeps its topology (the same pieces,
the same holes).  A ring wall around a bore, the wall around the pin relief,
a pin half, or a neck of tile left between cuts vanishes or opens at its
width.

No feature is left below the process minimum, ``min_wall_mm`` (two nozzle
widths by default; the preset refuses less than one): a sub-minimum feature
is repaired or refused, never only warned.  The two sections each tile is
extruded from (its whole-thickness body, and the layer beside its rings) are
opened by ``min_wall_mm`` (erode by half of it, dilate back): strands,
whisker pillars, slivers and islands narrower than that are removed and
nothing else moves, so no interference is created; the ring seats are added
after the opening, so the hinge is untouched.  Each removal is listed in
``details["repairs"]``.  Refused with a :class:`FabricationError` that names
the part, the place, the width and the fix: an opening that would cut the
tile apart, and a measured wall under ``min_wall_mm`` (the hinge's own
walls: only the preset can fix those).  A corner carrying a ring narrower
than ``min_corner_mm`` is warned: it does not grow with the cell where the
tile meets its anchor in a needle, so only the optimizer can widen it.

The package, by job: :mod:`.ring` (the dimensions and the assembly
transforms), :mod:`.pins` (the hinge solids of each pin style, with
:mod:`.pin_styles` for hardware and :mod:`.loose_pin`), :mod:`.tiles` (each
tile's section and solid), :mod:`.checks` (free range, interference,
insertion, walls), :mod:`.build` (the steps), :mod:`.kind` (the joint kind the
registry holds) and :mod:`.guide` (the assembly guide).
"""

from __future__ import annotations

from .build import build_snap_ring, resolve_pin
from .checks import _HingePieces, _placed, free_range, interference, interference_by_class, snap_check
from .pins import _HingeKits
from .ring import FLIP_T2, RingDims, assembly_matrices
from .tiles import _opened, _Where

__all__ = ["RingDims", "build_snap_ring", "interference", "interference_by_class", "assembly_matrices", "FLIP_T2",
           "free_range", "resolve_pin", "snap_check", "_HingeKits", "_HingePieces", "_placed", "_opened", "_Where"]

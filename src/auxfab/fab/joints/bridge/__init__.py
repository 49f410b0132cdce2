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

The package, by job: :mod:`.necks` (the trimmed tiles, the necks and the
sheet), :mod:`.sizing` (the strain and the finite-element sizing),
:mod:`.build` (the range, the angle, the gaps and the steps) and :mod:`.kind`
(the joint kind the registry holds).
"""

from __future__ import annotations

from .build import build_bridge, deploy_range
from .necks import _neck_layout, _sheet_polygon, label_box, label_spots
from .sizing import MIN_USEFUL_RANGE_DEG, allowable_strain, choose_neck, neck_strain

__all__ = ["build_bridge", "neck_strain", "choose_neck", "allowable_strain", "deploy_range", "label_box",
           "label_spots", "MIN_USEFUL_RANGE_DEG", "_neck_layout", "_sheet_polygon"]

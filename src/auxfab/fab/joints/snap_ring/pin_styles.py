"""Hardware pin styles of the snap-ring joint: a metal dowel, or an M3 screw and nut.

The printed snap pin (``pin = "printed"``) is built in :mod:`.pins`; the
styles here replace it with bought hardware through both rings, for thin
panels (a printed pin in PLA needs about h >= 6 mm to flex within its strain)
or for joints that must come apart.

* ``"dowel"``: a steel dowel pin (ISO 8734) of ``pin_diameter_mm``, pressed
  into the T1 ring (its bore is ``press_fit_mm`` under the dowel's radius)
  and free in the T2 ring (``clearance_mm`` over it).  No snap.
* ``"screw"``: an M3 socket-head screw (ISO 4762) through both rings, its
  head sunk in a counterbore of the T2 ring's top face and its hex nut
  (ISO 4032) in a trap in the T1 ring's bottom face, both below the faces.
  The T1 bore is the screw's clearance hole, the T2 bore a free fit.

Every solid is a vertical cylinder or prism about the hinge axis, starting on
a bed face (T1 prints upright, T2 upside down), so none needs support.  A
kit's ``bom`` lists the hardware with sizes that are sold: the longest
standard length that stays inside the panel and still engages.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["HardwareKit", "hardware_kit", "DOWEL_LENGTHS_MM", "M3_LENGTHS_MM", "M3"]

#: Stock lengths of 2-6 mm dowel pins (ISO 8734), mm.
DOWEL_LENGTHS_MM = (4, 5, 6, 8, 10, 12, 14, 16, 18, 20, 24, 25, 30, 32, 35, 40)
#: Stock lengths of M3 socket-head screws (ISO 4762), mm.
M3_LENGTHS_MM = (4, 5, 6, 8, 10, 12, 14, 16, 18, 20, 22, 25, 30, 35, 40)
#: M3 sizes (mm): clearance hole (medium, ISO 273), head diameter and height (ISO 4762), nut across flats and
#: height (ISO 4032).
M3 = {"clearance_d": 3.4, "head_d": 5.5, "head_h": 3.0, "nut_af": 5.5, "nut_h": 2.4}


@dataclass(frozen=True)
class HardwareKit:
    """The hinge of one hardware style: radii, recesses, and the bill of materials.

    All radii are about the hinge axis (mm); depths are measured from the
    ring's free face (the bed face of its part).

    Attributes
    ----------
    style : str
        ``"dowel"`` or ``"screw"``.
    t1_hole_r, t2_hole_r : float
        Bore radius through the T1 and the T2 ring.
    t1_recess : (radius, depth, sides) or None
        A nut trap (``sides = 6``, radius to the corners) in the T1 ring's bottom face.
    t2_recess : (radius, depth, sides) or None
        A counterbore (``sides = 0``: round) in the T2 ring's top face.
    ring_radius : float
        Outer radius of both rings.
    length_mm : float
        Length of the dowel or screw.
    item : str
        What to buy, e.g. ``"steel dowel pin ISO 8734, 3 x 6 mm"``.
    """

    style: str
    t1_hole_r: float
    t2_hole_r: float
    t1_recess: tuple[float, float, int] | None
    t2_recess: tuple[float, float, int] | None
    ring_radius: float
    length_mm: float
    item: str

    def bom(self, hinges: int) -> list[dict]:
        """The bill of materials for ``hinges`` hinges."""
        out = [{"item": self.item, "count": hinges, "length_mm": self.length_mm}]
        if self.style == "screw":
            out.append({"item": "hex nut ISO 4032, M3", "count": hinges, "height_mm": M3["nut_h"]})
        return out


def _longest(stock, most: float, least: float) -> float | None:
    fit = [x for x in stock if least - 1e-9 <= x <= most + 1e-9]
    return float(max(fit)) if fit else None


def hardware_kit(style: str, params, h: float, ring_h: float, name: str) -> HardwareKit:
    """The kit of ``style`` for unit height ``h`` and ring height ``ring_h``, or a :class:`JointError`.

    ``params`` are the preset's (``pin_diameter_mm``, ``press_fit_mm``,
    ``clearance_mm``, ``ring_wall_mm``, ``min_wall_mm``).
    """
    from ....core.errors import JointError

    c, wall, floor = max(params["clearance_mm"], 0.01), params["ring_wall_mm"], params["min_wall_mm"]
    where = f"joint preset {name!r} (pin = {style!r})"
    if style == "dowel":
        d = params["pin_diameter_mm"]
        # the dowel must reach at least half-way into the T2 ring, and not stand out of either face
        length = _longest(DOWEL_LENGTHS_MM, h, h - ring_h / 2)
        if length is None:
            raise JointError(f"{where}: no stock dowel length (ISO 8734: {', '.join(map(str, DOWEL_LENGTHS_MM))} mm) "
                             f"fits within h = {h:g} mm and reaches half-way into the T2 ring; change --height",
                             fields=("height_mm",))
        return HardwareKit("dowel", d / 2 - params["press_fit_mm"], d / 2 + c, None, None, d / 2 + c + wall,
                           length, f"steel dowel pin ISO 8734, {d:g} x {length:g} mm")
    trap = (M3["nut_af"] / 2 + c) * 2 / math.sqrt(3), M3["nut_h"] + 0.2, 6
    cbore = M3["head_d"] / 2 + c, M3["head_h"] + 0.2, 0
    for what, depth in (("nut trap", trap[1]), ("head counterbore", cbore[1])):
        if ring_h < depth + floor - 1e-9:
            raise JointError(f"{where}: the {what} ({depth:g} mm deep) leaves less than min_wall_mm {floor:g} of "
                             f"the {ring_h:g} mm ring; raise --height to at least "
                             f"{2 * (depth + floor) + h - 2 * ring_h:g} mm", fields=("height_mm",))
    # from the counterbore's floor down through the nut, engaging it by at least 1.5 mm, not out of the bed face
    top = h - cbore[1]
    length = _longest(M3_LENGTHS_MM, top, top - trap[1] + 1.5)
    if length is None:
        raise JointError(f"{where}: no stock M3 screw length fits between the head's counterbore and the nut at "
                         f"h = {h:g} mm; change --height", fields=("height_mm",))
    return HardwareKit("screw", M3["clearance_d"] / 2, M3["clearance_d"] / 2 + c / 2, trap, cbore,
                       max(trap[0], cbore[0]) + wall, length, f"socket head screw ISO 4762, M3 x {length:g} mm")

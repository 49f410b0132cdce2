"""The snap ring's pin styles as hinge solids: the printed snap pin (its root fillet and trimmed lip),
the sockets of a loose pin (:mod:`.loose_pin`), the bores of hardware (:mod:`.pin_styles`), and the
rings' cuts, gathered per style into the hinge kits that every tile's hinges share.

Every solid is in tile coordinates about a hinge at the origin; :class:`_HingeKits`
builds them once and the tiles translate them to each hinge.
"""

from __future__ import annotations

import math

import numpy as np

from ...solids import box, cylinder, revolve_profile, subtract_all
from .loose_pin import loose_pin, t1_socket
from .ring import RingDims

__all__ = ["t1_cut", "t1_relief", "t1_pin", "lip_trim", "t1_hardware", "t2_hardware", "t2_cut", "t2_bore"]


# The tile is extruded with its ring discs (radius R) included, so no
# boolean has coplanar faces: cuts cross the tile's walls transversally
# and the pin's base is buried in the disc floor.
def t1_cut(dims: RingDims):
    """The upper part inside ``R + c`` (the T2 ring turns there)."""
    return cylinder(dims.r_cut, dims.ring_h, dims.h + 1.0, segments=dims.seg)


def t1_relief(dims: RingDims):
    """Room around the pin down to the relief floor, so the pin halves flex along their length."""
    return cylinder(dims.r_pin + dims.slot, dims.floor, dims.h + 1.0, segments=dims.seg_small)


def t1_pin(dims: RingDims):
    """The slotted pin with its root fillet and snap lip (two 45-degree cones), base buried in the floor."""
    h, d, rp, s = dims.h, dims.lip, dims.r_pin, dims.slot
    base = dims.floor - 0.3
    prof = np.array([[0, base], *_root_fillet(dims, base), [rp, h - 2 * d], [rp + d, h - d], [rp, h], [0, h]],
                    float)
    pin = revolve_profile(prof, dims.seg_small)
    # the slot floor sits above the relief floor: the halves stand on a solid base.  Inside the
    # relief the slot stays clear of the disc wall; above the disc it also splits the lip.
    z0, z1 = dims.root_z, dims.ring_h + 0.2
    low, high = rp + s / 2, rp + d + 0.3
    slot = box((-low, -s / 2, z0), (low, s / 2, z1)) + \
        box((-high, -s / 2, dims.ring_h + 0.1), (high, s / 2, h + 1.1))
    return pin - lip_trim(dims) - slot


def _root_fillet(dims: RingDims, base: float) -> list[tuple[float, float]]:
    """Profile points ``(r, z)`` of a quarter-circle fillet between the pin and its floor.

    Its centre sits a tenth of the radius low, so the fillet meets the
    floor face at an angle (no tangent, coplanar contact for the boolean).
    """
    f, rp = dims.fillet, dims.r_pin
    if f <= 0:
        return [(rp + 0.2, base), (rp + 0.2, dims.floor - 0.1), (rp, dims.floor - 0.1)]
    cz = dims.floor + 0.9 * f
    t = np.linspace(1.5 * np.pi, np.pi, 7)  # from the floor up to the pin wall
    arc = [(rp + f + f * math.cos(a), cz + f * math.sin(a)) for a in t]
    return [(rp + f, base)] + arc


def lip_trim(dims: RingDims):
    """What is cut off the lip so each half fits a circle of ``lobe_r`` about ``(0, +-lobe)``."""
    z_lo, big = dims.h - 2 * dims.lip - 0.05, dims.r_pin + dims.lip + 1.0
    keep = []
    for sign in (1.0, -1.0):
        disc = cylinder(dims.lobe_r, z_lo - 0.5, dims.h + 1.5, center=(0.0, sign * dims.lobe),
                        segments=2 * dims.seg_small)
        half = box((-big, 0.0, z_lo - 1.0), (big, big, dims.h + 2.0)) if sign > 0 else \
            box((-big, -big, z_lo - 1.0), (big, 0.0, dims.h + 2.0))
        keep.append(disc ^ half)
    return subtract_all(box((-big, -big, z_lo), (big, big, dims.h + 1.0)), keep)


def t1_hardware(dims: RingDims):
    """The T1 bore through the ring, with the nut trap in its bottom face (screws)."""
    kit = dims.kit
    assert kit is not None  # a dowel or a screw: RingDims sized its kit
    bore = cylinder(kit.t1_hole_r, -1.0, dims.h + 1.0, segments=dims.seg_small)
    if kit.t1_recess is None:
        return bore
    r, depth, sides = kit.t1_recess
    return bore + cylinder(r, -1.0, depth, segments=sides)


def t2_hardware(dims: RingDims):
    """The T2 bore through the ring, with the head's counterbore in its top face (screws)."""
    kit = dims.kit
    assert kit is not None  # a dowel or a screw: RingDims sized its kit
    bore = cylinder(kit.t2_hole_r, -1.0, dims.h + 1.0, segments=dims.seg_small)
    if kit.t2_recess is None:
        return bore
    r, depth, _ = kit.t2_recess
    return bore + cylinder(r, dims.h - depth, dims.h + 1.0, segments=dims.seg_small)


def t2_cut(dims: RingDims):
    """The lower part inside ``R + c`` (the T1 disc turns there)."""
    return cylinder(dims.r_cut, -1.0, dims.h - dims.ring_h, segments=dims.seg)


def t2_bore(dims: RingDims):
    """The T2 bore with the 45-degree countersink at its top that the lip snaps into."""
    h, d, rb = dims.h, dims.lip, dims.r_bore
    prof = np.array([[0, -1.0], [rb, -1.0], [rb, h - 2 * d], [rb + 2 * d + 0.5, h + 0.5], [0, h + 0.5]], float)
    return revolve_profile(prof, dims.seg_small)


class _HingeKits:
    """The hinge solids of both sides, built once and translated to every hinge."""

    def __init__(self, dims: RingDims):
        self.t1_cut, self.t2_cut = t1_cut(dims), t2_cut(dims)
        self.loose = None
        if dims.style == "printed":
            self.t1_relief, self.t1_pin, self.t2_bore = t1_relief(dims), t1_pin(dims), t2_bore(dims)
        elif dims.style == "loose":  # the same socket in both rings, and the pin on its own
            self.t2_bore = t2_bore(dims)
            self.t1_relief, self.t1_pin = t1_socket(self.t2_bore, dims.h), None
            self.loose = loose_pin(dims, lip_trim(dims))
        else:  # a dowel or a screw: bores (and recesses) through both rings, no printed pin
            self.t1_relief, self.t1_pin, self.t2_bore = t1_hardware(dims), None, t2_hardware(dims)
        self.quad = max(3, dims.seg // 4)  # quarter-circle segments of the ring and bore discs

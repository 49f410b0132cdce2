"""The loose snap pin (``pin = "loose"``): a separate pin printed lying flat, snapped into both rings.

A printed-on pin (``"printed"``) stands upright, so its halves bend across the
layer lines, FDM's weakest direction.  A loose pin is printed on its side, on
one of two flats, as BOSL2's ``snap_pin`` and Emmet's gear-cube pins are:
its halves then bend along the layers.  Both rings get the same socket, a
bore of ``r_pin + clearance`` with a 45-degree countersink in the ring's free
face; the pin has a snap lip at each end, split by a slot from each end to a
solid bridge in the middle (in the axial play between the rings), and each
lip is trimmed as the printed pin's is, so the insertion check of
:mod:`auxfab.fab.joints.snapfit` holds at both ends.

Users of such pins report that pins below about 2.5 mm diameter x 4 mm are
too fragile; the strain check refuses short ones.
"""

from __future__ import annotations

import numpy as np

__all__ = ["bridge_length", "loose_pin", "t1_socket", "print_pose", "pin_parts"]


def bridge_length(dims) -> float:
    """Length of the unslotted middle of the pin (mm): the axial play and 0.3 mm into each ring."""
    return max(1.0, dims.h - 2 * dims.ring_h + 0.6)


def loose_pin(dims, lip_trim):
    """The pin on the ``z`` axis from ``z = 0`` to ``h`` (assembly pose), slot along ``x``, flats at ``+-x``.

    ``lip_trim`` is the printed pin's top-lip trim (:func:`.pins.lip_trim`);
    its mirror image trims the bottom lip.
    """
    from ...solids import box, revolve_profile, subtract_all

    h, d, rp, s = dims.h, dims.lip, dims.r_pin, dims.slot
    prof = np.array([[0, 0], [rp, 0], [rp + d, d], [rp, 2 * d], [rp, h - 2 * d], [rp + d, h - d], [rp, h], [0, h]],
                    float)
    pin = revolve_profile(prof, dims.seg_small)
    mirror = np.diag([1.0, 1.0, -1.0, 1.0])[:3]
    mirror[2, 3] = h
    big = rp + d + 1.0
    mid = bridge_length(dims) / 2
    slots = [box((-big, -s / 2, h / 2 + mid), (big, s / 2, h + 1.0)),
             box((-big, -s / 2, -1.0), (big, s / 2, h / 2 - mid))]
    pin = subtract_all(pin, [lip_trim, lip_trim.transform(mirror), *slots])
    # the flats: the pin lies on one to print, so its halves (either side of the slot) bend in the layers' plane
    flat = rp - 0.3
    return pin ^ box((-flat, -big, -1.0), (flat, big, h + 1.0))


def t1_socket(t2_bore, h: float):
    """The T1 ring's socket: the T2 bore cutter mirrored, its countersink in the T1 ring's bottom face."""
    mirror = np.diag([1.0, 1.0, -1.0, 1.0])[:3]
    mirror[2, 3] = h
    return t2_bore.transform(mirror)


def print_pose(dims) -> np.ndarray:
    """``(4, 4)`` transform from the pin's assembly pose (axis ``z``) to its print pose, on a flat at ``z = 0``."""
    flat = dims.r_pin - 0.3
    # x -> z: the flat at x = -flat goes to the bed; the axis turns to run along x
    m = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, flat], [0.0, 0.0, 0.0, 1.0]])
    return m


def pin_parts(t1_parts, dims, pin) -> list:
    """One loose pin part per T1 hinge, printed flat, placed in its sockets in the assembly."""
    import shapely

    from ...parts import Part
    from ...solids import bounds, to_affine3x4

    pose = print_pose(dims)
    flat = pin.transform(to_affine3x4(pose))
    lo = bounds(flat)
    shift = np.eye(4)
    shift[:3, 3] = -np.asarray(lo[:3], float) * np.array([1.0, 1.0, 0.0])
    flat = flat.transform(to_affine3x4(shift))
    b = bounds(flat)
    outline = shapely.box(b[0], b[1], b[3], b[4])
    to_pin = np.linalg.inv(shift @ pose)  # print pose -> the pin's assembly pose at the origin
    out: list[Part] = []
    for part in t1_parts:
        for x, y, _ in part.holes:
            at = part.placement @ np.array([x, y, 0.0, 1.0])
            place = np.eye(4)
            place[:2, :2] = part.placement[:2, :2]
            place[:3, 3] = at[:3]
            out.append(Part(f"pin{len(out) + 1:02d}", 2, flat, outline, place @ to_pin, variant="pin"))
    return out

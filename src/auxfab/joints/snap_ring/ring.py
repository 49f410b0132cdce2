"""The snap ring's dimensions and hinge solids: :class:`RingDims` (from the preset and the unit height),
the hinge kits built once per build (:class:`_HingeKits`), and the assembly transforms.

The joint's design is in :mod:`auxfab.joints.snap_ring`; the pin styles other
than the printed snap pin are :mod:`auxfab.joints.pin_styles` (hardware) and
:mod:`auxfab.joints.loose_pin`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...errors import JointError
from ...solids import box, cylinder, planar_to_3d, revolve_profile, subtract_all
from .. import JointPreset
from ..loose_pin import bridge_length, loose_pin, t1_socket
from ..patch import PatchGeometry
from ..pin_styles import HardwareKit, hardware_kit

__all__ = ["RingDims", "FLIP_T2", "assembly_matrices"]


class RingDims:
    """Derived dimensions of the snap ring (mm), see the module docstring."""

    def __init__(self, preset: JointPreset, height: float):
        p = preset.params
        self.h = float(height)
        self.auto_height = p["ring_height_mm"] == "auto"
        # "auto": both rings share the height, less the preset's axial play
        self.ring_h = (self.h - p["axial_play_mm"]) / 2 if self.auto_height else float(p["ring_height_mm"])
        self.r_pin = p["pin_radius_mm"]
        # moving surfaces stay at least 0.01 mm apart in the model, so a zero clearance still gives
        # separate solids (the printer cannot resolve the difference)
        self.c = max(p["clearance_mm"], 0.01)
        self.lip = p["lip_mm"]
        self.slot = p["slot_width_mm"]
        self.wall = p["ring_wall_mm"]
        self.min_wall = p["min_wall_mm"]
        self.floor = p["pin_floor_mm"]
        self.fillet = p["pin_fillet_mm"]
        self.seg = int(p["segments"])
        # the pin, its relief and the bore are small: two thirds of the segments keep their chord error
        # under 0.01 mm and make every part (and the interference check) cheaper
        self.seg_small = max(16, (2 * self.seg // 3) // 4 * 4)
        # "auto" is built as the printed pin; resolve_pin switches it to a dowel where that cannot snap
        self.style = "printed" if p["pin"] == "auto" else p["pin"]
        self.kit: HardwareKit | None = None
        if self.style in ("dowel", "screw"):
            self._hardware(p, preset.name)
            return
        self.r_bore = self.r_pin + self.c
        self.R = self.r_bore + 2 * self.lip + self.wall
        self.r_cut = self.R + self.c
        # the lip is sized for insertion: each half's lip lies inside a circle of the bore's inscribed
        # radius less the clearance, centred ``lobe`` off the axis, so closing the slot by ``lobe`` lets
        # it pass the bore with the clearance all round (see joints.snapfit)
        self.r_inscribed = self.r_bore * math.cos(math.pi / self.seg_small)
        self.lobe_r = self.r_inscribed - self.c
        # when the slot allows more closing than the lip needs, the circle passes 0.02 mm outside the lip's
        # crown instead of touching it: a tangent circle leaves vertices microns apart that single-precision
        # files merge (manifold3d 3.x), and the crown then needs no trim
        self.lobe = min(self.slot / 2, self.r_pin + self.lip - self.lobe_r + 0.02)
        self.root_z = self.floor + 0.2  # where the slot splits the pin into its flexing halves
        self.t1_hole_r = self.r_bore  # a loose pin's T1 socket is a bore like T2's
        if self.style == "loose":  # slotted from each end to the bridge in the middle
            self.root_z = self.h / 2 + bridge_length(self) / 2
        self._check(preset.name)
        self.pin_free = self.h - self.root_z - self.lip  # cantilever length of a pin half
        half = self.r_pin - self.slot / 2
        self.snap_strain: float | None = 1.5 * half * (self.lobe + self.lobe_r - self.r_inscribed) / self.pin_free ** 2
        self.walls = {
            "ring_wall_mm": self.wall,
            "pin_half_mm": half,
            "relief_outer_wall_mm": self.R - self.r_pin - self.slot,
            "relief_floor_mm": self.floor,
            "bore_length_mm": self.ring_h - 2 * self.lip,
        }

    def _hardware(self, p, name: str) -> None:
        """Dimensions of a dowel or screw hinge (:mod:`auxfab.joints.pin_styles`)."""
        if self.ring_h > self.h / 2 + 1e-9:
            raise JointError(f"joint preset {name!r}: ring_height_mm {self.ring_h:g} is taller than h/2 = "
                             f"{self.h / 2:g} mm (height_mm {self.h:g}); lower ring_height_mm or raise height_mm",
                             fields=("height_mm",))
        self.kit = hardware_kit(self.style, p, self.h, self.ring_h, name)
        self.r_bore, self.t1_hole_r = self.kit.t2_hole_r, self.kit.t1_hole_r
        self.R = self.kit.ring_radius
        self.r_cut = self.R + self.c
        self.snap_strain = None
        self.walls = {"ring_wall_mm": self.wall, "ring_mm": self.ring_h}

    def _check(self, name: str) -> None:
        """Refuse dimensions that cannot be built, naming the key to change."""
        where = f"joint preset {name!r}"
        key = "axial_play_mm" if self.auto_height else "ring_height_mm"
        if self.ring_h > self.h / 2 + 1e-9:
            raise JointError(f"{where}: ring_height_mm {self.ring_h:g} is taller than h/2 = {self.h / 2:g} mm "
                             f"(height_mm {self.h:g}); lower ring_height_mm or raise height_mm", fields=("height_mm",))
        if self.ring_h - 2 * self.lip < self.min_wall - 1e-9:
            raise JointError(f"{where}: ring_height_mm {self.ring_h:g} leaves {self.ring_h - 2 * self.lip:g} mm "
                             f"of bore under the {2 * self.lip:g} mm countersink; at least min_wall_mm "
                             f"{self.min_wall:g} is needed (raise --height, lower {key} or lower lip_mm)")
        if self.h - 2 * self.lip < self.ring_h + 0.3:
            raise JointError(f"{where}: the snap lip ({2 * self.lip:g} mm high) does not fit on the pin above the "
                             f"{self.ring_h:g} mm disc within h = {self.h:g} mm; lower lip_mm or ring_height_mm")
        if self.style == "printed" and self.ring_h < self.floor + 0.4 - 1e-9:
            raise JointError(f"{where}: ring_height_mm {self.ring_h:g} leaves under 0.4 mm of pin relief above "
                             f"the {self.floor:g} mm pin floor; raise --height, lower {key} or pin_floor_mm")
        if self.R - self.r_pin - self.slot < self.min_wall - 1e-9:
            raise JointError(f"{where}: the disc wall around the pin relief is "
                             f"{self.R - self.r_pin - self.slot:g} mm, below min_wall_mm {self.min_wall:g}; "
                             "thicken ring_wall_mm or narrow slot_width_mm")

    def as_dict(self) -> dict[str, Any]:
        if self.kit is not None:
            return {"pin": self.style, "outer_radius_mm": self.R, "bore_radius_mm": self.r_bore,
                    "t1_bore_radius_mm": self.kit.t1_hole_r, "cut_radius_mm": self.r_cut,
                    "ring_height_mm": self.ring_h, "axial_play_mm": self.h - 2 * self.ring_h,
                    "hardware_length_mm": self.kit.length_mm}
        return {"pin": self.style, "t1_bore_radius_mm": self.t1_hole_r if self.style == "loose" else None,
                "outer_radius_mm": self.R, "bore_radius_mm": self.r_bore, "pin_radius_mm": self.r_pin,
                "cut_radius_mm": self.r_cut, "ring_height_mm": self.ring_h, "lip_mm": self.lip,
                "countersink_depth_mm": 2 * self.lip, "axial_play_mm": self.h - 2 * self.ring_h,
                "snap_strain": self.snap_strain, "pin_floor_mm": self.floor, "pin_fillet_mm": self.fillet,
                "lip_lobe_offset_mm": self.lobe, "lip_lobe_radius_mm": self.lobe_r}

    # -- the hinge kits (built once, translated per hinge) -------------------
    # The tile is extruded with its ring discs (radius R) included, so no
    # boolean has coplanar faces: cuts cross the tile's walls transversally
    # and the pin's base is buried in the disc floor.
    def t1_cut(self):
        """The upper part inside ``R + c`` (the T2 ring turns there)."""
        return cylinder(self.r_cut, self.ring_h, self.h + 1.0, segments=self.seg)

    def t1_relief(self):
        """Room around the pin down to the relief floor, so the pin halves flex along their length."""
        return cylinder(self.r_pin + self.slot, self.floor, self.h + 1.0, segments=self.seg_small)

    def t1_pin(self):
        """The slotted pin with its root fillet and snap lip (two 45-degree cones), base buried in the floor."""
        h, d, rp, s = self.h, self.lip, self.r_pin, self.slot
        base = self.floor - 0.3
        prof = np.array([[0, base], *self._root_fillet(base), [rp, h - 2 * d], [rp + d, h - d], [rp, h], [0, h]],
                        float)
        pin = revolve_profile(prof, self.seg_small)
        # the slot floor sits above the relief floor: the halves stand on a solid base.  Inside the
        # relief the slot stays clear of the disc wall; above the disc it also splits the lip.
        z0, z1 = self.root_z, self.ring_h + 0.2
        low, high = rp + s / 2, rp + d + 0.3
        slot = box((-low, -s / 2, z0), (low, s / 2, z1)) + \
            box((-high, -s / 2, self.ring_h + 0.1), (high, s / 2, h + 1.1))
        return pin - self._lip_trim() - slot

    def _root_fillet(self, base: float) -> list[tuple[float, float]]:
        """Profile points ``(r, z)`` of a quarter-circle fillet between the pin and its floor.

        Its centre sits a tenth of the radius low, so the fillet meets the
        floor face at an angle (no tangent, coplanar contact for the boolean).
        """
        f, rp = self.fillet, self.r_pin
        if f <= 0:
            return [(rp + 0.2, base), (rp + 0.2, self.floor - 0.1), (rp, self.floor - 0.1)]
        cz = self.floor + 0.9 * f
        t = np.linspace(1.5 * np.pi, np.pi, 7)  # from the floor up to the pin wall
        arc = [(rp + f + f * math.cos(a), cz + f * math.sin(a)) for a in t]
        return [(rp + f, base)] + arc

    def _lip_trim(self):
        """What is cut off the lip so each half fits a circle of ``lobe_r`` about ``(0, +-lobe)``."""
        z_lo, big = self.h - 2 * self.lip - 0.05, self.r_pin + self.lip + 1.0
        keep = []
        for sign in (1.0, -1.0):
            disc = cylinder(self.lobe_r, z_lo - 0.5, self.h + 1.5, center=(0.0, sign * self.lobe),
                            segments=2 * self.seg_small)
            half = box((-big, 0.0, z_lo - 1.0), (big, big, self.h + 2.0)) if sign > 0 else \
                box((-big, -big, z_lo - 1.0), (big, 0.0, self.h + 2.0))
            keep.append(disc ^ half)
        return subtract_all(box((-big, -big, z_lo), (big, big, self.h + 1.0)), keep)

    def t1_hardware(self):
        """The T1 bore through the ring, with the nut trap in its bottom face (screws)."""
        bore = cylinder(self.kit.t1_hole_r, -1.0, self.h + 1.0, segments=self.seg_small)
        if self.kit.t1_recess is None:
            return bore
        r, depth, sides = self.kit.t1_recess
        return bore + cylinder(r, -1.0, depth, segments=sides)

    def t2_hardware(self):
        """The T2 bore through the ring, with the head's counterbore in its top face (screws)."""
        bore = cylinder(self.kit.t2_hole_r, -1.0, self.h + 1.0, segments=self.seg_small)
        if self.kit.t2_recess is None:
            return bore
        r, depth, _ = self.kit.t2_recess
        return bore + cylinder(r, self.h - depth, self.h + 1.0, segments=self.seg_small)

    def t2_cut(self):
        """The lower part inside ``R + c`` (the T1 disc turns there)."""
        return cylinder(self.r_cut, -1.0, self.h - self.ring_h, segments=self.seg)

    def t2_bore(self):
        h, d, rb = self.h, self.lip, self.r_bore
        prof = np.array([[0, -1.0], [rb, -1.0], [rb, h - 2 * d], [rb + 2 * d + 0.5, h + 0.5], [0, h + 0.5]], float)
        return revolve_profile(prof, self.seg_small)


#: T2 parts print upside down: part (print) coordinates -> tile coordinates, an involution.
def FLIP_T2(h: float) -> np.ndarray:  # noqa: N802 - a constant-like transform
    f = np.diag([1.0, -1.0, -1.0, 1.0])
    f[2, 3] = h
    return f


def assembly_matrices(geom: PatchGeometry, parts_origin: list[np.ndarray], kinds: list[int], h: float,
                      theta: float) -> list[np.ndarray]:
    """``(4, 4)`` part-to-assembly transforms of every tile at ``theta`` (rad)."""
    mats = geom.matrices(theta)
    out = []
    for i, m in enumerate(mats):
        t = planar_to_3d(m)
        t[:2, 3] += m[:2, :2] @ parts_origin[i]
        out.append(t @ FLIP_T2(h) if kinds[i] == 1 else t)
    return out


class _HingeKits:
    """The hinge solids of both sides, built once and translated to every hinge."""

    def __init__(self, dims: RingDims):
        self.t1_cut, self.t2_cut = dims.t1_cut(), dims.t2_cut()
        self.loose = None
        if dims.style == "printed":
            self.t1_relief, self.t1_pin, self.t2_bore = dims.t1_relief(), dims.t1_pin(), dims.t2_bore()
        elif dims.style == "loose":  # the same socket in both rings, and the pin on its own
            self.t2_bore = dims.t2_bore()
            self.t1_relief, self.t1_pin = t1_socket(self.t2_bore, dims.h), None
            self.loose = loose_pin(dims, dims._lip_trim())
        else:  # a dowel or a screw: bores (and recesses) through both rings, no printed pin
            self.t1_relief, self.t1_pin, self.t2_bore = dims.t1_hardware(), None, dims.t2_hardware()
        self.quad = max(3, dims.seg // 4)  # quarter-circle segments of the ring and bore discs

"""The snap ring's dimensions: :class:`RingDims` (from the preset and the unit height), and the transforms
that place the parts in the assembly.

The joint's design is in :mod:`auxfab.fab.joints.snap_ring`; the hinge solids of
each pin style are :mod:`.pins`, the hardware's sizes :mod:`.pin_styles` and
the loose pin :mod:`.loose_pin`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ....core.errors import JointError
from ...solids import planar_to_3d
from .. import JointPreset
from ..patch import PatchGeometry
from .loose_pin import bridge_length
from .pin_styles import HardwareKit, hardware_kit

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
        """Dimensions of a dowel or screw hinge (:mod:`.pin_styles`)."""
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

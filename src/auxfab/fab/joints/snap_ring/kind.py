"""The snap-ring joint kind: its preset schema and what fabrication, the pipeline, the guide and the coupon ask of it.

>>> from auxfab.fab.joints import load_preset
>>> KIND.name, KIND.one_piece, load_preset("snap-ring").kind
('snap-ring', False, 'snap-ring')
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

from ....core.errors import JointError
from .. import JointPreset, Key
from ..registry import JointKind

if TYPE_CHECKING:
    from ....core.records import FabricationReport, FabricationSpec
    from ...parts import AssemblyGuide, Fabrication, Part
    from ..patch import PatchGeometry

__all__ = ["SnapRing", "KIND", "SCHEMA"]

#: Every key of a snap-ring preset.
SCHEMA: Mapping[str, Key] = MappingProxyType({
    "ring_height_mm": Key("auto", "height of each ring (at most h/2), or auto = (h - axial_play_mm) / 2",
                          kind="auto-float", lo=0.0, lo_open=True, hi=50.0),
    "axial_play_mm": Key(0.4, "axial play between the two rings when ring_height_mm is auto", lo=0.0, hi=10.0),
    "pin_radius_mm": Key(1.8, "radius of the slotted pin", lo=0.5, hi=20.0),
    "ring_wall_mm": Key(1.2, "radial wall of the upper ring at its thinnest", lo=0.1, hi=20.0),
    "clearance_mm": Key(0.3, "radial and axial play between moving surfaces", lo=0.0, hi=2.0),
    "lip_mm": Key(0.5, "radial depth of the snap lip (45 degree cones)", lo=0.05, hi=5.0),
    "slot_width_mm": Key(1.0, "width of the slot that lets the pin flex", lo=0.1, hi=10.0),
    "nozzle_mm": Key(0.4, "printer nozzle width", lo=0.1, hi=2.0),
    "min_wall_mm": Key(0.8, "the process minimum (2 nozzle widths): thinner features are removed, "
                        "thinner walls refused", lo=0.1, hi=10.0),
    "min_corner_mm": Key(3.0, "tile material where a ring joins its tile; thinner is refused", lo=0.0,
                          hi=100.0),
    "layer_height_mm": Key(0.2, "print layer height (the pin floor is at least 3 layers)", lo=0.04, hi=1.0),
    "pin_floor_mm": Key(1.2, "solid floor under the pin relief (at least 1.2 mm and 3 layers)", lo=1.2, hi=20.0),
    "pin_fillet_mm": Key(0.4, "fillet radius where the pin rises from its floor", lo=0.0, hi=5.0),
    "permissible_strain": Key(0.025, "permissible short-term strain of the pin at insertion (PLA)",
                              lo=0.0, lo_open=True, hi=0.5),
    "max_angle_deg": Key(45.0, "upper end of the deployment range considered", lo=0.0, lo_open=True, hi=89.0),
    "angle_step_deg": Key(1.0, "sampling step of the interference check", lo=0.01, hi=1.0),
    "segments": Key(48, "polygon segments of a full circle", kind="int", lo=12, hi=512),
    "pin": Key("auto", "auto (the printed snap pin where it passes its insertion check, else a steel dowel), "
               "printed snap pin, loose (a snap pin printed lying flat), or hardware: dowel (a steel dowel pin) or "
               "screw (M3 screw and nut)", kind="choice", choices=("auto", "printed", "loose", "dowel", "screw")),
    "pin_diameter_mm": Key(3.0, "diameter of the steel dowel (pin = dowel)", lo=1.0, hi=10.0),
    "press_fit_mm": Key(0.05, "radial interference of the dowel in the T1 ring (pin = dowel)", lo=0.0, hi=0.5),
    "id_depth_mm": Key(0.5, "depth of the variant ID debossed into each part's bed face (0: none)", lo=0.0, hi=1.0),
})


class SnapRing(JointKind):
    """Snap-ring hinges: one printed part per tile, rings at every hinge (:mod:`..snap_ring`)."""

    name = "snap-ring"
    schema = SCHEMA

    def check(self, p: dict[str, Any], where: str) -> None:
        """Walls, pin halves, floor, fillet, lip and slot that the process cannot make or that cannot snap."""
        half_pin = p["pin_radius_mm"] - p["slot_width_mm"] / 2
        if p["min_wall_mm"] < p["nozzle_mm"] - 1e-9:
            raise JointError(f"{where}: min_wall_mm {p['min_wall_mm']:g} is thinner than one nozzle "
                             f"({p['nozzle_mm']:g} mm); use at least 2 nozzle widths")
        if p["ring_wall_mm"] < p["min_wall_mm"] - 1e-9:
            raise JointError(f"{where}: ring_wall_mm {p['ring_wall_mm']:g} is below min_wall_mm "
                             f"{p['min_wall_mm']:g}; thicken the ring wall")
        if half_pin < p["min_wall_mm"] - 1e-9:
            raise JointError(f"{where}: each pin half is {half_pin:g} mm thick (pin_radius_mm - slot_width_mm/2), "
                             f"below min_wall_mm {p['min_wall_mm']:g}; use a thicker pin or a narrower slot")
        if p["pin_floor_mm"] < 3 * p["layer_height_mm"] - 1e-9:
            raise JointError(f"{where}: pin_floor_mm {p['pin_floor_mm']:g} is under 3 layers of "
                             f"layer_height_mm {p['layer_height_mm']:g}; raise pin_floor_mm")
        if p["pin_fillet_mm"] >= p["slot_width_mm"] - 1e-9:
            raise JointError(f"{where}: pin_fillet_mm {p['pin_fillet_mm']:g} fills the pin relief "
                             f"(slot_width_mm {p['slot_width_mm']:g}); lower pin_fillet_mm")
        if p["lip_mm"] <= p["clearance_mm"]:
            raise JointError(f"{where}: lip_mm {p['lip_mm']:g} must exceed clearance_mm "
                             f"{p['clearance_mm']:g}, or the snap does not hold")
        if p["slot_width_mm"] < 2 * (p["lip_mm"] - p["clearance_mm"]) - 1e-9:
            raise JointError(f"{where}: slot_width_mm {p['slot_width_mm']:g} is too narrow for the pin halves "
                             f"to close by 2*(lip - clearance) = {2 * (p['lip_mm'] - p['clearance_mm']):g} mm")

    def free_range(self, geom: PatchGeometry, preset: JointPreset, spec: FabricationSpec) -> tuple[float, float]:
        """Where the rings of every two hinges clear each other (:func:`.checks.free_range`), for the pin built."""
        from .build import resolve_pin
        from .checks import free_range
        from .ring import RingDims

        preset = resolve_pin(preset, spec.height_mm)[0]
        return free_range(geom, RingDims(preset, spec.height_mm), preset.params["max_angle_deg"])

    def build(self, geom: PatchGeometry, preset: JointPreset, spec: FabricationSpec, *,
              free: tuple[float, float] | None = None, jobs: int = 1) -> tuple[tuple[Part, ...], FabricationReport]:
        """One part per tile (:func:`.build.build_snap_ring`)."""
        from .build import build_snap_ring

        return build_snap_ring(geom, preset, spec, free_range_deg=free, jobs=jobs)

    def guide(self, fab: Fabrication) -> AssemblyGuide:
        """Which variant goes where, and the steps (:func:`.guide.ring_guide`)."""
        from .guide import ring_guide

        return ring_guide(fab)

    def coupon_preset(self, preset: JointPreset, params: Mapping[str, Any]) -> JointPreset:
        """The preset with ``params``, the value debossed instead of a variant ID, and a printed pin.

        A coupon tests the printed snap: ``pin = "auto"`` is built as the
        printed pin, which is refused rather than swapped for a dowel when it
        cannot snap.
        """
        p = preset.replace(**params, id_depth_mm=0.0)
        return p.replace(pin="printed") if p["pin"] == "auto" else p

    def keepout_mm(self, preset: JointPreset, spec: FabricationSpec) -> float:
        """The cut radius about each hinge, where the other tile's ring turns."""
        from .ring import RingDims

        return float(RingDims(preset, spec.height_mm).r_cut)


#: The snap-ring kind (:data:`auxfab.fab.joints.registry.BUILTIN`).
KIND = SnapRing()

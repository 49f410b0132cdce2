"""The bridge joint kind: its preset schema and what fabrication and the pipeline ask of it.

>>> from auxfab.fab.joints import load_preset
>>> KIND.name, KIND.one_piece, KIND.labels, load_preset("bridge-pla").kind
('bridge', True, 'off', 'bridge')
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
    from ...parts import Part, Plate
    from ..patch import PatchGeometry

__all__ = ["Bridge", "KIND", "SCHEMA"]

#: Every key of a bridge preset.
SCHEMA: Mapping[str, Key] = MappingProxyType({
    "process": Key("print", "print (FDM) or cut (laser)", kind="choice", choices=("print", "cut")),
    "material": Key("PLA", "material name, for the report", kind="str"),
    "width_mm": Key("auto", "neck width w, or auto", kind="auto-float", lo=0.05, hi=50.0),
    "length_mm": Key("auto", "neck length L, or auto", kind="auto-float", lo=0.1, hi=200.0),
    "allowable_strain": Key(0.03, "allowable strain of the material (finite elements), or auto: the materials "
                                  "table's value for material and service", kind="auto-float", lo=0.0, lo_open=True,
                            hi=0.5),
    "service": Key("few-cycles", "which allowable auto takes: few-cycles or cyclic", kind="choice",
                   choices=("few-cycles", "cyclic")),
    "materials": Key({}, "materials table: name -> cyclic_strain, few_cycles_strain, source", kind="materials"),
    "nozzle_mm": Key(0.4, "printer nozzle width (print: w >= 2 nozzles)", lo=0.1, hi=2.0),
    "thickness_mm": Key("auto", "sheet thickness; auto uses height_mm", kind="auto-float", lo=0.1, hi=100.0),
    "kerf_mm": Key(0.0, "laser kerf (cut: gaps >= 2 kerf)", lo=0.0, hi=5.0),
    "fabrication_angle_deg": Key("mid", "per-tile angle of the layout, or mid", kind="angle", lo=0.0, hi=89.0),
    "min_angle_deg": Key(0.0, "lower end of the deployment range", lo=0.0, hi=89.0),
    "max_angle_deg": Key(45.0, "upper end of the deployment range", lo=0.0, lo_open=True, hi=89.0),
    "max_length_fraction": Key(0.35, "longest neck as a fraction of the shortest frame side", lo=0.01, hi=0.5),
    "corner_width_factor": Key(2.0, "tile material at a neck root, in neck widths; less is warned", lo=1.0, hi=20.0),
    "segments": Key(32, "polygon segments of a full circle", kind="int", lo=12, hi=512),
})


class Bridge(JointKind):
    """Thin bridges: the whole patch is one sheet, its tiles joined at every hinge by a neck (:mod:`..bridge`)."""

    name = "bridge"
    schema = SCHEMA
    one_piece = True
    labels = "off"  # a one-piece sheet's show face: its tile labels are engraved only when asked for

    def check(self, p: dict[str, Any], where: str) -> None:
        """An empty range, an allowable strain the materials table cannot give, a cut sheet without thickness."""
        if p["min_angle_deg"] >= p["max_angle_deg"]:
            raise JointError(f"{where}: min_angle_deg {p['min_angle_deg']:g} must be below max_angle_deg "
                             f"{p['max_angle_deg']:g}")
        if p["allowable_strain"] == "auto" and p["material"] not in p["materials"]:
            known = ", ".join(sorted(p["materials"])) or "none"
            raise JointError(f"{where}: allowable_strain = \"auto\" needs material {p['material']!r} in the "
                             f"materials table (it has {known}); add it, or give allowable_strain as a number")
        if p["process"] == "cut" and p["thickness_mm"] == "auto":
            raise JointError(f"{where}: a cut (laser) preset needs thickness_mm, the material thickness")

    def fixes_size(self, preset: JointPreset) -> bool:
        """A neck length or width given in the preset: the neck asked for is refused as it is, at any cell."""
        return preset.params["length_mm"] != "auto" or preset.params["width_mm"] != "auto"

    def free_range(self, geom: PatchGeometry, preset: JointPreset, spec: FabricationSpec) -> tuple[float, float]:
        """From ``min_angle_deg`` to the first collision or the cap (:func:`.build.deploy_range`)."""
        from .build import deploy_range

        lo, hi, _ = deploy_range(geom, preset.params, None)
        return lo, hi

    def build(self, geom: PatchGeometry, preset: JointPreset, spec: FabricationSpec, *,
              free: tuple[float, float] | None = None, jobs: int = 1) -> tuple[tuple[Part, ...], FabricationReport]:
        """The one bridged sheet (:func:`.build.build_bridge`); it finds its own range, in one process."""
        from .build import build_bridge

        return build_bridge(geom, preset, spec)

    def plates(self, parts: tuple[Part, ...], preset: JointPreset, spec: FabricationSpec, gap_mm: float,
               grid: tuple[int, int]) -> list[Plate]:
        """The print plate of a printed sheet, none for a cut one; a sheet larger than its bed is refused.

        A printed sheet must fit the print bed (``bed_mm``), a cut one the laser
        bed (``sheet_mm``, when given): :func:`auxfab.fab.joints.plates.check_sheet_fits`
        (the bridge builder checks the placed tiles before its FE sizing, this is
        the check of the sheet as built).
        """
        from ..plates import check_sheet_fits, pack_plates

        outline = parts[0].outline
        check_sheet_fits(outline, preset["process"], spec, gap_mm, grid)
        if preset["process"] == "cut":
            return []
        return pack_plates([outline], bed=spec.bed_mm, gap=gap_mm)

    def manifest(self, report: FabricationReport) -> dict[str, Any]:
        """``necks``: every neck's FE figures."""
        necks = report.details.get("bridge", {}).get("necks")
        return {} if necks is None else {"necks": list(necks)}


#: The bridge kind (:data:`auxfab.fab.joints.registry.BUILTIN`).
KIND = Bridge()

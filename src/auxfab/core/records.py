"""Typed, frozen records that the stages hand each other, and their JSON form.

Each record is a frozen dataclass with a ``to_dict()`` that gives plain JSON
values; ``manifest.json`` and the sweep rows are built from these records in
:class:`auxfab.pipeline.RunResult` only.  ``Tessellation.metadata`` keeps
provenance (what a stage did, for the files it is written to); the records
are what the next stage reads.

>>> spec = FabricationSpec(cell_mm=30.0)
>>> spec.height_mm, spec.kerf_mm, spec.bed_mm
(6.0, None, (256.0, 256.0))
>>> FabricationSpec(height_mm=-5)
Traceback (most recent call last):
...
auxfab.core.errors.FabricationError: height_mm -5 mm is invalid; give a positive size in mm
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from .errors import FabricationError
from .options import OptimizeOptions, SearchOptions  # the stages' options, here with the reports they give

__all__ = ["FabricationSpec", "SPEC_FIELDS", "Checks", "FabricationReport", "RangeChoice", "CellChoice",
           "NeckField", "OptimizeOptions", "SearchOptions",
           "OptimizeReport", "RepairReport", "DeploySummary"]

#: The fields of :class:`FabricationSpec`, in order (the CLI maps each to its flag).
SPEC_FIELDS = ("cell_mm", "height_mm", "angle_deg", "kerf_mm", "bed_mm", "sheet_mm")


def _spec_error(name: str, message: str) -> FabricationError:
    """A :class:`FabricationError` about spec field ``name``; ``fields`` lets the CLI name its flag."""
    return FabricationError(message, fields=(name,))


@dataclass(frozen=True)
class FabricationSpec:
    """The sizes a fabrication is built with, validated once.

    Attributes
    ----------
    cell_mm : float
        Length of the frame vector ``u``, mm.
    height_mm : float
        Unit height ``h`` of printed parts, mm (a cut preset uses its
        material thickness instead; :attr:`FabricationReport.height_mm` is the
        thickness that was built).
    angle_deg : float or None
        Assembly (snap rings) or fabrication (bridges) angle per tile, in
        ``[0, 90)`` degrees; None: the middle of the joint's range.
    kerf_mm : float or None
        Laser kerf in ``[0, 5)`` mm; None: the preset's (``0`` switches a cut
        preset's kerf off).
    bed_mm : (float, float)
        Print bed for the plates, mm.
    sheet_mm : (float, float) or None
        Laser bed (the largest sheet a cut preset may make), mm; None: not
        checked.

    Raises
    ------
    FabricationError
        A value out of range; the message names the field, and the error's
        ``fields`` attribute holds its name.
    """

    cell_mm: float = 40.0
    height_mm: float = 6.0
    angle_deg: float | None = None
    kerf_mm: float | None = None
    bed_mm: tuple[float, float] = (256.0, 256.0)
    sheet_mm: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name, (low, high) in SIZE_RANGE_MM.items():
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value > 0):
                raise _spec_error(name, f"{name} {_shown(value)} mm is invalid; give a positive size in mm")
            if not low <= value <= high:
                raise _spec_error(name, f"{name} {_shown(value)} mm is out of range; give a size from {low:g} to "
                                        f"{high:g} mm, e.g. {getattr(FabricationSpec, name):g}")
            object.__setattr__(self, name, float(value))
        k = self.kerf_mm
        if k is not None:
            if not (_is_number(k) and math.isfinite(k) and 0.0 <= k < 5.0):
                raise _spec_error("kerf_mm", f"kerf_mm {_shown(k)} mm is invalid; give a laser kerf in [0, 5) mm, "
                                             f"e.g. 0.15")
            object.__setattr__(self, "kerf_mm", float(k))
        a = self.angle_deg
        if a is not None:
            if not (_is_number(a) and math.isfinite(a) and 0.0 <= a < 90.0):
                raise _spec_error("angle_deg", f"angle_deg {_shown(a)} is invalid; give a per-tile angle in "
                                               f"[0, 90) degrees")
            object.__setattr__(self, "angle_deg", float(a))
        bed = tuple(self.bed_mm)
        if len(bed) != 2 or not all(_is_number(b) and math.isfinite(b) and b > 0 for b in bed):
            shown = "x".join(_shown(b) for b in bed)
            raise _spec_error("bed_mm", f"bed_mm {shown} is invalid; give a positive bed size in mm")
        object.__setattr__(self, "bed_mm", (float(bed[0]), float(bed[1])))
        if self.sheet_mm is not None:
            sheet = tuple(self.sheet_mm)
            if len(sheet) != 2 or not all(_is_number(b) and math.isfinite(b) and b > 0 for b in sheet):
                shown = "x".join(_shown(b) for b in sheet)
                raise _spec_error("sheet_mm", f"sheet_mm {shown} is invalid; give a positive laser bed size in mm")
            object.__setattr__(self, "sheet_mm", (float(sheet[0]), float(sheet[1])))


#: The sizes a part can be made at, in mm: a cell (the frame vector u) or a thickness outside them is a typo
#: or a unit mistake (1e300, 1e-300), refused before any work rather than failing deep in the geometry.
SIZE_RANGE_MM = {"cell_mm": (1.0, 5000.0), "height_mm": (0.1, 500.0)}


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _shown(value: Any) -> str:
    return f"{value:g}" if _is_number(value) else repr(value)


@dataclass(frozen=True)
class Checks:
    """What was measured on the built solids.

    Attributes
    ----------
    watertight : bool
        Every part is closed and consistently wound (trimesh, after merging
        the vertices), with a positive volume.
    manifold : bool
        manifold3d reports every part's solid valid.
    max_interference_mm3 : float or None
        Largest overlap of neighbouring parts over the sampled angles (snap
        rings); None where parts cannot meet (one bridged sheet).
    min_wall_mm : float or None
        Thinnest wall measured on the parts.
    peak_bridge_strain : float or None
        Largest neck strain over the deployment range (bridges).
    extra : mapping
        Joint-specific measurements (``interference_samples``,
        ``min_corner_mm``, ``components`` ...), in the order recorded.
    """

    watertight: bool
    manifold: bool
    max_interference_mm3: float | None = None
    min_wall_mm: float | None = None
    peak_bridge_strain: float | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The ``checks`` of ``manifest.json``."""
        return {"watertight": self.watertight, "max_interference_mm3": self.max_interference_mm3,
                "min_wall_mm": self.min_wall_mm, "peak_bridge_strain": self.peak_bridge_strain,
                "manifold": self.manifold, **dict(self.extra)}


@dataclass(frozen=True)
class RangeChoice:
    """The deployment range a bridged sheet was built for when the preset's own could not be met.

    Attributes
    ----------
    requested_deg : (float, float)
        The preset's range (clipped to the tessellation's collisions).
    chosen_deg : (float, float)
        The range built: the preset's width moved to where the gaps between tiles stay open, or
        narrowed about the fabrication angle until the necks are within the allowable strain.
    fabrication_angle_deg : float
    reason : str
        ``"gap"`` (no fabrication angle of the preset's range keeps the gaps open) or ``"strain"``
        (no neck the cell allows survives the preset's range).
    detail : str
        The numbers behind it, as in the warning line.
    """

    requested_deg: tuple[float, float]
    chosen_deg: tuple[float, float]
    fabrication_angle_deg: float
    reason: str
    detail: str

    def to_dict(self) -> dict[str, Any]:
        return {"requested_deg": list(self.requested_deg), "chosen_deg": list(self.chosen_deg),
                "fabrication_angle_deg": self.fabrication_angle_deg, "reason": self.reason, "detail": self.detail}


@dataclass(frozen=True)
class CellChoice:
    """The cell a bridged sheet was built at when the requested one could not hold it.

    Attributes
    ----------
    requested_mm : float
        The requested cell (``--cell``, default 40 mm).
    chosen_mm : float
        The cell built: smaller when the sheet is larger than its bed, larger when a gap between tiles or
        a neck cannot be made at the requested one (within the bed).
    reason : str
        ``"bed"`` or ``"gap-or-strain"``.
    detail : str
        The numbers behind it, as in the warning line.
    tried : tuple of (float, str)
        Every cell built before the chosen one, and why it failed.
    """

    requested_mm: float
    chosen_mm: float
    reason: str
    detail: str
    tried: tuple[tuple[float, str], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {"requested_mm": self.requested_mm, "chosen_mm": self.chosen_mm, "reason": self.reason,
                "detail": self.detail, "tried": [{"cell_mm": c, "error": e} for c, e in self.tried]}


@dataclass(frozen=True)
class FabricationReport:
    """What the fabricate stage built, for the manifest and the sweep rows.

    Attributes
    ----------
    kind : str
        ``"snap-ring"`` or ``"bridge"``.
    joint : mapping
        The preset's parameters with the values the builder resolved
        (``"auto"`` widths, ring dimensions ...).
    grid : (int, int)
    cell_mm : float
    height_mm : float
        The thickness that was built: ``h`` for printed parts, the sheet's
        thickness for a bridged sheet.
    kerf_mm : float
        The kerf of the cut drawing (0: none).
    angle_range_deg : (float, float)
        Range of per-tile angles the joint allows.
    angle_deg : float
        Assembly (snap rings) or fabrication (bridges) angle per tile.
    checks : Checks
    warnings : tuple of str
    details : mapping
        The builder's own record: ``{"ring": ..., "walls_mm": ...}`` or
        ``{"bridge": ...}``.
    strain_field : NeckField or None
        The strain field of a bridged sheet's worst neck (for ``strain.png``;
        not part of :meth:`to_dict`).
    range_choice : RangeChoice or None
        A bridged sheet built for another range than its preset's, and why (``"range_choice"``).
    cell_choice : CellChoice or None
        A bridged sheet built at another cell than the requested one, and why (``"cell_choice"``).
    """

    kind: str
    joint: Mapping[str, Any]
    grid: tuple[int, int]
    cell_mm: float
    height_mm: float
    kerf_mm: float
    angle_range_deg: tuple[float, float]
    angle_deg: float
    checks: Checks
    warnings: tuple[str, ...] = ()
    details: Mapping[str, Any] = field(default_factory=dict)
    strain_field: NeckField | None = None
    range_choice: RangeChoice | None = None
    cell_choice: CellChoice | None = None

    def to_dict(self) -> dict[str, Any]:
        """The report as plain values (``Fabrication.info``)."""
        return {"range_choice": None if self.range_choice is None else self.range_choice.to_dict(),
                "cell_choice": None if self.cell_choice is None else self.cell_choice.to_dict(),
                "joint": dict(self.joint), **{k: v for k, v in self.details.items()},
                "angle_range_deg": list(self.angle_range_deg), "assembly_angle_deg": self.angle_deg,
                "height_mm": self.height_mm, "kerf_mm": self.kerf_mm, "grid": list(self.grid),
                "cell_mm": self.cell_mm, "units": "mm", "checks": self.checks.to_dict(),
                "warnings": list(self.warnings)}


@dataclass(frozen=True, eq=False)
class NeckField:
    """The finite-element strain field of one neck at the worse end of the deployment range.

    Attributes
    ----------
    hinge : int
        The hinge whose neck it is.
    region : shapely.Polygon
        The modelled piece of the sheet (mm).
    points : (P, 2) float
        Quadrature points (mm).
    strain : (P,) float
        Largest principal strain magnitude at each point.
    peak : float
    at : (float, float)
        Where the peak is.
    allowable : float
    bent : bool
        The neck bends at its hinge.
    """

    hinge: int
    region: Any
    points: Any
    strain: Any
    peak: float
    at: tuple[float, float]
    allowable: float
    bent: bool


@dataclass(frozen=True)
class OptimizeReport:
    """What the optimize stage reports (paper §4.2).

    Attributes
    ----------
    frame : str
        The template family.
    fdd_before, fdd_after : (float, float)
        FDD of S1 and S2 in that family, before and after.
    lam : float
        The merge weight λ (``"lambda"``): with a λ per edge, their mean.
    e_sim : float
        The similarity energy of the chosen λ.
    sim : mapping
        Its terms per shape: ``{"S1": {...}, "S2": {...}}``.
    cdd_before, cdd_after : (float, float)
        CDD of the input as given and of T1/T2 (0 after).
    iterations : tuple of int
        Iterations of the contour heuristic per edge.
    seconds : mapping
        ``frame``, ``merge``, ``contour``, ``total``.
    iou : (float, float) or None
        IoU of each input (S1, S2) with its final tile (T1, T2),
        similarity-aligned with the areas equal
        (:func:`auxfab.design.similarity.silhouette_iou`); with the inputs from
        ``tessellate`` these are the silhouettes.
    rotation : str or None
        The direction T1 turns (reported as ``rotation``).
    depdis_by_rotation : mapping or None
        ``{"ccw": ..., "cw": ...}``, the input's DepDis each way, when
        ``--rotation auto`` chose the direction (``rotation_auto``).
    lam_edges : (float, float, float, float) or None
        λ of each edge of T1 (``lambda_edges``; all equal with the scalar merge).
    merge : str or None
        The merge: ``"edge"`` (a λ per edge) or ``"scalar"`` (the paper's single λ).
    fit : str or None
        ``"inputs"`` when T1 was fitted to the inputs after the merge
        (:mod:`auxfab.design.fit`; ``e_sim`` and ``sim`` are then the fitted
        contour's), ``"none"`` when not.
    corners : mapping or None
        What the corner constraint did (:class:`auxfab.design.fabricable.CornerReport`):
        ``turned_deg``, ``met``, ``short``.
    boundary : (float, float) or None
        After a fit: the symmetric Hausdorff distance between each figure
        (S1, S2) in its best pose and its tile, over the square root of the
        tile's area (:func:`auxfab.design.similarity.posed_boundary`): a thin
        limb the fit lost shows here, where area IoU hardly sees it.
    fit_range : mapping or None
        After a fit (``"range"``): the collision-free per-tile range of the
        closed 4 x 4 patch before and after it (``unfitted_deg``,
        ``fitted_deg``, up to 45), the fit's weight kept (``fit_weight``, 1:
        the whole fit) and ``keep``, the share of the range the fit may not go below.
    minima : mapping or None
        Each tile's fabricability measures by name
        (:class:`auxfab.design.fabricable.TileMinima`): corner angles at the
        anchors (degrees), hinge neighbourhoods and the erosion that splits
        the tile (times ``sqrt(A)``).
    """

    frame: str
    fdd_before: tuple[float, float]
    fdd_after: tuple[float, float]
    lam: float
    e_sim: float
    sim: Mapping[str, Any]
    cdd_before: tuple[float, float]
    cdd_after: tuple[float, float]
    iterations: Any
    seconds: Mapping[str, float]
    iou: tuple[float, float] | None = None
    rotation: str | None = None
    depdis_by_rotation: Mapping[str, float] | None = None
    lam_edges: tuple[float, ...] | None = None
    merge: str | None = None
    fit: str | None = None
    corners: Mapping[str, Any] | None = None
    boundary: tuple[float, float] | None = None
    fit_range: Mapping[str, Any] | None = None
    minima: Mapping[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The ``report`` of ``manifest.json`` and of ``metadata["report"]``."""
        doc = {"frame": self.frame, "fdd_before": list(self.fdd_before), "fdd_after": list(self.fdd_after),
               "lambda": self.lam, "e_sim": self.e_sim, "sim": dict(self.sim),
               "cdd_before": list(self.cdd_before), "cdd_after": list(self.cdd_after),
               "iterations": self.iterations, "seconds": dict(self.seconds)}
        if self.iou is not None:
            doc["iou"] = list(self.iou)
        if self.rotation is not None:
            doc["rotation"] = self.rotation
        if self.depdis_by_rotation is not None:
            doc["rotation_auto"] = dict(self.depdis_by_rotation)
        if self.lam_edges is not None:
            doc["lambda_edges"] = list(self.lam_edges)
        if self.merge is not None:
            doc["merge"] = self.merge
        if self.fit is not None:
            doc["fit"] = self.fit
        if self.corners is not None:
            doc["corners"] = dict(self.corners)
        if self.boundary is not None:
            doc["boundary"] = list(self.boundary)
        if self.fit_range is not None:
            doc["range"] = dict(self.fit_range)
        if self.minima is not None:
            doc["minima"] = dict(self.minima)
        return doc

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> OptimizeReport:
        """The record back from :meth:`to_dict` (e.g. a tessellation's ``metadata["report"]``)."""
        def pair(key: str) -> tuple[float, float]:
            a, b = doc[key]
            return a, b

        return cls(doc["frame"], pair("fdd_before"), pair("fdd_after"), doc["lambda"], doc["e_sim"], doc["sim"],
                   pair("cdd_before"), pair("cdd_after"), doc["iterations"], doc["seconds"],
                   pair("iou") if "iou" in doc else None, doc.get("rotation"), doc.get("rotation_auto"),
                   tuple(doc["lambda_edges"]) if "lambda_edges" in doc else None, doc.get("merge"),
                   doc.get("fit"), doc.get("corners"), pair("boundary") if "boundary" in doc else None,
                   doc.get("range"), doc.get("minima"))


@dataclass(frozen=True)
class RepairReport:
    """What the repair stage did (:func:`auxfab.design.repair.repair`).

    Attributes
    ----------
    target_angle_deg : float
        Per-tile angle up to which the patch had to deploy freely.
    free_angle_before_deg, free_angle_after_deg : float
        The free angle of the input and of the result (4 decimals).
    status : str
        ``"already-free"``, ``"reached"``, ``"stalled"`` (no step gains
        anything more) or ``"max-iterations"``.
    reached : bool
        The result is free up to the target.
    iterations : int
        Rounds run.
    points_moved : int
        Contour points of T1 that moved.
    max_move, max_move_rel : float
        The largest move, in the tessellation's units and as a fraction of
        the frame size.
    iou : mapping
        ``{"T1": ..., "T2": ...}``: each shape against the input's.
    dual_error : float
        Of the result (0 to rounding: T2 is rebuilt as T1's edge swap).
    cdd : mapping
        ``{"T1": ..., "T2": ...}`` of the result (0: contour-deployable).
    limit_before, limit_after : mapping or None
        The collision that ends the free range before and after
        (:meth:`auxfab.mechanism.kinematics.Collision.to_dict`); None when free.
    iou_reference : mapping or None
        ``{"before": {"T1", "T2"}, "after": {...}}``: IoU with the reference
        shapes (the optimizer's inputs), when given.
    """

    target_angle_deg: float
    free_angle_before_deg: float
    status: str
    free_angle_after_deg: float
    reached: bool
    iterations: int
    points_moved: int
    max_move: float
    max_move_rel: float
    iou: Mapping[str, float]
    dual_error: float
    cdd: Mapping[str, float]
    limit_before: Mapping[str, Any] | None = None
    limit_after: Mapping[str, Any] | None = None
    iou_reference: Mapping[str, Mapping[str, float]] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The ``repair`` of ``manifest.json`` and of ``metadata["repair"]`` (keys in the order they were found)."""
        doc: dict[str, Any] = {"target_angle_deg": self.target_angle_deg,
                               "free_angle_before_deg": self.free_angle_before_deg}
        if self.limit_before is not None:
            doc["limit_before"] = self.limit_before
        doc.update({"status": self.status, "free_angle_after_deg": self.free_angle_after_deg,
                    "reached": self.reached, "iterations": self.iterations})
        if self.limit_after is not None:
            doc["limit_after"] = self.limit_after
        doc.update({"points_moved": self.points_moved, "max_move": self.max_move,
                    "max_move_rel": self.max_move_rel, "iou": self.iou})
        if self.iou_reference is not None:
            doc["iou_reference"] = self.iou_reference
        doc.update({"dual_error": self.dual_error, "cdd": self.cdd})
        return doc

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any]) -> RepairReport:
        """The record back from :meth:`to_dict` (e.g. a cached run's ``deploy["repair"]``)."""
        return cls(doc["target_angle_deg"], doc["free_angle_before_deg"], doc["status"],
                   doc["free_angle_after_deg"], doc["reached"], doc["iterations"], doc["points_moved"],
                   doc["max_move"], doc["max_move_rel"], doc["iou"], doc["dual_error"], doc["cdd"],
                   doc.get("limit_before"), doc.get("limit_after"), doc.get("iou_reference"))


@dataclass(frozen=True)
class DeploySummary:
    """The deploy check of a run (``auxfab deploy``'s document, and the repair if one ran).

    Attributes
    ----------
    grid : (int, int)
    rotation : str
    max_free_angle_deg : float
    limit : mapping or None
        The collision that ends the free range (cells, kind, edges, angle).
    poisson : tuple of mapping
        ``angle_deg``, ``nu_xy``, ``nu_yx`` per sampled angle.
    area_ratio : tuple of mapping
        ``angle_deg``, ``ratio`` per sampled angle.
    repair : RepairReport or None
        The repair stage's report, when the patch collided before the target.
    auxetic_range : mapping or None
        ``start_deg``, ``end_deg``: where the lattice widens in every
        direction (:func:`auxfab.mechanism.kinematics.auxetic_range`); None when never.
    """

    grid: tuple[int, int]
    rotation: str
    max_free_angle_deg: float
    limit: Mapping[str, Any] | None
    poisson: tuple[Mapping[str, Any], ...]
    area_ratio: tuple[Mapping[str, Any], ...]
    repair: RepairReport | None = None
    auxetic_range: Mapping[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The ``deploy`` of ``manifest.json``."""
        doc: dict[str, Any] = {"grid": list(self.grid), "rotation": self.rotation,
                               "max_free_angle_deg": self.max_free_angle_deg,
                               "auxetic_range_deg": self.auxetic_range, "limit": self.limit,
                               "poisson": list(self.poisson), "area_ratio": list(self.area_ratio)}
        if self.repair is not None:
            doc["repair"] = self.repair.to_dict()
        return doc

    @classmethod
    def from_dict(cls, doc: Mapping[str, Any], repair: RepairReport | None = None) -> DeploySummary:
        """From :func:`auxfab.mechanism.kinematics.deploy_summary`'s document, or back from :meth:`to_dict`.

        ``repair`` is the repair stage's record; without it, the document's
        own ``"repair"`` (a cached run's), if it has one.
        """
        if repair is None and doc.get("repair") is not None:
            repair = RepairReport.from_dict(doc["repair"])
        rows, cols = doc["grid"]
        return cls((rows, cols), doc["rotation"], doc["max_free_angle_deg"], doc["limit"], tuple(doc["poisson"]),
                   tuple(doc["area_ratio"]), repair, doc.get("auxetic_range_deg"))

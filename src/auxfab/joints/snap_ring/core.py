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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ...errors import CellTooSmall, FabricationError, JointError
from ...parts import Part
from ...records import Checks, FabricationReport, FabricationSpec
from ...solids import (
    SolidCheck,
    WallMemo,
    bounds,
    box,
    check_solid,
    compose,
    cylinder,
    extrude,
    footprint,
    from_record,
    mesh_arrays,
    part_wall,
    planar_to_3d,
    revolve_profile,
    simplify,
    subtract_all,
    to_affine3x4,
    to_record,
    union_all,
    vertical_wall,
    volume,
)
from .. import JointPreset
from ..loose_pin import bridge_length, loose_pin, pin_parts, t1_socket
from ..neighbourhood import motion, neighbourhoods, pair_classes, sweep_region
from ..part_ids import deboss_ids
from ..patch import PatchGeometry, corner_width, interval_where
from ..pin_styles import HardwareKit, hardware_kit
from ..snapfit import SnapCheck, insertion_check, require_insertion
from ..variants import part_variants

__all__ = ["RingDims", "build_snap_ring", "interference", "assembly_matrices", "FLIP_T2"]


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


def _sweep_regions(geom: PatchGeometry, lo: float, hi: float, radius: float, step: float = np.deg2rad(0.25)):
    """For each cell, the union of foreign hinge discs swept over ``[lo, hi]`` (shapely, tile coordinates)."""
    import shapely

    ts = np.append(np.arange(lo, hi, step), hi)
    mats = [geom.matrices(t) for t in ts]
    hp = np.stack([geom.hinge_points(t, m) for t, m in zip(ts, mats)])  # (T, H, 2)
    cells_of = [(geom.cells[h.t1][:2], geom.cells[h.t2][:2]) for h in geom.hinge_list]
    out = []
    for i, (r, c, k) in enumerate(geom.cells):
        poly = geom.polygons[k]
        inv = np.stack([np.linalg.inv(m[i]) for m in mats])  # (T, 3, 3)
        pieces = []
        for j, h in enumerate(geom.hinge_list):
            if i in (h.t1, h.t2):
                continue
            (ra, ca), (rb, cb) = cells_of[j]
            if min(max(abs(ra - r), abs(ca - c)), max(abs(rb - r), abs(cb - c))) > 1:
                continue
            local = np.einsum("tij,tj->ti", inv[:, :2, :2], hp[:, j]) + inv[:, :2, 2]
            path = shapely.LineString(local) if len(local) > 1 else shapely.Point(local[0])
            if shapely.distance(path, poly) >= radius:
                continue
            pieces.append(path.buffer(radius, quad_segs=12))
        out.append(shapely.union_all(pieces) if pieces else None)
    return out


def interference(parts: list[Part], geom: PatchGeometry, dims: RingDims, origins, thetas) -> list[float]:
    """Largest overlap volume (mm³) between two parts, at each angle of ``thetas`` (rad).

    Parts are grouped by the parity of (row, col): parts of one group are two
    cells apart and are composed into one solid without a boolean.  The six
    intersections of group solids hold every pair's overlap; where their
    volume exceeds 1e-4 mm³ the nearby pairs are intersected one by one and
    the largest pair volume is returned, otherwise the (upper bound) sum.
    """
    kinds = [p.kind for p in parts]
    pairs = geom.nearby_pairs(2)
    groups: dict[tuple[int, int], list[int]] = {}
    for i, (r, c, _) in enumerate(geom.cells):
        groups.setdefault((r % 2, c % 2), []).append(i)
    keys = sorted(groups)
    worst = []
    for t in thetas:
        mats = assembly_matrices(geom, origins, kinds, dims.h, t)
        placed = [p.mesh.transform(to_affine3x4(m)) for p, m in zip(parts, mats)]
        solids = [compose([placed[i] for i in groups[k]]) for k in keys]
        excess = math.fsum(float((solids[x] ^ solids[y]).volume())
                           for x in range(len(solids)) for y in range(x + 1, len(solids)))
        # a group is composed on the premise that its parts are apart: check the pairs whose boxes meet
        boxes = [bounds(m) for m in placed]
        for k in keys:
            idx = groups[k]
            for x in range(len(idx)):
                for y in range(x + 1, len(idx)):
                    a, b = boxes[idx[x]], boxes[idx[y]]
                    if np.all(a[:2] < b[3:5]) and np.all(b[:2] < a[3:5]):
                        excess += float((placed[idx[x]] ^ placed[idx[y]]).volume())
        if excess > 1e-4:
            excess = max(float((placed[i] ^ placed[j]).volume()) for i, j in pairs)
        worst.append(max(excess, 0.0))
    return worst


def interference_by_class(parts: list[Part], geom: PatchGeometry, dims: RingDims, origins, thetas,
                          pairs: list[list[tuple[int, int]]]) -> list[float]:
    """Largest overlap volume (mm³) between two parts at each angle of ``thetas``, one pair per class.

    ``pairs`` are the classes of :func:`.neighbourhood.pair_classes`: the
    pairs of one class are the same two solids in the same relative placement
    (the lattice's periodicity, checked on the geometry), so the first pair
    of each class stands for all; the result equals :func:`interference`'s
    all-pairs check.  At each angle a pair whose bounding circles or shadows
    stay apart cannot meet; the others are intersected one by one, near
    their hinges only where that is where their shadows meet
    (:class:`_HingePieces`).
    """
    kinds = [p.kind for p in parts]
    reps = [g[0] for g in pairs]
    # each part's bounding circle in plan (part coordinates): pairs whose circles stay apart cannot meet
    circles = {}
    for i in {c for ij in reps for c in ij}:
        b = bounds(parts[i].mesh)
        centre = np.array([(b[0] + b[3]) / 2, (b[1] + b[4]) / 2, 0.0, 1.0])
        circles[i] = centre, 0.5 * float(np.hypot(b[3] - b[0], b[4] - b[1]))
    shadows = {i: footprint(parts[i].mesh) for i in circles}  # solids whose shadows stay apart cannot meet
    local = _HingePieces(dims.r_cut + 0.5 * dims.min_wall)
    worst = []
    for t in thetas:
        mats = assembly_matrices(geom, origins, kinds, dims.h, t)
        near = [(i, j) for i, j in reps
                if np.hypot(*((mats[i] @ circles[i][0])[:2] - (mats[j] @ circles[j][0])[:2]))
                < circles[i][1] + circles[j][1]]
        # each part's shadow, body and hinge discs placed at this angle, once for all its pairs
        seen = {i: local.placed(parts[i], shadows[i], mats[i]) for i in {c for ij in near for c in ij}}
        vol = 0.0
        for i, j in near:
            if seen[i][0].intersects(seen[j][0]):
                vol = max(vol, local.overlap(parts[i], mats[i], seen[i], parts[j], mats[j], seen[j]))
        worst.append(max(vol, 0.0))
    return worst


class _HingePieces:
    """Each part within a vertical cylinder about each of its hinges, cut once per solid.

    Two neighbours' shadows meet about their shared hinge, where one's ring
    lies in the other's cut.  Where neither part's *body* (its shadow less
    the discs about its hinges) meets the other's shadow, every point common
    to the two solids is in a cylinder of each, so intersecting the pieces
    gives the same volume as intersecting the whole parts, from meshes a
    fraction of their size.  The cylinders of one part must be apart (else
    the part is intersected whole), so that the pieces' overlaps add up
    without counting a volume twice.
    """

    def __init__(self, radius: float, segments: int = 64):
        self.radius, self.segments = float(radius), int(segments)
        self._cut: dict[int, list | None] = {}
        self._body: dict[int, object] = {}  # each solid's shadow less its discs (part coordinates)
        self._pairs: dict[tuple, float] = {}
        self._keys: dict[int, int] = {}
        self._ids: dict[bytes, int] = {}

    def pieces(self, part: Part) -> list | None:
        """``[(test disc, piece)]`` of ``part`` (part coordinates), or ``None`` when its cylinders meet."""
        import shapely

        key = id(part.mesh)
        if key not in self._cut:
            centres = [np.array(m[:2], float) for m in part.marks if str(m[2]).startswith("h")]
            apart = all(np.hypot(*(a - b)) > 2 * self.radius for k, a in enumerate(centres) for b in centres[k + 1:])
            out = None
            if centres and apart:
                b = bounds(part.mesh)
                out = []
                for q in centres:
                    disc = shapely.Point(q).buffer(self.radius, quad_segs=self.segments // 4)
                    piece = part.mesh ^ extrude(disc, b[5] - b[2] + 2.0, b[2] - 1.0)
                    # the test disc lies inside the cylinder's inscribed polygon, clear of its facets
                    out.append((shapely.Point(q).buffer(self.radius - 0.05, quad_segs=self.segments // 4), piece))
            self._cut[key] = out
        return self._cut[key]

    def placed(self, part: Part, shadow, m: np.ndarray) -> tuple:
        """``(shadow, body, discs)`` of ``part`` placed by ``m``; ``body`` and ``discs`` are None without pieces."""
        import shapely

        pieces = self.pieces(part)
        if pieces is None:
            return _placed(shadow, m), None, None
        key = id(part.mesh)
        if key not in self._body:
            self._body[key] = shadow.difference(shapely.union_all([d for d, _ in pieces]))
        return _placed(shadow, m), _placed(self._body[key], m), [_placed(d, m) for d, _ in pieces]

    def overlap(self, a: Part, ma: np.ndarray, at: tuple, b: Part, mb: np.ndarray, bt: tuple) -> float:
        """Overlap volume (mm³) of ``a`` and ``b`` placed by ``ma`` and ``mb`` (``at``, ``bt``: :meth:`placed`)."""
        (sa, body_a, da), (sb, body_b, db) = at, bt
        if da is not None and db is not None and not body_a.intersects(sb) and not body_b.intersects(sa):
            pa, pb = self.pieces(a), self.pieces(b)
            assert pa is not None and pb is not None
            return math.fsum(self._pair(pa[x][1], ma, pb[y][1], mb)
                             for x, xa in enumerate(da) if xa.intersects(sb)
                             for y, xb in enumerate(db) if xb.intersects(sa) and xa.intersects(xb))
        return volume(a.mesh.transform(to_affine3x4(ma)) ^ b.mesh.transform(to_affine3x4(mb)))

    def _pair(self, pa, ma: np.ndarray, pb, mb: np.ndarray) -> float:
        """Overlap volume of piece ``pa`` placed by ``ma`` and ``pb`` by ``mb``, once per such pair.

        The same hinge piece recurs in several variants (they differ at
        other hinges) and so in several classes of pairs: a pair of pieces
        equal vertex for vertex, placed alike relative to each other within
        1e-9, is one overlap.  It is intersected where the patch puts it, as
        the whole parts are: tiles of a kind share their rotation, so the
        pairs of one key differ by a translation, and manifold3d 3.x answers
        a boolean in a turned frame differently at touching faces.
        """
        key = (self._key(pa), self._key(pb), np.round(np.linalg.inv(ma) @ mb, 9).tobytes())
        if key not in self._pairs:
            self._pairs[key] = volume(pa.transform(to_affine3x4(ma)) ^ pb.transform(to_affine3x4(mb)))
        return self._pairs[key]

    def _key(self, piece) -> int:
        """A number per distinct piece: its vertices to 1e-7 mm, sorted (another boolean lists them otherwise)."""
        if id(piece) not in self._keys:
            v = np.round(mesh_arrays(piece)[0], 7) + 0.0  # no negative zeros
            self._keys[id(piece)] = self._ids.setdefault(v[np.lexsort(v.T[::-1])].tobytes(), len(self._ids))
        return self._keys[id(piece)]


def resolve_pin(preset: JointPreset, height: float) -> tuple[JointPreset, str | None]:
    """``pin = "auto"`` made concrete: ``(preset, warning)``.

    The printed snap pin where it can be built at ``height`` and passes its
    insertion check (:func:`snap_check`); otherwise a steel dowel (a printed
    PLA pin in a 4 mm panel would strain its root far beyond the permissible
    strain), with a warning that says why.  Any other ``pin`` is returned as
    it is.
    """
    if preset.params["pin"] != "auto":
        return preset, None
    printed = preset.replace(pin="printed")
    dims = RingDims(printed, height)  # dimensions that cannot be built are the user's to fix: refused
    snap = snap_check(dims, _HingeKits(dims), printed.params["permissible_strain"])
    if snap.strain <= snap.permissible_strain + 1e-9:
        require_insertion(snap, preset.name)  # a lip that cannot pass or does not snap: refused, never swapped
        return printed, None
    # only a pin too short for its strain (a thin panel) falls back to the dowel
    dowel = preset.replace(pin="dowel")
    RingDims(dowel, height)  # a dowel that does not fit either is refused with its own reason
    return dowel, (f"pin = \"auto\" uses a {dowel.params['pin_diameter_mm']:g} mm steel dowel: a printed pin "
                   f"{snap.cantilever_mm:.2f} mm long would strain its root by {100 * snap.strain:.2f} % at "
                   f"insertion, above permissible_strain {100 * snap.permissible_strain:g} %; "
                   "raise --height for printed pins")


def _placed(shadow, m: np.ndarray):
    """A part's shadow (part coordinates) where the (4, 4) placement ``m`` puts it in plan."""
    from shapely import affinity

    return affinity.affine_transform(shadow, [m[0, 0], m[0, 1], m[1, 0], m[1, 1], m[0, 3], m[1, 3]])


def build_snap_ring(geom: PatchGeometry, preset: JointPreset, spec: FabricationSpec, *,
                    check_interference: bool = True, share: bool = True,
                    free_range_deg: tuple[float, float] | None = None,
                    jobs: int = 1) -> tuple[tuple[Part, ...], FabricationReport]:
    """Snap-ring parts of a patch, laid out deployed.

    The steps, each a function below: the free range of the rings
    (:func:`free_range`), one solid per tile (:func:`_tile_part`), the 3D
    interference check that may narrow the range (:func:`_narrow_range`), and
    the wall report measured on the solids (:func:`_wall_warnings`).

    Parameters
    ----------
    geom : PatchGeometry
        The patch in millimetres.
    preset : JointPreset
        A ``snap-ring`` preset.
    spec : FabricationSpec
        ``height_mm`` is the unit height ``h``; ``angle_deg`` the assembly
        angle per tile (None: the middle of the free range).
    check_interference : bool
        Run the 3D interference check over the range.
    share : bool
        Build each distinct part once (:mod:`.neighbourhood`) and check each
        class of neighbouring pairs once; ``False`` builds and checks every
        tile and pair (the reference the tests compare with).
    free_range_deg : (lo, hi), optional
        :func:`free_range` of this patch and joint, when the caller has it.
    jobs : int
        Processes that build the distinct parts (:mod:`auxfab.parallel`);
        the parts are the same for any number.

    Returns
    -------
    parts : tuple of Part
        One part per tile, named ``T1_r0c0`` ...; tiles of one neighbourhood
        share one mesh.
    report : FabricationReport
        The ring dimensions (``details``), angle range, checks measured on the
        solids and warnings.
    """
    preset, chosen = resolve_pin(preset, spec.height_mm)
    dims = RingDims(preset, spec.height_mm)
    p = preset.params
    lo, hi = free_range(geom, dims, p["max_angle_deg"]) if free_range_deg is None else free_range_deg
    angle_deg = _assembly_angle(lo, hi, spec.angle_deg)
    kits = _HingeKits(dims)
    snap = snap_check(dims, kits, p["permissible_strain"]) if dims.kit is None else None
    if snap is not None:
        require_insertion(snap, preset.name)
    tiles, hood = _build_tiles(geom, dims, kits, (lo, hi), share, jobs)
    parts = [t.part for t in tiles]
    variants = part_variants(parts)
    origins = [t.origin for t in tiles]
    warnings = ([chosen] if chosen else []) + _corner_warnings(tiles, p["min_corner_mm"])
    lo, hi, angle_deg, scan = _narrow_range(parts, geom, dims, origins, (lo, hi), p["angle_step_deg"], angle_deg,
                                            spec.angle_deg, check_interference, warnings,
                                            pair_classes(geom, hood) if share else None)
    mats = assembly_matrices(geom, origins, [q.kind for q in parts], dims.h, np.deg2rad(angle_deg))
    parts = [Part(q.name, q.kind, q.mesh, q.outline, m, q.holes, q.marks) for q, m in zip(parts, mats)]
    # the IDs are cut last: they change neither the interference nor the walls measured above
    parts, ids = _mark_variants(parts, variants, dims, p["id_depth_mm"], warnings)
    if kits.loose is not None:  # one loose pin per hinge, after the tiles (whose order is the cells')
        parts += pin_parts([q for q in parts if q.kind == 0], dims, kits.loose)
    measured = {t.part.name: (t.wall, t.wall_z) for t in tiles}
    min_wall = _require_walls(measured, dims.min_wall, warnings)
    checks = _checks(dims, tiles, scan, snap, variants, min_wall)
    details = {"ring": dims.as_dict(), "walls_mm": dims.walls,
               "walls_measured_mm": {n: round(w, 4) for n, (w, _) in measured.items()},
               "walls_vertical_mm": {t.part.name: round(t.wall_v, 4) for t in tiles},
               "repairs": _repairs(tiles),
               "variants": [{**v.as_dict(), **_id_of(ids, v.id)} for v in variants],
               "print_orientation": {"T1": "upright", "T2": "upside down (rings on the bed)"},
               "bom": _bom(dims, len(geom.hinge_list))}
    kerf = 0.0 if spec.kerf_mm is None else spec.kerf_mm  # only the cut drawing uses it
    # the manifest's joint section shows the ring height as built ("auto" resolved)
    joint = {**preset.as_dict(), "ring_height_mm": dims.ring_h}
    report = FabricationReport("snap-ring", joint, (geom.rows, geom.cols), spec.cell_mm, dims.h, kerf,
                               (lo, hi), float(angle_deg), checks, tuple(warnings), details)
    return tuple(parts), report


def _checks(dims: RingDims, tiles: list[_Tile], scan: _Scan, snap: SnapCheck | None, variants,
            min_wall: float) -> Checks:
    """The report's checks, measured on the solids."""
    return Checks(
        # measured on every part's solid by check_solid (trimesh edges, manifold3d status)
        watertight=all(t.check.watertight for t in tiles),
        manifold=all(t.check.status == "NoError" for t in tiles),
        max_interference_mm3=scan.max_volume, min_wall_mm=float(min_wall), peak_bridge_strain=None,
        extra={"interference_samples": scan.samples, "interference_step_deg": scan.step_deg,
               "min_corner_mm": float(min(t.corner_min for t in tiles)), "ring_height_mm": dims.ring_h,
               **_snap_checks(dims, tiles, snap, variants)})


def _mark_variants(parts: list[Part], variants, dims: RingDims, depth: float, warnings: list[str]):
    """Deboss the variant IDs (:mod:`.part_ids`) and check the marked solids again."""
    marked, ids, missing = deboss_ids(parts, variants, keepout=dims.r_cut, depth=depth)
    warnings.extend(missing)
    if depth > 0:
        distinct = {id(part.mesh): part for part in marked}.values()  # shared meshes are checked once
        problems = [q for part in distinct for q in check_solid(part.mesh, name=part.name).problems]
        if problems:
            raise FabricationError("snap-ring solids with their IDs failed their checks: " + "; ".join(problems[:4]))
    return list(marked), ids


def _bom(dims: RingDims, hinges: int) -> list[dict]:
    """What to buy or print besides the tiles: hardware, or loose pins."""
    if dims.kit is not None:
        return dims.kit.bom(hinges)
    if dims.style == "loose":
        return [{"item": f"loose snap pin (printed lying flat), {2 * dims.r_pin:g} x {dims.h:g} mm", "count": hinges,
                 "length_mm": dims.h, "printed": True}]
    return []


def _id_of(ids, vid: str) -> dict:
    """The ``deboss`` entry of variant ``vid``'s manifest record (empty when it has no ID)."""
    return next(({"deboss": m.as_dict()} for m in ids if m.id == vid), {})


def _snap_checks(dims: RingDims, tiles: list[_Tile], snap: SnapCheck | None, variants) -> dict[str, Any]:
    """The insertion check, the pin floor, both wall measures and the variant counts, for the checks."""
    return {
        "min_wall_horizontal_mm": float(min(t.wall_h for t in tiles)),
        "min_wall_vertical_mm": float(min(t.wall_v for t in tiles)),
        "pin_floor_mm": dims.floor if dims.kit is None else None,
        "axial_play_mm": dims.h - 2 * dims.ring_h,
        "insertion": snap.as_dict() if snap is not None else None,  # hardware does not snap
        # interchangeable parts: {variant ID: count}; the full list is the report's "variants"
        "variants": {v.id: v.count for v in variants},
    }


def free_range(geom: PatchGeometry, dims: RingDims, max_angle_deg: float) -> tuple[float, float]:
    """``(lo, hi)`` degrees, rounded inward to 0.01: where the rings of every two hinges clear each other.

    The range ends at the first of ``max_angle_deg``, the fully open state and
    a tile collision.  Raises :class:`FabricationError` when the cell is too
    small for the rings.
    """
    side = geom.shortest_side
    if 2 * dims.r_cut + dims.min_wall > side:
        raise CellTooSmall(
            f"the cell is too small for the joint: rings of outer radius {dims.R:g} mm at both ends of a "
            f"{side:.3g} mm frame side need at least {2 * dims.r_cut + dims.min_wall:.3g} mm; "
            f"use a larger cell_mm or a smaller ring", fields=("cell_mm",),
            scale=(2 * dims.r_cut + dims.min_wall) / side)
    cap = min(np.deg2rad(max_angle_deg), geom.open_angle())
    cap = min(cap, geom.body_collision_angle(cap))
    geom = geom.window()  # every kind of hinge pair (PatchGeometry.window): the whole patch's range
    nh = len(geom.hinge_list)
    iu = np.triu_indices(nh, 1)
    need = 2 * dims.R + dims.c

    def rings_free(t: float) -> bool:
        if nh < 2:
            return True
        hp = geom.hinge_points(t)
        d = np.hypot(*(hp[:, None, :] - hp[None, :, :]).transpose(2, 0, 1))[iu]
        return bool(d.min() >= need)

    rng = interval_where(rings_free, 1e-6, cap, np.deg2rad(0.1), tol=1e-6)
    if rng is None or rng[1] - rng[0] < np.deg2rad(0.5):
        raise CellTooSmall(
            f"the cell is too small for the joint: rings of outer radius {dims.R:g} mm never clear each other "
            f"below {np.rad2deg(cap):.1f} degrees; use a larger cell_mm or a smaller ring", fields=("cell_mm",))
    return math.ceil(np.rad2deg(rng[0]) * 100) / 100, math.floor(np.rad2deg(rng[1]) * 100) / 100


def snap_check(dims: RingDims, kits: _HingeKits, permissible: float) -> SnapCheck:
    """The insertion check (:mod:`.snapfit`) on the hinge kits' pin and bore, in tile coordinates."""
    # the T2 bore cutter's straight part is below the countersink, in the T2 ring's layer
    bore_z = 0.5 * ((dims.h - dims.ring_h) + (dims.h - 2 * dims.lip))
    pin = kits.t1_pin if kits.loose is None else kits.loose  # a loose pin's two ends are alike: check the top
    return insertion_check(pin, kits.t2_bore, lip_z=(dims.h - 2 * dims.lip, dims.h), root_z=dims.root_z,
                           bore_z=bore_z, deflection=dims.lobe, clearance=dims.c, permissible=permissible)


def _assembly_angle(lo: float, hi: float, angle_deg: float | None) -> float:
    """The given assembly angle, checked against ``[lo, hi]``, or the middle of the range."""
    if angle_deg is None:
        return round(0.5 * (lo + hi), 2)
    if not lo <= angle_deg <= hi:
        raise FabricationError(f"assembly angle {angle_deg:g} degrees is outside the free range [{lo:g}, {hi:g}]")
    return angle_deg


def _build_tiles(geom: PatchGeometry, dims: RingDims, kits: _HingeKits, rng: tuple[float, float],
                 share: bool, jobs: int = 1):
    """Every cell's :class:`_Tile`: built once per neighbourhood class (every cell when not ``share``).

    The classes are built in up to ``jobs`` processes (:func:`_build_classes`).
    """
    lo, hi = np.deg2rad(rng[0]), np.deg2rad(rng[1])
    moved = motion(geom, lo, hi)
    hood = neighbourhoods(geom, moved, dims.r_cut)
    first: dict[int, int] = {}  # class -> its first cell, the one that is built
    for i in range(len(geom.cells)):
        first.setdefault(hood.classes[i] if share else -1 - i, i)
    todo = [(c, i, sweep_region(geom, i, hood, moved, dims.r_cut)) for c, i in first.items()]
    built = _build_classes(geom, dims, kits, todo, jobs)
    tiles = []
    for i in range(len(geom.cells)):
        c = hood.classes[i] if share else -1 - i
        tiles.append(built[c] if first[c] == i else _instance(built[c], geom, i, dims))
    problems = [q for t in built.values() for q in t.problems]
    if problems:
        raise FabricationError("snap-ring solids failed their checks: " + "; ".join(problems[:4]))
    return tiles, hood


def _build_classes(geom: PatchGeometry, dims: RingDims, kits: _HingeKits, todo: list[tuple[int, int, Any]],
                   jobs: int) -> dict[int, _Tile]:
    """``{class: tile}`` of ``todo`` = ``[(class, cell, sweep region)]``, in up to ``jobs`` processes.

    Each worker builds its share of the classes dealt round (a tile's cost
    hardly depends on its class) with hinge kits of its own, and sends the
    solids back as arrays (:func:`~auxfab.solids.to_record`: manifold3d
    solids do not pickle).  A serial build's solids go through the same
    arrays: manifold3d sorts the mesh it is built from, so the solids, and
    the files written from them, are the same bytes for any ``jobs``.  Two
    classes per job at least, or the pool costs more than it saves.
    """
    from ...parallel import map_jobs

    chunks = [todo[k::jobs] for k in range(jobs)] if jobs > 1 and len(todo) >= 2 * jobs else [todo]
    if len(chunks) == 1:
        memo = WallMemo()  # the parts share their hinge kits' section pieces: each measured once
        return {c: _received(_sent(_tile_part(geom, i, dims, sweep, kits, memo)))
                for c, i, sweep in todo}
    done = map_jobs(_tile_chunk, [(geom, dims, chunk) for chunk in chunks], jobs=jobs,
                    preload=[__name__])
    return {c: _received(t) for res in done for c, t in res}


def _sent(t: _Tile) -> _Tile:
    """``t`` with its part's solid as :func:`to_record` arrays, as a worker sends it."""
    return replace(t, part=replace(t.part, mesh=to_record(t.part.mesh)))


def _received(t: _Tile) -> _Tile:
    """:func:`_sent` undone: the part's solid built again from the arrays."""
    return replace(t, part=replace(t.part, mesh=from_record(t.part.mesh)))


def _tile_chunk(task) -> list[tuple[int, _Tile]]:
    """A worker's share of :func:`_build_classes`: its tiles, each part's solid as :func:`to_record` arrays."""
    geom, dims, chunk = task
    kits, memo = _HingeKits(dims), WallMemo()
    return [(c, _sent(_tile_part(geom, i, dims, sweep, kits, memo))) for c, i, sweep in chunk]


def _part_frame(geom: PatchGeometry, k: int, dims: RingDims) -> np.ndarray:
    """``(4, 4)`` tile-to-part (print) transform of kind ``k``: origin at P0, T2 upside down."""
    to_part = np.eye(4)
    to_part[:2, 3] = -np.asarray(geom.origins[k], float)
    return FLIP_T2(dims.h) @ to_part if k == 1 else to_part


def _hinge_marks(geom: PatchGeometry, i: int, dims: RingDims) -> tuple:
    """Cell ``i``'s hinge marks ``(x, y, "h<index>")`` in part coordinates."""
    m = _part_frame(geom, geom.cells[i][2], dims)
    return tuple((*map(float, m[:2, :2] @ np.asarray(q) + m[:2, 3]), f"h{hg.index}") for hg, q in geom.tile_hinges(i))


def _instance(rep: _Tile, geom: PatchGeometry, i: int, dims: RingDims) -> _Tile:
    """Cell ``i`` as a copy of ``rep``, a tile of its neighbourhood class: the same mesh, its own name and marks."""
    r, c, k = geom.cells[i]
    name = f"T{k + 1}_r{r}c{c}"
    marks = ((*rep.part.marks[0][:2], name),) + _hinge_marks(geom, i, dims)
    return replace(rep, part=replace(rep.part, name=name, marks=marks))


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


@dataclass(frozen=True, eq=False)
class _Tile:
    """One tile's part and what was measured while building it."""

    part: Part
    origin: np.ndarray
    check: SolidCheck
    wall: float
    wall_z: float
    wall_h: float  # thinnest over horizontal sections
    wall_v: float  # thinnest over vertical sections through the hinge axes
    corner_min: float
    repairs: tuple[dict, ...]  # features under min_wall that the sections' opening removed (_tile_section)
    problems: tuple[str, ...]


def _tile_part(geom: PatchGeometry, i: int, dims: RingDims, sweep, kits: _HingeKits,
               memo: WallMemo | None = None) -> _Tile:
    """Cell ``i``'s part: its 2D section (:func:`_tile_section`), solid, print pose and checks.

    ``memo`` shares the wall measurements with the build's other parts (the same walls as without it).
    """
    r, c, k = geom.cells[i]
    name = f"T{k + 1}_r{r}c{c}"
    origin = np.asarray(geom.origins[k], float)
    own = geom.tile_hinges(i)
    centres = [np.asarray(pt) for _, pt in own]
    sec = _tile_section(geom.polygons[k], name, origin, centres, dims, sweep)
    body, footprint, holes = _tile_solid(sec, k, centres, dims, kits)
    # -- to part (print) coordinates: origin at P0, T2 upside down -----------
    to_part = _part_frame(geom, k, dims)
    # booleans can leave vertices microns apart; collapse them so that
    # single-precision files (STL, 3MF) keep the solid watertight
    mesh = simplify(body.transform(to_affine3x4(to_part)), 1e-4)
    a, b = to_part[:2, :2], to_part[:2, 3]
    from shapely import affinity

    outline = affinity.affine_transform(footprint, [a[0, 0], a[0, 1], a[1, 0], a[1, 1], b[0], b[1]])
    holes = tuple((*(a @ np.array(hh[:2]) + b), hh[2]) for hh in holes)
    label_at = outline.representative_point()
    marks = ((float(label_at.x), float(label_at.y), name),) + _hinge_marks(geom, i, dims)
    wall_h, wall_z = part_wall(mesh, memo=memo)
    # vertical sections through every hinge axis, along and across the slot: the floor under the pin
    # relief and the ring walls' profiles are seen only there
    axes = [tuple(map(float, a @ q + b)) for q in centres]  # hinge axes in part coordinates
    wall_v, _ = vertical_wall(mesh, axes, dims.R - 0.01, memo=memo)
    wall = min(wall_h, wall_v)
    chk = check_solid(mesh, name=name, components=1)
    problems = list(chk.problems)
    expected_genus = 0 if k == 0 and dims.style == "printed" else len(centres)  # one through-bore per hinge
    if chk.genus != expected_genus:
        problems.append(f"{name}: genus {chk.genus}, expected {expected_genus}")
    part = Part(name, k, mesh, outline, np.eye(4), holes, marks)
    return _Tile(part, origin, chk, wall, wall_z if k == 0 else dims.h - wall_z,  # z in the assembled tile
                 wall_h, wall_v, sec.corner_min, sec.repairs, tuple(problems))


@dataclass(frozen=True, eq=False)
class _Section:
    """A tile's plan after the neighbours' cuts (tile coordinates)."""

    body: Any          # shapely Polygon: the tile minus the swept discs, opened by min_wall (no thinner feature)
    layer_thin: Any    # features thinner than min_wall next to the ring discs in the ring's layer, or None
    corner_min: float  # narrowest tile corner that holds a ring (mm)
    repairs: tuple[dict, ...]  # what the opening removed: part, at, width_mm, area_mm2, minimum_mm


def _tile_section(poly, name: str, origin: np.ndarray, centres: list[np.ndarray], dims: RingDims,
                  sweep) -> _Section:
    """The tile's section with its neighbours' swept rings cut away and every sub-minimum feature repaired.

    The process minimum is ``min_wall_mm`` (two nozzle widths by default, never
    under one: the preset's validation).  Both sections the solid is extruded
    from, the whole-thickness body and the layer beside the rings, are opened
    by it (:func:`_opened`): strands, whiskers, slivers and islands narrower
    than ``min_wall_mm`` are removed, nothing else moves.  What cannot be
    repaired is refused (:class:`FabricationError`): a tile cut apart, a
    neighbour's ring through this one's.  Narrow corners are measured and
    warned (:func:`_corners`).
    """
    import shapely

    where = _Where(name, origin, dims.min_wall)
    body2d = poly if sweep is None else poly.difference(sweep)
    # the opening's own polygon facets leave no piece over 1e-4 of the area; anything larger was material
    # the ring discs themselves: a needle corner reaches into them, a strand beside the ring does not
    seats = shapely.union_all([shapely.Point(q).buffer(dims.R, quad_segs=16) for q in centres])
    body2d, _, repairs = _opened(body2d, dims.min_wall, where, poly.area, "the neighbours' rings", keep=seats)
    if sweep is not None and any(shapely.distance(shapely.Point(q), sweep) < dims.R - 1e-6 for q in centres):
        raise FabricationError(f"{name}: a neighbouring ring passes through this tile's ring; use a larger cell_mm",
                               fields=("cell_mm",))
    corner_min = _corners(body2d, centres, dims)
    discs = shapely.union_all([shapely.Point(q).buffer(dims.r_cut, quad_segs=16) for q in centres])
    layer = body2d.difference(discs)  # upper (T1) or lower (T2) section next to the rings
    # only the features are cut from the layer: its corners are the opened body's, or blunt where it meets a cut
    _, thin, more = _opened(layer, dims.min_wall, where, poly.area, "the ring cuts", split_ok=True, keep=seats)
    return _Section(body2d, shapely.union_all(thin) if thin else None, corner_min, tuple(repairs + more))


@dataclass(frozen=True)
class _Where:
    """Whose section is repaired: the part's name, its tile origin (for the figures) and the minimum."""

    name: str
    origin: np.ndarray
    minimum: float

    def at(self, g) -> str:
        c = g.representative_point()
        return f"({c.x - self.origin[0]:.1f}, {c.y - self.origin[1]:.1f}) mm"


def _opened(section, w: float, where: _Where, tile_area: float, cause: str, split_ok: bool = False, keep=None):
    """``(opened, features, repairs)``: ``section`` with every feature narrower than ``w`` removed, the rest unmoved.

    A morphological opening (erode by ``w / 2``, dilate back) keeps exactly
    the points covered by a disc of diameter ``w`` inside the section.  Each
    piece it removes that reaches more than ``w / 2`` past what it keeps (a
    strand, whisker pillar, sliver or island, not the rounding of an ordinary
    corner) is one of ``features`` and one record of ``repairs`` (where, its
    width, its area); ``opened`` is the section less the features (0.02 mm
    past their roots), so it lies inside the section (removing material
    creates no interference) and is the section itself when there are none.
    Unless ``split_ok`` (the layer beside the rings, whose pieces stand on the
    body), the largest piece is kept; the others must be under 1 % of the tile
    or the tile is refused as cut apart.  A piece that touches ``keep`` (the
    seats of the tile's own rings) stays: it is what carries a ring where the
    tile meets its anchor in a needle, and removing it would leave the ring
    a separate solid.
    """
    import shapely

    opened = section.buffer(-w / 2, quad_segs=8).buffer(w / 2, quad_segs=8)
    pieces = sorted((g for g in shapely.get_parts(opened) if g.geom_type == "Polygon" and g.area > 1e-9),
                    key=lambda g: g.area, reverse=True)
    if not split_ok:
        if not pieces or sum(g.area for g in pieces[1:]) > 0.01 * tile_area:
            gone = section.difference(shapely.union_all(pieces[:1]))
            raise FabricationError(
                f"{where.name}: {cause} leave the tile joined by material narrower than min_wall_mm "
                f"{w:g} mm near {where.at(gone)}; removing it would cut the tile apart: use a larger "
                "cell_mm or a smaller ring", fields=("cell_mm",))
        pieces = pieces[:1]
    kept = shapely.union_all(pieces) if pieces else shapely.Polygon()
    features, repairs = [], []
    for g in shapely.get_parts(section.difference(kept)):
        if g.geom_type != "Polygon" or g.area < 1e-6 or (keep is not None and g.intersects(keep)):
            continue
        reach = g.hausdorff_distance(g.intersection(kept.buffer(1e-6))) if g.intersects(kept) else math.inf
        if reach > w / 2:  # a 60-degree tip or sharper; the rounding of a blunter corner reaches less
            width = 2 * shapely.maximum_inscribed_circle(g, tolerance=0.002).length
            features.append(g)
            repairs.append({"part": where.name, "at": where.at(g), "width_mm": round(float(width), 3),
                            "area_mm2": round(float(g.area), 4), "minimum_mm": w})
    if not split_ok:
        # only the features go (0.02 mm past their root, so no face is left on the cut): ordinary corners keep
        # their points, and a section without features is the section itself
        kept = section.difference(shapely.union_all(features).buffer(0.02)) if features else section
        kept = max(shapely.get_parts(kept), key=lambda g: g.area)
    return kept, features, repairs


def _corners(body2d, centres: list[np.ndarray], dims: RingDims) -> float:
    """Narrowest tile corner that carries a ring (mm), warned when under ``min_corner_mm`` (:func:`_corner_warnings`).

    Material cannot be added to a corner without moving the neighbours' cuts,
    and a tile that meets its anchor in a needle keeps it at every cell (the
    width does not grow with the cell), so a narrow corner is neither repaired
    nor refused here: the optimizer has to keep a hinge neighbourhood (a
    constraint it does not have yet).
    """
    widths = [corner_width(body2d, q, np.linspace(dims.r_cut, dims.r_cut + 2 * dims.min_wall, 5), 32)
              for q in centres]
    return min(widths, default=math.inf)


def _corner_warnings(tiles, min_corner: float) -> list[str]:
    """One warning line when a corner carrying a ring is narrower than ``min_corner_mm`` (it prints, but is weak)."""
    narrow = sorted((t.corner_min, t.part.name) for t in tiles if t.corner_min < min_corner - 1e-9)
    if not narrow:
        return []
    names = ", ".join(n for _, n in narrow[:4]) + (", ..." if len(narrow) > 4 else "")
    return [f"{len(narrow)} part(s) carry a ring on a tile corner narrower than min_corner_mm {min_corner:g} "
            f"(narrowest {narrow[0][0]:.2f} mm: {names}): the corner is the weak point; a larger cell_mm widens "
            "it where the neighbours' rings narrow it"]


def _tile_solid(sec: _Section, k: int, centres: list[np.ndarray], dims: RingDims, kits: _HingeKits):
    """``(solid, footprint, holes)`` of a tile in tile coordinates (assembled orientation).

    The tile is extruded with its ring discs included, the hinge kits are
    cut (and for T1 the pins added) at every own hinge.
    """
    import shapely

    ring_discs = shapely.union_all([shapely.Point(q).buffer(dims.R, quad_segs=kits.quad) for q in centres])
    footprint = shapely.union_all([sec.body, ring_discs])
    body = extrude(footprint, dims.h)
    moves = [(float(q[0]), float(q[1]), 0.0) for q in centres]
    extra = []  # thin tips the ring cut leaves in its layer
    if sec.layer_thin is not None:
        # 0.05 mm past the layer's face, so no face of this cut is coplanar with the ring cut's
        z0, z1 = (dims.ring_h - 0.05, dims.h + 1.0) if k == 0 else (-1.0, dims.h - dims.ring_h + 0.05)
        keep = shapely.union_all([shapely.Point(q).buffer(dims.R + 0.5 * dims.c + 1e-3, quad_segs=16)
                                  for q in centres])
        tip = sec.layer_thin.buffer(0.02).intersection(sec.body.buffer(0.1)).difference(keep)
        extra = [extrude(tip, z1 - z0, z0)] if tip.area > 0 else []
    if k == 0:
        body = subtract_all(body, [kits.t1_cut.translate(m) for m in moves]
                            + [kits.t1_relief.translate(m) for m in moves] + extra)
        if kits.t1_pin is not None:
            return union_all([body] + [kits.t1_pin.translate(m) for m in moves]), footprint, ()
        r = dims.t1_hole_r  # a socket or hardware bore through the T1 ring, cut like T2's
        footprint = footprint.difference(shapely.union_all([shapely.Point(q).buffer(r, quad_segs=kits.quad)
                                                            for q in centres]))
        return body, footprint, tuple((float(q[0]), float(q[1]), r) for q in centres)
    body = subtract_all(body, [kits.t2_cut.translate(m) for m in moves] + [kits.t2_bore.translate(m) for m in moves]
                        + extra)
    footprint = footprint.difference(shapely.union_all([shapely.Point(q).buffer(dims.r_bore, quad_segs=kits.quad)
                                                        for q in centres]))
    return body, footprint, tuple((float(q[0]), float(q[1]), dims.r_bore) for q in centres)


@dataclass(frozen=True)
class _Scan:
    """The interference scan over the final range."""

    max_volume: float | None  # mm³; None when the check was skipped
    samples: int
    step_deg: float


def _narrow_range(parts: list[Part], geom: PatchGeometry, dims: RingDims, origins, rng: tuple[float, float],
                  step_deg: float, angle_deg: float, user_angle: float | None, check: bool,
                  warnings: list[str], pairs=None) -> tuple[float, float, float, _Scan]:
    """Check interference at least every ``step_deg`` over ``rng``; keep the longest clean run of samples.

    Returns ``(lo, hi, assembly angle, scan)``; the 3D check has the last
    word over the 2D free range, and a narrowed range is warned.  ``pairs``
    (classes of neighbouring pairs) checks one pair per class; ``None``
    checks every pair.
    """
    lo, hi = rng
    n = max(2, int(math.ceil((hi - lo) / step_deg - 1e-9)) + 1)
    samples = np.linspace(lo, hi, n)
    if not check:
        return lo, hi, angle_deg, _Scan(None, 0, float(samples[1] - samples[0]))
    vols = interference(parts, geom, dims, origins, np.deg2rad(samples)) if pairs is None else \
        interference_by_class(parts, geom, dims, origins, np.deg2rad(samples), pairs)
    max_vol = float(max(vols))
    if max_vol > 1e-3:
        best, start = (0, -1), None
        for j, ok in enumerate([v <= 1e-3 for v in vols] + [False]):
            if ok and start is None:
                start = j
            elif not ok and start is not None:
                best = max(best, (j - start, start))
                start = None
        if best[0] < 2:
            raise FabricationError(f"parts overlap by up to {max_vol:.3g} mm^3 over the whole range "
                                   f"[{lo:g}, {hi:g}] degrees; use a larger cell_mm or a smaller ring",
                                   fields=("cell_mm",))
        new_lo, new_hi = float(samples[best[1]]), float(samples[best[1] + best[0] - 1])
        warnings.append(f"the 3D interference check narrowed the free range from [{lo:g}, {hi:g}] to "
                        f"[{new_lo:.2f}, {new_hi:.2f}] degrees (overlap up to {max_vol:.3g} mm^3 outside it)")
        keep = (samples >= new_lo - 1e-12) & (samples <= new_hi + 1e-12)
        samples, vols = samples[keep], [v for v, k_ in zip(vols, keep) if k_]
        max_vol = float(max(vols))
        lo, hi = round(new_lo, 2), round(new_hi, 2)
        angle_deg = _assembly_angle(lo, hi, user_angle)
    step = float(samples[1] - samples[0]) if len(samples) > 1 else 0.0
    return lo, hi, angle_deg, _Scan(max_vol, int(len(vols)), step)


#: A wall this much thinner than ``min_wall_mm`` (as a share of it) is the polygon chords of a hinge's own
#: circles; a thinner one is the tile itself where a needle carries a ring seat.
CHORD_SHORTFALL = 0.1


def _require_walls(measured: dict[str, tuple[float, float]], min_wall: float, warnings: list[str]) -> float:
    """The thinnest wall over the parts; a hinge wall thinner than ``min_wall`` is refused.

    The tile sections are opened by ``min_wall`` (:func:`_tile_section`)
    except at the seats of their own rings, so a thinner wall left in a solid
    is either the hinge's own (the ring wall, a pin half, a floor), made
    thinner than the preset's figure by the polygon chords of its circles
    (by less than :data:`CHORD_SHORTFALL`: only a thicker wall or finer
    circles fix it, and it is refused), or the tile where it meets its anchor
    in a needle that carries a ring: no cell widens a needle, the optimizer
    has to keep a hinge neighbourhood, and it is warned.
    """
    below = sorted((w, n, z) for n, (w, z) in measured.items() if w < min_wall - 1e-9)
    chords = [b for b in below if b[0] >= (1.0 - CHORD_SHORTFALL) * min_wall]
    needles = [b for b in below if b not in chords]
    if chords:
        where = ", ".join(f"{n} {w:.2f} mm at z = {z:.2f} mm" for w, n, z in chords[:4])
        short = math.ceil((min_wall - chords[0][0]) * 100 + 1) / 100  # the shortfall, rounded up, and 0.01 mm
        raise FabricationError(f"{len(chords)} part(s) have walls thinner than min_wall_mm {min_wall:g} ({where}"
                               f"{', ...' if len(chords) > 4 else ''}); thicken ring_wall_mm by {short:g} mm "
                               "(the polygon chords of its circles thin it)")
    if needles:
        where = ", ".join(f"{n} {w:.2f} mm" for w, n, _ in needles[:4])
        warnings.append(f"{len(needles)} part(s) carry a ring where the tile meets its anchor in a needle, with "
                        f"walls under min_wall_mm {min_wall:g} there ({where}{', ...' if len(needles) > 4 else ''}); "
                        "the ring holds by that corner alone")
    return min(w for w, _ in measured.values())


def _repairs(tiles: list[_Tile]) -> list[dict]:
    """The features under min_wall_mm removed from the distinct parts (a class shares its part and records)."""
    seen, out = set(), []
    for t in tiles:
        if id(t.part.mesh) not in seen:
            seen.add(id(t.part.mesh))
            out += list(t.repairs)
    return out

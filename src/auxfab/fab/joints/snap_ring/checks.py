"""The snap ring's checks: the 2D free range of the rings, the 3D interference scan that may narrow it, the
insertion check of the snap, and the walls measured on the solids.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ....core.errors import CellTooSmall, FabricationError
from ....core.records import Checks
from ...parts import Part
from ...solids import bounds, compose, extrude, footprint, mesh_arrays, to_affine3x4, volume
from ..patch import PatchGeometry, interval_where
from ..snapfit import SnapCheck, insertion_check
from .pins import _HingeKits
from .ring import RingDims, assembly_matrices

if TYPE_CHECKING:
    from .tiles import _Tile

__all__ = ["free_range", "interference", "interference_by_class", "snap_check"]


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
    """The insertion check (:mod:`auxfab.fab.joints.snapfit`) on the hinge kits' pin and bore, in tile coordinates."""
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

    ``pairs`` are the classes of :func:`auxfab.fab.joints.neighbourhood.pair_classes`: the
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


def _placed(shadow, m: np.ndarray):
    """A part's shadow (part coordinates) where the (4, 4) placement ``m`` puts it in plan."""
    from shapely import affinity

    return affinity.affine_transform(shadow, [m[0, 0], m[0, 1], m[1, 0], m[1, 1], m[0, 3], m[1, 3]])


@dataclass(frozen=True)
class _Scan:
    """The interference scan over the final range."""

    max_volume: float | None  # mm³; None when the check was skipped
    samples: int
    step_deg: float


@dataclass(frozen=True)
class _ScanPlan:
    """What :func:`_narrow_range` scans: the free range, the step, the assembly angle (and the user's), whether."""

    rng: tuple[float, float]
    step_deg: float
    angle_deg: float
    user_angle: float | None
    check: bool


def _narrow_range(parts: list[Part], geom: PatchGeometry, dims: RingDims, origins, plan: _ScanPlan,
                  warnings: list[str], pairs=None) -> tuple[float, float, float, _Scan]:
    """Check interference at least every ``plan.step_deg`` over ``plan.rng``; keep the longest clean run of samples.

    Returns ``(lo, hi, assembly angle, scan)``; the 3D check has the last
    word over the 2D free range, and a narrowed range is warned.  ``pairs``
    (classes of neighbouring pairs) checks one pair per class; ``None``
    checks every pair.
    """
    lo, hi = plan.rng
    step_deg, angle_deg, user_angle, check = plan.step_deg, plan.angle_deg, plan.user_angle, plan.check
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

    The tile sections are opened by ``min_wall`` (:func:`.tiles._tile_section`)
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

"""The finite-element check of a bridged sheet's necks: peak strain and buckling over the range.

For every hinge the model is the sheet inside a disc about the hinge that
reaches ``margin`` neck widths past the neck's roots (the neck and enough of
both tile corners to carry the load), cut from the very outline that is
exported.  The rim of one tile's corner is clamped, the rim of the other turns
about the hinge (:func:`auxfab.fab.flexure.neck_strain`).  The solution is linear
in the rotation, so one solve per distinct neck gives the strain at both ends
of the range: moving from the fabrication angle ``theta_f`` to ``theta`` the
two tiles turn by ``2 (theta - theta_f)`` relative to each other.

Necks of the same shape (by periodicity, those at the same frame corner) are
solved once: a neck is keyed by its model region moved to its hinge.

The peak is taken away from the model's own rims: within a neck width of the
clamped or turned arc the field is the cut's, not the sheet's (a thin strip of
tile clamped at the rim concentrates strain there that no real sheet has).

Trust: every FE peak is compared with its beam estimate (:func:`beam_estimate`,
``w D / (2 L)``, plus the forced shortening ``D^2 / 12`` of a straight neck).
Sound models of slender necks measure 1.1 to 1.9 times it (the root fillets'
concentration).  A model that gives more than :data:`TRUST_FACTOR` times it,
or whose mesh has fewer than :data:`MIN_ACROSS` triangle edges across the
neck, is solved again on a mesh twice as fine.  Where the beam formula does
not hold (a stubby neck with ``L`` near ``2 w``, a tile corner as thin as the
neck that bends with it, a bent neck's elbow near its tile) the two meshes
agree to :data:`CONVERGED` and the FE figure stands: it is the sheet's strain.
A peak that still disagrees with the beam estimate and moves with the mesh (a
singular corner, a broken model) raises :class:`NeckModelError` (an internal
error, not a refusal of the user's input).

Buckling: a straight neck that the range shortens is a column clamped in both
tile corners; Euler's critical strain for a clamped-clamped strut of width
``w`` and free length ``L`` is ``pi^2 w^2 / (3 L^2)``.  The FE mean axial
strain of the neck's middle is compared with it.  A bent neck carries the
shortening in bending, which the strain check covers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..flexure import NeckStrain, neck_strains

__all__ = ["NeckCheck", "NeckShape", "NeckLoad", "NeckModelError", "neck_model", "check_neck", "euler_strain",
           "root_shift", "neck_key",
           "beam_estimate", "away_from", "TRUST_FACTOR", "MIN_ACROSS", "CONVERGED"]

#: Largest FE peak over beam estimate trusted.  Sound necks measure 1.1-1.9 (fillet concentration, bent necks'
#: corner); a broken model (a point clamp, material of a third tile in the model) measures tens to hundreds.
TRUST_FACTOR = 3.0

#: Fewest triangle edges across the neck's middle that resolve its bending (linear strain over the width).
MIN_ACROSS = 3.0

#: Largest relative change of the peak from a mesh to one twice as fine that counts as converged (a filleted root
#: moves by a few per cent; a sharp re-entrant corner's singular peak by 15-40 %).
CONVERGED = 0.1


class NeckModelError(RuntimeError):
    """The FE model of a neck disagrees with its beam estimate even on a finer mesh: a bug, not bad input."""


@dataclass(frozen=True)
class NeckCheck:
    """FE figures of one neck over the deployment range (strains are fractions, not per cent).

    Attributes
    ----------
    hinge : int
        Index of the hinge (the first of the necks of this shape).
    peak_strain : float
        Largest principal strain magnitude at either end of the range.
    allowable : float
        The material's allowable strain.
    safety : float
        ``allowable / peak_strain``.
    compression : float
        Largest mean shortening strain of the neck's middle over the range (0 if it only stretches).
    buckling_strain : float or None
        Euler's critical strain of a straight neck; None for a bent neck.
    buckling_safety : float or None
        ``buckling_strain / compression`` (inf when it never shortens).
    nodes : int
        Mesh vertices of the model.
    beam_strain : float
        The beam estimate of the peak (:func:`beam_estimate`).
    trust : float
        ``peak_strain / beam_strain``: at most :data:`TRUST_FACTOR`.
    min_angle_deg : float
        Smallest triangle angle of the mesh.
    across : float
        Triangle edges across the neck's middle (its width over the median edge length there).
    remeshed : bool
        Solved again on a mesh twice as fine (the first disagreed with the beam estimate or was too coarse).
    """

    hinge: int
    peak_strain: float
    allowable: float
    safety: float
    compression: float
    buckling_strain: float | None
    buckling_safety: float | None
    nodes: int
    beam_strain: float = math.nan
    trust: float = math.nan
    min_angle_deg: float = math.nan
    across: float = math.nan
    remeshed: bool = False

    @property
    def ok(self) -> bool:
        """Within the allowable strain, and clear of buckling."""
        return self.safety >= 1.0 and (self.buckling_safety is None or self.buckling_safety >= 1.0)

    def to_dict(self) -> dict[str, Any]:
        return {"hinge": self.hinge, "peak_strain": self.peak_strain, "allowable_strain": self.allowable,
                "safety_factor": self.safety, "compression": self.compression,
                "buckling_strain": self.buckling_strain, "buckling_safety_factor": self.buckling_safety,
                "mesh_nodes": self.nodes, "beam_strain": self.beam_strain, "fe_over_beam": self.trust,
                "mesh_min_angle_deg": self.min_angle_deg, "mesh_across": self.across, "remeshed": self.remeshed}


def beam_estimate(width: float, length: float, rotation: float, *, straight: bool, offset: float = 0.0) -> float:
    """The beam estimate of a neck's peak strain: ``w |D| / (2 L)``, plus ``(D^2 / 12 + |D| e / L)`` if straight.

    The bending strain of a neck of length ``L`` turned by ``D`` at its ends
    (Euler-Bernoulli), the shortening a finite rotation forces on a straight
    neck (:func:`root_shift`), and the stretch of a hinge ``offset`` = ``e``
    mm beside its axis (the far corner moves by ``D e`` along it); a bent
    neck, its elastic centre on the hinge, takes the rest in bending.

    >>> round(beam_estimate(2.0, 15.0, 0.5, straight=True), 4)
    0.0542
    """
    d = abs(float(rotation))
    return width * d / (2.0 * length) + ((d * d / 12.0 + d * abs(offset) / length) if straight else 0.0)


def euler_strain(width: float, length: float) -> float:
    """Critical axial strain ``pi^2 w^2 / (3 L^2)`` of a strut of width ``w`` clamped at both ends.

    >>> round(euler_strain(0.8, 10.47), 4)
    0.0192
    """
    return math.pi ** 2 * width ** 2 / (3.0 * length ** 2)


def neck_model(sheet: Any, hinge: Any, tile_a: Any, tile_b: Any, *, width: float, length: float,
               margin: float = 3.0) -> tuple[Any, Any, Any]:
    """``(region, clamp, turn)``: the sheet about ``hinge`` and the rims of tile A's and B's corners.

    ``tile_a`` and ``tile_b`` are the untrimmed tiles (shapely polygons) at
    the fabrication angle; the region is the piece of ``sheet`` inside the
    disc of radius ``length / 2 + margin * width`` that holds the hinge,
    widened (twice, four times the margin) until both corners reach its rim.
    """
    import shapely

    h = shapely.Point(*map(float, hinge))
    for grow in (1.0, 2.0, 4.0):  # a corner that reaches the rim only further out widens the disc
        reach = 0.5 * length + grow * margin * width
        cut = sheet.intersection(h.buffer(reach, quad_segs=32))
        pieces = list(getattr(cut, "geoms", [cut]))
        region = min((g for g in pieces if g.geom_type == "Polygon"), key=lambda g: g.distance(h))
        rim = region.boundary.difference(h.buffer(reach - 0.05 * width, quad_segs=32))
        clamp, turn = rim.intersection(tile_a.buffer(1e-6)), rim.intersection(tile_b.buffer(1e-6))
        if clamp.length > 0.5 * width and turn.length > 0.5 * width:
            break
    return region, clamp, turn


def root_shift(hinge: Any, root_a: Any, root_b: Any, rotation: float) -> np.ndarray:
    """The second-order translation of tile B's corner relative to tile A's when they turn by ``rotation``.

    An infinitesimal rotation about the hinge keeps the distance between the
    two roots of a neck; a finite one does not.  Co-rotated (A turns by
    ``-rotation / 2``, B by ``+rotation / 2``), each root moves by
    ``(R(+-a) - I -+ a K) r`` beyond the infinitesimal rotation, a rigid
    translation of its tile (``a = rotation / 2``, ``K`` the quarter turn).
    The neck bends into an arc whose chord is shorter than its length by the
    factor ``sin(a) / a``; only the excess over that is forced on the neck.
    A straight neck centred on its hinge shortens by ``L (sin(a)/a - cos(a))``,
    about ``L D^2 / 12``.

    Parameters
    ----------
    hinge, root_a, root_b : (2,) float
    rotation : float
        Relative rotation ``D`` (rad) of B with respect to A.

    Returns
    -------
    (2,) float
        The translation of B with respect to A (mm).

    >>> s = root_shift((0.0, 0.0), (-5.0, 0.0), (5.0, 0.0), 0.5)
    >>> round(float(s[0]), 4), round(float(s[1]), 6), round(10 * 0.5 ** 2 / 12, 4)
    (-0.207, 0.0, 0.2083)
    """
    h = np.asarray(hinge, float)
    ra, rb = np.asarray(root_a, float) - h, np.asarray(root_b, float) - h
    a = 0.5 * float(rotation)

    def quarter(r: np.ndarray) -> np.ndarray:
        return np.array([-r[1], r[0]])

    tb = (math.cos(a) - 1.0) * rb + (math.sin(a) - a) * quarter(rb)
    ta = (math.cos(a) - 1.0) * ra - (math.sin(a) - a) * quarter(ra)
    arc = (1.0 - math.sin(a) / a) * (rb - ra) if a else np.zeros(2)
    return tb - ta + arc


@dataclass(frozen=True)
class NeckShape:
    """The neck a check models.

    Attributes
    ----------
    width, length : float
        ``w`` and ``L`` (mm).
    straight : bool
        A straight neck through its hinge (else bent at an elbow).
    direction : (2,) float, optional
        The straight neck's axis (for the buckling check); None: the long
        axis of the model's middle.
    roots : (2, 2) float, optional
        The neck's root points in tiles A and B: a finite rotation then also
        shifts B by :func:`root_shift`.
    """

    width: float
    length: float
    straight: bool
    direction: Any = None
    roots: Any = None


@dataclass(frozen=True)
class NeckLoad:
    """What a neck must bear: ``rotations`` (rad), B's rotation relative to A at the two ends of the range, and
    the ``allowable`` peak strain (a fraction)."""

    rotations: tuple[float, float]
    allowable: float


def check_neck(sheet: Any, hinge_index: int, hinge: Any, tile_a: Any, tile_b: Any, neck: NeckShape, load: NeckLoad,
               *, mesh_per_width: float = 6.0) -> tuple[NeckCheck, NeckStrain]:
    """Check one neck of ``sheet`` at ``hinge`` between the untrimmed tiles ``tile_a`` and ``tile_b``.

    Each end of ``load.rotations`` is solved on its own: the rotation about
    the hinge and, when ``neck.roots`` are given, the translation
    :func:`root_shift` that a finite rotation adds.  The mesh has about
    ``mesh_per_width`` triangle edges across the neck, twice as many when the
    first solve is not trusted (module docstring).  Returns the check and the
    strain field of the worse end (for pictures).

    Raises
    ------
    NeckModelError
        The FE peak is over :data:`TRUST_FACTOR` times the beam estimate on
        the finer mesh too and moved more than :data:`CONVERGED` between them.
    """
    import shapely

    width, length, straight, direction, roots = neck.width, neck.length, neck.straight, neck.direction, neck.roots
    rotations, allowable = load.rotations, load.allowable
    region, clamp, turn = neck_model(sheet, hinge, tile_a, tile_b, width=width, length=length)
    middle = shapely.Point(*map(float, hinge)).buffer(0.3 * length).intersection(region)
    if straight and direction is None:
        direction = _long_axis(middle)
    loads = [(float(r), (0.0, 0.0) if roots is None else root_shift(hinge, roots[0], roots[1], r))
             for r in rotations]
    offset = 0.0
    if straight:  # the hinge's distance from the neck's middle line
        c = np.asarray(middle.centroid.coords[0]) - np.asarray(hinge, float)
        offset = float(abs(c[0] * direction[1] - c[1] * direction[0]) / np.hypot(*direction))
    beam = beam_estimate(width, length, max(abs(r) for r in rotations), straight=straight, offset=offset)
    rims, coarse = shapely.union_all([clamp, turn]), None
    for per_width in (mesh_per_width, 2.0 * mesh_per_width):
        remeshed = per_width > mesh_per_width
        fields = [away_from(f, rims, width) for f in neck_strains(
            region, clamp=clamp, turn=turn, hinge=hinge, loads=loads, max_area=0.5 * (width / per_width) ** 2)]
        worst = max(fields, key=lambda f: f.peak)
        min_angle, edge = worst.mesh_quality(middle)
        trust = worst.peak / beam if beam > 0 else 1.0
        resolved = width / edge >= MIN_ACROSS
        converged = coarse is not None and abs(worst.peak - coarse) <= CONVERGED * worst.peak
        if resolved and (trust <= TRUST_FACTOR or converged):
            break
        coarse = worst.peak if resolved else None
    else:
        raise NeckModelError(
            f"internal error: the finite-element model of the neck at hinge {hinge_index} gives "
            f"{100 * worst.peak:.2f}% strain, {trust:.1f} times its beam estimate {100 * beam:.2f}% (trusted up to "
            f"{TRUST_FACTOR:g}), moving with the mesh (to {worst.nodes} nodes with {width / edge:.1f} triangles "
            f"across the {width:g} mm neck, smallest angle {min_angle:.1f} degrees); the model is wrong, not the "
            "design: please report it with the input")
    peak = worst.peak
    compression = max(0.0, *(-f.axial(middle, direction) for f in fields)) if straight else 0.0
    if straight:
        crit = euler_strain(width, length)
        buckle: float | None = crit / compression if compression > 0 else math.inf
    else:
        crit, buckle = None, None
    check = NeckCheck(int(hinge_index), float(peak), float(allowable), float(allowable / peak) if peak else math.inf,
                      float(compression), crit, buckle, worst.nodes, float(beam), float(trust), float(min_angle),
                      float(width / edge), remeshed)
    return check, worst


def away_from(field: NeckStrain, rims: Any, band: float) -> NeckStrain:
    """``field`` with its peak (value and place) taken more than ``band`` from ``rims``, the model's cut arcs.

    >>> import shapely
    >>> f = NeckStrain(0.5, np.zeros(2), 0.0, 3, np.array([[0.0, 0.0], [5.0, 0.0]]), np.array([0.5, 0.2]),
    ...                np.zeros((2, 3)), 0.5)
    >>> g = away_from(f, shapely.LineString([(0, -1), (0, 1)]), 1.0)
    >>> float(g.peak), g.at.tolist()
    (0.2, [5.0, 0.0])
    """
    import dataclasses

    import shapely

    keep = shapely.distance(rims, shapely.points(field.points)) > band
    if keep.all() or not keep.any():  # nothing near the rims, or nothing else (a model too small to judge)
        return field
    k = np.flatnonzero(keep)[int(np.argmax(field.strain[keep]))]
    return dataclasses.replace(field, peak=float(field.strain[k]), at=field.points[k])


def _long_axis(poly: Any) -> np.ndarray:
    """Unit vector along the longer side of the polygon's minimum rotated rectangle."""
    c = np.asarray(poly.minimum_rotated_rectangle.exterior.coords, float)
    sides = np.diff(c[:3], axis=0)
    d = sides[int(np.argmax(np.hypot(*sides.T)))]
    return d / np.hypot(*d)


def neck_key(region: Any, hinge: Any) -> tuple:
    """A key equal for congruent necks in the same orientation (region moved to its hinge)."""
    from shapely import affinity

    moved = affinity.translate(region, -float(hinge[0]), -float(hinge[1]))
    return (round(moved.area, 3), *np.round(moved.bounds, 2).tolist())

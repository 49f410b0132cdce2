"""The insertion check of the snap pin, measured on the built solids.

A snap pin goes into its bore only if its split halves can close far enough
for the lip to pass, and it survives only if that closing strains its root
less than the material allows.  Both are measured here on the solids the
joint builder cuts and adds (the pin and the bore cutter), not taken from the
preset:

* **clearance**: each half (``y > 0`` and ``y < 0`` of the slot) is moved
  toward the axis by the designed deflection; the largest radius of its
  sections over the lip's height, in any direction, must be at most the
  bore's inscribed radius (the polygon's, measured on its section) less the
  clearance;
* **strain**: a half is a cantilever from the slot floor (its root) to the
  lip's widest section; the bore pushes it in by the undercut ``y`` (the
  lip's largest radius less the bore's inscribed radius), and the root
  strain is the snap-fit design guides' ``eps = 1.5 t y / l**2`` for a
  rectangular section of thickness ``t`` (the half's thickness across the
  slot) and length ``l``.

The preset's ``permissible_strain`` bounds ``eps``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ...core.errors import JointError

__all__ = ["SnapCheck", "insertion_check", "require_insertion"]


@dataclass(frozen=True)
class SnapCheck:
    """Figures of the insertion check (mm unless noted).

    Attributes
    ----------
    lip_closed_radius_mm : float
        Largest radius of the lip after closing the halves by ``deflection_mm``.
    bore_inscribed_radius_mm : float
        Inscribed radius of the bore polygon.
    clearance_mm : float
        The preset's clearance (at least 0.01 in the model).
    lip_margin_mm : float
        ``bore_inscribed - clearance - lip_closed``; negative fails.
    deflection_mm : float
        Designed closing of each half toward the axis.
    undercut_mm : float
        Deflection the bore forces on each half: the open lip's largest
        radius less the bore's inscribed radius.
    half_thickness_mm : float
        ``t``: thickness of a half across the slot.
    cantilever_mm : float
        ``l``: from the root (slot floor) to the lip's widest section.
    strain : float
        ``1.5 t y / l**2``, dimensionless.
    permissible_strain : float
    """

    lip_closed_radius_mm: float
    bore_inscribed_radius_mm: float
    clearance_mm: float
    lip_margin_mm: float
    deflection_mm: float
    undercut_mm: float
    half_thickness_mm: float
    cantilever_mm: float
    strain: float
    permissible_strain: float

    def as_dict(self) -> dict[str, float]:
        return {k: round(float(v), 5) for k, v in asdict(self).items()}


def _half_extent(pin, z: float, sign: float, shift: float) -> tuple[float, float, float]:
    """``(largest radius, y_min, y_max)`` of one half's section at ``z``, moved by ``-sign * shift`` in ``y``."""
    from ..solids import section_polygons

    pts = [r for r in section_polygons(pin, z) if len(r)]
    if not pts:
        return 0.0, 0.0, 0.0
    v = np.concatenate(pts)
    v = v[v[:, 1] * sign > 1e-9]  # this half (the slot is centred on y = 0)
    if not len(v):
        return 0.0, 0.0, 0.0
    moved = v - np.array([0.0, sign * shift])
    return float(np.hypot(*moved.T).max()), float(v[:, 1].min()), float(v[:, 1].max())


def insertion_check(pin, bore, *, lip_z: tuple[float, float], root_z: float, bore_z: float,
                    deflection: float, clearance: float, permissible: float) -> SnapCheck:
    """Measure the insertion of ``pin`` (solid on the z axis, slot along x) into ``bore`` (the cutter).

    Parameters
    ----------
    pin, bore : solid
        The pin and the bore cutter of one hinge, axis at the origin.
    lip_z : (2,) float
        The lip's height range on the pin.
    root_z : float
        The slot floor, where the halves start to flex.
    bore_z : float
        A height in the bore's straight part (on the cutter).
    deflection : float
        Designed closing of each half (mm).
    clearance, permissible : float
    """
    import shapely

    from ..solids import section_polygons

    rings = section_polygons(bore, bore_z)
    r_in = min(float(shapely.Polygon(r).exterior.distance(shapely.Point(0.0, 0.0))) for r in rings)
    zs = np.linspace(lip_z[0] + 1e-3, lip_z[1] - 1e-3, 41)
    closed = max(_half_extent(pin, z, s, deflection)[0] for z in zs for s in (1.0, -1.0))
    open_r = [max(_half_extent(pin, z, s, 0.0)[0] for s in (1.0, -1.0)) for z in zs]
    widest = int(np.argmax(open_r))
    mid = 0.5 * (root_z + lip_z[0])
    _, y0, y1 = _half_extent(pin, mid, 1.0, 0.0)
    t = y1 - y0
    length = float(zs[widest]) - root_z
    undercut = max(open_r[widest] - r_in, 0.0)
    strain = 1.5 * t * undercut / length ** 2
    return SnapCheck(closed, r_in, clearance, r_in - clearance - closed, deflection, undercut, t, length,
                     strain, permissible)


def require_insertion(check: SnapCheck, name: str) -> None:
    """Refuse a pin that cannot pass its bore, does not snap, or strains beyond the permissible strain."""
    where = f"joint preset {name!r}"
    if check.lip_margin_mm < -1e-4:
        raise JointError(
            f"{where}: after closing its slot by {check.deflection_mm:.3g} mm the lip reaches "
            f"r = {check.lip_closed_radius_mm:.3f} mm, more than the bore's inscribed radius "
            f"{check.bore_inscribed_radius_mm:.3f} mm less clearance_mm {check.clearance_mm:g}; "
            "widen slot_width_mm or lower lip_mm")
    if check.undercut_mm <= 1e-3:
        raise JointError(f"{where}: the lip does not reach past the bore, so the pin does not snap; "
                         "widen slot_width_mm (the lip needs a slot wider than 2 * clearance_mm) or raise lip_mm")
    if check.strain > check.permissible_strain + 1e-9:
        raise JointError(
            f"{where}: inserting the pin strains its root by {100 * check.strain:.2f}% "
            f"(1.5 t y / l^2 with t = {check.half_thickness_mm:.2f}, y = {check.undercut_mm:.3f}, "
            f"l = {check.cantilever_mm:.2f} mm), above permissible_strain {100 * check.permissible_strain:g}%; "
            "narrow slot_width_mm (less undercut), raise --height (a longer pin), raise permissible_strain "
            "for a tougher material, or use pin = \"dowel\" (a steel dowel, no snap)")

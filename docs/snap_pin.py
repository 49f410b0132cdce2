"""Draw the snap pin of the default preset as docs/snap-pin.png (run: python docs/snap_pin.py [height_mm]).

Left: the T1 disc and pin cut through the hinge axis across the slot (the
floor under the relief, the root fillet, the two halves and the lip), with
the T2 ring above it.  Right: the lip's section in plan, open and closed by
the designed deflection, inside the bore's inscribed circle less the
clearance.  Every outline is a section of the solids the joint builder
makes (``RingDims`` kits), not a drawing of the preset.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _rings(solid, z):
    from auxfab.fab.solids import section_polygons

    return section_polygons(solid, z)


def main(height: float = 6.0) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import shapely
    from shapely import affinity

    from auxfab.fab.joints import load_preset
    from auxfab.fab.joints.snap_ring import RingDims, _HingeKits, snap_check
    from auxfab.fab.solids import cylinder, subtract_all, to_affine3x4

    preset = load_preset("snap-ring")
    d = RingDims(preset, height)
    kits = _HingeKits(d)
    chk = snap_check(d, kits, preset["permissible_strain"])
    disc = subtract_all(cylinder(d.R, 0.0, d.ring_h, segments=d.seg), [kits.t1_relief]) + kits.t1_pin
    ring = subtract_all(cylinder(d.R, d.h - d.ring_h, d.h, segments=d.seg), [kits.t2_bore])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4.6))
    turn = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 0]], float)  # the plane x = 0 -> z = 0
    for solid, colour in ((disc, "#4c72b0"), (ring, "#dd8452")):
        for r in _rings(solid.transform(to_affine3x4(np.vstack([turn, [0, 0, 0, 1]]))), 1e-3):
            ax.fill(*np.vstack([r, r[:1]]).T, color=colour, alpha=0.8, lw=0.6, ec="k")
    ax.axhline(d.floor, color="k", ls=":", lw=0.8)
    ax.annotate(f"floor {d.floor:g} mm", (d.r_pin + 0.5 * d.slot, d.floor), (d.R + 0.3, d.floor - 0.6),
                arrowprops={"arrowstyle": "->"}, fontsize=8)
    ax.annotate(f"root fillet r {d.fillet:g}", (d.r_pin + 0.1, d.floor + 0.15), (d.R + 0.3, d.floor + 0.9),
                arrowprops={"arrowstyle": "->"}, fontsize=8)
    ax.set_title(f"T1 disc + pin and T2 ring, section across the slot (h = {height:g} mm)", fontsize=9)
    ax.set_aspect("equal")
    ax.set_xlabel("mm")
    z = d.h - d.lip  # the lip's widest section
    for shift, style, label in ((0.0, "--", "lip, open"), (chk.deflection_mm, "-", "lip, slot closed")):
        pin = shapely.union_all([shapely.Polygon(r) for r in _rings(kits.t1_pin, z)])
        for sign in (1.0, -1.0):
            half = pin.intersection(shapely.box(-5, 0, 5, 5) if sign > 0 else shapely.box(-5, -5, 5, 0))
            for g in getattr(half, "geoms", [half]):
                if g.geom_type == "Polygon" and g.area > 1e-3:
                    x, y = np.asarray(affinity.translate(g, 0, -sign * shift).exterior.coords).T
                    bx.plot(x, y, style, color="#4c72b0", lw=1.2, label=label if sign > 0 else None)
    t = np.linspace(0, 2 * np.pi, 200)
    for radius, colour, label in ((chk.bore_inscribed_radius_mm, "#dd8452", "bore (inscribed)"),
                                  (chk.bore_inscribed_radius_mm - chk.clearance_mm, "#c44e52",
                                   "bore less clearance")):
        bx.plot(radius * np.cos(t), radius * np.sin(t), color=colour, lw=1, label=label)
    bx.set_aspect("equal")
    bx.legend(fontsize=7, loc="lower right")
    bx.set_title(f"closed lip r {chk.lip_closed_radius_mm:.3f} <= {chk.bore_inscribed_radius_mm:.3f} - "
                 f"{chk.clearance_mm:g};  strain {100 * chk.strain:.2f}% <= {100 * chk.permissible_strain:g}%",
                 fontsize=9)
    out = ROOT / "docs" / "snap-pin.png"
    fig.tight_layout()
    fig.savefig(out, dpi=130)
    return out


if __name__ == "__main__":
    print(main(float(sys.argv[1]) if len(sys.argv) > 1 else 6.0))

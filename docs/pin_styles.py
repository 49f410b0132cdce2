"""Draw the four pin styles of the snap-ring joint as docs/pin-styles.png (run: python docs/pin_styles.py).

Each panel is a section through one hinge axis, in the assembled state: the
T1 ring (blue, below), the T2 ring (orange, above), and what joins them —
the printed snap pin, a loose snap pin, a steel dowel, or an M3 screw and
nut (grey).  The rings and pins are sections of the solids the joint builder
makes (``RingDims`` kits); the hardware is drawn at its stock size and the
length the bill of materials lists.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
STYLES = (("printed", 6.0), ("loose", 12.0), ("dowel", 6.0), ("screw", 10.0))


def _hardware(d):
    """The dowel, or the screw and its nut, as solids on the hinge axis."""
    from auxfab.fab.joints.snap_ring.pin_styles import M3
    from auxfab.fab.solids import cylinder

    kit = d.kit
    if kit.style == "dowel":
        return [cylinder(kit.t1_hole_r + 0.05, 0.0, kit.length_mm, segments=32)]
    top = d.h - kit.t2_recess[1]
    shaft = cylinder(1.5, top - kit.length_mm, top, segments=32)
    head = cylinder(M3["head_d"] / 2, top, top + M3["head_h"], segments=32)
    nut = cylinder(M3["nut_af"] / np.sqrt(3), 0.2, 0.2 + M3["nut_h"], segments=6) - cylinder(1.5, -1, 4, segments=32)
    return [shaft + head, nut]


def main() -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from auxfab.fab.joints import load_preset
    from auxfab.fab.joints.snap_ring import RingDims, _HingeKits
    from auxfab.fab.solids import cylinder, section_polygons, subtract_all, to_affine3x4

    turn = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 0], [0, 0, 0, 1]], float)  # the plane x = 0 -> z = 0
    fig, axes = plt.subplots(1, 4, figsize=(14, 4.4))
    for ax, (style, h) in zip(axes, STYLES):
        d = RingDims(load_preset("snap-ring").replace(pin=style), h)
        kits = _HingeKits(d)
        disc = subtract_all(cylinder(d.R, 0.0, d.ring_h, segments=d.seg), [kits.t1_relief])
        if kits.t1_pin is not None:
            disc = disc + kits.t1_pin
        ring = subtract_all(cylinder(d.R, d.h - d.ring_h, d.h, segments=d.seg), [kits.t2_bore])
        joined = [kits.loose] if kits.loose is not None else _hardware(d) if d.kit is not None else []
        for solids, colour in (([disc], "#4c72b0"), ([ring], "#dd8452"), (joined, "#9a9a9a")):
            for solid in solids:
                for r in section_polygons(solid.transform(to_affine3x4(turn)), 1e-3):
                    ax.fill(*np.vstack([r, r[:1]]).T, color=colour, alpha=0.85, lw=0.6, ec="k")
        ax.set_aspect("equal")
        ax.set_xlim(-d.R - 1.5, d.R + 1.5)
        ax.set_ylim(-0.8, d.h + (3.5 if style == "screw" else 0.8))
        note = {"printed": "snap pin printed on T1", "loose": "loose pin, printed flat",
                "dowel": f"steel dowel {d.kit.item.split(', ')[-1] if d.kit else ''}",
                "screw": f"M3 x {d.kit.length_mm:g} screw and nut" if d.kit else ""}[style]
        ax.set_title(f'pin = "{style}", h = {h:g} mm\n{note}', fontsize=10)
        ax.set_xlabel("mm")
    fig.tight_layout()
    out = ROOT / "docs" / "pin-styles.png"
    fig.savefig(out, dpi=110)
    return out


if __name__ == "__main__":
    print(main())

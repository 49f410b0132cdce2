"""Render docs/gallery.png: six figure pairs, each with its two silhouettes, the tessellation closed
(flat) and deployed (in the middle of its auxetic range, where it widens in every direction).

The flat panel marks each tile's thinnest place in red: the hinge neighbourhood disc of its thinnest
corner (:func:`auxfab.design.fabricable.thinnest_place`), its radius in the title (times sqrt(A)).

Run: python benchmarks/gallery.py [OUT.png]   (the pairs of benchmarks/bench_tessellate.py)
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def main(out: str = "docs/gallery.png") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from bench_tessellate import PAIRS

    from auxfab.core.tiling import patch_polygons
    from auxfab.design.fabricable import thinnest_place
    from auxfab.fab.parts import T_COLORS
    from auxfab.inputs import tessellate
    from auxfab.io import read_contour
    from auxfab.mechanism.kinematics import auxetic_range, max_free_angle

    pairs = PAIRS[:6]
    colours = [np.array(c[:3]) / 255 for c in T_COLORS]
    fig, axes = plt.subplots(len(pairs), 4, figsize=(14, 3.6 * len(pairs)))
    for row, (label, specs) in zip(axes, pairs):
        found = tessellate(specs)
        tess = found.optimized.tessellation
        free = max_free_angle(tess).angle_deg
        aux = auxetic_range(tess, free)
        angle = 0.5 * (aux.start_deg + aux.end_deg) if not aux.empty else 0.5 * free
        for ax, spec, name, col in zip(row[:2], specs, label.split("+"), colours):
            ax.fill(*read_contour(spec).T, color=col)
            ax.set_title(f"{name} ({spec.split('@')[1]})")
        places = [thinnest_place(s.points, s.anchors) for s in tess.shapes]
        minima = tess.metadata["report"]["minima"]
        least = min(min(m["hinge_radius"]) for m in minima.values())
        for ax, theta, title in ((row[2], 0.0, f"flat (thinnest r {least:.3f} √A)"),
                                 (row[3], np.deg2rad(angle), f"deployed {angle:.1f}°")):
            for pl, poly in patch_polygons(tess, 4, 4, theta):
                ax.fill(*poly.T, color=colours[pl.kind], ec="k", lw=0.4)
                if theta == 0.0:  # closed: each copy is its tile translated
                    shape = tess.shapes[pl.kind]
                    centre, radius, _ = places[pl.kind]
                    at = centre + poly[0] - shape.points[0]
                    ax.add_patch(plt.Circle(tuple(at), radius, fill=False, ec="red", lw=1.2))
            ax.set_title(title)
        iou = tess.metadata["report"]["iou"]
        row[0].text(0.0, 1.25, f"{label}: IoU {iou[0]:.2f} / {iou[1]:.2f}, frame {tess.frame.family}, "
                    f"auxetic up to {aux.end_deg:.1f}°, free up to {free:.1f}°", transform=row[0].transAxes,
                    fontsize=11)
        for ax in row:
            ax.set_aspect("equal")
            ax.axis("off")
        print(label, "done", flush=True)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=50, bbox_inches="tight")
    print(f"wrote {out} ({Path(out).stat().st_size // 1024} KB)")


if __name__ == "__main__":
    main(*sys.argv[1:2])

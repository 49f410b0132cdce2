"""``auxfab deploy``: deployment check of an exact tessellation (free angle, collisions, Poisson's ratio)."""

from __future__ import annotations

import argparse
import math

from .common import finite_float, grid_size, output_path

NAME = "deploy"
HELP = "deploy a patch: largest collision-free angle, limiting collision, Poisson's ratio"
DESCRIPTION = (
    "Deploy an RxC patch of an exact T1/T2 tessellation (the output of `auxfab optimize`), find the "
    "largest per-tile angle at which no two tiles overlap (exact polygon check), name the limiting "
    "pair of tiles, and sample the incremental Poisson's ratio and area ratio every degree up to it."
)


def add_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", metavar="TESS", help="tessellation file (.json, .txt) or example:")
    p.add_argument("--grid", type=grid_size, default=(4, 4), metavar="RxC",
                   help="patch size, rows x columns (default 4x4)")
    p.add_argument("--max-angle", type=finite_float, default=45.0, metavar="DEG",
                   help="largest per-tile angle searched, degrees (default 45)")
    p.add_argument("--rotation", choices=("ccw", "cw"), default=None,
                   help="direction in which T1 turns (default: the input's)")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    p.add_argument("--out", metavar="DIR", default=None, type=output_path,
                   help="write pictures: patch.png, poisson.png, deploy.gif (a new or empty folder, or one an "
                        "earlier deploy --out wrote; files auxfab did not write are never replaced)")


def run(args: argparse.Namespace) -> int:
    import json

    from ..core.errors import NotDeployable
    from ..inputs import load
    from ..io.ownership import check_folder
    from ..mechanism.kinematics import deploy_summary, max_free_angle, require_exact_dual

    rows, cols = args.grid
    if not 0.0 < args.max_angle <= 90.0:
        raise NotDeployable(f"--max-angle {args.max_angle:g} is out of range; give a per-tile angle in (0, 90] degrees")
    if args.out:  # before the deploy check: the folder follows run's ownership rule
        check_folder(args.out, KIND, PICTURES, flag="--out")
    tess = load(args.input)
    if args.rotation:
        tess = tess.replace(rotation=args.rotation)
    require_exact_dual(tess)
    free = max_free_angle(tess, rows, cols, args.max_angle)
    doc = deploy_summary(tess, rows, cols, args.max_angle, free=free)
    files = write_pictures(tess, doc, free, args.out, rows, cols) if args.out else []
    if args.json:
        print(json.dumps(doc, indent=1))
        return 0
    print(f"patch {rows}x{cols}, T1 turns {doc['rotation']}")
    if doc["limit"] is None:
        print(f"no collision up to {args.max_angle:g} deg per tile")
    else:
        lim = doc["limit"]
        (a, b), (ea, eb) = lim["cells"], lim["edges"]
        print(f"max collision-free angle: {doc['max_free_angle_deg']:.2f} deg per tile "
              f"({2 * doc['max_free_angle_deg']:.2f} deg between neighbours)")
        print(f"limited by a {lim['kind']} collision: cell {tuple(a)} edge {ea} with cell {tuple(b)} edge {eb}")
    aux = doc["auxetic_range_deg"]
    print(f"auxetic (widens in every direction) from {aux['start_deg']:.2f} to {aux['end_deg']:.2f} deg per tile"
          if aux else "never auxetic: some direction always shrinks as the patch opens")
    for p, ar in list(zip(doc["poisson"], doc["area_ratio"]))[:: max(1, len(doc["poisson"]) // 6)]:
        fmt = lambda x: "   n/a" if x is None else f"{x:8.4f}"  # noqa: E731
        print(f"  {p['angle_deg']:5.1f} deg  nu_xy {fmt(p['nu_xy'])}  nu_yx {fmt(p['nu_yx'])}  "
              f"area x{fmt(ar['ratio'])}")
    for f in files:
        print(f"wrote {f}")
    return 0


# -- pictures -----------------------------------------------------------------

#: The names ``--out`` writes, and the kind of the folder's marker (:mod:`auxfab.io.ownership`).
PICTURES = ("patch.png", "poisson.png", "deploy.gif")
KIND = "deploy"


def _draw_patch(ax, tess, rows, cols, theta, limit, show_overlaps=True):
    import numpy as np
    from matplotlib.collections import PolyCollection

    from ..mechanism.kinematics import collisions, deployed_patch

    patch = deployed_patch(tess, rows, cols, theta)
    pair = {tuple(c) for c in limit["cells"]} if limit else set()
    colours = ((0.906, 0.435, 0.318), (0.165, 0.616, 0.561))
    hot = [(pl.row, pl.col) in pair for pl in patch.placements]
    faces = [(*colours[pl.kind], 0.85 if h else 0.55) for pl, h in zip(patch.placements, hot)]
    ax.add_collection(PolyCollection(list(patch.polygons), facecolors=faces, edgecolors="black",
                                     linewidths=[1.4 if h else 0.4 for h in hot]))
    ax.autoscale_view()
    if show_overlaps:
        import shapely

        for c in collisions(tess, rows, cols, theta):
            for g in getattr(c.region, "geoms", [c.region]):
                if isinstance(g, shapely.Polygon) and not g.is_empty:
                    xy = np.asarray(g.exterior.coords)
                    ax.fill(xy[:, 0], xy[:, 1], color="red", alpha=0.9, lw=0)
                    ax.plot(xy[:, 0], xy[:, 1], color="red", lw=2.5)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(f"{math.degrees(theta):.1f}°", fontsize=9)


def write_pictures(tess, doc: dict, free, out_dir, rows: int, cols: int) -> list:
    """Write ``patch.png``, ``poisson.png`` and ``deploy.gif`` into ``out_dir``.

    The three are drawn first and then written each atomically and recorded
    in the folder's marker (:func:`auxfab.io.ownership.write_files`): a
    later ``deploy --out`` replaces them, and a file of those names that
    auxfab did not write is never replaced (nothing is written then).
    Returns the written paths.
    """
    from ..io.atomic import ensure_dir
    from ..io.ownership import write_files

    data = dict(zip(PICTURES, (_patch_png(tess, doc, free, rows, cols), _poisson_png(tess, free.angle),
                               _deploy_gif(tess, doc, free.angle, rows, cols))))
    out = ensure_dir(out_dir, flag="--out")
    write_files(out, data, kind=KIND)
    return [out / n for n in PICTURES]


def _png(fig) -> bytes:
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    return buf.getvalue()


def _patch_png(tess, doc: dict, free, rows: int, cols: int) -> bytes:
    """The patch at several angles; past the limit the overlap is drawn in red."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    limit = doc["limit"]
    top = free.angle
    angles = [0.0, top / 3, 2 * top / 3, top]
    if free.limit is not None:
        angles.append(min(free.max_angle, free.limit.theta + math.radians(3.0)))
    fig, axes = plt.subplots(1, len(angles), figsize=(3.2 * len(angles), 3.4))
    for ax, t in zip(np.atleast_1d(axes), angles):
        _draw_patch(ax, tess, rows, cols, t, limit)
    if limit:
        fig.suptitle(f"free up to {doc['max_free_angle_deg']:.2f}° per tile; limit: {limit['kind']} "
                     f"collision of cells {tuple(limit['cells'][0])} and {tuple(limit['cells'][1])} (red)", fontsize=10)
    else:
        fig.suptitle(f"no collision up to {math.degrees(free.max_angle):.1f}° per tile", fontsize=10)
    data = _png(fig)
    plt.close(fig)
    return data


def _poisson_png(tess, top: float) -> bytes:
    """nu(theta) up to ``top`` radians: numeric markers against the closed form (cf. the paper's Fig. 11)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..mechanism.poisson import closed_form, poisson_ratio

    deg = np.linspace(0.5, max(math.degrees(top), 1.0), 90)
    cf_xy, cf_yx = (np.array(c, float) for c in closed_form(tess, np.radians(deg)))
    finite = np.concatenate([cf_xy[np.isfinite(cf_xy)], cf_yx[np.isfinite(cf_yx)]])
    lo, hi = np.percentile(finite, [2, 98]) if len(finite) else (-2.0, 1.0)
    pad = 0.1 * max(hi - lo, 0.5)
    for c in (cf_xy, cf_yx):  # break the curve at a pole instead of drawing a vertical line
        c[~np.isfinite(c) | (c < lo - 5 * pad) | (c > hi + 5 * pad)] = np.nan
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(deg, cf_xy, "-", color="#264653", label="closed form ν_xy")
    ax.plot(deg, cf_yx, "-", color="#e9c46a", label="closed form ν_yx")
    samples = np.linspace(deg[0], deg[-1], 15)
    num = np.array([poisson_ratio(tess, math.radians(d)) for d in samples])
    ax.plot(samples, num[:, 0], "o", color="#264653", ms=4, label="numeric ν_xy")
    ax.plot(samples, num[:, 1], "s", color="#e9c46a", ms=4, label="numeric ν_yx")
    ax.set_ylim(lo - pad, hi + pad)
    ax.axhline(-1, color="grey", lw=0.5, ls=":")
    ax.set_xlabel("per-tile angle θ (deg); the angle between neighbours is 2θ")
    ax.set_ylabel("Poisson's ratio")
    ax.legend(fontsize=8)
    ax.set_title("incremental Poisson's ratio while deploying")
    data = _png(fig)
    plt.close(fig)
    return data


def _deploy_gif(tess, doc: dict, top: float, rows: int, cols: int) -> bytes:
    """The deployment as an animated GIF, closed -> ``top`` radians and back."""
    import matplotlib

    matplotlib.use("Agg")
    import io

    import matplotlib.pyplot as plt
    import numpy as np
    from PIL import Image

    from ..mechanism.kinematics import deployed_patch

    far = deployed_patch(tess, rows, cols, top)
    allpts = np.vstack(list(far.polygons) + list(deployed_patch(tess, rows, cols, 0.0).polygons))
    lo, hi = allpts.min(axis=0), allpts.max(axis=0)
    pad = 0.03 * (hi - lo).max()
    frames = []
    ts = np.linspace(0.0, top, 16)
    fig, ax = plt.subplots(figsize=(4, 4), dpi=80)
    for t in np.concatenate([ts, ts[::-1][1:]]):
        ax.clear()
        _draw_patch(ax, tess, rows, cols, float(t), doc["limit"], show_overlaps=False)
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
        fig.canvas.draw()
        rgba = fig.canvas.buffer_rgba()  # type: ignore[attr-defined]  # the Agg canvas has it
        frames.append(Image.fromarray(np.asarray(rgba)[..., :3].copy()))
    plt.close(fig)
    buf = io.BytesIO()
    frames[0].save(buf, format="GIF", save_all=True, append_images=frames[1:], duration=90, loop=0)
    return buf.getvalue()

"""``auxfab optimize``: make an imperfect dihedral tessellation exact and deployable (paper §4.2)."""

from __future__ import annotations

import argparse
import sys

from .common import (
    FRAME_CHOICES,
    add_force_option,
    add_merge_fit_options,
    add_pick_option,
    check_not_an_input,
    finite_float,
    output_path,
    point_count,
)

NAME = "optimize"
HELP = "frame template, bounding-box ARAP, merge with lambda and contour optimization"
DESCRIPTION = (
    "Turn S1/S2 (a tessellation file, example:, or two shapes) into an exact, deployable T1/T2: "
    "anchor frames on a template of one family, T2 the exact edge swap of T1, CDD = 0 for both. "
    "Without -o, print a one-line summary in the columns of the paper's Table 1."
)


def add_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="a tessellation (.json, .txt, example:), or one or two shapes (INPUT INPUT2)")
    p.add_argument("-o", "--output", metavar="OUT.json", default=None, type=output_path,
                   help="write the optimized tessellation (auxfab.tessellation/1 with a report)")
    p.add_argument("--frame", choices=FRAME_CHOICES, default="auto",
                   help="frame template family (default: auto, the most regular within tolerance)")
    p.add_argument("--rotation", choices=("ccw", "cw", "auto"), default=None,
                   help="direction in which T1 turns when deploying (default: the input's, else ccw)")
    p.add_argument("--points", type=point_count, default=100, metavar="N",
                   help="points per shape (default 100, as in the paper; a fitted pair has twice as many)")
    p.add_argument("--prefer", choices=("regular", "auxetic"), default="regular",
                   help="with --frame auto: the most regular frame family (default), or the one whose lattice "
                        "stays auxetic longest")
    add_merge_fit_options(p)
    add_pick_option(p)
    p.add_argument("--plot", metavar="OUT.png", default=None, type=output_path,
                   help="draw the stages side by side: input, after ARAP, merged, final, closed patch")
    p.add_argument("--s2-anchor-shift", type=int, default=None, metavar="K",
                   help="label S2's anchors from its K-th anchor (default: the best match to S1's swapped edges)")
    add_force_option(p)
    p.add_argument("--target-angle", type=finite_float, default=None, metavar="DEG",
                   help="after the contour step, repair collisions between non-adjacent edges until the "
                        "4x4 patch deploys freely to DEG degrees per tile (auxfab deploy checks it)")


def lambda_text(report: dict) -> str:
    """The report's λ: ``0.42``, or with a λ per edge that differ, ``0.42 (0.30/0.50/0.40/0.48)``."""
    edges = report.get("lambda_edges")
    if not edges or max(edges) - min(edges) < 5e-3:
        return f"{report['lambda']:.2f}"
    return f"{report['lambda']:.2f} (" + "/".join(f"{x:.2f}" for x in edges) + ")"


def summary_line(label: str, report: dict) -> str:
    """One row of the paper's Table 1: input, frame, FDD, lambda, E_sim, CDD, time.

    FDD and CDD are the input's (the larger of S1 and S2), as in the paper;
    the arrow gives the value after optimization.
    """
    fdd_b, cdd_b = max(report["fdd_before"]), max(report["cdd_before"])
    fdd_a, cdd_a = max(report["fdd_after"]), max(report["cdd_after"])
    iou = f"  IoU {report['iou'][0]:.3f} {report['iou'][1]:.3f}" if report.get("iou") else ""
    return (f"{label}  frame {report['frame']}  FDD {fdd_b:.3f} -> {fdd_a:.0e}  lambda {lambda_text(report)}  "
            f"E_sim {report['e_sim']:.3f}{iou}  CDD {cdd_b:.3f} -> {cdd_a:g}  time {report['seconds']['total']:.2f}s"
            + (f"  rotation auto -> {report['rotation']}" if report.get("rotation_auto") else ""))


def plot_stages(result, path) -> None:
    """Draw the stages of an :class:`~auxfab.design.optimization.OptimizationResult` side by side (PNG, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..core.tiling import patch_polygons, t2_contour
    from ..io import atomic_path

    corners = np.asarray(result.corners)
    tess = result.tessellation

    def t2_of(points, anchors=tess.t1.anchors):
        return t2_contour(points, anchors, corners)

    panels = [
        ("input (S2 aligned)", [result.s1.points, result.s2.points],
         [result.s1.anchor_points, result.s2.anchor_points]),
        ("after ARAP + recovery", list(result.deformed), [corners, corners]),
        (f"merged (lambda = {lambda_text(result.report.to_dict())})",
         [result.merged, t2_of(result.merged, result.merged_anchors)], [corners]),
        ("final T1 / T2", [tess.t1.points, tess.t2.points], [corners]),
    ]
    fig, axes = plt.subplots(1, 5, figsize=(20, 4.4))
    colors = ("#e76f51", "#2a9d8f")
    for ax, (title, shapes, frames) in zip(axes, panels):
        for i, pts in enumerate(shapes):
            c = np.vstack([pts, pts[:1]])
            ax.fill(c[:, 0], c[:, 1], color=colors[i % 2], alpha=0.25)
            ax.plot(c[:, 0], c[:, 1], color=colors[i % 2], lw=1.2)
        for f in frames:
            q = np.vstack([f, f[:1]])
            ax.plot(q[:, 0], q[:, 1], "k--", lw=0.7)
            ax.plot(f[:, 0], f[:, 1], "ko", ms=3)
        ax.set_title(title, fontsize=10)
    ax = axes[4]
    for pl, pts in patch_polygons(tess, 4, 4):
        c = np.vstack([pts, pts[:1]])
        ax.fill(c[:, 0], c[:, 1], color=colors[pl.kind], alpha=0.6, lw=0)
        ax.plot(c[:, 0], c[:, 1], color="k", lw=0.4)
    ax.set_title("closed 4x4 patch", fontsize=10)
    for ax in axes:
        ax.set_aspect("equal")
        ax.axis("off")
    fig.suptitle(summary_line("", result.report.to_dict()).strip(), fontsize=9)
    fig.tight_layout()
    with atomic_path(path, flag="--plot") as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    from ..core.errors import ExportError
    from ..core.records import OptimizeOptions
    from ..design.fabricable import limit_warnings
    from ..inputs import optimized, resolve
    from ..io import write

    for target, suffixes in ((args.output, (".json",)), (args.plot, (".png",))):
        if target is not None and not str(target).lower().endswith(suffixes):
            raise ExportError(f"{target}: expected a {' or '.join(suffixes)} file name")
    check_not_an_input(args, ("-o", args.output), ("--plot", args.plot))
    source = resolve(args.inputs, pick=args.pick)  # optimize resamples once, to --points
    options = OptimizeOptions(args.frame, args.rotation, args.points, args.prefer, args.merge, args.fit,
                              args.s2_anchor_shift, args.target_angle, args.min_anchor_angle, args.min_hinge_radius,
                              args.fit_keep_range)
    result = optimized(source, options)
    if args.target_angle is not None:
        rep = result.tessellation.metadata.get("repair", {})
        print(f"repair: {rep.get('status', '?')}, free angle {rep.get('free_angle_before_deg', float('nan')):.2f} -> "
              f"{rep.get('free_angle_after_deg', float('nan')):.2f} deg (target {args.target_angle:g})")
    for warning in limit_warnings(dict(result.report.minima or {}), options.limits):
        print(f"auxfab: warning: {warning}", file=sys.stderr)
    if args.plot:
        plot_stages(result, args.plot)
    if args.output:
        write(result.tessellation, args.output)
        print(f"wrote {args.output}")
    else:
        print(summary_line(" ".join(args.inputs), result.report.to_dict()))
    return 0

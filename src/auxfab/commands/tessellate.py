"""``auxfab tessellate``: silhouettes (SVG, PNG/JPG, glyph:CHAR@FONT, one-shape files) to a tessellation."""

from __future__ import annotations

import argparse

from .common import (
    FRAME_CHOICES,
    add_force_option,
    add_pick_option,
    bounded_int,
    check_not_an_input,
    output_path,
    point_count,
)

NAME = "tessellate"
HELP = "choose anchors (and B's rotation and scale) for one or two silhouettes; write a tessellation"


def add_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("inputs", nargs="+", metavar="SHAPE",
                   help="one or two silhouettes: .svg, .png/.jpg, glyph:CHAR@FONT, or a one-shape .json/.txt; or "
                        "one .svg of two figures")
    p.add_argument("-o", "--output", required=True, type=output_path, metavar="TESS.json",
                   help="the tessellation to write (auxfab.tessellation/1, input of auxfab optimize)")
    p.add_argument("--frame", choices=FRAME_CHOICES, default="auto", help="frame template family (default auto)")
    p.add_argument("--rotation", choices=("ccw", "cw", "auto"), default="ccw",
                   help="direction in which T1 turns (auto tries both; default ccw)")
    p.add_argument("--candidates", type=bounded_int(100), default=24, metavar="K",
                   help="how many of the best anchor placements go through the full optimize, ranked by the "
                        "silhouettes' IoU with their tiles (default 24, at most 10 of them)")
    p.add_argument("--partner", choices=("auto", "none"), default="auto",
                   help="for one shape: auto pairs it with the best figures of the partner library (see "
                        "auxfab library), none keeps T2 whatever the edge swap leaves (default auto)")
    p.add_argument("--points", type=point_count, default=None, metavar="N",
                   help="points per output shape (default 160)")
    add_pick_option(p)
    add_force_option(p)
    p.add_argument("--merge", choices=("scalar", "edge"), default="scalar",
                   help="the lambda merge of the full optimize: the paper's single lambda (default), or edge, a "
                        "lambda per edge of T1")


def _check_output_folder(output: str) -> None:
    """Refuse an output whose folder is a file or not writable, creating nothing (the write checks again)."""
    import os
    from pathlib import Path

    from ..core.errors import ExportError

    folder = Path(os.path.abspath(output)).parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise ExportError(f"output folder {str(folder)!r} is a file; give a folder path with -o")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ExportError(f"output folder {str(folder)!r} is not writable; choose another with -o or fix its "
                          "permissions")


def run(args: argparse.Namespace) -> int:
    from ..core.errors import InputFormatError
    from ..core.records import SearchOptions
    from ..inputs import tessellate
    from ..io import write

    if len(args.inputs) > 2:
        raise InputFormatError(f"give one or two shapes to tessellate, not {len(args.inputs)}")
    check_not_an_input(args, ("-o", args.output))
    _check_output_folder(args.output)  # before the search, which takes seconds
    options = SearchOptions(points=args.points, frame=args.frame, rotation=args.rotation,
                            candidates=args.candidates, partner=args.partner, merge=args.merge)
    tess = tessellate(args.inputs, options, pick=args.pick).tessellation
    info = dict(tess.metadata["tessellate"])
    # the file holds what was chosen, not how long it took: the same inputs write the same bytes
    write(tess, args.output, report={"tessellate": {k: v for k, v in info.items() if k != "seconds"}})
    anchors = "  ".join(f"{n}: {a}" for n, a in zip(("S1", "S2"), info["anchors"]))
    e_sim = "n/a (optimize unavailable)" if info["e_sim"] is None else f"{info['e_sim']:.3f}"
    print(f"anchors {anchors}")
    if info.get("partner"):
        print(f"partner {info['partner']} (from the partner library)")
    iou = "" if not info.get("iou") else "  IoU " + " ".join(f"{x:.3f}" for x in info["iou"])
    print(f"E_sim {e_sim}{iou}  rotation {info['rotation']}  time {info['seconds']['total']:.2f} s  -> {args.output}")
    return 0

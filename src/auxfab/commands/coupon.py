"""``auxfab coupon``: a calibration plate with one snap-ring hinge pair per value."""

from __future__ import annotations

import argparse

from ..core.records import FabricationSpec
from .common import finite_float, output_path

NAME = "coupon"
HELP = "write a test plate of snap-ring hinge pairs, one per value of a joint key, to calibrate a printer"
DESCRIPTION = (
    "Build one hinge pair (a T1 and a T2 part on one hinge) per value of --vary, with the panel's joint builder "
    "and checks, debossed with its value, and write them on one plate: coupon.stl, coupon.3mf, coupon.png and "
    "manifest.json. Print it, try each pair, and use the value that snaps and turns best for the panel. "
    "--vary takes the syntax of auxfab sweep: KEY=V1,V2,... or KEY=START:STOP:STEP."
)


def add_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("--joint", default="snap-ring", metavar="NAME|PATH",
                   help="snap-ring joint preset, or a preset .toml file (default snap-ring)")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=VALUES",
                   help="a preset key and its values, e.g. clearance_mm=0.3,0.35,0.4 (repeatable: their grid)")
    p.add_argument("--height", type=finite_float, default=None, metavar="MM",
                   help=f"unit thickness in mm (default {FabricationSpec.height_mm:g})")
    p.add_argument("-o", "--output", default=None, type=output_path, metavar="DIR",
                   help="output folder (default outputs/coupon-<joint>/)")


def run(args: argparse.Namespace) -> int:
    from ..fab.coupon import build_coupon
    from ..fab.joints import load_preset
    from ..pipeline import write_coupon
    from ..sweep.grid import parse_vary

    varies = [parse_vary(v) for v in args.vary]
    spec = FabricationSpec() if args.height is None else FabricationSpec(height_mm=args.height)
    coupon = build_coupon(load_preset(args.joint), varies, spec)
    folder, files = write_coupon(coupon, args.output)
    print(f"{folder}/  ({len(coupon.pairs)} hinge pair(s): {', '.join(q.label for q in coupon.pairs)})")
    for name in files:
        print(f"  {name}")
    return 0

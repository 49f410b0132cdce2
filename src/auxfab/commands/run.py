"""``auxfab run``: from a tessellation to files you can print or cut."""

from __future__ import annotations

import argparse

from ..core.records import FabricationSpec
from .common import (
    add_frame_options,
    add_merge_fit_options,
    add_pick_option,
    finite_float,
    grid_size,
    output_path,
    plain_number,
)

NAME = "run"
HELP = "optimize, check deployment, build the joints and write STL/3MF/DXF/SVG/PNG (the whole pipeline)"
DESCRIPTION = (
    "Chain optimize -> deploy check (with repair) -> fabricate -> export and write the output folder "
    "(manifest.json, parts/*.stl, plate*.stl/.3mf/.png, assembly.3mf, layout.dxf/.svg, deployed.png). "
    "With no INPUT the built-in example is used."
)


def _size(text: str) -> tuple[float, float]:
    parts = str(text).lower().split("x")
    if len(parts) != 2 or not all(plain_number(x) for x in parts):
        raise argparse.ArgumentTypeError(f"{text!r} is not of the form WxH in mm, e.g. 256x256")
    w, h = (float(x) for x in parts)
    return w, h


def _jobs(text: str) -> int | str:
    if text == "auto":
        return text
    n = int(text) if plain_number(text, integer=True) else 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of at least 1, or auto")
    return n


def add_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("inputs", nargs="*", metavar="INPUT",
                   help="a tessellation (.json, .txt, example:), or one or two shapes/silhouettes "
                        "(default: example:)")
    p.add_argument("--joint", default="snap-ring", metavar="NAME|PATH",
                   help="joint preset: snap-ring, bridge-pla, bridge-leather, or a preset .toml file "
                        "(default snap-ring)")
    p.add_argument("--grid", type=grid_size, default=(4, 4), metavar="RxC", help="patch rows x columns (default 4x4)")
    p.add_argument("--cell", type=finite_float, default=None, metavar="MM",
                   help=f"length of the frame vector u in mm (default {FabricationSpec.cell_mm:g})")
    p.add_argument("--height", type=finite_float, default=None, metavar="MM",
                   help=f"unit thickness in mm (default {FabricationSpec.height_mm:g}; a cut preset uses its "
                        f"material's)")
    p.add_argument("--angle", type=finite_float, default=None, metavar="DEG",
                   help="assembly / fabrication angle per tile (default: middle of the joint's range "
                        "within the auxetic range, else of the joint's range)")
    p.add_argument("--kerf", type=finite_float, default=None, metavar="MM",
                   help="laser kerf: the DXF/SVG cut moves out by kerf/2 (default: the preset's, else 0; 0 switches "
                        "a preset's kerf off)")
    bed = "x".join(f"{b:g}" for b in FabricationSpec.bed_mm)
    p.add_argument("--bed", type=_size, default=None, metavar="WxH", help=f"print bed in mm (default {bed})")
    p.add_argument("--sheet", type=_size, default=None, metavar="WxH",
                   help="laser bed in mm: a cut sheet larger than it is refused (default: not checked)")
    p.add_argument("--labels", choices=("engrave", "off"), default=None,
                   help="tile labels on the drawing's LABEL layer (default: off for one-piece bridged sheets, "
                        "engrave for separate parts)")
    p.add_argument("--step", action="store_true", help="also write assembly.step (build123d; slower)")
    p.add_argument("-o", "--output", default=None, type=output_path, metavar="DIR",
                   help="output folder (default outputs/<input>-<joint>/)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--jobs", type=_jobs, default="auto", metavar="N|auto",
                   help="processes that build the distinct snap-ring parts (default auto: the CPUs auxfab may "
                        "use from 4 on, else 1; the files are the same for any number)")
    add_frame_options(p)
    p.add_argument("--prefer", choices=("regular", "auxetic"), default="regular",
                   help="with --frame auto: the most regular frame family (default), or the one whose lattice "
                        "stays auxetic longest")
    add_merge_fit_options(p)
    add_pick_option(p)


def run(args: argparse.Namespace) -> int:
    from ..pipeline import RunConfig
    from ..pipeline import run as run_pipeline

    given = {"cell_mm": args.cell, "height_mm": args.height, "bed_mm": args.bed}
    config = RunConfig.of(
        inputs=tuple(args.inputs) or ("example:",),
        pick=args.pick,
        joint=args.joint,
        grid=tuple(args.grid),
        angle_deg=args.angle,
        kerf_mm=args.kerf,
        sheet_mm=args.sheet,
        labels=args.labels,
        **{k: v for k, v in given.items() if v is not None},  # the defaults are FabricationSpec's
        cell_search=args.cell is None,  # a cell the user gave is built as given, or refused naming one that holds
        step=args.step,
        output=args.output,
        frame=args.frame,
        rotation=args.rotation,
        points=args.points if args.points is not None else 100,
        prefer=args.prefer,
        merge=args.merge,
        fit=args.fit,
        min_anchor_angle=args.min_anchor_angle,
        min_hinge_radius=args.min_hinge_radius,
        fit_keep_range=args.fit_keep_range,
        progress=not args.quiet,
        jobs=args.jobs,
    )
    result = run_pipeline(config)
    m = result.manifest
    lo_hi = m.get("angle_range_deg")
    rng = f", range {lo_hi[0]:.1f}-{lo_hi[1]:.1f} deg" if isinstance(lo_hi, list) and len(lo_hi) == 2 else ""
    aux = m["deploy"].get("auxetic_range_deg")
    rng += f", auxetic {aux['start_deg']:.1f}-{aux['end_deg']:.1f} deg" if aux else ", never auxetic"
    print(f"{result.output}/  ({m['joint'].get('kind', args.joint)}, {m['grid'][0]}x{m['grid'][1]}, "
          f"angle {m['assembly_angle_deg']:.1f} deg{rng})")
    for path in result.files:
        print(f"  {path.relative_to(result.output)}")
    c = m["checks"]
    print("checks: " + ", ".join(f"{k}={v}" for k, v in c.items()))
    return 0

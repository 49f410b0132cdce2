"""``auxfab sweep``: joint parameter sweeps over the full run pipeline."""

from __future__ import annotations

import argparse

from .common import grid_size, output_path, positive_int

NAME = "sweep"
HELP = "run the pipeline over a grid of joint parameters; results.csv/json and plots"
DESCRIPTION = (
    "Run `auxfab run` for every point of the cartesian grid of --vary keys (preset keys or cell_mm, "
    "height_mm, angle_deg, kerf_mm). A rerun skips the points already done. Results go to "
    "DIR/results.csv, DIR/results.json and DIR/plot_<key>.png, one folder per point. Exit code 1 when "
    "some points failed (their status says why), 2 when the sweep is refused before it runs."
)


def add_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("inputs", nargs="*", metavar="INPUT", help="tessellation or silhouettes (default: example:)")
    p.add_argument("--joint", default="snap-ring", help="joint preset name or TOML path (default snap-ring)")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=VALUES", required=True,
                   help="KEY=V1,V2,... or KEY=START:STOP:STEP (repeatable)")
    p.add_argument("--grid", type=grid_size, default=(4, 4), metavar="RxC", help="patch rows x columns (default 4x4)")
    p.add_argument("-o", "--out", default=None, type=output_path, metavar="DIR",
                   help="output folder (default outputs/sweep-<input>-<joint>)")
    p.add_argument("--workers", type=positive_int, default=None, help="local worker processes (default: cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="submit to a dask.distributed scheduler")
    p.add_argument("--yes", action="store_true", help="allow more than 10,000 points")
    p.add_argument("--no-cache", dest="cache", action="store_false",
                   help="optimize and check the input at every point instead of once (DIR/.cache)")


def run(args: argparse.Namespace) -> int:
    import sys
    from pathlib import Path

    from ..io import input_label
    from ..pipeline import joint_label
    from ..sweep import SweepExecution, parse_vary, sweep

    varies = [parse_vary(v) for v in args.vary]
    inputs = tuple(args.inputs) or ("example:",)
    out = args.out or str(Path("outputs") / f"sweep-{input_label(list(inputs))}-{joint_label(args.joint)}")
    rows = sweep(inputs, args.joint, varies, out, grid_size=tuple(args.grid),
                 execution=SweepExecution(workers=args.workers, scheduler=args.scheduler, yes=args.yes,
                                          cache=args.cache))
    ok = sum(r["status"] == "ok" for r in rows)
    failed = len(rows) - ok
    hits = sum(r.get("cache") == "hit" for r in rows)
    reused = f" ({hits} reused the cached optimize and deploy check)" if args.cache else ""
    print(f"{len(rows)} points, {ok} ok, {failed} failed{reused}; results in {Path(out) / 'results.csv'}")
    if failed:  # exit 1, not 2: the sweep ran; its failed points are recorded, not refused
        print(f"auxfab: {failed} of {len(rows)} sweep points failed; the status column of "
              f"{Path(out) / 'results.csv'} says why", file=sys.stderr)
        return 1
    return 0

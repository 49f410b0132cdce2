"""Sweep throughput: points per minute with 1 and 2 local workers (and Dask with --dask).

Each configuration runs with the stage cache (``DIR/.cache``: optimize, repair
and the deploy check once per sweep) and, with ``--compare``, without it
(``cache=False``, what every point did before), back to back, so that a
machine loaded by other work loads both alike.

Usage: python benchmarks/bench_sweep.py [--grid 4x4] [--points 4] [--dask] [--compare]
       [--input example: | --input "glyph:♞" --input "glyph:✈"]
"""

from __future__ import annotations

import argparse
import tempfile
import time

from auxfab.sweep import SweepExecution, sweep


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grid", default="4x4")
    ap.add_argument("--points", type=int, default=4)
    ap.add_argument("--dask", action="store_true")
    ap.add_argument("--compare", action="store_true", help="also run each configuration without the cache")
    ap.add_argument("--input", action="append", default=None, help="input spec (repeatable; default example:)")
    args = ap.parse_args()
    inputs = args.input or ["example:"]
    rows, cols = (int(x) for x in args.grid.split("x"))
    values = [round(0.3 + 0.02 * i, 3) for i in range(args.points)]
    vary = [("clearance_mm", values)]
    runs = [("local", 1), ("local", 2)] + ([("dask", 2)] if args.dask else [])
    print(f"sweep of {args.points} snap-ring points on {args.grid} ({' '.join(inputs)})")
    for kind, workers in runs:
        for cache in ((False, True) if args.compare else (True,)):
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                if kind == "dask":
                    from distributed import LocalCluster

                    with LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None) as cluster:
                        out = sweep(inputs, "snap-ring", vary, tmp, grid_size=(rows, cols),
                                    execution=SweepExecution(scheduler=cluster.scheduler_address, progress=False,
                                                             cache=cache))
                else:
                    out = sweep(inputs, "snap-ring", vary, tmp, grid_size=(rows, cols),
                                execution=SweepExecution(workers=workers, progress=False, cache=cache))
                dt = time.perf_counter() - t0
            ok = sum(r["status"] == "ok" for r in out)
            hits = sum(r.get("cache") == "hit" for r in out)
            label = f"cache {'on ' if cache else 'off'} ({hits} hits)"
            print(f"  {kind:5} workers={workers} {label}: {dt:6.1f} s, {ok}/{len(out)} ok, "
                  f"{60 * len(out) / dt:5.2f} points/min", flush=True)


if __name__ == "__main__":
    main()

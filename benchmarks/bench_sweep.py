"""Sweep throughput: points per minute with 1 and 2 local workers (and Dask with --dask).

Usage: python benchmarks/bench_sweep.py [--grid 4x4] [--points 4] [--dask]
"""

from __future__ import annotations

import argparse
import tempfile
import time

from auxfab.sweep import sweep


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--grid", default="4x4")
    ap.add_argument("--points", type=int, default=4)
    ap.add_argument("--dask", action="store_true")
    args = ap.parse_args()
    rows, cols = (int(x) for x in args.grid.split("x"))
    values = [round(0.3 + 0.02 * i, 3) for i in range(args.points)]
    vary = [("clearance_mm", values)]
    runs = [("local", 1), ("local", 2)] + ([("dask", 2)] if args.dask else [])
    print(f"sweep of {args.points} snap-ring points on {args.grid} (example:)")
    for kind, workers in runs:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            if kind == "dask":
                from distributed import LocalCluster

                with LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None) as cluster:
                    out = sweep(["example:"], "snap-ring", vary, tmp, grid_size=(rows, cols),
                                scheduler=cluster.scheduler_address, progress=False)
            else:
                out = sweep(["example:"], "snap-ring", vary, tmp, grid_size=(rows, cols), workers=workers,
                            progress=False)
            dt = time.perf_counter() - t0
        ok = sum(r["status"] == "ok" for r in out)
        print(f"  {kind:5} workers={workers}: {dt:6.1f} s, {ok}/{len(out)} ok, {60 * len(out) / dt:5.2f} points/min")


if __name__ == "__main__":
    main()

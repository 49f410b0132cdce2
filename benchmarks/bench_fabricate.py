"""Benchmark: fabricate with the snap-ring preset on 4x4, 6x6 and 8x8 patches.

Prints wall time, CPU time, peak Python allocations (tracemalloc) and the
process's peak resident memory (resource) per grid, with the free range and
interference figures.  Run: ``python benchmarks/bench_fabricate.py``.
"""

from __future__ import annotations

import resource
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from auxfab.fab.fabrication import fabricate  # noqa: E402
from conftest import exact  # noqa: E402


def main(grids=((4, 4), (6, 6), (8, 8)), joint: str = "snap-ring") -> None:
    tess = exact((1.0, 0.0), (0.0, 1.0))
    fabricate(tess, joint=joint, grid=(2, 2))  # warm up imports
    print(f"{'grid':>5} {'parts':>5} {'wall s':>7} {'cpu s':>7} {'s/part':>7} {'py peak MB':>10} {'rss MB':>7}"
          f" {'range deg':>14} {'max mm3':>9} {'samples':>7}")
    for grid in grids:
        tracemalloc.start()
        t0, c0 = time.perf_counter(), time.process_time()
        fab = fabricate(tess, joint=joint, grid=grid)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        n = len(fab.parts)
        chk = fab.info.get("checks", {})
        rng = fab.info.get("angle_range_deg", [np.nan, np.nan])
        print(f"{grid[0]}x{grid[1]:<3} {n:5d} {wall:7.2f} {cpu:7.2f} {wall / n:7.3f} {peak / 2**20:10.1f} {rss:7.0f}"
              f" [{rng[0]:5.2f},{rng[1]:6.2f}] {chk.get('max_interference_mm3') or 0:9.2g}"
              f" {chk.get('interference_samples', 0):7d}")


if __name__ == "__main__":
    main()

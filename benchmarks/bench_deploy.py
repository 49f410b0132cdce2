"""Benchmark: max collision-free angle of R x C patches at N = 100 points per tile.

Prints the time of :func:`auxfab.mechanism.kinematics.max_free_angle` (sweep at 0.5
degrees, bisection to 0.05 degrees over [0, 45]) for 4x4, 8x8 and 16x16
patches, for a tessellation that collides (non-adjacent bumps) and one that
deploys freely (the full sweep), the number of patch checks and the cost per
tile-check, plus the time of one repair to 30 degrees.

Run: ``python benchmarks/bench_deploy.py``.  Target: 4x4 in <= 1 s.
"""

from __future__ import annotations

import time

import numpy as np

from auxfab.core.examples import edge_curve
from auxfab.core.geometry import resample_polyline
from auxfab.core.model import Shape
from auxfab.core.tiling import dual_tessellation
from auxfab.design.repair import repair
from auxfab.mechanism.kinematics import max_free_angle


def design(bumps: dict, per_edge: int = 25):
    c = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    edges = [resample_polyline(edge_curve(c[k], c[(k + 1) % 4], bumps.get(k, [])), per_edge + 1) for k in range(4)]
    return dual_tessellation(Shape.from_edges(edges, "T1"))


def best_of(fn, repeat=3):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    cases = {
        "non-adjacent bumps": design({1: [(-0.25, 0.9, 0.05)], 3: [(0.25, 0.9, 0.05)]}),
        "wavy, free to 45": design({k: [(0.05 * (-1) ** k, 0.5, 0.15)] for k in range(4)}),
    }
    print(f"{'case':<20} {'patch':>6} {'N':>4} {'free deg':>9} {'checks':>7} {'time s':>8} {'x 4x4':>6} "
          f"{'us/tile-check':>14}")
    for name, tess in cases.items():
        base = None
        for n in (4, 8, 16):
            dt, res = best_of(lambda tess=tess, n=n: max_free_angle(tess, n, n, 45.0), repeat=3 if n < 16 else 1)
            base = base or dt
            per = dt / (res.evaluations * n * n) * 1e6
            print(f"{name:<20} {n:>2}x{n:<3} {tess.t1.n:>4} {res.angle_deg:9.3f} {res.evaluations:7d} {dt:8.3f} "
                  f"{dt / base:6.1f} {per:14.1f}")
    tess = cases["non-adjacent bumps"]
    dt, (out, rep) = best_of(lambda: repair(tess, 30.0), repeat=1)
    print(f"repair to 30 deg (4x4, N=100): {dt:.2f} s, status {rep.status}, "
          f"{rep.free_angle_before_deg:.2f} -> {rep.free_angle_after_deg:.2f} deg, "
          f"IoU T1 {rep.iou['T1']:.4f} T2 {rep.iou['T2']:.4f}, iterations {rep.iterations}")


if __name__ == "__main__":
    main()

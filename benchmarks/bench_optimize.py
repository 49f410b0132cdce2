"""Time of ``auxfab.design.optimization.optimize`` per tessellation at N = 100, 200, 400 points.

Runs the built-in example (both rotation directions) and the imperfect
tessellations of ``tests/design/test_optimization.py`` (irregular frames, mismatched
edges, hooks, every family), ``--repeat`` times each, and prints the median
time per N, the per-stage medians, and the IoU, λ and iteration figures.
The target is a median of at most 0.5 s at N = 100 (the paper reports
13-20 s on an i7-11700F).

    python benchmarks/bench_optimize.py [--points 100 200 400] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np


def _inputs():
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    import test_optimization  # the generated imperfect tessellations

    from auxfab.io import read

    ex = read("example:")
    yield "example-ccw", ex, "auto"
    yield "example-cw", ex.replace(rotation="cw"), "auto"
    yield from test_optimization.CASES


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, nargs="+", default=[100, 200, 400])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    from auxfab.core.records import OptimizeOptions
    from auxfab.design.metric import cdd, opposite
    from auxfab.design.optimization import optimize_stages
    from auxfab.design.similarity import anchored_iou

    cases = list(_inputs())
    optimize_stages(cases[0][1], OptimizeOptions(points=60))  # imports and caches out of the timings
    print(f"{len(cases)} tessellations, {args.repeat} runs each")
    print(f"{'N':>5} {'median s':>9} {'worst s':>8} {'frame':>7} {'merge':>7} {'contour':>8} "
          f"{'IoU med':>8} {'IoU min':>8} {'lambda':>12} {'iter':>9} {'CDD after':>10}")
    for n in args.points:
        times, stages, ious, lams, iters, cdds = [], {"frame": [], "merge": [], "contour": []}, [], [], [], []
        for _, tess, frame in cases:
            runs = []
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                res = optimize_stages(tess, OptimizeOptions(frame=frame, points=n))
                runs.append(time.perf_counter() - t0)
            times.append(statistics.median(runs))
            rep = res.report.to_dict()
            for k in stages:
                stages[k].append(rep["seconds"][k])
            out = res.tessellation
            for src, dst in ((res.s1, out.t1), (res.s2, out.t2)):
                ious.append(anchored_iou(src.points, dst.points, src.anchors[0], dst.anchors[0]))
            lams.append(rep["lambda"])
            iters.append(rep["iterations"])
            cdds.append(max(cdd(out.t1, out.rotation), cdd(out.t2, opposite(out.rotation))))
        print(f"{n:>5} {statistics.median(times):9.3f} {max(times):8.3f} "
              f"{statistics.median(stages['frame']):7.3f} {statistics.median(stages['merge']):7.3f} "
              f"{statistics.median(stages['contour']):8.3f} {np.median(ious):8.3f} {min(ious):8.3f} "
              f"{min(lams):5.2f}..{max(lams):4.2f} {min(iters):>3}..{max(iters):<4} {max(cdds):10.1g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

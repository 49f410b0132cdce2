"""DepDis throughput, and ``auxfab metric`` on long contours.

Run: ``python benchmarks/bench_metric.py [--batch 10000] [--points 100] [--repeat 5] [--sizes 100,1000,10000]``

1. Throughput: shapes per second on one core (target >= 5,000 for N = 100).
   Random valid shapes (star-shaped, so simple) with wavy and noisy outlines,
   so that many points are obstructed and CDD has real work to do; random
   anchors. Prints the best of ``--repeat`` runs for the vectorized
   ``depdis_batch`` and its FDD and CDD parts, and the per-shape path.
2. Long contours: ``auxfab metric --rotation auto`` in a fresh process on the
   built-in example resampled to each of ``--sizes`` points, and on a zigzag
   pair (a third of one edge obstructed by the rest: many obstructed pairs). Prints
   the wall time and the peak RSS of the process (targets at 10,000 points:
   <= 5 s and <= 500 MB) and the DepDis, which should not depend on N.
"""

from __future__ import annotations

import os

# one core: set before numpy is imported
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from auxfab.core.model import Shape  # noqa: E402
from auxfab.design.metric import cdd_edges_batch, depdis_batch, fdd_batch, shape_metric  # noqa: E402


def random_shapes(batch: int, n: int, seed: int = 0, noise: float = 0.04) -> tuple[np.ndarray, np.ndarray]:
    """``(B, n, 2)`` contours and ``(B, 4)`` anchors of random valid shapes."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    r = np.ones((batch, n))
    for k in range(2, 7):
        r += rng.uniform(0, 0.25 / k, (batch, 1)) * np.sin(k * t + rng.uniform(0, 2 * np.pi, (batch, 1)))
    r += rng.uniform(0, noise, (batch, 1)) * rng.standard_normal((batch, n))  # jagged: obstructions
    r = np.maximum(r, 0.2)
    pts = np.stack([r * np.cos(t), r * np.sin(t)], axis=-1) * rng.uniform(1, 100, (batch, 1, 1))
    start = rng.integers(0, n, batch)
    gaps = rng.multinomial(n - 4 * 8, [0.25] * 4, batch) + 8  # at least 8 points per edge
    anchors = (start[:, None] + np.concatenate([np.zeros((batch, 1), int), np.cumsum(gaps, 1)[:, :3]], 1)) % n
    return pts, anchors


def best_time(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def run(pts: np.ndarray, anc: np.ndarray, label: str, repeat: int, check: int) -> float:
    """Validate, cross-check and time one set of shapes; print its figures; return shapes/s."""
    # the inputs are valid CCW shapes, and the batch agrees with the per-shape path
    shapes = [Shape(p, tuple(a), f"s{i}") for i, (p, a) in enumerate(zip(pts[:check], anc[:check].tolist()))]
    assert all(s.anchors == tuple(a) for s, a in zip(shapes, anc[:check].tolist())), "inputs must be CCW"
    single = np.array([shape_metric(s, "ccw").depdis for s in shapes])
    assert np.allclose(depdis_batch(pts[:check], anc[:check], "ccw"), single, rtol=1e-12, atol=1e-15)

    ap = np.take_along_axis(pts, anc[..., None], axis=1)
    t_all = best_time(lambda: depdis_batch(pts, anc, "ccw"), repeat)
    t_fdd = best_time(lambda: fdd_batch(ap), repeat)
    t_cdd = best_time(lambda: cdd_edges_batch(pts, anc, "ccw"), repeat)
    t_one = best_time(lambda: [shape_metric(s, "ccw") for s in shapes], 1) / len(shapes)
    obstructed = cdd_edges_batch(pts, anc, "ccw").sum(1) > 0
    b = len(pts)
    print(f"{label}: {b} shapes, N = {pts.shape[1]}, {obstructed.mean() * 100:.0f} % with CDD > 0")
    print(f"  depdis_batch (FDD + CDD)      {b / t_all:10.0f} shapes/s   ({t_all * 1e3:.1f} ms per batch)")
    print(f"    fdd_batch, 4 families       {b / t_fdd:10.0f} shapes/s")
    print(f"    cdd_edges_batch             {b / t_cdd:10.0f} shapes/s")
    print(f"  shape_metric, one at a time   {1 / t_one:10.0f} shapes/s")
    return b / t_all


# the child runs the command in-process and reports its own wall time and peak RSS
_CHILD = """
import json, sys, time, io, contextlib
t0 = time.perf_counter()
from auxfab.cli import main
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    code = main(sys.argv[1:])
doc = json.loads(buf.getvalue())
# VmHWM is this program's own peak: ru_maxrss would keep the parent's size from before exec
with open("/proc/self/status") as f:
    peak_kb = next(int(x.split()[1]) for x in f if x.startswith("VmHWM:"))
print(json.dumps({"code": code, "seconds": time.perf_counter() - t0, "depdis": doc["results"][0]["depdis"],
                  "max_rss_mb": peak_kb / 1024}))
"""


def measure_cli(path: Path) -> dict:
    """Wall time (import included), peak RSS and DepDis of ``auxfab metric PATH --rotation auto``."""
    p = subprocess.run([sys.executable, "-c", _CHILD, "metric", str(path), "--rotation", "auto", "--json"],
                       capture_output=True, text=True, check=True)
    return json.loads(p.stdout)


def zigzag_pair(n: int):
    """A dual pair whose T1 bottom edge is a Z that walks back towards its hinge (tests/design/test_metric.py).

    About a third of that edge is obstructed by the rest, from either end: many
    obstructed pairs, and the same curve at every ``n``.
    """
    from auxfab.core.model import Shape
    from auxfab.core.tiling import dual_tessellation

    k = n // 4
    t = np.arange(k) / k
    s = np.sin(2 * np.pi * t)
    edges = [np.column_stack([t + 0.3 * s, 0.12 * s]), np.column_stack([1 + 0.08 * np.sin(np.pi * t), t]),
             np.column_stack([1 - t, 1 + 0.05 * s]), np.column_stack([np.zeros(k), 1 - t])]
    return dual_tessellation(Shape(np.vstack(edges), (0, k, 2 * k, 3 * k), "zigzag"))


def run_sizes(sizes: list[int]) -> None:
    """Print time and memory of ``auxfab metric`` at each contour size."""
    from auxfab import io
    from auxfab.core.examples import example
    from auxfab.core.model import resample

    ex = example()
    print("auxfab metric --rotation auto, fresh process (imports included)")
    print(f"  {'pair':<8} {'N':>6} {'seconds':>8} {'peak RSS':>9} {'DepDis':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for label, make in (("example", lambda n: ex.replace(t1=resample(ex.t1, n), t2=resample(ex.t2, n))),
                            ("zigzag", zigzag_pair)):
            for n in sizes:
                path = io.write(make(n), Path(tmp) / f"{label}{n}.json")
                r = measure_cli(path)
                print(f"  {label:<8} {n:>6} {r['seconds']:8.2f} {r['max_rss_mb']:6.0f} MB {r['depdis']:9.4f}")
    print("target at 10,000 points: <= 5 s and <= 500 MB")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=10_000)
    ap.add_argument("--points", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--check", type=int, default=200, help="shapes validated and cross-checked one by one")
    ap.add_argument("--sizes", default="100,1000,10000", help="contour sizes of the auxfab metric runs ('' skips)")
    args = ap.parse_args()
    print(f"DepDis benchmark, one thread, best of {args.repeat}")
    rates = [run(*random_shapes(args.batch, args.points, 0, noise), label, args.repeat, args.check)
             for noise, label in ((0.04, "wavy, some jagged"), (0.15, "jagged (worst case)"))]
    target = 5000
    print(f"target >= {target} shapes/s: {'met' if min(rates) >= target else 'NOT met'} (slowest {min(rates):.0f})")
    if args.sizes:
        run_sizes([int(x) for x in args.sizes.split(",")])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Benchmark of ``auxfab run`` with the snap-ring preset on 4x4, 6x6 and 8x8 patches.

Each size runs in a fresh child process (``python -m auxfab run``), so the
figures include imports and every stage.  Wall time is measured around the
child; peak memory is the child's ``ru_maxrss`` from ``resource.getrusage``.
Targets (issue 5): 6x6 in <= 30 s and <= 2 GB.

    /work/venv/bin/python benchmarks/bench_run.py [--joint snap-ring] [--grids 4x4,6x6,8x8] [--repeat 1]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path


def run_once(grid: str, joint: str, out: Path) -> tuple[float, float, dict]:
    """Wall seconds, peak MiB and the manifest's stage seconds of one child run."""
    cmd = [sys.executable, "-m", "auxfab", "run", "--joint", joint, "--grid", grid, "-o", str(out), "--quiet"]
    t = time.perf_counter()
    pid = os.posix_spawn(cmd[0], cmd, os.environ, file_actions=[(os.POSIX_SPAWN_OPEN, 1, os.devnull, os.O_WRONLY, 0)])
    _, status, usage = os.wait4(pid, 0)
    wall = time.perf_counter() - t
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"auxfab run --grid {grid} failed (exit {os.waitstatus_to_exitcode(status)})")
    manifest = json.loads((out / "manifest.json").read_text())
    return wall, usage.ru_maxrss / 1024.0, manifest


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--joint", default="snap-ring")
    ap.add_argument("--grids", default="4x4,6x6,8x8")
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args()
    print(f"auxfab run --joint {args.joint}: wall time and peak memory per child process")
    print(f"{'grid':>5} {'parts':>5} {'wall s':>8} {'s/part':>7} {'peak MiB':>9}  stages (s)")
    with tempfile.TemporaryDirectory() as tmp:
        for grid in args.grids.split(","):
            best = None
            for i in range(args.repeat):
                res = run_once(grid, args.joint, Path(tmp) / f"{grid}-{i}")
                best = res if best is None or res[0] < best[0] else best
            wall, mib, manifest = best
            r, c = manifest["grid"]
            stages = {k: v for k, v in manifest.get("seconds", {}).items() if k != "total"}
            print(f"{grid:>5} {r * c:>5} {wall:8.2f} {wall / (r * c):7.2f} {mib:9.0f}  "
                  + " ".join(f"{k}={v:.2f}" for k, v in stages.items()))
    print("targets: 6x6 <= 30 s and <= 2048 MiB")


if __name__ == "__main__":
    main()

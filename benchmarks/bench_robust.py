"""Robustness over freshly generated pairs (issue 26): how many give an exact result, a true error, a bug.

Usage::

    PYTHONPATH=src python benchmarks/bench_robust.py SEED N [--joints]

Runs ``N`` dihedral pairs of ``tests/generators.py`` (seeds ``SEED * 100000 + i``)
through :func:`auxfab.design.optimization.optimize` and sorts each outcome as the
acceptance tests do (``tests/test_acceptance.py``):

- ``exact``: CDD 0, FDD <= 1e-9, T2 the exact edge swap of T1, simple contours;
- ``input error``: an :class:`~auxfab.core.errors.AuxfabError` whose claim holds for the input;
- ``internal``: anything else (an :class:`~auxfab.core.errors.InternalError`, another
  exception, a false claim, an inexact result), each listed with its seed.

``--joints`` also runs every exact pair through :func:`auxfab.pipeline.run`
with each joint preset on a 3 x 3 grid (much slower); there an
``AuxfabError`` is counted as a refusal, its claim unchecked.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from auxfab.core.errors import AuxfabError  # noqa: E402
from auxfab.design.optimization import optimize  # noqa: E402
from generators import joint_presets, make_pair, pair_document  # noqa: E402
from test_acceptance import check_claim, check_exact  # noqa: E402


def classify(tess) -> tuple[str, str]:
    """``(outcome, detail)`` of one optimize call, as in the acceptance tests."""
    try:
        out = optimize(tess)
    except AuxfabError as exc:
        try:
            check_claim(exc, tess)
        except BaseException as bad:  # a false or unchecked claim (pytest.fail raises an outcome)
            return "internal", f"{type(exc).__name__}: {exc} -- {bad}"
        return "input error", f"{type(exc).__name__}: {exc}"
    except Exception as exc:
        return "internal", f"{type(exc).__name__}: {exc}"
    try:
        check_exact(out, tess.rotation)
    except AssertionError as exc:
        return "internal", f"inexact result: {exc}"
    return "exact", ""


def run_joints(tess, folder: Path, seed: int = 0) -> collections.Counter:
    """Outcomes of ``auxfab.pipeline.run`` of ``tess`` with every joint preset at 3 x 3."""
    from auxfab.pipeline import RunConfig, run

    src = folder / "pair.json"
    src.write_text(json.dumps(pair_document(tess)))
    counts: collections.Counter = collections.Counter()
    for joint in joint_presets():
        try:
            run(RunConfig.of(inputs=(str(src),), joint=joint, grid=(3, 3), output=str(folder / joint), progress=False))
            counts[f"{joint}: built"] += 1
        except AuxfabError as exc:
            counts[f"{joint}: refused"] += 1
            print(f"  {seed} {joint} refused: {exc}", file=sys.stderr, flush=True)
        except Exception as exc:
            counts[f"{joint}: internal"] += 1
            print(f"  {seed} {joint} INTERNAL: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
    return counts


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("seed", type=int)
    ap.add_argument("n", type=int)
    ap.add_argument("--joints", action="store_true", help="also fabricate each exact pair with every joint (3x3)")
    ap.add_argument("--part", default="1/1", metavar="K/M",
                    help="run only the pairs i with i %% M == K - 1 (to share N pairs among M processes)")
    args = ap.parse_args(argv)
    counts: collections.Counter = collections.Counter()
    joints: collections.Counter = collections.Counter()
    t0 = time.perf_counter()
    k, m = (int(x) for x in args.part.split("/"))
    for i in range(k - 1, args.n, m):
        seed = args.seed * 100_000 + i
        case = make_pair(seed)
        outcome, detail = classify(case.tessellation)
        counts[outcome] += 1
        if outcome != "exact":
            print(f"{outcome}: {case.label()}: {detail}", file=sys.stderr)
        print(f"{seed}: {outcome}", file=sys.stderr, flush=True)
        if args.joints and outcome == "exact":
            with tempfile.TemporaryDirectory() as tmp:
                joints += run_joints(case.tessellation, Path(tmp), seed)
    seconds = time.perf_counter() - t0
    part = "" if m == 1 else f", part {k}/{m}: {len(range(k - 1, args.n, m))} of them"
    print(f"pairs {args.n} (seeds {args.seed * 100_000}..{args.seed * 100_000 + args.n - 1}{part}) in {seconds:.0f} s: "
          f"exact {counts['exact']}, true input errors {counts['input error']}, internal {counts['internal']}")
    if args.joints:
        print("joints (3x3): " + ", ".join(f"{k} {v}" for k, v in sorted(joints.items())))
    internal = counts["internal"] + sum(v for k, v in joints.items() if k.endswith(": internal"))
    return 1 if internal else 0


if __name__ == "__main__":
    raise SystemExit(main())

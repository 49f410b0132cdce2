"""``auxfab metric``: deployability metric of tessellations, ranked by DepDis."""

from __future__ import annotations

import argparse

from .common import add_frame_options, finite_float

NAME = "metric"
HELP = "deployability metric (FDD, CDD, DepDis) of tessellations, best first"


def add_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="tessellation files (.json, .txt) or example:")
    add_frame_options(p)
    p.add_argument("--tolerance", type=finite_float, default=0.01,
                   help="frame_tolerance of the family choice (default 0.01)")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")


def _entry(spec, obj, args):
    from ..core.model import Shape
    from ..design.metric import evaluate, metric_by_rotation, pick_rotation, shape_metric

    if isinstance(obj, Shape):
        rots = ("ccw", "cw") if args.rotation == "auto" else (args.rotation or "ccw",)
        by = {r: shape_metric(obj, r, args.frame, args.tolerance) for r in rots}
        rot = pick_rotation({r: m.depdis for r, m in by.items()}) if len(rots) == 2 else rots[0]
        return {"input": spec, "rotation": rot, "depdis": by[rot].depdis, "shapes": [by[rot].to_dict()]}
    if args.rotation == "auto":  # as metric.choose_rotation, keeping the metric of the winner
        by_rot = metric_by_rotation(obj, args.frame, args.tolerance)
        rot = pick_rotation({r: m.depdis for r, m in by_rot.items()}, obj.rotation)
        return {"input": spec, **by_rot[rot].to_dict()}
    if args.rotation:
        obj = obj.replace(rotation=args.rotation)
    return {"input": spec, **evaluate(obj, args.frame, args.tolerance).to_dict()}


def _fit(text: str, width: int) -> str:
    """``text`` in at most ``width`` characters: a long path loses its start, not its file name.

    The cut is made at a folder separator when the tail holds one, so that the
    file name and the nearest folders stay whole.

    >>> _fit("/home/me/tests/data/golden_tessellation.txt", 28)
    '.../golden_tessellation.txt'
    >>> _fit("/home/me/tests/data/golden_cw_shape.txt", 28)
    '.../data/golden_cw_shape.txt'
    """
    if len(text) <= width:
        return text
    tail = text[len(text) - (width - 3):]
    cut = min((i for i in (tail.find("/"), tail.find("\\")) if i > 0), default=0)
    return "..." + tail[cut:]


def run(args: argparse.Namespace) -> int:
    import json

    from ..inputs import read

    results = [_entry(spec, read(spec, args.points), args) for spec in args.inputs]
    results.sort(key=lambda r: r["depdis"])  # stable: exact inputs (DepDis 0, metric.EXACT_TOL) keep their order
    if args.json:
        print(json.dumps({"results": results}, indent=1))
        return 0
    head = f"{'rank':>4}  {'input':<28} {'rot':<4} {'shape':<10} {'frame':<13} {'FDD':>8} {'CDD':>8} {'DepDis':>8}"
    print(head)
    print("-" * len(head))
    for i, r in enumerate(results, 1):
        for j, s in enumerate(r["shapes"]):
            first = j == 0
            print(f"{(str(i) if first else ''):>4}  {(_fit(r['input'], 28) if first else ''):<28} "
                  f"{(r['rotation'] if first else ''):<4} {s['name']:<10.10} {s['frame']:<13} "
                  f"{s['fdd_frame']:8.4f} {s['cdd']:8.4f} {s['depdis']:8.4f}")
        print(f"{'':>4}  {'':<28} {'':<4} {'DepDis of the tessellation':<33} {r['depdis']:17.4f}")
    return 0

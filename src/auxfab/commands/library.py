"""``auxfab library``: the figures of the partner library that single shapes are paired with."""

from __future__ import annotations

import argparse

NAME = "library"
HELP = "list the partner library: figures a single shape is paired with (tessellate --partner auto)"


def add_parser(p: argparse.ArgumentParser) -> None:
    p.add_argument("--kind", choices=("animal", "plant", "object"), default=None, help="only figures of this kind")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")


def run(args: argparse.Namespace) -> int:
    import json

    from ..design.tessellate.partners import LICENCE, library

    shapes = [p for p in library() if args.kind is None or p.kind == args.kind]
    if args.json:
        doc = {"licence": LICENCE, "shapes": [{"name": p.name, "kind": p.kind, "codepoint": p.codepoint,
                                               "font": p.font} for p in shapes]}
        print(json.dumps(doc, indent=1))
        return 0
    print(f"{'name':<24} {'kind':<7} {'glyph':<8} font")
    for p in shapes:
        print(f"{p.name:<24} {p.kind:<7} {p.codepoint:<8} {p.font}")
    print(f"{len(shapes)} figures; outlines under the {LICENCE}")
    return 0

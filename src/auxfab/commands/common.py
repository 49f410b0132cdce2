"""Argument helpers shared by the commands."""

from __future__ import annotations

import argparse

FRAME_CHOICES = ("auto", "square", "rectangle", "rhombus", "parallelogram")


def positive_int(text: str) -> int:
    from ..cli import ArgumentError

    try:
        v = int(text)
    except ValueError:
        raise ArgumentError(f"{text!r} is not an integer") from None
    if v < 1:
        raise ArgumentError(f"{text!r} must be a positive integer")
    return v


def finite_float(text: str) -> float:
    import math

    from ..cli import ArgumentError

    try:
        v = float(text)
    except ValueError:
        raise ArgumentError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise ArgumentError(f"{text!r} must be a finite number")
    return v


def add_frame_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rotation", choices=("ccw", "cw"), default=None,
                   help="direction in which T1 turns when deploying (default: the input's, else ccw)")
    p.add_argument("--frame", choices=FRAME_CHOICES, default="auto",
                   help="frame template family (default: auto, the most regular within tolerance)")
    p.add_argument("--points", type=positive_int, default=None, metavar="N",
                   help="resample every shape to N points first")

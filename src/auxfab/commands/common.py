"""Argument helpers shared by the commands.

The ``type=`` functions raise :class:`argparse.ArgumentTypeError`, so that
argparse names the flag: ``argument --points: '0' must be a positive integer``
(the CLI's parser turns that into one ``auxfab: error: ...`` line, exit 2).
"""

from __future__ import annotations

import argparse
import re

FRAME_CHOICES = ("auto", "square", "rectangle", "rhombus", "parallelogram")


#: A number as a person types it on the command line: ASCII digits, an optional sign, point and exponent.
#: Python's ``int``/``float`` also take full-width and other Unicode digits (``２``) and ``_`` separators
#: (``1_000``), which a typo or a pasted character would slip through silently.
_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?", re.ASCII)
_INTEGER = re.compile(r"[+-]?\d+", re.ASCII)


def plain_number(text: str, integer: bool = False) -> bool:
    """Whether ``text`` is a number written in ASCII digits (an integer with ``integer=True``).

    >>> plain_number("2.5e3"), plain_number("1_000"), plain_number("\uff12"), plain_number("2.0", integer=True)
    (True, False, False, False)
    """
    return (_INTEGER if integer else _NUMBER).fullmatch(text.strip()) is not None


def positive_int(text: str) -> int:
    """``type=`` for a count: an integer >= 1."""
    if not plain_number(text, integer=True):
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer; write it in the digits 0-9")
    v = int(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive integer")
    return v


def point_count(text: str) -> int:
    """``type=`` for ``--points``: an integer from 1 to :data:`auxfab.io.limits.MAX_POINTS`."""
    from ..io import limits

    v = positive_int(text)
    if v > limits.MAX_POINTS:
        raise argparse.ArgumentTypeError(f"{text!r} is too many; auxfab computes with at most {limits.MAX_POINTS} "
                                         "points per contour")
    return v


def bounded_int(high: int):
    """``type=`` for a count from 1 to ``high``."""
    def parse(text: str) -> int:
        v = positive_int(text)
        if v > high:
            raise argparse.ArgumentTypeError(f"{text!r} is too many; at most {high}")
        return v

    return parse


def finite_float(text: str) -> float:
    """``type=`` for a number that is not NaN or infinite."""
    import math

    if text.strip().lower().lstrip("+-") in ("nan", "inf", "infinity"):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number")
    if not plain_number(text):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number; write it in the digits 0-9, e.g. 2.5")
    v = float(text)
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number")
    return v


def grid_size(text: str) -> tuple[int, int]:
    """``type=`` for a patch size ``RxC`` (see :func:`auxfab.core.tiling.parse_grid`)."""
    from ..core.errors import AuxfabError
    from ..core.tiling import parse_grid

    try:
        return parse_grid(text)
    except AuxfabError as exc:  # a ValueError subclass: argparse would say only "invalid grid_size value"
        raise argparse.ArgumentTypeError(str(exc)) from None


def output_path(text: str) -> str:
    """``type=`` for an output path: not empty, and UTF-8 (every writer and every message can name it).

    A byte that is not UTF-8 reaches Python as a lone surrogate (PEP 383); it is
    refused here rather than deep inside a writer.
    """
    import os

    if not text:
        raise argparse.ArgumentTypeError("the output path is empty; give a file or folder name")
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        shown = os.fsencode(text).decode("ascii", "backslashreplace")
        raise argparse.ArgumentTypeError(f"output path '{shown}' is not valid UTF-8; give a name of UTF-8 "
                                         f"characters") from None
    return text


def figure_numbers(text: str) -> tuple[int, ...]:
    """``--pick 1,3``: one or two figure numbers (from 1, in document order).

    >>> figure_numbers("1,3")
    (1, 3)
    """
    try:
        numbers = tuple(int(x) for x in str(text).split(","))
    except ValueError:
        numbers = ()
    if not 1 <= len(numbers) <= 2 or min(numbers) < 1 or len(set(numbers)) != len(numbers):
        raise argparse.ArgumentTypeError(f"{text!r} is not one or two different figure numbers from 1, e.g. 1,3")
    return numbers


def add_pick_option(p: argparse.ArgumentParser) -> None:
    """``--pick``, for the commands that read outlines from an SVG."""
    p.add_argument("--pick", type=figure_numbers, default=None, metavar="K[,L]",
                   help="the figures of an SVG drawing to use, numbered from 1 in document order (S1, S2); needed "
                        "when the drawing holds more than two figures")


def add_merge_fit_options(p: argparse.ArgumentParser) -> None:
    """``--merge`` and ``--fit``, the optimize options of ``auxfab optimize`` and ``auxfab run``."""
    p.add_argument("--merge", choices=("scalar", "edge"), default="scalar",
                   help="the lambda merge of S1' and S2': the paper's single lambda (default), or edge, a lambda "
                        "per edge of T1, each chosen by E_sim")
    p.add_argument("--fit", choices=("auto", "inputs", "none"), default="auto",
                   help="after the merge, move T1's contour towards the inputs by their silhouette IoU: auto "
                        "(default) when the figures are known (a pair that tessellate built, also read from its "
                        "file), inputs always (to the shapes given when no figures are known), none never (the "
                        "paper's pipeline)")
    p.add_argument("--min-anchor-angle", type=finite_float, default=20.0, metavar="DEG",
                   help="least interior angle of each tile at each anchor (default 20; 0: none): the optimizer "
                        "opens needle corners, where no ring seat or bridge root fits")
    p.add_argument("--min-hinge-radius", type=finite_float, default=0.04, metavar="R",
                   help="least hinge neighbourhood, times the square root of the tile's area (default 0.04; "
                        "0: none): a disc of this radius inside the tile near each anchor")
    p.add_argument("--fit-keep-range", type=finite_float, default=0.9, metavar="F",
                   help="the share of the unfitted pair's collision-free range the fit must keep (default 0.9; "
                        "0: the fit may cost any range, 1: none); the fit is weakened until it does")


def add_frame_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rotation", choices=("ccw", "cw", "auto"), default=None,
                   help="direction in which T1 turns when deploying (default: the input's, else ccw; "
                        "auto: the one with the lower DepDis)")
    p.add_argument("--frame", choices=FRAME_CHOICES, default="auto",
                   help="frame template family (default: auto, the most regular within tolerance)")
    p.add_argument("--points", type=point_count, default=None, metavar="N",
                   help="resample every shape to N points first")


def add_force_option(p: argparse.ArgumentParser) -> None:
    """``--force``: let an output replace one of the command's own input files."""
    p.add_argument("--force", action="store_true", help="let an output replace one of the command's own input files")


def check_not_an_input(args: argparse.Namespace, *outputs: tuple[str, str | None]) -> None:
    """Refuse an output ``(flag, path)`` that is one of ``args.inputs`` (the same file), unless ``--force``.

    A file the user names may be replaced, as ``cp`` and compilers do, but not the
    file the command is reading: a typo would lose the input.
    """
    from ..core.errors import ExportError
    from ..io.ownership import replaces_input

    for flag, target in outputs:
        same = None if target is None or args.force else replaces_input(target, args.inputs)
        if same is not None:
            raise ExportError(f"{flag} {target} is the input {same}; auxfab does not replace its own input: give "
                              f"another {flag}, or add --force to replace it")

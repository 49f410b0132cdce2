"""The inputs of a command, from specs to the tessellation it works on: the one place that
composes reading (:mod:`auxfab.io`), tessellating (:mod:`auxfab.design.tessellate`) and optimizing
(:mod:`auxfab.optimize`).

What the inputs resolve to (:func:`resolve`):

=====================================================  ==========================================
inputs                                                 tessellation
=====================================================  ==========================================
one tessellation file (``.json``, ``.txt``), ``example:``  read as it is
one one-shape file or silhouette, or two of them       the anchor search's winner (an *input*
(SVG, PNG/JPG, ``glyph:CHAR@FONT``); one SVG of two    tessellation), with its optimize result
figures
one SVG of two figures with 4 anchors marked on each   read as it is, like a tessellation file
=====================================================  ==========================================

A tessellation the anchor search built records its silhouettes
(``metadata["silhouettes"]``: the two figures as the search placed them), so
that optimizing it later, from its file too, fits it to them.

The anchor search ranks its finalists by running the full optimize on each,
so the winner's optimize result is known when the search ends.
:func:`optimized` hands it back instead of computing it again when the
options asked for are the ones the search used (``auxfab run``'s defaults);
with other options it optimizes the winner with them.  Either way the result
is ``optimize_stages(winner, options)``.

>>> tess = optimize(resolve("example:"))
>>> tess.frame.family in ("square", "rectangle", "rhombus", "parallelogram")
True
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

from .core.errors import InputFormatError
from .core.model import Shape, Tessellation
from .core.records import OptimizeOptions, SearchOptions

if TYPE_CHECKING:  # optimize and tessellate are imported where they run (heavy, and not every command needs them)
    from .design.optimization import OptimizationResult
    from .design.tessellate import Tessellated

__all__ = ["Resolved", "read", "tessellate", "resolve", "load", "optimized", "optimize"]

Specs = str | os.PathLike | Sequence[str | os.PathLike]


@dataclasses.dataclass(frozen=True, eq=False)
class Resolved:
    """The tessellation the inputs give, and how it was found.

    Attributes
    ----------
    tessellation : Tessellation
        S1 and S2 with anchors: read from a file, or the anchor search's
        winner (``metadata["tessellate"]`` records the choice).
    tessellated : Tessellated or None
        The anchor search's result (with the winner's optimize result), when
        the inputs were shapes or silhouettes.
    """

    tessellation: Tessellation
    tessellated: Tessellated | None = None


def _spec_list(specs: Specs) -> list[str]:
    return [str(s) for s in ([specs] if isinstance(specs, (str, os.PathLike)) else specs)]


def read(spec: str | os.PathLike, points: int | None = None,
         pick: tuple[int, ...] | None = None) -> Tessellation | Shape:
    """One input as it is in its file: a tessellation or a single shape (see :func:`auxfab.io.read`)."""
    from .io import read as read_file

    return read_file(spec, points, pick)


def tessellate(specs: Specs, options: SearchOptions = SearchOptions(), *,
               pick: tuple[int, ...] | None = None) -> Tessellated:
    """Read one or two shapes or silhouettes and run the anchor search on them.

    Parameters
    ----------
    specs : one or two str
        SVG, PNG/JPG, ``glyph:CHAR@FONT``, or a one-shape JSON/TXT file; or
        one SVG of two figures (S1 and S2 in document order).
    options : SearchOptions
        Of :func:`auxfab.design.tessellate.from_outlines` (``partner``:
        ``auto`` pairs a single shape with figures of the partner library;
        ``merge``: ``scalar``, the paper's single λ, or ``edge``, a λ per edge).
    pick : tuple of int, optional
        The figures of one SVG to use (numbered from 1 in document order).

    Returns
    -------
    Tessellated
        The winner, ``metadata["tessellate"]`` with ``inputs`` (the specs)
        and ``seconds["read"]`` added, ``metadata["silhouettes"]`` for a pair
        of figures, and its optimize result.

    Raises
    ------
    InputFormatError, InvalidShape, InvalidTessellation, OptimizationError
        Bad options (checked before any file is read), unreadable inputs, more
        than two figures, a shape too thin for any anchor frame, or no
        candidate survives.
    """
    from .design.tessellate import check_options, from_outlines
    from .io import check_pick, read_outlines

    names = _spec_list(specs)
    check_options(len(names), options.points, options.frame, options.rotation or "ccw", options.merge)
    check_pick(names, pick)
    t0 = time.perf_counter()
    outlines = [o for s in names for o in read_outlines(s, pick)]
    if len(outlines) > 2:
        raise InputFormatError(f"{' and '.join(names)} hold {len(outlines)} figures; auxfab tessellates one or two: "
                               "give one drawing of a pair, or two drawings of one figure each (or --pick)")
    t_read = time.perf_counter() - t0
    found = from_outlines(outlines, options)
    info = found.tessellation.metadata["tessellate"]
    seconds = info["seconds"]
    info = {"inputs": names, **info,
            "seconds": {"read": t_read, **seconds, "total": t_read + seconds["total"]}}
    tess = found.tessellation
    meta = {**tess.metadata, "tessellate": info}
    count = _figures(meta)  # what optimize fitted the winner to, and fits it to again when read from its file
    if count:  # a single shape's dual is only the swap of its outline: its one figure is recorded
        meta["silhouettes"] = (tess.t1.points, tess.t2.points)[:count]
    return dataclasses.replace(found, tessellation=tess.replace(metadata=meta))


def _figures(metadata) -> int:
    """How many figures the anchor search's winner reads as: 2 for a pair (two inputs, or one and a
    partner), 1 for a single shape and its dual, 0 for anything else."""
    source = metadata.get("source")
    labelled = bool(metadata.get("labelled")) and isinstance(source, list)
    return len(source) if labelled and len(source) in (1, 2) else 0


def resolve(specs: Specs, points: int | None = None, pick: tuple[int, ...] | None = None) -> Resolved:
    """The tessellation a command works on, from one or two inputs.

    One tessellation file (or ``example:``), or one SVG of two figures with
    their anchors marked (:func:`auxfab.io.read_marked`), is read as it is
    (resampled to ``points`` when given).  A single shape (one-shape
    JSON/TXT, or a silhouette), two of them, or one SVG of two unmarked
    figures go through :func:`tessellate` (``points`` per output shape).
    ``pick`` chooses the figures of one SVG (numbered from 1 in document order).

    Raises
    ------
    InputFormatError
        Not one or two inputs, an input that cannot be read, or an SVG of
        more than two figures without ``pick``.
    """
    from .io import check_pick, is_silhouette, read_marked

    names = _spec_list(specs)
    if not 1 <= len(names) <= 2:
        raise InputFormatError(f"give one tessellation or one or two shapes, not {len(names)} inputs")
    check_pick(names, pick)
    if len(names) == 1 and (not is_silhouette(names[0]) or isinstance(read_marked(names[0], pick), Tessellation)):
        obj = read(names[0], points, pick)
        if isinstance(obj, Tessellation):
            return Resolved(obj)
    found = tessellate(names, SearchOptions(points=points), pick=pick)
    return Resolved(found.tessellation, found)


def load(specs: Specs, points: int | None = None, pick: tuple[int, ...] | None = None) -> Tessellation:
    """``resolve(specs, points, pick).tessellation``: the input tessellation, not optimized."""
    return resolve(specs, points, pick).tessellation


def optimized(source: Resolved, options: OptimizeOptions = OptimizeOptions()) -> OptimizationResult:
    """``optimize_stages(source.tessellation, ...)``, computed once.

    When the anchor search already optimized the winner with these options
    (its frame, point count and merge, the winner's rotation, no anchor shift and no
    target angle), its
    result is returned with the input's metadata (``"tessellate"``) carried,
    as :func:`auxfab.design.optimization.optimize` carries it.

    Parameters
    ----------
    source : Resolved
        From :func:`resolve`.
    options : OptimizeOptions
        Of :func:`auxfab.design.optimization.optimize_stages` (the search fitted
        its winner as ``fit="auto"`` does).
    """
    from .design.optimization import optimize_stages

    tess = source.tessellation
    found, o = source.tessellated, options
    if (found is not None and found.optimized is not None and o.frame == found.frame
            and (o.rotation or tess.rotation) == tess.rotation and o.points == found.points
            and o.s2_anchor_shift is None and o.target_angle is None and o.prefer == "regular"
            and o.merge == found.merge and o.fit == "auto" and o.limits == OptimizeOptions().limits
            and o.fit_keep_range == OptimizeOptions().fit_keep_range):
        result = found.optimized
        out = result.tessellation
        meta = {**tess.metadata, "report": out.metadata["report"]}
        return dataclasses.replace(result, tessellation=out.replace(metadata=meta))
    return optimize_stages(tess, o)


def optimize(source: Resolved, options: OptimizeOptions = OptimizeOptions()) -> Tessellation:
    """``optimized(source, options).tessellation``: the exact, deployable tessellation."""
    return optimized(source, options).tessellation

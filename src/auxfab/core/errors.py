"""Exceptions raised by auxfab.

Every error caused by bad input is an :class:`AuxfabError`; its message says
what is wrong and how to fix it.  The CLI prints it on one line and exits 2.

An :class:`InternalError` is the opposite: an invariant auxfab itself broke
(a contour it computed is not a valid shape, a CDD it guarantees is not 0).
It is not an :class:`AuxfabError`, so nothing reports it as the user's
mistake: the CLI calls it a bug, exits 1 and offers ``--debug``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

__all__ = [
    "AuxfabError",
    "CellTooSmall",
    "InvalidShape",
    "InvalidTessellation",
    "InputFormatError",
    "OptimizationError",
    "NotDeployable",
    "JointError",
    "FabricationError",
    "ExportError",
    "SweepError",
    "InternalError",
    "internal",
]


class AuxfabError(Exception):
    """Base class of every error caused by bad input or an impossible request.

    ``fields`` names the :class:`~auxfab.core.records.FabricationSpec` fields the
    message mentions (``"height_mm"`` ...), so that the CLI can name its
    flags instead (``--height``); library messages never name CLI flags.
    """

    def __init__(self, *args: object, fields: tuple[str, ...] = ()) -> None:
        super().__init__(*args)
        self.fields = tuple(fields)


class InvalidShape(AuxfabError, ValueError):
    """A contour or its anchors break the rules of docs/geometry.md."""


class InvalidTessellation(AuxfabError, ValueError):
    """Two shapes do not form a usable tessellation (or not an exact dual pair)."""


class InputFormatError(AuxfabError, ValueError):
    """A file is missing, empty, truncated or not in a format auxfab reads."""


class OptimizationError(AuxfabError, RuntimeError):
    """The optimizer cannot produce a valid result for this input."""


class NotDeployable(AuxfabError, RuntimeError):
    """A tessellation cannot be deployed as requested."""


class JointError(AuxfabError, ValueError):
    """A joint preset is unknown, has unknown keys or out-of-range values."""


class FabricationError(AuxfabError, RuntimeError):
    """Solids cannot be built with the requested sizes."""


class CellTooSmall(FabricationError):
    """The cell cannot hold the joint at all (a ring, the narrowest neck).

    ``scale`` is the least factor the cell must grow by (the joint's size does
    not grow with the cell), or None when it is not known: the cell search
    of :func:`auxfab.fab.fabrication.fabricate` jumps there instead of stepping.
    """

    def __init__(self, *args: object, fields: tuple[str, ...] = (), scale: float | None = None) -> None:
        super().__init__(*args, fields=fields)
        self.scale = scale


class ExportError(AuxfabError, OSError):
    """An output file cannot be written (unknown suffix, unwritable folder, ...)."""


class SweepError(AuxfabError, ValueError):
    """A parameter sweep is malformed (empty or too large a grid, bad key)."""


class InternalError(RuntimeError):
    """auxfab broke one of its own invariants: a bug, whatever the input (not an :class:`AuxfabError`)."""


@contextlib.contextmanager
def internal(what: str) -> Iterator[None]:
    """Turn a refusal of values auxfab computed itself into an :class:`InternalError` about ``what``.

    A :class:`~auxfab.core.model.Shape` built from computed points validates them
    as it would a user's, and its message ("remove duplicate consecutive
    points") would send the user to fix a file that has nothing wrong with it.

    >>> try:
    ...     with internal("T1 after the contour step"):
    ...         raise InvalidShape("shape 'S1': points 50 and 51 are the same")
    ... except InternalError as exc:
    ...     print(exc)
    auxfab built an invalid T1 after the contour step (shape 'S1': points 50 and 51 are the same)
    """
    try:
        yield
    except (InvalidShape, InvalidTessellation) as exc:
        raise InternalError(f"auxfab built an invalid {what} ({exc})") from exc

"""Thin command-line interface: parse, hand over to a command module, report errors.

Commands live in :mod:`auxfab.commands`, one module each with ``NAME``,
``HELP``, ``add_parser(parser)`` and ``run(args) -> int`` (after ezdxf's
command registry).  Command modules import heavy libraries only inside
``run`` so that ``auxfab --help`` stays fast.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys
from collections.abc import Iterator, Sequence

from .core.errors import AuxfabError, InternalError

__all__ = ["main", "COMMANDS", "ArgumentError", "error_text"]

#: The flag of ``auxfab run`` for each :class:`~auxfab.core.records.FabricationSpec` field: an error that names
#: such a field (``AuxfabError.fields``) is printed with the flag instead.
SPEC_FLAGS = {"cell_mm": "--cell", "height_mm": "--height", "angle_deg": "--angle", "kerf_mm": "--kerf",
              "bed_mm": "--bed", "sheet_mm": "--sheet"}

#: Command modules, in the order ``--help`` lists them.
COMMANDS = ("metric", "optimize", "deploy", "tessellate", "run", "sweep", "coupon", "library", "serve")


class ArgumentError(AuxfabError):
    """A command-line argument is malformed."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, no usage dump
        raise ArgumentError(f"{message} (see {self.prog} --help)")


def _commands():
    for name in COMMANDS:
        try:
            yield importlib.import_module(f"auxfab.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"auxfab.commands.{name}":
                raise


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = _Parser(prog="auxfab", description="Auxetic dihedral Escher tessellations: metric, optimization, "
                     "deployment checks and fabrication files.")
    parser.add_argument("--version", action="version", version=f"auxfab {__version__}")
    parser.add_argument("--debug", action="store_true", help=_DEBUG_HELP)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for mod in _commands():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP))
        mod.add_parser(p)
        # also after the command; SUPPRESS keeps "auxfab --debug run" from being reset to False
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=_DEBUG_HELP)
        p.set_defaults(_run=mod.run)
    return parser


_DEBUG_HELP = "on an internal error (a bug in auxfab), also print the traceback"


def _one_line(text: object) -> str:
    r"""``text`` on one line, with control characters shown as escapes.

    A message may quote what the user gave (a glyph spec, a file name); an escape
    sequence in it must not reach the terminal, where it could move the cursor or
    recolour the screen.

    >>> _one_line("glyph '\x1b[2J' is\nnot a letter")
    "glyph '\\x1b[2J' is not a letter"
    """
    import unicodedata

    def shown(ch: str) -> str:
        if ch.isspace() or unicodedata.category(ch) not in ("Cc", "Cf"):
            return ch
        return ascii(ch)[1:-1]  # '\x1b', '\u202e'

    return " ".join("".join(shown(ch) for ch in str(text)).split())


def _with_flags(message: str, fields: Sequence[str]) -> str:
    """``message`` with the spec fields it names replaced by their flags (:data:`SPEC_FLAGS`).

    >>> _with_flags("height_mm 0 mm is invalid; raise height_mm, not ring_height_mm", ("height_mm",))
    '--height 0 mm is invalid; raise --height, not ring_height_mm'
    """
    import re

    for name in fields:
        if name in SPEC_FLAGS:
            message = re.sub(rf"(?<![\w-]){name}\b", SPEC_FLAGS[name], message)
    return message


def error_text(exc: AuxfabError) -> str:
    """The one line the CLI prints after ``auxfab: error:`` for ``exc`` (the editor shows the same)."""
    return _with_flags(_one_line(exc), exc.fields)


#: CPython's full collections (``gc`` generation 2) run every 10 collections of generation 1; a command runs
#: them every 100.  Each rescans every live object, and a 12 x 12 run ends with about 160,000 (meshes,
#: footprints, outlines, the imported libraries): its six full collections took 0.43-0.57 s of about 9 s.  The
#: objects are long-lived and hardly form cycles, so the memory a full collection would free is small.
FULL_COLLECTION_EVERY = 100


def fewer_full_collections() -> tuple[int, int, int]:
    """Run full collections every :data:`FULL_COLLECTION_EVERY` generation-1 ones; the thresholds before."""
    import gc

    before = gc.get_threshold()
    gc.set_threshold(before[0], before[1], max(before[2], FULL_COLLECTION_EVERY))
    return before


@contextlib.contextmanager
def _fewer_full_collections() -> Iterator[None]:
    import gc

    before = fewer_full_collections()
    try:
        yield
    finally:  # main() also runs inside other programs (the tests): leave their collector as it was
        gc.set_threshold(*before)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``auxfab`` console script; returns the exit code."""
    parser = build_parser()
    args = None
    try:
        args = parser.parse_args(argv)
        if getattr(args, "_run", None) is None:
            parser.print_help()
            return 2
        with _fewer_full_collections():
            return int(args._run(args) or 0)
    except AuxfabError as exc:
        print(f"auxfab: error: {error_text(exc)}", file=sys.stderr)
        return 2
    except (FileNotFoundError, IsADirectoryError, PermissionError) as exc:
        print(f"auxfab: error: {_one_line(exc.strerror or exc)}: {exc.filename}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("auxfab: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as exc:  # a bug, not bad input: say so in one line, exit 1; --debug shows where
        if getattr(args, "debug", False):
            import traceback

            traceback.print_exc()
        # an InternalError is auxfab's own check of an invariant: its message is the whole story
        what = "" if isinstance(exc, InternalError) else f"{type(exc).__name__}: "
        print(f"auxfab: internal error: {what}{_one_line(exc)} (a bug in auxfab; rerun with "
              f"--debug for the traceback and report it)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())

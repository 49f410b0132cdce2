"""Resource limits of the readers, and a bounded file read.

Every input is checked against these caps *before* the expensive work
(decoding, parsing, flattening), so that a small hostile file cannot ask for
minutes or gigabytes.  The values are module constants, read at call time:
tests lower them with ``monkeypatch.setattr(auxfab.io.limits, "MAX_...", k)``.
docs/errors.md ("Limits") lists them.
"""

from __future__ import annotations

import os
import stat

from ..core.errors import InputFormatError

__all__ = ["MAX_INPUT_BYTES", "MAX_READ_POINTS", "MAX_POINTS", "MAX_IMAGE_PIXELS", "WORK_PIXELS",
           "MAX_SVG_ELEMENTS", "MAX_USE_DEPTH", "MAX_SVG_NESTING", "MAX_SVG_SEGMENTS", "MAX_FLATTEN_POINTS",
           "MAX_NUMBER_CHARS", "check_regular", "read_bytes"]

#: Largest input file (JSON, text, SVG, image, TOML preset) in bytes; fonts are read lazily, uncapped.
MAX_INPUT_BYTES = 64 * 2**20
#: A contour with more points than this is refused when it is read.
MAX_READ_POINTS = 1_000_000
#: Points per contour auxfab computes with: a longer contour is resampled down to this many
#: (edge by edge, anchors kept), and ``--points`` may not ask for more.
MAX_POINTS = 10_000
#: Largest raster image, in pixels, checked from the header before decoding.
MAX_IMAGE_PIXELS = 36_000_000
#: Images above this many pixels are reduced (box filter, integer factor) before tracing.
WORK_PIXELS = 4_000_000
#: SVG elements, counted after ``<use>`` references are expanded.
MAX_SVG_ELEMENTS = 10_000
#: Deepest chain of ``<use>`` referring to an element holding another ``<use>``.
MAX_USE_DEPTH = 8
#: Deepest element nesting of an SVG document.
MAX_SVG_NESTING = 100
#: Path segments and polygon/polyline vertices of an SVG, after ``<use>`` expansion.
MAX_SVG_SEGMENTS = 50_000
#: Points produced when flattening an SVG's curves (each curve gets its share).
MAX_FLATTEN_POINTS = 2_000_000
#: A number written with more characters than this (in JSON, SVG, TOML) is refused.
MAX_NUMBER_CHARS = 400


def _mib(n: int) -> str:
    """``64 MiB``, ``10 GiB``, ``300 bytes``."""
    for unit, size in (("GiB", 2**30), ("MiB", 2**20)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n} bytes"


def check_regular(st: os.stat_result, source: str) -> None:
    """Refuse what is not a regular file (FIFO, device, socket) or is over :data:`MAX_INPUT_BYTES`."""
    if stat.S_ISDIR(st.st_mode):
        raise InputFormatError(f"{source}: is a folder; give a file")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a FIFO (named pipe)" if stat.S_ISFIFO(st.st_mode) else
                "a device" if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise InputFormatError(f"{source}: is {kind}, not a regular file; give a file saved on disk")
    if st.st_size > MAX_INPUT_BYTES:
        raise InputFormatError(f"{source}: the file is {_mib(st.st_size)}; auxfab reads inputs of at most "
                               f"{_mib(MAX_INPUT_BYTES)}")


def read_bytes(path: str | os.PathLike, source: str | None = None) -> bytes:
    """The bytes of a regular file of at most :data:`MAX_INPUT_BYTES`.

    The file is opened non-blocking and checked with ``fstat`` before a byte
    is read, so a FIFO or device (``/dev/zero``) is refused instead of
    hanging; a file that grows while read is cut off and refused.

    Raises
    ------
    InputFormatError
        Not a regular file, or too large.
    """
    source = str(path) if source is None else source
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputFormatError(f"{source}: no such file") from None
    except IsADirectoryError:
        raise InputFormatError(f"{source}: is a folder; give a file") from None
    except PermissionError:
        raise InputFormatError(f"{source}: permission denied") from None
    with os.fdopen(fd, "rb") as f:
        check_regular(os.fstat(fd), source)
        data = f.read(MAX_INPUT_BYTES + 1)
    if len(data) > MAX_INPUT_BYTES:
        raise InputFormatError(f"{source}: the file is over {_mib(MAX_INPUT_BYTES)}; auxfab reads inputs of at "
                               f"most {_mib(MAX_INPUT_BYTES)}")
    return data

"""Checks on the files auxfab reads: they exist, are regular files, and text files are text."""

from __future__ import annotations

from pathlib import Path

from ..core.errors import InputFormatError
from . import limits

__all__ = ["existing_file", "read_text_file"]


def existing_file(spec: str, instead: str) -> Path:
    """``Path(spec)`` of an existing file; :class:`InputFormatError` when it is missing or a folder.

    ``instead`` says what to give in its place (``"a drawing"``).
    """
    p = Path(spec)
    if not p.exists():
        if p.is_symlink():
            raise InputFormatError(f"{spec}: a symbolic link to nothing (broken or a loop); give the file itself")
        raise InputFormatError(f"{spec}: no such file")
    if p.is_dir():
        raise InputFormatError(f"{spec}: is a folder; give {instead}")
    try:
        limits.check_regular(p.stat(), spec)  # a FIFO or /dev/zero would hang the reader
    except PermissionError:
        raise InputFormatError(f"{spec}: permission denied") from None
    return p


def read_text_file(path: Path) -> str:
    """The UTF-8 text of a contour or tessellation file, within :data:`limits.MAX_INPUT_BYTES`."""
    data = limits.read_bytes(path)
    if not data.strip():
        raise InputFormatError(f"{path}: the file is empty")
    if b"\x00" in data[:4096]:
        raise InputFormatError(f"{path}: binary data; expected a JSON or text contour file")
    try:  # a UTF-8 byte-order mark (Windows editors write one) is not part of the text
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputFormatError(f"{path}: not UTF-8 text; expected a JSON or text contour file") from None

"""Atomic writes: write to a temporary name next to the target, then rename."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from ..core.errors import ExportError

#: File name of the marker in every folder auxfab fills (see :mod:`auxfab.io.ownership`).
MARKER = ".auxfab.json"
#: ``format`` of the marker document.
FORMAT = "auxfab.owned/1"


def mark_temporary(folder: str | os.PathLike) -> None:
    """Mark ``folder`` as one of auxfab's temporaries (see :func:`auxfab.io.ownership.clean_stale`)."""
    import json
    import time

    doc = {"format": FORMAT, "kind": "temporary", "pid": os.getpid(), "created": round(time.time(), 3), "files": {}}
    with open(Path(folder) / MARKER, "x", encoding="utf-8") as f:
        f.write(json.dumps(doc) + "\n")

__all__ = ["atomic_path", "atomic_write_text", "ensure_dir", "default_mode"]


def ensure_dir(path: str | os.PathLike, flag: str = "-o") -> Path:
    """Create folder ``path`` (and parents); a clear error when it is a file or read-only.

    ``flag`` is the command-line option the messages tell the user to change.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ExportError(f"output folder {str(p)!r} is a file; give a folder path with {flag}")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ExportError(f"cannot create output folder {str(p)!r}: {exc.strerror or exc}; "
                          f"give another path with {flag}") from None
    if not os.access(p, os.W_OK | os.X_OK):
        raise ExportError(f"output folder {str(p)!r} is not writable; choose another with {flag} or fix its "
                          "permissions")
    return p


def default_mode(directory: bool = False) -> int:
    """The mode a plain ``open`` / ``mkdir`` gives: ``0o666`` / ``0o777`` less the umask.

    ``mkstemp`` and ``mkdtemp`` make private (``0600`` / ``0700``) entries; chmod them to this.
    """
    umask = os.umask(0)
    os.umask(umask)
    return (0o777 if directory else 0o666) & ~umask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, flag: str = "-o") -> Iterator[Path]:
    """Yield a temporary path; on success it is renamed to ``path``, on error removed.

    ``flag`` names the option that gave ``path``, for the message when its folder is unusable.
    The temporary path is ``.<name>.XXXXXXXX.part/<name>`` (an empty file at first): its folder
    holds auxfab's marker, so that a later run can tell a temporary left by a killed process from
    a user's file (:func:`auxfab.io.ownership.clean_stale`).

    >>> with atomic_path("/tmp/auxfab-doctest.txt") as tmp:
    ...     _ = tmp.write_text("ok")
    """
    target = Path(path)
    parent = target.parent if str(target.parent) else Path(".")
    ensure_dir(parent, flag)
    box = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".part", dir=parent))
    tmp = box / (target.name if target.name != MARKER else "marker.json")  # the box's own marker is MARKER
    try:
        mark_temporary(box)
        os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))  # the umask's mode, as before
        yield tmp
        if tmp.exists():
            os.chmod(tmp, default_mode(tmp.is_dir()))
        os.replace(tmp, target)
    except BaseException:
        shutil.rmtree(box, ignore_errors=True)
        raise
    shutil.rmtree(box, ignore_errors=True)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)

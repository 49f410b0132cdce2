"""The output-folder transaction of ``auxfab run`` and ``auxfab coupon``: check, stage, install.

A command that fills a folder (:func:`auxfab.pipeline.run`,
:func:`auxfab.pipeline.write_coupon`) declares it as an :class:`OutputFolder`
(where, which names it writes, which files it must never replace),
:meth:`~OutputFolder.check` s it before its long stages, and writes inside
:meth:`~OutputFolder.staged`::

    folder = OutputFolder(Path("outputs/x"), writes=NAMES, protected=("in.json",))
    folder.check()                      # refuses a folder auxfab may not fill, before any work
    with folder.staged() as tmp:        # a marked temporary folder beside it
        write_everything(tmp)           # an exception here removes tmp; the folder is as it was
    # on success the files moved into place: a new folder renamed at once, an
    # existing one updated file by file under a lock, its foreign files kept

The folder is auxfab's only as far as its marker ``.auxfab.json`` says
(:mod:`auxfab.io.ownership`): a rerun replaces the files the earlier run
wrote and keeps every other file; a non-empty folder without the marker is
refused.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from ..core.errors import ExportError

__all__ = ["OutputFolder", "install"]


@dataclass(frozen=True)
class OutputFolder:
    """An output folder a command fills as one transaction.

    Attributes
    ----------
    given : Path
        The folder as the user named it (messages show it as given; ``-o .``
        is worked on as its absolute path, :attr:`path`).
    writes : re.Pattern
        Every name the command may write (relative, ``/``-separated): a
        foreign file of such a name stops the command up front.
    protected : tuple of str
        Files never to replace, even inside the folder (the run's inputs).
    kind : str
        The marker's kind (``"run"``).
    """

    given: Path
    writes: re.Pattern
    protected: tuple[str, ...] = ()
    kind: str = "run"

    @property
    def path(self) -> Path:
        """The folder's absolute path ("-o ." has no name: its folder is named in its parent)."""
        return Path(os.path.abspath(self.given))

    def check(self) -> None:
        """Refuse, before the long stages, a folder that auxfab may not fill (:class:`ExportError`, one line).

        A folder is auxfab's to update only when it is empty or holds
        auxfab's marker of this :attr:`kind`; its foreign files are kept, but
        none may sit where the command writes.
        """
        out, shown = self.path, str(self.given)
        if out.is_symlink() and not out.exists():
            raise ExportError(f"output {shown!r} is a broken symbolic link; give a folder with -o")
        if out.exists():
            self._check_existing(out, shown)
        # fail before the long stages, not when the finished folder is moved into place
        parent = out.parent
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise ExportError(f"cannot create output folder {shown!r}: {str(parent)!r} is a file; "
                              f"give another path with -o")
        if not _can_write(parent):
            raise ExportError(f"cannot create output folder {shown!r}: {str(parent)!r} is not writable; "
                              f"choose another folder with -o")

    def _check_existing(self, out: Path, shown: str) -> None:
        from .ownership import MARKER, check_marker, name_list, read_marker, survey

        if not out.is_dir():
            raise ExportError(f"output {shown!r} is a file; give a folder with -o")
        check_marker(out, shown)
        marker = read_marker(out)
        if marker is None:
            entries = sorted(os.listdir(out))
            if entries:
                raise ExportError(f"output folder {shown!r} is not empty and was not written by auxfab (it has no "
                                  f"{MARKER} marker): it holds {name_list(entries)}; auxfab deletes nothing it did "
                                  f"not write, so choose another folder with -o")
        elif marker.get("kind") != self.kind:
            raise ExportError(f"output folder {shown!r} holds an auxfab {marker.get('kind')}, not a run output; "
                              f"choose another folder with -o")
        else:
            _, foreign = survey(out, marker, self.protected)
            clash = [f for f in foreign if self.writes.fullmatch(f.rstrip("/"))]
            if clash:
                raise ExportError(f"output folder {shown!r} holds {name_list(clash)}, which auxfab would overwrite "
                                  f"but did not write (or which changed since); move it away or choose another "
                                  f"folder with -o")
        if not _can_write(out):
            raise ExportError(f"output folder {shown!r} is not writable; choose another with -o or fix its permissions")

    @contextlib.contextmanager
    def staged(self) -> Iterator[Path]:
        """A marked temporary folder beside :attr:`path` to write into; installed when the block succeeds.

        Any exception (a stage that fails, a full disk, Ctrl-C) removes the
        temporary folder and leaves the output folder as it was.
        """
        out = self.path
        tmp = _staging_folder(out)
        try:
            yield tmp
            install(tmp, out, self.protected, self.kind)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise

    def clean_stale(self) -> None:
        """Remove auxfab's own temporaries older than a day beside the folder and inside it."""
        from .ownership import clean_stale

        for folder in (self.path.parent, self.path):
            if folder.is_dir():
                clean_stale(folder)


def _can_write(folder: Path) -> bool:
    """Try it: permission bits say nothing for root, read-only mounts or ACLs."""
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".auxfab-probe-", dir=folder))
    except OSError:
        return False
    return True


def _staging_folder(out: Path) -> Path:
    """A new marked temporary folder ``.<name>.tmp-XXXXXXXX`` beside ``out``."""
    from .atomic import default_mode, ensure_dir
    from .ownership import mark_temporary

    ensure_dir(out.parent)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        os.chmod(tmp, default_mode(directory=True))  # mkdtemp's 0700 would make the output folder private
        mark_temporary(tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return tmp


def install(tmp: Path, out: Path, protected: Sequence[str] = (), kind: str = "run") -> None:
    """Move the finished folder ``tmp`` to ``out``; only auxfab's own files of an earlier run are replaced.

    A new ``out`` is ``tmp`` renamed (atomic).  Into an existing ``out`` (empty
    or marked as auxfab's) the files move one by one, under a lock on the
    parent folder and with the marker accepting old and new versions
    meanwhile; the old run's files that the new run did not write are
    removed; foreign files stay where they are.  ``-o .`` thus works from
    inside an earlier output folder.
    """
    from .ownership import MARKER, file_record, locked, signals_deferred, write_marker

    names = sorted(p.relative_to(tmp).as_posix() for p in tmp.rglob("*") if p.is_file())
    names = [n for n in names if n != MARKER]
    names.sort(key=lambda n: n == "manifest.json")  # the manifest last: it describes a complete folder
    records = {n: [file_record(tmp / n)] for n in names}
    with locked(out.parent), signals_deferred():
        if not out.exists():
            write_marker(tmp, kind, records)
            os.replace(tmp, out)
            return
        old, owned = _owned_files(out, protected, kind)
        _replace_in_place(tmp, out, names, records, old, owned, kind)
    shutil.rmtree(tmp, ignore_errors=True)


def _owned_files(out: Path, protected: Sequence[str], kind: str) -> tuple[dict[str, list], list[str]]:
    """The marker's records and auxfab's files of ``out``; an error when ``out`` is not auxfab's."""
    from .ownership import name_list, read_marker, survey

    if not out.is_dir():
        raise ExportError(f"output {str(out)!r} is a file; give a folder with -o")
    marker = read_marker(out)
    if marker is None or marker.get("kind") != kind:
        if os.listdir(out):  # it changed since the check before the pipeline
            raise ExportError(f"output folder {str(out)!r} is not empty and was not written by auxfab: it holds "
                              f"{name_list(sorted(os.listdir(out)))}; choose another folder with -o")
        marker = {"files": {}}
    owned, _ = survey(out, marker, protected)
    return {k: list(v) for k, v in marker["files"].items()}, owned


def _replace_in_place(tmp: Path, out: Path, names: list[str], records: dict[str, list], old: dict[str, list],
                      owned: list[str], kind: str) -> None:
    from .ownership import conflicts, file_record, name_list, write_marker

    bad = conflicts(out, names, owned)
    if bad:
        raise ExportError(f"output folder {str(out)!r} holds {name_list(bad)}, which auxfab would overwrite but did "
                          f"not write (or which changed since); move it away or choose another folder with -o")
    mine = {n: old[n] for n in owned}
    write_marker(out, kind, {**mine, **{n: [*mine.get(n, []), *r] for n, r in records.items()}})
    for n in names:
        (out / n).parent.mkdir(parents=True, exist_ok=True)
        os.replace(tmp / n, out / n)
    for n in sorted(set(owned) - set(names)):
        path = out / n
        with contextlib.suppress(OSError):
            if file_record(path) in mine[n]:  # still as auxfab wrote it
                path.unlink()
            with contextlib.suppress(OSError):
                for parent in path.relative_to(out).parents:
                    if str(parent) != ".":
                        (out / parent).rmdir()  # only when empty
    write_marker(out, kind, records)

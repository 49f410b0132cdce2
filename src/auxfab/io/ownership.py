"""Which files in a folder auxfab wrote: the ``.auxfab.json`` marker.

Every folder auxfab fills (a ``run`` output, a sweep folder, a temporary
folder being built) holds a marker that lists the files auxfab wrote there,
each with its size and SHA-256.  A file is *auxfab's* only when it is listed
and its size and hash still match; everything else in the folder (a user's
notes, a sliced 3MF, photos, the input file itself) is *foreign* and is never
deleted or overwritten.

A listed name may carry several accepted versions while a folder is being
updated: the marker is first rewritten to accept both the old and the new
version of each file, then the files are replaced, then the marker lists the
new versions only.  A process killed half way thus leaves a folder whose
every auxfab file is still recognised as auxfab's.

Temporary folders (``.<name>.tmp-XXXXXXXX`` beside a run output,
``.<name>.XXXXXXXX.part`` from :func:`auxfab.io.atomic.atomic_path`) hold a
marker of kind ``temporary``; :func:`clean_stale` removes those older than a
day, and nothing else.

Every name a marker lists, and every name auxfab removes or writes through
it, must be a plain relative path inside the folder
(:func:`unsafe_reason`, :func:`resolve_inside`): no ``..``, ``.`` or empty
component, not absolute, no drive letter, backslash or NUL, and no symbolic
link on the way.  A marker arrives with any folder a user downloads or is
handed, so its names are never trusted: :func:`read_marker` drops the
records of unsafe names (no caller can act on them), and the commands refuse
a folder whose marker lists one (:func:`check_marker`), since auxfab never
writes such a name and the rest of that marker is suspect too.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import shutil
import stat
import time
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

from ..core.errors import ExportError
from .atomic import FORMAT, MARKER, mark_temporary

__all__ = ["MARKER", "FORMAT", "STALE_SECONDS", "unsafe_reason", "resolve_inside", "is_inside", "file_record",
           "read_marker", "refused_names", "check_marker", "check_folder", "replaces_input", "write_marker", "survey",
           "conflicts", "name_list", "locked", "signals_deferred", "mark_temporary", "is_temporary", "clean_stale",
           "write_files", "remove_files"]

#: Temporaries older than this (seconds) are removed by :func:`clean_stale`.
STALE_SECONDS = 24 * 3600
#: Names of auxfab's temporaries (``tempfile.mkdtemp`` appends 8 of ``[a-z0-9_]``).
_TEMP_NAME = re.compile(r"\..+\.(tmp-[a-z0-9_]{8}|[a-z0-9_]{8}\.part)")
#: A Windows drive (``C:``), which would make a name absolute there.
_DRIVE = re.compile(r"[A-Za-z]:")


def unsafe_reason(name: Any) -> str | None:
    """Why ``name`` is not a plain relative path (``a/b.stl``) that stays inside its folder; None when it is.

    Only the text is checked; :func:`resolve_inside` also checks the symbolic links on the way.

    >>> unsafe_reason("parts/t1.stl") is None
    True
    >>> unsafe_reason(".cache/../../v/data.csv")
    "has a '..' component"
    """
    if not isinstance(name, str) or not name:
        return "is empty"
    if "\0" in name:
        return "holds a NUL byte"
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        return "is not valid UTF-8"
    if "\\" in name:
        return "holds a backslash"
    if name.startswith("/"):
        return "is an absolute path"
    if _DRIVE.match(name):
        return "starts with a drive letter"
    parts = name.split("/")
    for bad, what in (("..", "'..'"), (".", "'.'"), ("", "empty")):
        if bad in parts:
            return f"has a{'n' if bad == '' else ''} {what} component"
    return None


def resolve_inside(folder: str | os.PathLike, name: str) -> Path:
    """``folder / name``, refused unless it stays inside ``folder``.

    ``name`` must pass :func:`unsafe_reason`; none of its parent folders may be
    a symbolic link (auxfab never writes through one), and the path the name
    reaches, links followed, must lie inside ``folder`` (so a final link
    pointing out is refused too).

    Raises
    ------
    ExportError
        Saying which name was refused and why.
    """
    reason = unsafe_reason(name)
    if reason is not None:
        raise ExportError(f"{name!r} {reason}, so it is not a file inside {str(folder)!r}; auxfab refuses it")
    root = Path(folder)
    path = root
    for part in name.split("/")[:-1]:
        path = path / part
        if os.path.islink(path):
            raise ExportError(f"{str(path)!r} is a symbolic link; auxfab does not write or delete through one")
    full = root / name
    real_root = os.path.realpath(root)
    if os.path.commonpath([real_root, os.path.realpath(full)]) != real_root:
        raise ExportError(f"{str(full)!r} leads outside {str(folder)!r} (through a symbolic link); auxfab refuses it")
    return full


def is_inside(folder: str | os.PathLike, name: str) -> bool:
    """:func:`resolve_inside` as a test."""
    try:
        resolve_inside(folder, name)
    except ExportError:
        return False
    return True


def file_record(path: str | os.PathLike) -> list:
    """``[bytes, sha256]`` of a regular file."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
            size += len(chunk)
    return [size, h.hexdigest()]


def read_marker(folder: str | os.PathLike) -> dict[str, Any] | None:
    """The marker document of ``folder``, or None when there is none (or it is not auxfab's).

    Records of unsafe names (:func:`unsafe_reason`) are dropped, so that no
    caller can remove or write through them; :func:`refused_names` lists them.
    """
    return _load_marker(folder)[0]


def refused_names(folder: str | os.PathLike) -> list[str]:
    """The names ``folder``'s marker lists that :func:`read_marker` drops as unsafe."""
    return _load_marker(folder)[1]


def check_marker(folder: str | os.PathLike, shown: str | None = None, flag: str = "-o") -> None:
    """Refuse ``folder`` when its marker lists a name outside it (:func:`refused_names`).

    auxfab never writes such a name: the marker was crafted or corrupted, so
    none of it is trusted, and the folder is not used at all.

    Raises
    ------
    ExportError
        One line naming the first refused name and why.
    """
    bad = refused_names(folder)
    if bad:
        shown = str(folder) if shown is None else shown
        more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
        raise ExportError(f"{str(Path(shown) / MARKER)!r} lists {bad[0]!r}{more}, which {unsafe_reason(bad[0])}: "
                          f"not a file inside the folder; auxfab never writes such a marker, so it refuses to "
                          f"remove or write anything there: choose another folder with {flag}")


def _load_marker(folder: str | os.PathLike) -> tuple[dict[str, Any] | None, list[str]]:
    """The marker with its safe records only, and the names dropped."""
    path = Path(folder) / MARKER
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode) or os.path.getsize(path) > 64 << 20:
            return None, []
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None, []
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or not isinstance(doc.get("files"), dict):
        return None, []
    files = doc["files"]
    ok = all(isinstance(k, str) and isinstance(v, list) and all(_is_record(r) for r in v) for k, v in files.items())
    if not ok:
        return None, []
    refused = sorted(k for k in files if unsafe_reason(k) is not None)
    return {**doc, "files": {k: v for k, v in files.items() if k not in refused}}, refused


def _is_record(r: Any) -> bool:
    return isinstance(r, list) and len(r) == 2 and isinstance(r[0], int) and isinstance(r[1], str)


def write_marker(folder: str | os.PathLike, kind: str, files: Mapping[str, Iterable[list]], **extra: Any) -> None:
    """Write ``folder``'s marker atomically: ``files`` maps a relative path to its accepted records."""
    from .atomic import atomic_write_text

    doc = {"format": FORMAT, "kind": kind,
           "note": "written by auxfab: the files it wrote here; a later run replaces only these",
           **extra, "files": {k: [list(r) for r in v] for k, v in sorted(files.items())}}
    atomic_write_text(Path(folder) / MARKER, json.dumps(doc, indent=1) + "\n")


def _walk(folder: Path, rel: str = "") -> Iterator[tuple[str, os.stat_result]]:
    """Every entry below ``folder`` (relative, ``/``-separated), symlinks not followed."""
    with os.scandir(folder / rel if rel else folder) as it:
        entries = sorted(it, key=lambda e: e.name)
    for e in entries:
        r = f"{rel}{e.name}"
        st = e.stat(follow_symlinks=False)
        yield r, st
        if stat.S_ISDIR(st.st_mode):
            yield from _walk(folder, r + "/")


def survey(folder: str | os.PathLike, marker: Mapping[str, Any] | None,
           protected: Iterable[str | os.PathLike] = ()) -> tuple[list[str], list[str]]:
    """Split the files below ``folder`` into auxfab's and foreign ones.

    Parameters
    ----------
    folder : an existing folder
    marker : its marker (:func:`read_marker`), or None: every file is foreign
    protected : paths that are never auxfab's, whatever the marker says (the run's inputs)

    Returns
    -------
    owned, foreign : lists of relative paths
        ``owned``: regular files listed in the marker whose size and hash
        match; ``foreign``: every other file, link or special file, and
        every folder that holds no listed file.  The marker itself is in neither.
    """
    root = Path(folder)
    listed = dict(marker["files"]) if marker else {}
    keep = {os.path.realpath(p) for p in protected}
    parents = {p for name in listed for p in _prefixes(name)}
    owned, foreign, dirs = [], [], []
    for rel, st in _walk(root):
        if rel == MARKER:
            continue
        if stat.S_ISDIR(st.st_mode):
            if rel not in parents:
                dirs.append(rel)
            continue
        versions = listed.get(rel)
        if (versions and stat.S_ISREG(st.st_mode) and os.path.realpath(root / rel) not in keep
                and any(v[0] == st.st_size for v in versions) and file_record(root / rel) in versions):
            owned.append(rel)
        else:
            foreign.append(rel)
    # a folder that holds foreign files is shown through them; an empty one by itself
    full = {p for f in foreign for p in _prefixes(f)} | {p for d in dirs for p in _prefixes(d)}
    return owned, sorted(foreign + [d + "/" for d in dirs if d not in full])


def _prefixes(rel: str) -> list[str]:
    parts = rel.split("/")[:-1]
    return ["/".join(parts[: i + 1]) for i in range(len(parts))]


def conflicts(folder: str | os.PathLike, names: Iterable[str], owned: Iterable[str]) -> list[str]:
    """The entries of ``folder`` that writing ``names`` would overwrite or write through.

    A name may replace an ``owned`` file or be new; each of its parent
    folders must be a real folder (not a file, not a symlink) or absent.
    """
    root = Path(folder)
    mine = set(owned)
    bad: list[str] = []
    for name in names:
        for p in _prefixes(name):
            try:
                st = os.lstat(root / p)
            except FileNotFoundError:
                break
            if not stat.S_ISDIR(st.st_mode):
                bad.append(p)
                break
        else:
            if name not in mine and os.path.lexists(root / name):
                bad.append(name)
    return sorted(set(bad))


def name_list(names: Iterable[str], limit: int = 5) -> str:
    """``a, b, c and 4 more`` (names quoted when they hold odd characters)."""
    names = list(names)
    shown = [n if re.fullmatch(r"[\w.,+=/@-]+", n) else repr(n) for n in names[:limit]]
    more = f" and {len(names) - limit} more" if len(names) > limit else ""
    return ", ".join(shown) + more


@contextlib.contextmanager
def locked(folder: str | os.PathLike) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``folder`` itself (no lock file is left behind)."""
    import fcntl

    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except PermissionError:  # a folder we may write but not list: go on unlocked
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


@contextlib.contextmanager
def signals_deferred() -> Iterator[None]:
    """Hold SIGINT/SIGTERM until the block is done, so that a Ctrl-C cannot stop a folder half moved."""
    import signal

    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def is_temporary(path: str | os.PathLike) -> bool:
    """``path`` has a temporary's name and holds auxfab's marker."""
    p = Path(path)
    return (bool(_TEMP_NAME.fullmatch(p.name)) and p.is_dir() and not p.is_symlink()
            and read_marker(p) is not None)


def clean_stale(parent: str | os.PathLike, older_than: float = STALE_SECONDS) -> list[Path]:
    """Remove auxfab's own temporaries in ``parent`` untouched for ``older_than`` seconds.

    A temporary is a folder named ``.<name>.tmp-XXXXXXXX`` or
    ``.<name>.XXXXXXXX.part`` that holds auxfab's marker; an entry that lacks
    either is never touched.  Returns the removed paths.
    """
    removed: list[Path] = []
    now = time.time()
    try:
        with os.scandir(os.fspath(parent)) as it:
            candidates = [Path(e.path) for e in it if e.name.startswith(".") and _TEMP_NAME.fullmatch(e.name)]
    except OSError:
        return removed
    for p in candidates:
        try:
            if not is_temporary(p):
                continue
            age = now - max(os.lstat(p).st_mtime, os.lstat(p / MARKER).st_mtime)
        except OSError:
            continue
        if age > older_than:
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    return removed


def check_folder(folder: str | os.PathLike, kind: str, names: Iterable[str], *, shown: str | None = None,
                 flag: str = "-o") -> None:
    """Refuse, before any work, a folder that a command of ``kind`` may not write ``names`` into.

    ``run``'s rule for a command that writes fixed names into a folder: the
    folder is new, empty, or holds auxfab's marker of the same ``kind``
    (:func:`check_marker` first), and each name is new or replaces a file
    that marker lists, unchanged since.  Creates nothing;
    :func:`write_files` checks again while it writes.

    Raises
    ------
    ExportError
        One line naming the folder, what is in the way and the flag to change.
    """
    root = Path(folder)
    shown = str(folder) if shown is None else shown
    if not os.path.lexists(root):
        parent = root.parent
        while not os.path.lexists(parent) and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir():
            raise ExportError(f"cannot create output folder {shown!r}: {str(parent)!r} is a file; give a folder "
                              f"path with {flag}")
        return
    if not root.is_dir():
        raise ExportError(f"output {shown!r} is a file; give a folder path with {flag}")
    check_marker(root, shown, flag)
    marker = read_marker(root)
    if marker is None:
        entries = sorted(os.listdir(root))
        if entries:
            raise ExportError(f"output folder {shown!r} is not empty and was not written by auxfab (it has no "
                              f"{MARKER} marker): it holds {name_list(entries)}; auxfab overwrites nothing it did "
                              f"not write, so choose another (new or empty) folder with {flag}")
        return
    if marker.get("kind") != kind:
        raise ExportError(f"output folder {shown!r} holds an auxfab {marker.get('kind')} output, not a {kind} one; "
                          f"choose another folder with {flag}")
    names = list(names)
    listed = marker["files"]
    owned = _unchanged(root, names, listed)
    bad = conflicts(root, names, owned)
    if bad:
        raise ExportError(f"output folder {shown!r} holds {name_list(bad)}, which auxfab would overwrite but did "
                          f"not write (or which changed since); move it away or choose another folder with {flag}")


def _unchanged(root: Path, names: Iterable[str], listed: Mapping[str, list]) -> list[str]:
    """The ``names`` that are regular files (not links) as the marker's ``listed`` records them."""
    return [n for n in names if n in listed and os.path.isfile(root / n) and not os.path.islink(root / n)
            and file_record(root / n) in listed[n]]


def replaces_input(target: str | os.PathLike, inputs: Iterable[str | os.PathLike]) -> str | None:
    """The input among ``inputs`` that writing ``target`` would replace (the same file), or None.

    Compared as files (:func:`os.path.samefile`: hard links and ``./x`` too),
    or by resolved path when ``target`` does not exist yet; specs that are
    not files (``example:``, ``glyph:...``) never match.

    >>> replaces_input("/tmp/auxfab-doctest-none.json", ["example:"]) is None
    True
    """
    real = os.path.realpath(target)
    for spec in inputs:
        if not os.path.isfile(spec):
            continue
        try:
            if os.path.samefile(spec, target):
                return str(spec)
        except OSError:  # target does not exist yet (or cannot be reached)
            if os.path.realpath(spec) == real:
                return str(spec)
    return None


def write_files(folder: str | os.PathLike, files: Mapping[str, bytes], kind: str) -> None:
    """Write ``files`` (relative name -> content) into ``folder``, each atomically, and record them.

    A name may only replace a file the marker lists (unchanged since); any
    other existing entry at that name raises :class:`ExportError` and
    nothing is written.  ``folder`` gets a marker of ``kind`` when it has none.
    """
    from .atomic import atomic_path

    root = Path(folder)
    for n in files:
        resolve_inside(root, n)  # before anything is written
    with locked(root):
        doc = read_marker(root) or {"kind": kind, "files": {}}
        listed = {k: list(v) for k, v in doc["files"].items()}
        owned = _unchanged(root, files, listed)
        bad = conflicts(root, files, owned)
        if bad:
            raise ExportError(f"{name_list(str(root / b) for b in bad)} was not written by auxfab (or was changed "
                              f"since); auxfab does not overwrite it: move it away or choose another folder")
        records = {n: [len(data), hashlib.sha256(data).hexdigest()] for n, data in files.items()}
        extra = {k: v for k, v in doc.items() if k not in ("format", "kind", "note", "files")}
        # accept old and new versions while the files are replaced, the new ones only afterwards
        both = {**listed, **{n: [*(listed.get(n, []) if n in owned else []), r] for n, r in records.items()}}
        write_marker(root, doc.get("kind", kind), both, **extra)
        for n, data in files.items():
            with atomic_path(root / n) as tmp:
                tmp.write_bytes(data)
        write_marker(root, doc.get("kind", kind), {**listed, **{n: [r] for n, r in records.items()}}, **extra)


def remove_files(folder: str | os.PathLike, names: Iterable[str]) -> list[str]:
    """Delete those of ``names`` that are auxfab's in ``folder`` and drop them from its marker.

    A name whose file is listed but gone is dropped from the marker too; a
    file auxfab did not write, or that changed since, is kept (and stays
    listed, so that it is still never taken for auxfab's).  A name that is
    not inside ``folder`` (:func:`resolve_inside`: ``..``, an absolute path,
    a symbolic link on the way...) is never touched.  Returns the names
    deleted or dropped.
    """
    root = Path(folder)
    with locked(root):
        doc = read_marker(root)
        if doc is None:
            return []
        listed = {k: list(v) for k, v in doc["files"].items()}
        gone = []
        for n in names:
            if n not in listed or not is_inside(root, n):
                continue
            path = root / n
            if not os.path.lexists(path):
                gone.append(n)
            elif path.is_file() and not path.is_symlink() and file_record(path) in listed[n]:
                path.unlink()
                gone.append(n)
        if gone:
            extra = {k: v for k, v in doc.items() if k not in ("format", "kind", "note", "files")}
            write_marker(root, doc.get("kind", "run"), {k: v for k, v in listed.items() if k not in gone}, **extra)
    return gone

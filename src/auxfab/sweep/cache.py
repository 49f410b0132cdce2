"""The sweep's stage cache: optimize, repair and the deploy check once per input, not once per point.

Every point of a sweep fabricates the same input; only the joint keys and
sizes change, and those the stages before fabricate never see
(:func:`auxfab.pipeline.prepare` reads only
:data:`~auxfab.pipeline.PREPARE_FIELDS`).  The first point computes them
and stores the result, a :class:`~auxfab.pipeline.Prepared`, in the sweep's
folder; the later points, and a resumed sweep, read it and only rebuild the
joints and write the files.

``DIR/.cache/<key>.json``
    ``key`` hashes the input's content (the geometry hash of the sweep's
    identity, :func:`input_hash`), the values of the ``PREPARE_FIELDS`` but
    the input spec, the versions of auxfab and its geometry libraries and
    :data:`FORMAT`.  A sweep key that changes those fields (none of
    :data:`~auxfab.sweep.grid.RUN_KEYS` does today) thus gives its points
    entries of their own.  The entry holds the tessellation as an
    ``auxfab.tessellation/1`` document (floats written exactly), its
    metadata, the optimize report and the deploy summary: plain JSON, read
    back through the same readers as any tessellation file.

An entry is used only when the sweep folder's marker (:mod:`auxfab.io.ownership`)
lists it with its size and SHA-256, i.e. it is the file auxfab wrote, unchanged,
and it reads back as an entry of that key; anything else is ignored and the
stages run again.  Entries are written like the sweep's results files
(:func:`auxfab.io.ownership.write_files`: atomically, recorded in the marker,
never over a file auxfab did not write): a foreign or changed file at an
entry's name is kept, and the points run uncached with a warning.

Workers of the local pool or of Dask that want an entry at the same time
take an exclusive lock on ``DIR/.cache`` while they look it up and, on a
miss, compute and store it: the entry is computed once and the others read
it.  (Points whose entries differ therefore prepare one at a time.)

Entries written by another release of auxfab or of its geometry libraries
can never be read again (the versions are part of the key), so a sweep
deletes them before its points run (:func:`prune`); entries of the same
versions, for other options, are kept for a rerun that wants them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..core.errors import AuxfabError

if TYPE_CHECKING:
    from ..pipeline import Prepared, RunConfig

__all__ = ["FORMAT", "FOLDER", "input_hash", "stage_key", "entry_name", "read_entry", "write_entry", "prepared",
           "prune"]

#: ``format`` of a cache entry; part of the key, so entries of another layout are never read.  2: optimize fits
#: ``tessellate``'s pairs of figures to their inputs (:mod:`auxfab.design.fit`), so an entry of 1 holds another
#: tessellation for the same input and options (and a sweep prunes it).  3: the key's options hold ``merge`` and
#: ``fit``, which :class:`~auxfab.pipeline.RunConfig` now has, so no key reaches an entry of 2 any more.
FORMAT = "auxfab.sweep-cache/3"
#: The cache's folder inside a sweep folder.
FOLDER = ".cache"


def _sha(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()


def input_hash(tess: Any) -> str:
    """SHA-256 of a tessellation's geometry (points, anchors, frame, rotation, units), not of its report.

    The ``input`` part of :func:`auxfab.sweep.sweep_identity`.

    >>> from auxfab.io import read
    >>> tess = read("example:")
    >>> input_hash(tess) == input_hash(tess.replace(metadata={"report": {"seconds": 1}}))
    True
    """
    from ..io.jsonfmt import to_document

    return _sha({k: v for k, v in to_document(tess).items() if k != "report"})


def stage_key(input_sha: str, config: RunConfig) -> str:
    """The key of the entry that holds ``prepare(config)`` for the input of hash ``input_sha``.

    >>> from auxfab.pipeline import RunConfig
    >>> a = stage_key("0" * 64, RunConfig.of(joint_overrides={"clearance_mm": 0.3}, cell_mm=30))
    >>> a == stage_key("0" * 64, RunConfig.of(joint_overrides={"clearance_mm": 0.5}, cell_mm=50))
    True
    >>> a == stage_key("0" * 64, RunConfig.of(points=80))
    False
    """
    from ..core.provenance import library_versions
    from ..io.jsonfmt import json_safe
    from ..pipeline import PREPARE_FIELDS

    flat = config.flat()
    options = {f: flat[f] for f in PREPARE_FIELDS if f != "inputs"}  # the input counts by content
    return _sha({"format": FORMAT, "input": input_sha, "options": json_safe(options),
                 "versions": library_versions()})[:32]


def entry_name(key: str) -> str:
    """The entry's path relative to the sweep folder, as its marker lists it."""
    return f"{FOLDER}/{key}.json"


def write_entry(out: Path, key: str, value: Prepared) -> None:
    """Store ``value`` as the entry ``key`` of sweep folder ``out`` (atomically, recorded in its marker).

    Raises
    ------
    ExportError
        A file auxfab did not write (or that changed since) is at the entry's name.
    """
    from ..core.provenance import library_versions
    from ..io.jsonfmt import json_safe, to_document
    from ..io.ownership import write_files

    tess = value.tessellation
    doc = {"format": FORMAT, "key": key, "versions": library_versions(), "tessellation": to_document(tess),
           "metadata": json_safe(dict(tess.metadata)), "optimize": json_safe(value.optimize.to_dict()),
           "deploy": json_safe(value.deploy.to_dict())}
    data = (json.dumps(doc, allow_nan=False) + "\n").encode()
    write_files(out, {entry_name(key): data}, kind="sweep")


def read_entry(out: Path, key: str) -> Prepared | None:
    """The entry ``key`` of sweep folder ``out``; None when absent, not auxfab's, changed or not readable."""
    from ..io.ownership import is_inside, read_marker

    name = entry_name(key)
    path = out / name
    marker = read_marker(out)
    if marker is None or marker.get("kind") != "sweep" or path.is_symlink() or not is_inside(out, name):
        return None
    try:
        data = path.read_bytes()
    except OSError:
        return None
    if not _as_written(data, marker["files"].get(name, [])):
        return None  # not the file auxfab wrote there: never trusted
    try:
        return _from_document(json.loads(data), key, name)
    except (AuxfabError, KeyError, TypeError, ValueError, AttributeError):
        return None


def _as_written(data: bytes, records: list) -> bool:
    """``data`` is one of the versions the marker lists (``[size, sha256]`` records)."""
    return [len(data), hashlib.sha256(data).hexdigest()] in records


def _from_document(doc: Any, key: str, source: str) -> Prepared | None:
    from ..core.model import Tessellation
    from ..core.records import DeploySummary, OptimizeReport
    from ..io.jsonfmt import from_document
    from ..pipeline import Prepared

    if not isinstance(doc, dict) or doc.get("format") != FORMAT or doc.get("key") != key:
        return None
    tess = from_document(doc["tessellation"], source)
    if not isinstance(tess, Tessellation) or not isinstance(doc["metadata"], dict):
        return None
    deploy = doc["deploy"]
    return Prepared(tess.replace(metadata=doc["metadata"]), OptimizeReport.from_dict(doc["optimize"]),
                    DeploySummary.from_dict(deploy))


def prepared(out: Path, input_sha: str, config: RunConfig) -> Prepared:
    """``prepare(config)`` through the cache of sweep folder ``out``: read, or computed and stored.

    The result's ``cache`` says ``"hit"`` or ``"miss"``.  A cache that
    cannot be used (a foreign file at the entry's name, an unwritable
    folder) only costs the saving: the stages run, a warning goes to stderr.
    """
    from ..io.ownership import locked
    from ..pipeline import prepare

    key = stage_key(input_sha, config)
    folder = out / FOLDER
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        _warn(f"cannot create {str(folder)!r} ({exc.strerror or exc}); this point runs without the cache")
        return dataclasses.replace(prepare(config), cache="miss", key=key)
    with locked(folder):  # workers that want the same entry compute it once
        found = read_entry(out, key)
        if found is not None:
            return dataclasses.replace(found, cache="hit", key=key)
        fresh = prepare(config)
        try:
            write_entry(out, key, fresh)
        except (AuxfabError, OSError) as exc:
            _warn(_unusable(out / entry_name(key), exc))
    return dataclasses.replace(fresh, cache="miss", key=key)


def prune(out: Path) -> list[str]:
    """Delete the entries of sweep folder ``out`` that no key of this installation can reach.

    An entry is deleted when it is auxfab's (listed in the marker, unchanged)
    and its ``format`` or ``versions`` differ from this installation's, or
    it does not parse; a listed entry that is gone leaves the marker; a
    file auxfab did not write, or changed since, is kept, and so is anything
    a name reaches outside ``out`` (:func:`auxfab.io.ownership.resolve_inside`).  Returns the
    names deleted, relative to ``out``.

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     prune(Path(d))
    []
    """
    from ..core.provenance import library_versions
    from ..io.ownership import is_inside, locked, read_marker, remove_files

    folder = out / FOLDER
    if not folder.is_dir() or folder.is_symlink():
        return []
    with locked(folder):  # not while a worker stores an entry
        listed = (read_marker(out) or {}).get("files", {})
        now = library_versions()
        stale = []
        for name, records in listed.items():
            # the prefix alone is not enough: ".cache/../../v/data.csv" starts with it
            if not name.startswith(FOLDER + "/") or not is_inside(out, name):
                continue
            path = out / name
            if not os.path.lexists(path):
                stale.append(name)  # listed but gone: only the marker's line goes
                continue
            if not path.is_file() or path.is_symlink():
                continue
            data = path.read_bytes()
            if not _as_written(data, records):
                continue  # changed since auxfab wrote it: not auxfab's to delete
            try:
                doc = json.loads(data)
                current = doc.get("format") == FORMAT and doc.get("versions") == now
            except (ValueError, AttributeError):
                current = False
            if not current:
                stale.append(name)
        return remove_files(out, stale) if stale else []


def _unusable(path: Path, exc: Exception) -> str:
    """Why an entry could not be stored, and what to do."""
    if os.path.lexists(path):  # what read_entry refused: never replaced, since auxfab cannot tell it is its own
        return (f"{str(path)!r} is not the entry auxfab wrote there (it changed since, or auxfab did not write it), "
                f"so it is ignored and kept; this point ran without the cache (delete the file to let the sweep "
                f"cache again)")
    return f"{' '.join(str(exc).split())}; this point ran without the cache"


def _warn(message: str) -> None:
    print(f"auxfab: warning: sweep cache: {message}", file=sys.stderr, flush=True)

"""Joint parameter sweeps: a cartesian grid of runs, resumable, local or on Dask.

A sweep point is one full ``auxfab run`` with some preset keys or run
options changed.  Each point writes its own folder ``DIR/<point-id>/`` and,
last of all, ``DIR/<point-id>/row.json`` (atomically): a point whose row
exists is done, which is what makes an interrupted sweep resumable.
``results.csv`` and ``results.json`` are rewritten atomically after every
finished point, so they always hold complete rows only.

A sweep folder is marked as auxfab's (:mod:`auxfab.io.ownership`) with the
sweep's identity: hashes of the input tessellation, the grid, the run options
and the preset contents (:func:`sweep_identity`).  A rerun with another
configuration is refused instead of mixing the two; every ``row.json``
carries the same hash.  The sweep never overwrites a file it did not write.
A resume trusts a point's ``row.json`` only while the files the point's
marker lists are unchanged (:func:`~auxfab.sweep.results.done_row`); the
sweep's marker lists the point folders (``points``), so that a sweep over
other keys or values in the same folder removes the old points' folders and
plots, as far as auxfab wrote them (a user's file there stays).

Optimize, repair and the deploy check do not depend on the varied joint keys
and sizes: they run once per sweep and are kept in ``DIR/.cache/``
(:mod:`~auxfab.sweep.cache`), so the points only rebuild joints and files.

The package: :mod:`~auxfab.sweep.grid` (``--vary``, the grid, its caps),
:mod:`~auxfab.sweep.executors` (one point, the local pool, Dask),
:mod:`~auxfab.sweep.cache` (the stages before fabricate, once) and
:mod:`~auxfab.sweep.results` (rows, results files, plots); this module
checks a sweep folder and runs the points.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core.errors import SweepError
from .cache import FOLDER as CACHE
from .cache import input_hash, prune
from .executors import connect, dask_executor, interrupts_recorded, local_executor, run_point
from .grid import (
    MAX_POINTS,
    MAX_TOTAL,
    MAX_VALUES,
    RUN_KEYS,
    SweepPoint,
    check_keys,
    check_values,
    grid,
    parse_vary,
    point_id,
)
from .results import METRIC_COLUMNS, done_row, geometry_hash, plot_results, record_interrupted, write_results

__all__ = [
    "geometry_hash",
    "RUN_KEYS",
    "METRIC_COLUMNS",
    "SweepPoint",
    "parse_vary",
    "grid",
    "point_id",
    "sweep_identity",
    "connect",
    "MAX_POINTS",
    "MAX_VALUES",
    "MAX_TOTAL",
    "run_point",
    "sweep",
    "SweepExecution",
    "write_results",
    "plot_results",
]


@dataclass(frozen=True)
class SweepExecution:
    """How :func:`sweep` runs its points (none of it changes a row but ``cache``'s hit or miss).

    Attributes
    ----------
    workers : int or None
        Local processes (None: the number of cores); ignored with ``scheduler``.
    scheduler : str, distributed.Client or None
        A Dask scheduler address (or a client) to submit the points to.
    yes : bool
        Run a grid above :data:`MAX_POINTS` points (up to :data:`MAX_TOTAL`).
    progress : bool
        Report each finished point on stderr.
    cache : bool
        Optimize, repair and the deploy check once, in ``out_dir/.cache/``
        (:mod:`auxfab.sweep.cache`); False: at every point.
    on_row : callable or None
        Called with each finished point's row.
    """

    workers: int | None = None
    scheduler: Any = None
    yes: bool = False
    progress: bool = True
    cache: bool = True
    on_row: Callable[[dict], None] | None = None


def sweep(inputs: Sequence[str], joint: str, varies: Sequence[tuple[str, list]], out_dir: str | os.PathLike, *,
          grid_size: tuple[int, int] = (4, 4), options: Mapping[str, Any] | None = None,
          execution: SweepExecution = SweepExecution()) -> list[dict[str, Any]]:
    """Run every point of the grid that is not done yet; return all rows in grid order.

    Parameters
    ----------
    inputs : one or two input specs (``example:`` when empty)
    joint : preset name or path
    varies : ``[(key, values), ...]`` as from :func:`parse_vary`
    out_dir : folder for ``results.*``, plots and one folder per point
    grid_size : the patch of every point (``--grid``)
    options : run options of every point (flat, :meth:`auxfab.run_config.RunConfig.of`)
    execution : workers, scheduler, progress, the cache (:class:`SweepExecution`)

    Everything is checked before anything is written: the grid, the values,
    the input, the scheduler, and that ``out_dir`` holds no other sweep and
    no file of the sweep's names that the sweep did not write.  A Ctrl-C
    raises ``KeyboardInterrupt`` after the workers stopped; the points they
    were running are not recorded, so a rerun runs them.
    """
    from ..fab.joints import load_preset
    from ..io.atomic import ensure_dir
    from ..io.ownership import clean_stale

    ex = execution
    points_params = grid(varies, yes=ex.yes)
    keys = [k for k, _ in varies]
    preset = load_preset(joint)
    check_keys(preset, joint, keys)
    inputs = tuple(inputs) or ("example:",)
    rows_cols = (int(grid_size[0]), int(grid_size[1]))
    check_values(joint, varies, inputs, rows_cols, dict(options or {}), preset=preset)
    identity = sweep_identity(_check_inputs(inputs), rows_cols, dict(options or {}), preset)
    config = identity["config"]
    points = [SweepPoint(i, p, inputs, joint, rows_cols, dict(options or {}), str(out_dir), config,
                         identity["parts"]["input"], ex.cache) for i, p in enumerate(points_params)]
    rows = _check_folder(Path(out_dir), identity, points, keys)
    client, own = connect(ex.scheduler) if ex.scheduler is not None else (None, False)
    try:
        out = ensure_dir(out_dir)
        _mark_sweep(out, identity)
        _clear_stale(out, {p.id for p in points}, keys)  # another grid's points and plots, as auxfab wrote them
        clean_stale(out)
        if (out / CACHE).is_dir() and not (out / CACHE).is_symlink():
            clean_stale(out / CACHE)  # entries half written by a killed worker
            prune(out)  # entries of other releases, which no key reaches any more
        return _run_points(points, rows, keys, out, client, ex)
    finally:
        if own and client is not None:
            client.close()


def _run_points(points, rows, keys, out, client, ex: SweepExecution) -> list[dict[str, Any]]:
    todo = [p for p in points if p.id not in rows]
    order = [p.id for p in points]
    bar = _progress(len(points), len(rows), ex.progress)
    with interrupts_recorded():
        try:
            if todo:
                execute = dask_executor(todo, client) if client is not None else local_executor(
                    todo, ex.workers or os.cpu_count() or 1)
                for row in execute:
                    rows[row["point"]] = row
                    write_results(out, [rows[i] for i in order if i in rows], keys, total=len(points))
                    bar(row)
                    if ex.on_row is not None:
                        ex.on_row(row)
        except KeyboardInterrupt:
            record_interrupted(points, keys, out)
            raise
    all_rows = [rows[i] for i in order]
    write_results(out, all_rows, keys, total=len(points))
    plot_results(out, all_rows, keys)
    return all_rows


def sweep_identity(tess: Any, grid_size: tuple[int, int], options: Mapping[str, Any], preset: Any) -> dict[str, Any]:
    """What makes two sweeps the same: hashes of the input tessellation, grid, run options and preset.

    Only the geometry of the input counts (points, anchors, frame, rotation,
    units), not its timings; ``config`` hashes all four parts.
    """
    from ..io.jsonfmt import json_safe

    parts = {"grid": list(grid_size), "options": json_safe(dict(options)), "preset": json_safe(preset.as_dict())}
    hashes = {"input": input_hash(tess), **{k: _sha(v) for k, v in parts.items()}}
    return {"config": _sha(hashes)[:16], "parts": hashes}


def _sha(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()


_PART_NAMES = {"input": "input tessellation", "grid": "--grid", "options": "run options", "preset": "joint preset"}


def _check_folder(out: Path, identity: Mapping[str, Any], points: Sequence[SweepPoint],
                  keys: Sequence[str]) -> dict[str, dict]:
    """Refuse a folder that holds another sweep or foreign files at the sweep's names; the rows done."""
    from ..io.ownership import check_marker, file_record, name_list, read_marker

    if not out.exists():
        return {}
    if not out.is_dir():
        raise SweepError(f"output {str(out)!r} is a file; give a folder with -o")
    check_marker(out)  # a crafted marker that names files outside the folder: nothing there is touched
    marker = read_marker(out)
    if marker is not None and marker.get("kind") != "sweep":
        raise SweepError(f"{str(out)!r} holds an auxfab {marker.get('kind')} output, not a sweep; choose another "
                         f"folder with -o")
    theirs = (marker or {}).get("sweep")
    if isinstance(theirs, dict) and theirs.get("config") != identity["config"]:
        differ = [_PART_NAMES[k] for k in _PART_NAMES
                  if (theirs.get("parts") or {}).get(k) != identity["parts"][k]] or ["configuration"]
        verb = "differs" if len(differ) == 1 else "differ"
        raise SweepError(f"{str(out)!r} holds a sweep of another configuration (its {', '.join(differ)} "
                         f"{verb}); auxfab never mixes two sweeps: choose another folder with -o, or delete "
                         f"{str(out)!r} to start over")
    listed = (marker or {}).get("files", {})
    foreign = [n for n in ("results.csv", "results.json", *(f"plot_{k}.png" for k in keys))
               if os.path.lexists(out / n) and not (os.path.isfile(out / n) and not os.path.islink(out / n)
                                                     and file_record(out / n) in listed.get(n, []))]
    cache = out / CACHE
    if os.path.lexists(cache) and (cache.is_symlink() or not cache.is_dir()):  # the entries go in a real folder
        foreign.append(CACHE)
    rows: dict[str, dict] = {}
    for p in points:
        folder = out / p.id
        if not os.path.lexists(folder):
            continue
        done = done_row(p)
        if done is not None:
            rows[p.id] = done
        elif (folder.is_symlink() or not folder.is_dir() or not _row_is_ours(folder)
              or (any(folder.iterdir()) and (read_marker(folder) or {}).get("kind") != "run")):
            foreign.append(p.id + ("/" if folder.is_dir() else ""))
    if foreign:
        raise SweepError(f"{str(out)!r} holds {name_list(foreign)}, which this sweep would overwrite but did not "
                         f"write; move it away or choose another folder with -o")
    return rows


def _row_is_ours(folder: Path) -> bool:
    """``folder`` has no ``row.json``, or the one its marker lists, unchanged (a rerun may replace it)."""
    from ..io.ownership import file_record, read_marker

    path = folder / "row.json"
    if not os.path.lexists(path):
        return True
    listed = (read_marker(folder) or {}).get("files", {}).get("row.json", [])
    return path.is_file() and not path.is_symlink() and file_record(path) in listed


def _clear_stale(out: Path, ids: set[str], keys: Sequence[str]) -> None:
    """Remove what an earlier sweep in ``out`` wrote for points and keys this one no longer has; record ``ids``.

    The sweep's marker lists the point folders its sweeps made (``points``)
    and the plots.  Of a point folder that is not among ``ids``, only the
    files its own marker lists, unchanged, are removed (then the marker and
    the folders left empty); a user's file keeps the folder.  A plot of a
    key not in ``keys`` goes the same way.  Names that do not stay inside
    ``out`` are never touched (:func:`auxfab.io.ownership.resolve_inside`).
    """
    from ..io.ownership import is_inside, locked, read_marker, remove_files, write_marker

    marker = read_marker(out)
    if marker is None:
        return
    old = marker.get("points")
    for pid in old if isinstance(old, list) else []:
        if isinstance(pid, str) and pid not in ids and "/" not in pid and pid != CACHE and is_inside(out, pid):
            _remove_point_folder(out / pid)
    plots = [n for n in marker["files"] if re.fullmatch(r"plot_.+\.png", n) and n not in
             {f"plot_{k}.png" for k in keys}]
    if plots:
        remove_files(out, plots)
    with locked(out):
        doc = read_marker(out) or marker
        extra = {k: v for k, v in doc.items() if k not in ("format", "kind", "note", "files", "points")}
        write_marker(out, doc.get("kind", "sweep"), doc["files"], **extra, points=sorted(ids))


def _remove_point_folder(folder: Path) -> None:
    """Remove the files a point's marker lists, unchanged; then the marker and the folders, if nothing else is left."""
    from ..io.ownership import MARKER, read_marker, remove_files

    if folder.is_symlink() or not folder.is_dir():
        return
    marker = read_marker(folder)
    if marker is None or marker.get("kind") != "run":
        return  # not a folder auxfab wrote
    remove_files(folder, list(marker["files"]))
    left = read_marker(folder)
    dirs, others = [], []
    for root, subdirs, files in os.walk(folder):  # links are listed, never followed
        dirs.append(Path(root))
        others += [Path(root) / f for f in files] + [Path(root) / d for d in subdirs if os.path.islink(Path(root) / d)]
    if left is None or left["files"] or others != [folder / MARKER]:
        return  # a user's file (or one auxfab wrote that changed since) keeps the folder and its marker
    (folder / MARKER).unlink()
    with contextlib.suppress(OSError):  # a file that appeared meanwhile keeps its folder
        for d in sorted(dirs, key=lambda p: -len(p.parts)):
            d.rmdir()


def _mark_sweep(out: Path, identity: Mapping[str, Any]) -> None:
    """Give ``out`` a sweep marker that records the sweep's identity (once)."""
    from ..io.ownership import read_marker, write_marker

    marker = read_marker(out)
    if marker is None or not isinstance(marker.get("sweep"), dict):
        files = (marker or {}).get("files", {})
        write_marker(out, "sweep", files, sweep=dict(identity))


def _check_inputs(inputs: Sequence[str]) -> Any:
    """Read the input once, so that a bad file is refused before any point runs; the tessellation."""
    from ..inputs import load

    return load(list(inputs))


def _progress(total: int, done: int, enabled: bool) -> Callable[[dict], None]:
    state = {"n": done}
    if enabled:
        print(f"sweep: {total} points, {done} already done", file=sys.stderr)

    def tick(row: dict) -> None:
        state["n"] += 1
        if enabled:
            print(f"sweep: [{state['n']}/{total}] {row['point']}: {row['status']} ({row.get('wall_s', 0):.1f} s)",
                  file=sys.stderr, flush=True)

    return tick

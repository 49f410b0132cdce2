"""Sweep results: the rows, ``results.csv`` / ``results.json`` and the plots.

A row is a point's parameters, its status and :data:`METRIC_COLUMNS`, the
metrics coming from :meth:`auxfab.pipeline.RunResult.metrics`, and whether
the point reused the sweep's stage cache (``cache``: ``hit``, ``miss`` or
``off``; empty when the point failed before it got there).
"""

from __future__ import annotations

import csv
import io as _io
import json
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..fab.parts import geometry_hash
from .grid import SweepPoint

__all__ = ["METRIC_COLUMNS", "geometry_hash", "write_results", "plot_results", "read_row", "done_row", "files_intact",
           "record_interrupted"]

#: Metric columns of a result row, in order.
METRIC_COLUMNS = (
    "theta_min_deg", "theta_max_deg", "max_interference_mm3", "min_wall_mm", "peak_bridge_strain",
    "total_volume_mm3", "part_count", "geometry_sha1", "wall_s",
)


def read_row(point: SweepPoint) -> dict[str, Any] | None:
    """The ``row.json`` of ``point``'s folder when it is a row of this very sweep and point, else None."""
    path = Path(point.out_dir) / point.id / "row.json"
    if not path.is_file() or path.is_symlink():
        return None
    try:
        row = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return row if isinstance(row, dict) and row.get("point") == point.id and row.get("config") == point.config \
        else None


def done_row(point: SweepPoint) -> dict[str, Any] | None:
    """The row of a point done earlier by this very sweep, or None: then the point runs (again).

    A row counts only while the point's files are as auxfab wrote them: every
    file its folder's marker lists (the run's files and ``row.json``) is still
    there with the size and SHA-256 recorded, and an ``ok`` row's folder holds
    its ``manifest.json``.  A point whose files were deleted or changed thus
    runs again (a changed file is then the user's, and the run refuses to
    overwrite it: the point's status says so).
    """
    row = read_row(point)
    return row if row is not None and files_intact(Path(point.out_dir) / point.id, row.get("status") == "ok") \
        else None


def files_intact(folder: Path, complete: bool) -> bool:
    """Every file ``folder``'s marker lists is there as recorded; ``complete``: a run's manifest among them."""
    from ..io.ownership import file_record, is_inside, read_marker

    marker = read_marker(folder)
    if marker is None or marker.get("kind") != "run":
        return not complete
    listed = marker["files"]
    if complete and "manifest.json" not in listed:
        return False
    for name, records in listed.items():
        path = folder / name
        if not is_inside(folder, name) or path.is_symlink() or not path.is_file():
            return False
        if not any(r[0] == os.path.getsize(path) for r in records) or file_record(path) not in records:
            return False
    return True


def write_results(out_dir: str | os.PathLike, rows: Sequence[Mapping[str, Any]], keys: Sequence[str], *,
                  total: int | None = None) -> None:
    """Write ``results.csv`` and ``results.json`` atomically (rows in grid order).

    ``total`` is the number of points of the sweep (default: ``len(rows)``);
    ``results.json`` says ``"complete": false`` while rows are missing, so a
    reader of a file written during the run knows that points are pending.
    """
    from ..core.provenance import library_versions
    from ..io.ownership import write_files

    total = len(rows) if total is None else int(total)
    columns = ["point", *keys, "status", *METRIC_COLUMNS, "cache", "folder"]
    buf = _io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in columns})
    doc = json.dumps({"complete": len(rows) >= total, "points_total": total,
                      "versions": library_versions(), "columns": columns,
                      "rows": [{k: r.get(k) for k in columns} for r in rows]}, indent=1)
    # never over a results file that this sweep did not write (the user's own results.csv)
    write_files(out_dir, {"results.csv": buf.getvalue().encode(), "results.json": doc.encode()}, kind="sweep")


def plot_results(out_dir: str | os.PathLike, rows: Sequence[Mapping[str, Any]], keys: Sequence[str]) -> list[Path]:
    """One PNG per varied key: the main metrics of the ``ok`` rows against it.

    Like :func:`write_results`, never replaces a file the folder's marker does not list.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io.ownership import write_files

    metrics = [m for m in METRIC_COLUMNS if m not in ("wall_s", "geometry_sha1")]
    ok = [r for r in rows if r.get("status") == "ok"]
    written = []
    for key in keys:
        xs_all = [r.get(key) for r in ok]
        if not xs_all or not all(isinstance(x, (int, float)) for x in xs_all):
            continue
        shown = [m for m in metrics if any(isinstance(r.get(m), (int, float)) for r in ok)]
        if not shown:
            continue
        fig, axes = plt.subplots(1, len(shown), figsize=(3.2 * len(shown), 3.0), squeeze=False)
        for ax, m in zip(axes[0], shown):
            pts = sorted((r[key], r[m]) for r in ok if isinstance(r.get(m), (int, float)))
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o", ms=4)
            ax.set_xlabel(key)
            ax.set_title(m, fontsize=9)
            ax.grid(alpha=0.3)
        fig.tight_layout()
        png = _io.BytesIO()
        fig.savefig(png, dpi=90, format="png")
        plt.close(fig)
        write_files(out_dir, {f"plot_{key}.png": png.getvalue()}, kind="sweep")
        written.append(Path(out_dir) / f"plot_{key}.png")
    return written


def record_interrupted(points: Sequence[SweepPoint], keys: Sequence[str], out: Path) -> None:
    """After a Ctrl-C: results of every point done (its ``row.json``, whoever reported it) and a note."""
    from ..io.ownership import signals_deferred

    with signals_deferred():  # a second Ctrl-C must not cut the results file short
        done = [row for row in map(done_row, points) if row is not None]
        if done:
            write_results(out, done, keys, total=len(points))
    print(f"sweep: interrupted with {len(done)} of {len(points)} points done; run the same command again "
          f"to run the others", file=sys.stderr, flush=True)

"""Process pools where they pay: how many jobs a build may use, and a map over worker processes.

A build asks for ``jobs`` (an int, or ``"auto"``: the CPUs this process may
run on, from four of them on; one below that, where a pool does not pay).
:func:`map_jobs` runs in this process when one job is asked for, when there
is one task, or when this process may not have children (a sweep's worker
processes are daemons); otherwise in a pool of worker processes started by a
fork server. The fork server is a fresh interpreter that imports the modules
the tasks need once and forks each worker from itself: workers start in
milliseconds, and never inherit this process's threads (a plain ``fork`` of
a process whose geometry kernel has started its thread pool can deadlock).

>>> resolve_jobs(1), resolve_jobs("auto") >= 1
(1, True)
>>> map_jobs(abs, [-1, 2, -3], jobs=1)
[1, 2, 3]
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from typing import Any

from .errors import FabricationError

__all__ = ["cpus", "resolve_jobs", "map_jobs"]


def cpus() -> int:
    """CPUs this process may run on (its affinity, where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


#: ``"auto"`` starts a pool from this many CPUs on.  Below it the pool does not pay: on 2 CPUs a 4x4
#: snap-ring panel's 14 distinct parts took 1.35-2.06 s in two processes against 1.50-1.65 s in one
#: (manifold3d's own threads already keep a second CPU partly busy, and the fork server starts first).
AUTO_FROM = 4


def resolve_jobs(jobs: int | str) -> int:
    """``jobs`` as a number of processes; refuses anything below 1.

    ``"auto"`` is :func:`cpus` from :data:`AUTO_FROM` CPUs on, else 1.
    """
    if jobs == "auto":
        return cpus() if cpus() >= AUTO_FROM else 1
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise FabricationError(f"jobs {jobs!r} must be a whole number of at least 1, or \"auto\"")
    return jobs


def map_jobs(fn: Callable[[Any], Any], tasks: Sequence[Any], *, jobs: int = 1,
             preload: Sequence[str] = ()) -> list:
    """``[fn(t) for t in tasks]``, in up to ``jobs`` worker processes where that can run.

    ``fn`` and the tasks must pickle (``fn`` a module-level function);
    ``preload`` names the modules the fork server imports once for all its
    workers.  An exception raised by a task is raised here.
    """
    import multiprocessing

    n = min(int(jobs), len(tasks))
    if n <= 1 or multiprocessing.current_process().daemon:
        return [fn(t) for t in tasks]
    from concurrent.futures import ProcessPoolExecutor

    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(list(preload))
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
        return list(pool.map(fn, tasks))

"""Running sweep points: one point (:func:`run_point`), the local process pool with its Ctrl-C handling, Dask.

A point interrupted half way is never recorded (:class:`_Interrupt`); the
local pool stops its workers on Ctrl-C and a second Ctrl-C does not wait for
them; on Dask no new point starts and running ones finish.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from ..core.errors import AuxfabError, SweepError
from .grid import RUN_KEYS, SweepPoint
from .results import METRIC_COLUMNS

__all__ = ["run_point", "connect", "local_executor", "dask_executor", "interrupts_recorded"]

class _Interrupt:
    """This process's Ctrl-C state while it runs sweep points.

    A point interrupted half way must not be recorded: its run may have
    failed only because of the interrupt (a ``KeyboardInterrupt`` inside an
    import leaves a half-initialised module behind, and later calls fail with
    an ``AttributeError``).  Once a SIGINT arrived, no point of this process
    is recorded and no new point starts.  In a pool worker the signal raises
    only while a point runs, and only once, so that a second signal cannot
    break the clean-up of the first.
    """

    requested = False
    running = False
    always_raise = True

    @classmethod
    def handler(cls, signum, frame) -> None:
        first = not cls.requested
        cls.requested = True
        if cls.always_raise or (first and cls.running):
            raise KeyboardInterrupt


def _worker_init() -> None:
    """Pool worker start: take SIGINT through :class:`_Interrupt`, then let it in (it starts blocked).

    The worker runs points the way the ``auxfab`` command does, with fewer full collections
    (:data:`auxfab.cli.FULL_COLLECTION_EVERY`).
    """
    import signal

    from ..cli import fewer_full_collections

    fewer_full_collections()
    _Interrupt.always_raise = False
    signal.signal(signal.SIGINT, _Interrupt.handler)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def run_point(point: SweepPoint, jobs: int | str = 1) -> dict[str, Any]:
    """Run one point and return its row; a failure becomes the row's status.

    ``jobs`` builds the point's parts in that many processes
    (:mod:`auxfab.core.parallel`): the serial executor's points use the CPUs the
    sweep's workers would, pools and Dask run one job per point.

    Writes ``<out_dir>/<id>/`` through the pipeline and ``row.json`` last (recorded in the folder's marker);
    the stages before fabricate come through the sweep's cache
    (:mod:`auxfab.sweep.cache`) unless ``point.cache`` is false, and the
    row's ``cache`` says ``hit``, ``miss`` or ``off``.  An interrupt
    (Ctrl-C) raises ``KeyboardInterrupt`` and records nothing, so that a
    rerun runs the point again.
    """
    from ..io.ownership import write_files
    from ..pipeline import RunConfig, run

    folder = Path(point.out_dir) / point.id
    row: dict[str, Any] = {"point": point.id, **dict(point.params)}
    used = None
    t0 = time.perf_counter()
    joint_overrides = {k: v for k, v in point.params.items() if k not in RUN_KEYS}
    run_options = {**dict(point.options), **{k: v for k, v in point.params.items() if k in RUN_KEYS}}
    if "cell_mm" in run_options:  # a cell the sweep varies is a point's value: built as given or refused
        run_options.setdefault("cell_search", False)
    _Interrupt.running = True
    try:
        if _Interrupt.requested:
            raise KeyboardInterrupt
        config = RunConfig.of(inputs=tuple(point.inputs), joint=point.joint, joint_overrides=joint_overrides,
                              grid=point.grid, output=str(folder), progress=False, clean_stale=False,
                              jobs=jobs, **run_options)
        stages = _prepared(point, config)
        used = "off" if stages is None else stages.cache
        result = run(config, stages)
        row.update(status="ok", **result.metrics())
    except AuxfabError as exc:
        row.update(status=" ".join(str(exc).split()), **{k: None for k in METRIC_COLUMNS})
    except Exception as exc:  # a crashing point is recorded; the sweep goes on
        row.update(status=f"internal error: {type(exc).__name__}: {' '.join(str(exc).split())}",
                   **{k: None for k in METRIC_COLUMNS})
    finally:
        _Interrupt.running = False
    if _Interrupt.requested:  # whatever the point returned, it ran while being interrupted
        raise KeyboardInterrupt
    row["cache"] = used
    row["wall_s"] = round(time.perf_counter() - t0, 3)
    row["folder"] = str(folder)
    row["config"] = point.config
    folder.mkdir(parents=True, exist_ok=True)
    # recorded in the point's marker: a resume checks it with the run's files, a later sweep may remove it
    write_files(folder, {"row.json": json.dumps(row, indent=1).encode()}, kind="run")
    return row


def _prepared(point: SweepPoint, config: Any) -> Any:
    """The point's stages before fabricate through the sweep's cache (None: ``run`` computes them)."""
    from . import cache

    if not point.cache or not point.out_dir:
        return None
    input_sha = point.input_sha
    if not input_sha:  # a point made by hand: its sweep did not hash the input
        from ..inputs import load

        input_sha = cache.input_hash(load(list(point.inputs)))
    return cache.prepared(Path(point.out_dir), input_sha, config)


@contextlib.contextmanager
def interrupts_recorded():
    """Route this (main) process's SIGINT through :class:`_Interrupt` while the block runs."""
    import signal
    import threading

    _Interrupt.requested = False
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, _Interrupt.handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _Interrupt.requested = False  # the next sweep of this process starts afresh


def local_executor(points: Sequence[SweepPoint], workers: int) -> Iterator[dict[str, Any]]:
    if workers <= 1:
        for p in points:
            yield run_point(p, jobs="auto")
        return
    import multiprocessing as mp
    import signal
    from concurrent.futures import ProcessPoolExecutor

    ctx = mp.get_context("spawn")  # no forked copies of threads or open handles
    before = set(mp.active_children())
    # workers inherit a blocked SIGINT and let it in once _worker_init has set their handler: a Ctrl-C
    # while they start is held, not a traceback from their bootstrap
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)
        futures = [pool.submit(run_point, p) for p in points]
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    procs = [p for p in mp.active_children() if p not in before]
    try:
        yield from _results_until_interrupt(futures)
    except BaseException:  # Ctrl-C (or the consumer stopped): stop the workers, let them clean up
        for f in futures:
            f.cancel()
        _signal_all(procs, signal.SIGINT)
        try:
            pool.shutdown(wait=True, cancel_futures=True)
        except KeyboardInterrupt:  # a second Ctrl-C: do not wait for them
            _signal_all(procs, signal.SIGKILL)
            pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _results_until_interrupt(futures: list) -> Iterator[dict[str, Any]]:
    """Yield the futures' results as they complete; a Ctrl-C raises ``KeyboardInterrupt`` here, between waits.

    The parent's SIGINT handler only sets a flag while the pool runs: a
    KeyboardInterrupt raised wherever the signal lands (inside a weakref
    callback of the pool's machinery, say) would print a traceback of its own.
    """
    import signal
    import threading
    from concurrent.futures import FIRST_COMPLETED, wait

    stop = threading.Event()
    own = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, lambda *_: stop.set()) if own else None
    try:
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=0.1, return_when=FIRST_COMPLETED)
            for f in done:  # points that finished are recorded, even after a Ctrl-C
                yield f.result()
            if stop.is_set():
                raise KeyboardInterrupt
    finally:
        if own:
            signal.signal(signal.SIGINT, previous)


def _signal_all(procs: Sequence[Any], signum: int) -> None:
    for proc in procs:
        with contextlib.suppress(ProcessLookupError, TypeError):
            if proc.pid is not None and proc.is_alive():
                os.kill(proc.pid, signum)


def _require_distributed() -> None:
    """``--scheduler`` needs dask.distributed, an optional extra: say what to install, before any work."""
    import importlib.util

    if importlib.util.find_spec("distributed") is None:
        raise SweepError("a Dask scheduler needs dask.distributed, which is not installed; "
                         "install it with pip install 'auxfab[cluster]', or run the sweep locally without it")


def connect(scheduler: Any, timeout: float = 10.0) -> tuple[Any, bool]:
    """A ``distributed.Client`` for ``scheduler`` (an address or a client) and whether we own it.

    A malformed address, a refused connection or a scheduler that does not
    answer within ``timeout`` seconds raises :class:`SweepError`, and so does
    a missing dask.distributed (an optional extra).
    """
    _require_distributed()
    from distributed import Client

    if isinstance(scheduler, Client):
        return scheduler, False
    address = str(scheduler)
    host, port = _parse_scheduler(address)
    if host is not None:  # a refused port or an unknown host fails at once, not after the timeout
        import socket

        try:
            socket.create_connection((host, port), timeout=timeout).close()
        except OSError as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {address!r}: "
                             f"{exc.strerror or type(exc).__name__}; check --scheduler and that the scheduler "
                             f"runs") from None
    try:
        return Client(address, timeout=f"{timeout:g}s"), True
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(f"cannot reach the Dask scheduler at {address!r}: {' '.join(str(exc).split())}") from None


def _parse_scheduler(address: str) -> tuple[str | None, int | None]:
    """Check a scheduler address; its TCP host and port (None for other transports)."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port
    from distributed.comm.registry import backends

    hint = "give tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786"
    try:
        scheme, loc = parse_address(address)
        if scheme not in backends:
            raise ValueError(f"unknown scheme {scheme!r}")
        if scheme not in ("tcp", "tls"):
            return None, None
        host, port = parse_host_port(loc)
    except (ValueError, TypeError) as exc:
        raise SweepError(f"--scheduler {address!r} is not a Dask scheduler address ({exc}); {hint}") from None
    if not host or not 0 < int(port) < 65536:
        raise SweepError(f"--scheduler {address!r} is not a Dask scheduler address (port {port} is out of "
                         f"range 1-65535); {hint}")
    return host, int(port)


def dask_executor(points: Sequence[SweepPoint], client: Any) -> Iterator[dict[str, Any]]:
    from distributed import as_completed

    futures = client.map(run_point, list(points), pure=False, key=[f"auxfab-{p.id}-{p.index}" for p in points])
    try:
        for f in as_completed(futures):
            yield f.result()
    except BaseException:  # Ctrl-C: no new point starts; running ones finish and are recorded
        client.cancel(futures)
        raise

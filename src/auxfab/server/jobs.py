"""Long work of the editor (optimize, tessellate, run) in a pool of worker processes.

Each job gets its own temporary folder under the manager's root, made by the
server (the client never names a path); the worker writes its progress there
(``progress.json``, replaced atomically) and the server streams it to the page.
At most :data:`limits.MAX_JOBS` jobs run at once, one per pool worker; one more
is refused with :class:`Busy` (the page gets a 503), so a request never waits
for a free worker.

A job is cancelled with a ``cancel`` file in its folder and ``SIGUSR1`` to the
worker running it (its pid is in ``pid``): the worker's handler raises
:class:`JobCancelled` inside the job, between two Python bytecodes, only while
that job is the one running, so the worker itself lives on.  A finished job's
folder is removed after its download or after :data:`limits.JOB_TTL_S`; a job
that runs longer than that is cancelled.
"""

from __future__ import annotations

import contextlib
import functools
import json
import os
import secrets
import shutil
import signal
import tempfile
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core.errors import AuxfabError
from . import limits

__all__ = ["Busy", "JobCancelled", "Job", "JobManager", "KINDS"]

#: What a job may be.
KINDS = ("optimize", "tessellate", "run")


class Busy(AuxfabError, RuntimeError):
    """Every worker is taken: try again when a job finishes."""


class JobCancelled(BaseException):
    """The job was cancelled (from the page, or because it ran too long).

    A ``BaseException``, like ``KeyboardInterrupt``: no ``except Exception`` of a
    stage may swallow it, and the pipeline's clean-up (``except BaseException``)
    still runs.
    """


# -- the worker side -----------------------------------------------------------

_RUNNING: str | None = None  # the folder of the job this worker is running


def _on_cancel(signum: int, frame: Any) -> None:
    if _RUNNING is not None and os.path.exists(os.path.join(_RUNNING, "cancel")):
        raise JobCancelled("the job was cancelled")


def _worker_init() -> None:
    signal.signal(signal.SIGUSR1, _on_cancel)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C in the terminal stops the server, which ends the pool


def _write_progress(folder: str, fraction: float, message: str) -> None:
    tmp = os.path.join(folder, ".progress.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump({"fraction": round(float(fraction), 3), "message": message}, f)
    os.replace(tmp, os.path.join(folder, "progress.json"))


#: ``auxfab run``'s progress lines (its stage descriptions) and the fraction done when each starts.
_RUN_STAGES = (("reading", 0.02), ("optimize", 0.05), ("deploy check", 0.35), ("repair", 0.45),
               ("fabricate", 0.5), ("writing", 0.8), ("writing assembly.step", 0.95))


class _StageLines:
    """A stand-in for stderr that turns the pipeline's ``auxfab: STAGE ...`` lines into progress."""

    def __init__(self, folder: str) -> None:
        self.folder = folder
        self.buffer = ""

    def write(self, text: str) -> int:
        self.buffer += text
        while "\n" in self.buffer:
            line, self.buffer = self.buffer.split("\n", 1)
            self._line(line.strip())
        return len(text)

    def _line(self, line: str) -> None:
        if not line.startswith("auxfab: ") or " done in " in line:
            return
        what = line[len("auxfab: "):].removesuffix(" ...")
        fraction = max((f for name, f in _RUN_STAGES if what.startswith(name)), default=None)
        if fraction is not None:
            _write_progress(self.folder, fraction, what)

    def flush(self) -> None:
        pass


def _optimize(folder: str, payload: dict) -> dict:
    from ..design.optimization import optimize_stages
    from .editor import read_tessellation, stages_view, view

    tess = read_tessellation(payload["tessellation"])
    _write_progress(folder, 0.1, "optimize: frame template, ARAP, merge, contour optimization")
    result = optimize_stages(tess)
    out = view(result.tessellation)
    return {**out, "stages": stages_view(result), "report": result.report.to_dict()}


def _tessellate(folder: str, payload: dict) -> dict:
    from ..inputs import load
    from .editor import view

    _write_progress(folder, 0.1, "tessellate: anchor search")
    out = view(load(list(payload["inputs"]), points=100))  # names relative to the job's folder (the cwd)
    report = out["tessellation"].get("report")
    shown = dict(zip(payload["inputs"], payload.get("shown") or payload["inputs"]))
    if isinstance(report, dict) and isinstance(report.get("tessellate"), dict):
        names = report["tessellate"].get("inputs") or []
        report["tessellate"]["inputs"] = [shown.get(n, n) for n in names]  # the client's file names
    return out


def _run(folder: str, payload: dict) -> dict:
    from ..io import jsonfmt
    from ..pipeline import RunConfig
    from ..pipeline import run as run_pipeline
    from .editor import read_tessellation

    tess = read_tessellation(payload["tessellation"])
    source = "design.json"  # relative to the job's folder (the cwd): the manifest's input names no server path
    with open(os.path.join(folder, source), "w", encoding="utf-8") as f:
        f.write(jsonfmt.dumps(tess))
    out = os.path.join(folder, "out")
    config = RunConfig.of(inputs=(source,), output=out, progress=True, clean_stale=False, **payload["options"])
    with contextlib.redirect_stderr(_StageLines(folder)):
        result = run_pipeline(config)
    m = result.manifest
    files = sorted(str(p.relative_to(result.output)) for p in result.files)
    return {"files": files, "checks": m["checks"], "angle_range_deg": m.get("angle_range_deg"),
            "assembly_angle_deg": m.get("assembly_angle_deg"), "joint": m["joint"].get("kind")}


_WORK = {"optimize": _optimize, "tessellate": _tessellate, "run": _run}


def work(kind: str, folder: str, payload: dict) -> dict:
    """Run one job in a worker: ``{"result": ...}``, or ``{"error": ..., "cancelled": bool}``.

    Bad input (an :class:`AuxfabError`) gives the CLI's one-line message; a
    bug gives ``internal error: ...`` (the server logs nothing else).
    """
    global _RUNNING
    from ..cli import error_text

    with open(os.path.join(folder, "pid"), "w", encoding="utf-8") as f:
        f.write(str(os.getpid()))
    _RUNNING = folder
    try:
        if os.path.exists(os.path.join(folder, "cancel")):
            raise JobCancelled("the job was cancelled")
        with contextlib.chdir(folder):  # a worker runs one job at a time: its cwd is that job's
            result = _WORK[kind](folder, payload)
        _RUNNING = None
        _write_progress(folder, 1.0, "done")
        return {"result": result}
    except JobCancelled:
        return {"error": "the job was cancelled", "cancelled": True}
    except AuxfabError as exc:
        return {"error": error_text(exc), "cancelled": False}
    except Exception as exc:  # a bug: one line for the page, as the CLI says it
        return {"error": f"internal error: {type(exc).__name__}: {exc} (a bug in auxfab)", "cancelled": False}
    finally:
        _RUNNING = None


# -- the server side -----------------------------------------------------------

@dataclass(eq=False)
class Job:
    """One job: its folder, its future and, once finished, its outcome."""

    id: str
    kind: str
    folder: Path
    future: Future | None = None
    started: float = field(default_factory=time.monotonic)
    finished: float | None = None
    outcome: dict | None = None

    @property
    def state(self) -> str:
        """``running``, ``done``, ``failed`` or ``cancelled``."""
        if self.outcome is None:
            return "running"
        if "result" in self.outcome:
            return "done"
        return "cancelled" if self.outcome.get("cancelled") else "failed"

    def progress(self) -> dict:
        """``fraction`` (0 to 1) and ``message`` as the worker last wrote them."""
        try:
            return json.loads((self.folder / "progress.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return {"fraction": 0.0, "message": "waiting for a worker"}

    def status(self) -> dict:
        """What ``GET /api/jobs/{id}`` answers."""
        doc: dict[str, Any] = {"id": self.id, "kind": self.kind, "state": self.state, **self.progress()}
        if self.outcome is not None and self.state != "done":
            doc["error"] = self.outcome["error"]
        return doc


@dataclass(eq=False)
class Slot:
    """A job slot taken before the work is known (an upload being read and decoded); see :meth:`JobManager.reserve`."""

    used: bool = False
    released: bool = False


class JobManager:
    """The worker pool, the jobs and their folders (under one temporary root, removed by :meth:`shutdown`).

    A slot is a running job or a :class:`Slot` reserved for one (an upload being read and decoded):
    at most :attr:`max_jobs` of them at once.
    """

    def __init__(self, max_jobs: int | None = None, ttl_s: float | None = None) -> None:
        self.max_jobs = limits.MAX_JOBS if max_jobs is None else max_jobs
        self.ttl_s = limits.JOB_TTL_S if ttl_s is None else ttl_s
        self.root = Path(tempfile.mkdtemp(prefix="auxfab-serve-"))
        self.jobs: dict[str, Job] = {}
        self.reserved = 0
        self._downloads: dict[str, int] = {}
        self._pool: ProcessPoolExecutor | None = None
        self._lock = threading.Lock()

    def _executor(self) -> ProcessPoolExecutor:
        import multiprocessing

        if self._pool is None:
            # spawn: the server runs threads, which a forked worker would inherit half-way
            self._pool = ProcessPoolExecutor(self.max_jobs, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=_worker_init)
        return self._pool

    def new_folder(self) -> Path:
        """A fresh folder for a job's inputs (the job takes it over in :meth:`submit`)."""
        return Path(tempfile.mkdtemp(prefix="job-", dir=self.root))

    def _busy(self) -> Busy:
        return Busy(f"busy: {self.max_jobs} job(s) or uploads are running, the most this server runs at once; "
                    f"try again when one finishes")

    def reserve(self) -> Slot:
        """Take a slot for work to come (:class:`Busy` when every slot is taken); give it to :meth:`submit`
        or back with :meth:`release`."""
        self.expire()
        with self._lock:
            if self._taken() >= self.max_jobs:
                raise self._busy()
            self.reserved += 1
        return Slot()

    def release(self, slot: Slot) -> None:
        """Give back a slot that started no job."""
        with self._lock:
            if not (slot.used or slot.released):
                slot.released = True
                self.reserved -= 1

    def _taken(self) -> int:
        return self.reserved + sum(1 for j in self.jobs.values() if j.outcome is None)

    def submit(self, kind: str, payload: dict, folder: Path | None = None, slot: Slot | None = None) -> Job:
        """Start a job in ``slot`` (reserved), or in a free one; :class:`Busy` when there is none."""
        if kind not in KINDS:
            raise ValueError(f"unknown job kind {kind!r}")
        if slot is None:
            self.expire()
        with self._lock:
            if slot is not None and not (slot.used or slot.released):
                slot.used = True
                self.reserved -= 1
            elif self._taken() >= self.max_jobs:
                if folder is not None:
                    shutil.rmtree(folder, ignore_errors=True)
                raise self._busy()
            folder = folder or self.new_folder()
            job = Job(secrets.token_hex(8), kind, folder)
            self.jobs[job.id] = job
        try:
            job.future = self._executor().submit(work, kind, str(folder), payload)
        except Exception:  # a broken pool (a worker was killed): start a new one once
            self._pool = None
            job.future = self._executor().submit(work, kind, str(folder), payload)
        job.future.add_done_callback(functools.partial(self._finish, job))
        return job

    def _finish(self, job: Job, fut: Future) -> None:
        if fut.cancelled():  # cancelled before a worker took it
            job.outcome = {"error": "the job was cancelled", "cancelled": True}
        else:
            try:
                job.outcome = fut.result()
            except BaseException as exc:  # the worker died (killed, out of memory)
                job.outcome = {"error": f"the worker stopped ({type(exc).__name__})", "cancelled": False}
        job.finished = time.monotonic()

    def get(self, job_id: str) -> Job | None:
        return self.jobs.get(job_id) if isinstance(job_id, str) else None

    def cancel(self, job: Job) -> None:
        """Ask the job to stop: before it starts, or inside it (``SIGUSR1`` to its worker)."""
        if job.outcome is not None:
            return
        (job.folder / "cancel").touch()
        if job.future is not None and job.future.cancel():
            return
        with contextlib.suppress(OSError, ValueError):
            pid = int((job.folder / "pid").read_text(encoding="utf-8"))
            pool = self._pool
            workers = getattr(pool, "_processes", None) or {}
            if pid in workers:  # only a worker of this pool, never another process that took the pid
                os.kill(pid, signal.SIGUSR1)

    def begin_download(self, job: Job) -> bool:
        """Count a download of ``job`` (False: the job is gone); its folder stays until the last one ends."""
        with self._lock:
            if self.jobs.get(job.id) is not job:
                return False
            self._downloads[job.id] = self._downloads.get(job.id, 0) + 1
            return True

    def end_download(self, job: Job, remove: bool) -> None:
        """A download of ``job`` ended; with ``remove``, the job goes once no other download is running."""
        with self._lock:
            left = self._downloads.get(job.id, 1) - 1
            if left > 0:
                self._downloads[job.id] = left
                return
            self._downloads.pop(job.id, None)
        if remove:
            self.remove(job)

    def remove(self, job: Job) -> None:
        """Forget a finished job and remove its folder."""
        self.jobs.pop(job.id, None)
        shutil.rmtree(job.folder, ignore_errors=True)

    def expire(self) -> None:
        """Remove finished jobs older than :attr:`ttl_s`; cancel running ones older than that."""
        now = time.monotonic()
        for job in list(self.jobs.values()):
            if job.outcome is None and now - job.started > self.ttl_s:
                self.cancel(job)
            elif job.finished is not None and now - job.finished > self.ttl_s:
                self.remove(job)

    def shutdown(self) -> None:
        """Cancel what runs, stop the pool and remove every job folder."""
        for job in list(self.jobs.values()):
            self.cancel(job)
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        shutil.rmtree(self.root, ignore_errors=True)

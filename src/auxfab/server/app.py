"""The Starlette application of ``auxfab serve`` and the uvicorn runner.

Endpoints (JSON unless said otherwise; an error is ``{"error": "..."}`` with
the CLI's one-line text and a 4xx status, or 503 when every worker is busy):

=======================================  ===================================================
``GET /``                                the editor page (``static/index.html``)
``GET /static/...``                      the page's scripts, styles and vendored three.js
``GET /api/example``                     the built-in example: tessellation and metric
``POST /api/upload``                     multipart, one or two files: a tessellation (answered
                                         at once) or silhouettes/shapes (a tessellate job)
``POST /api/glyph``                      ``{"char": "♞"}``, optionally a second: a tessellate job
``POST /api/metric``                     ``{"tessellation"}``: FDD, CDD per edge, DepDis
``POST /api/deploy``                     ``{"tessellation", "grid"}``: free and auxetic ranges, limit, Poisson
``POST /api/pose``                       ``{"tessellation", "grid", "angle_deg"}``: the deployed patch
``GET /api/presets``                     the joint presets and their keys
``POST /api/presets/check``              the run form, validated as the CLI validates it
``POST /api/jobs``                       ``{"kind": "optimize"|"run", "tessellation", "form"}``: 202
``GET /api/jobs/{id}``                   state, progress and (when done) the result
``GET /api/jobs/{id}/events``            the same as server-sent events until the job ends
``DELETE /api/jobs/{id}``                cancel
``GET /api/jobs/{id}/files/{k}``         the k-th file of a finished run (the STL preview)
``GET /api/jobs/{id}/download``          a zip of the run's output folder; the job's folder is then removed
=======================================  ===================================================

The server never takes a file path from the client: uploads are stored
under names it makes, presets are picked from the shipped ones, a glyph's
font is always the default, and a run's files are addressed by index.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import re
import shutil
import sys
from importlib import resources
from pathlib import Path
from typing import Any

from ..core.errors import AuxfabError
from . import editor, limits
from .guard import server_config
from .handling import (
    RequestError,
    answer,
    capped_receive,
    check_declared,
    compute,
    error_response,
    read_body,
    require_type,
    run_cpu,
)
from .jobs import Busy, Job, JobManager

__all__ = ["create_app", "serve", "ServeError", "STATIC"]

#: The page's files (package data).
STATIC = Path(str(resources.files("auxfab.server") / "static"))


class ServeError(AuxfabError, OSError):
    """The server cannot start (the address is taken or invalid)."""


def _shown(name: str | None, k: int) -> str:
    """The client's file name, for messages only: its last component, printable, at most 80 characters."""
    base = re.split(r"[\\/]", name or "")[-1]
    base = "".join(ch for ch in base if ch.isprintable())[:80]
    return base or f"upload{k + 1}"


def _suffix(name: str) -> str:
    from ..io import READERS

    suffix = Path(name).suffix.lower()
    if suffix not in READERS:
        known = ", ".join(sorted(READERS))
        raise RequestError(415, f"{name}: unknown file type {suffix or '(none)'!r}; upload one of {known}")
    return suffix


def _readable(paths: list[Path], shown: list[str]):
    """Read the uploads as the CLI would (every reader's caps apply): the editor's view of a tessellation,
    or None for shapes.

    Messages name the client's file names, never the server's folders.
    """
    from ..core.model import Tessellation
    from ..io import is_silhouette, jsonfmt, read, read_outline, read_outlines

    try:
        if len(paths) == 1 and not is_silhouette(str(paths[0])):
            obj = read(str(paths[0]))
            if isinstance(obj, Tessellation):
                editor.read_tessellation(jsonfmt.to_document(obj), shown[0])  # the editor's point cap
                return editor.view(obj)
        if len(paths) == 1:  # one drawing may hold the pair (S1 and S2, in document order)
            read_outlines(str(paths[0]))
        else:
            for p in paths:
                read_outline(str(p))
    except AuxfabError as exc:
        text = str(exc)
        for p, s in zip(paths, shown):
            text = text.replace(str(p), s)
        raise type(exc)(text) from None
    return None


def _job_answer(job: Job, status: int = 202):
    from starlette.responses import JSONResponse

    return JSONResponse(job.status(), status_code=status)


def _jobs(request) -> JobManager:
    return request.app.state.jobs


#: Where the page's token goes in ``index.html``.
_TOKEN_SLOT = '<meta name="auxfab-token" content="">'


async def _index(request):
    from starlette.responses import HTMLResponse

    page = (STATIC / "index.html").read_text(encoding="utf-8")
    token = request.app.state.token  # URL-safe base64: nothing to escape in an attribute
    return HTMLResponse(page.replace(_TOKEN_SLOT, f'<meta name="auxfab-token" content="{token}">'),
                        headers={"Cache-Control": "no-store"})


async def _example(request):
    from starlette.responses import JSONResponse

    from ..core.examples import example as built_in

    return await run_cpu(request, lambda: JSONResponse(editor.view(built_in())))


def _tessellation_and_grid(doc: dict):
    return editor.read_tessellation(doc.get("tessellation")), editor.read_grid(doc.get("grid"))


async def _metric(request):
    return await answer(request, lambda doc: editor.metric_view(editor.read_tessellation(doc.get("tessellation"))))


async def _deploy(request):
    return await answer(request, lambda doc: editor.deploy_view(*_tessellation_and_grid(doc)))


async def _pose(request):
    return await answer(request, lambda doc: editor.pose_view(*_tessellation_and_grid(doc), doc.get("angle_deg")))


async def _presets(request):
    from starlette.responses import JSONResponse

    return await run_cpu(request, lambda: JSONResponse({"presets": editor.preset_forms()}))


def _checked(doc: dict) -> dict:
    options = editor.run_options(doc)
    return {"ok": True, "options": {**options, "grid": list(options["grid"])}}


async def _check(request):
    return await answer(request, _checked)


async def _read_form(request, folder: Path) -> tuple[list[str], list[str]]:
    """Store the upload's one or two files in ``folder`` (names the server makes); their names, as shown."""
    from starlette.datastructures import UploadFile
    from starlette.requests import ClientDisconnect, Request

    capped = Request(request.scope, capped_receive(request.receive, limits.MAX_UPLOAD_BYTES))
    try:
        async with capped.form(max_files=2, max_fields=4) as form:
            files = [f for _, f in form.multi_items() if isinstance(f, UploadFile)]
            if not 1 <= len(files) <= 2:
                raise RequestError(400, f"upload one tessellation or one or two shapes, not {len(files)} files")
            shown = [_shown(f.filename, k) for k, f in enumerate(files)]
            names = [f"input{k + 1}{_suffix(s)}" for k, s in enumerate(shown)]
            for f, name in zip(files, names):
                with open(folder / name, "wb") as out:
                    while chunk := await f.read(2**20):
                        out.write(chunk)
    except ClientDisconnect:
        raise RequestError(400, "the client went away before the upload ended", close=True) from None
    return names, shown


async def _upload(request):
    """An upload is read and decoded only while it holds a job slot: at most MAX_JOBS decodes at once."""
    from starlette.responses import JSONResponse

    manager = _jobs(request)
    require_type(request, "multipart/form-data", "an upload")
    check_declared(request, limits.MAX_UPLOAD_BYTES)
    try:
        slot = manager.reserve()  # Busy (503) before the upload is stored or decoded
    except Busy:
        await read_body(request, limits.MAX_UPLOAD_BYTES, keep=False)  # so that the client reads the answer
        raise
    folder = manager.new_folder()
    try:
        names, shown = await _read_form(request, folder)
        view = await run_cpu(request, _readable, [folder / n for n in names], shown)
        if view is not None:
            return JSONResponse(view)
        return _job_answer(manager.submit("tessellate", {"inputs": names, "shown": shown}, folder, slot=slot))
    finally:
        if not slot.used:
            manager.release(slot)
            shutil.rmtree(folder, ignore_errors=True)


def _glyph_specs(doc: dict) -> list[str]:
    from ..io.glyph import parse_glyph_spec

    chars = [c for c in (doc.get("char"), doc.get("char2")) if c]
    if not chars or not all(isinstance(c, str) and 1 <= len(c) <= limits.MAX_GLYPH_CHARS and "@" not in c
                            for c in chars):
        raise RequestError(400, "give one character (or U+XXXX) per glyph; the font is always the default")
    specs = [f"glyph:{c}" for c in chars]
    for s in specs:
        parse_glyph_spec(s)  # the CLI's message for a bad character
    return specs


async def _glyph(request):
    specs = await compute(request, _glyph_specs)
    return _job_answer(_jobs(request).submit("tessellate", {"inputs": specs}))


def _job_payload(doc: dict) -> dict:
    """The job a ``POST /api/jobs`` asks for, checked as the CLI checks it: ``{"kind", "payload"}``."""
    from ..io import jsonfmt

    kind = doc.get("kind")
    if kind not in ("optimize", "run"):
        raise RequestError(400, f"kind {str(kind)[:40]!r} is unknown; use optimize or run")
    tess = editor.read_tessellation(doc.get("tessellation"))
    payload: dict[str, Any] = {"tessellation": jsonfmt.to_document(tess)}
    if kind == "run":
        form = doc.get("form")
        if form is not None and not isinstance(form, dict):
            raise RequestError(400, "form must be an object of the run form's fields")
        payload["options"] = editor.run_options(form or {})
    return {"kind": kind, "payload": payload}


async def _submit(request):
    job = await compute(request, _job_payload)
    return _job_answer(_jobs(request).submit(job["kind"], job["payload"]))


def _job_of(request) -> Job:
    job = _jobs(request).get(request.path_params["id"])
    if job is None:
        raise RequestError(404, "no such job (it finished and was removed, or never existed)")
    return job


async def _status(request):
    from starlette.responses import JSONResponse

    job = _job_of(request)
    doc = job.status()
    if job.outcome is not None and job.state == "done":
        doc["result"] = job.outcome["result"]
    return JSONResponse(doc)


async def _events(request):
    from starlette.responses import StreamingResponse

    job = _job_of(request)

    async def stream():
        last = None
        while True:
            doc = job.status()
            if doc != last:
                yield f"data: {json.dumps(doc)}\n\n"
                last = doc
            if job.state != "running" or await request.is_disconnected():
                return
            await asyncio.sleep(0.15)

    return StreamingResponse(stream(), media_type="text/event-stream", headers={"Cache-Control": "no-store"})


async def _cancel(request):
    from starlette.responses import JSONResponse

    job = _job_of(request)
    _jobs(request).cancel(job)
    return JSONResponse(job.status())


def _finished_run(request) -> tuple[Job, list[str]]:
    job = _job_of(request)
    if job.kind != "run" or job.outcome is None or job.state != "done":
        raise RequestError(409, f"the job is a {job.kind} job in state {job.state}; only a finished run has files")
    return job, job.outcome["result"]["files"]


async def _file(request):
    from starlette.responses import FileResponse

    job, files = _finished_run(request)
    k = request.path_params["k"]
    if not 0 <= k < len(files):
        raise RequestError(404, f"the run wrote {len(files)} files; there is no file {k}")
    media = "model/stl" if files[k].endswith(".stl") else "application/octet-stream"
    return FileResponse(job.folder / "out" / files[k], media_type=media)


async def _download(request):
    """A zip of the run, built for this request alone; the job goes when its last download ends."""
    from starlette.background import BackgroundTask
    from starlette.concurrency import run_in_threadpool
    from starlette.responses import FileResponse

    job, _ = _finished_run(request)
    manager = _jobs(request)
    if not manager.begin_download(job):
        raise RequestError(404, "no such job (it finished and was removed, or never existed)")
    try:
        zip_path = await run_in_threadpool(_zip, job.folder / "out", job.folder)
    except BaseException:
        manager.end_download(job, remove=False)
        raise

    def done() -> None:
        zip_path.unlink(missing_ok=True)
        manager.end_download(job, remove=True)

    return FileResponse(zip_path, media_type="application/zip", filename="auxfab-run.zip",
                        background=BackgroundTask(done))


def _routes() -> list:
    from starlette.routing import Mount, Route
    from starlette.staticfiles import StaticFiles

    post = ["POST"]
    return [
        Route("/", _index), Mount("/static", StaticFiles(directory=STATIC), name="static"),
        Route("/api/example", _example), Route("/api/metric", _metric, methods=post),
        Route("/api/deploy", _deploy, methods=post), Route("/api/pose", _pose, methods=post),
        Route("/api/presets", _presets), Route("/api/presets/check", _check, methods=post),
        Route("/api/upload", _upload, methods=post), Route("/api/glyph", _glyph, methods=post),
        Route("/api/jobs", _submit, methods=post), Route("/api/jobs/{id}", _status),
        Route("/api/jobs/{id}", _cancel, methods=["DELETE"]), Route("/api/jobs/{id}/events", _events),
        Route("/api/jobs/{id}/files/{k:int}", _file), Route("/api/jobs/{id}/download", _download),
    ]


def _zip(folder: Path, where: Path) -> Path:
    """A zip of ``folder``'s files (paths relative to it) in a new file of its own in ``where``."""
    import tempfile
    import zipfile

    fd, name = tempfile.mkstemp(prefix="download-", suffix=".zip", dir=where)
    try:
        with open(fd, "wb") as f, zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as z:
            for p in sorted(folder.rglob("*")):
                if p.is_file():
                    z.write(p, p.relative_to(folder).as_posix())
    except BaseException:
        Path(name).unlink(missing_ok=True)
        raise
    return Path(name)


def _handlers() -> dict:
    """The exception handlers: bad input is a 4xx with the CLI's text, a bug one ``internal error`` line."""
    from starlette.exceptions import HTTPException
    from starlette.requests import ClientDisconnect

    from ..cli import error_text

    async def on_auxfab(request, exc):
        if isinstance(exc, Busy):
            return error_response(503, str(exc), {"Retry-After": "5"})
        return error_response(422, error_text(exc))

    async def on_http(request, exc):
        if isinstance(exc, RequestError):
            return error_response(exc.status, str(exc), {"Connection": "close"} if exc.close else None)
        return error_response(exc.status_code, str(exc.detail))

    async def on_gone(request, exc):
        return error_response(400, "the client went away before the request ended", {"Connection": "close"})

    async def on_bug(request, exc):  # the server's boundary: one line for the page (Starlette logs the bug)
        return error_response(500, f"internal error: {type(exc).__name__}: {exc} (a bug in auxfab)")

    return {AuxfabError: on_auxfab, RequestError: on_http, HTTPException: on_http, ClientDisconnect: on_gone,
            Exception: on_bug}


def create_app(manager: JobManager | None = None, token: str | None = None, hosts: tuple[str, ...] = ()):
    """The editor's ASGI application; its job folders are removed when it shuts down.

    Parameters
    ----------
    manager : JobManager, optional
        The worker pool (default: a new one with :data:`limits.MAX_JOBS` workers).
    token : str, optional
        The page's token, which every request that changes state must carry
        (default: a new random one; ``app.state.token``).
    hosts : tuple of str
        Host names the server answers to besides ``127.0.0.1``, ``localhost``
        and ``[::1]`` (``auxfab serve --host``).
    """
    import secrets

    import anyio
    from starlette.applications import Starlette
    from starlette.middleware import Middleware

    from .guard import Guard

    manager = manager or JobManager()
    token = token or secrets.token_urlsafe(32)

    @contextlib.asynccontextmanager
    async def lifespan(app):
        async def expire():
            while True:
                await asyncio.sleep(30)
                manager.expire()

        app.state.cpu = anyio.CapacityLimiter(limits.CPU_THREADS)  # bound to the serving event loop
        task = asyncio.create_task(expire())
        try:
            yield
        finally:
            task.cancel()
            manager.shutdown()

    app = Starlette(routes=_routes(), lifespan=lifespan, exception_handlers=_handlers(),
                    middleware=[Middleware(Guard, token=token, extra_hosts=tuple(hosts))])
    app.state.jobs = manager
    app.state.token = token
    app.state.cpu = anyio.CapacityLimiter(limits.CPU_THREADS)
    return app


def _check_address(host: str, port: int) -> None:
    """Refuse, in one line, an address this machine cannot listen on (before uvicorn tries)."""
    import socket

    try:
        family, _, _, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
        with socket.socket(family, socket.SOCK_STREAM) as sock:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind(address)
    except OSError as exc:
        raise ServeError(f"cannot listen on {host}:{port} ({exc.strerror or exc}); choose another --host or "
                         f"--port") from None


def serve(host: str = "127.0.0.1", port: int = 8765, open_browser: bool = False) -> None:
    """Serve the editor on ``host:port`` until Ctrl-C; prints the URL (and a warning off localhost)."""
    import uvicorn

    _check_address(host, port)
    if host not in ("127.0.0.1", "localhost", "::1"):
        print(f"auxfab: warning: listening on {host}: anyone who can reach this machine can use the editor and "
              f"its workers; use --host 127.0.0.1 to keep it local", file=sys.stderr, flush=True)

    class Server(uvicorn.Server):
        async def startup(self, sockets=None) -> None:
            await super().startup(sockets)
            bound = self.servers[0].sockets[0].getsockname()[1] if self.servers else port  # the port 0 chose
            url = f"http://{f'[{host}]' if ':' in host else host}:{bound}/"
            print(f"auxfab serve: the editor is at {url} (Ctrl-C stops it)", flush=True)
            if open_browser:
                import webbrowser

                webbrowser.open(url)

    hosts = () if host in ("0.0.0.0", "::") else (f"[{host}]" if ":" in host else host,)
    Server(server_config(create_app(hosts=hosts), host, port)).run()

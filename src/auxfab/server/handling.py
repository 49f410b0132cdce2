"""What the handlers of :mod:`auxfab.server.app` share: refusals, request bodies under caps, bounded work.

A request is refused by raising :class:`RequestError` (a 4xx status and a
one-line message, answered as ``{"error": ...}``).  A body is read only up to
a byte cap that counts what arrives, not what the headers declare
(:func:`read_body`), parsed as a JSON object no deeper than
:data:`~auxfab.server.limits.MAX_JSON_DEPTH` (:func:`compute`), and the work
runs in a thread, at most :data:`~auxfab.server.limits.CPU_THREADS` at once
(:func:`run_cpu`), so that the event loop keeps answering.
"""

from __future__ import annotations

import json
from typing import Any

from . import limits
from .jobs import Busy

__all__ = ["RequestError", "error_response", "require_type", "check_declared", "capped_receive", "read_body",
           "run_cpu", "compute", "answer"]


class RequestError(Exception):
    """A request refused with an HTTP ``status`` and a one-line message (the handlers answer it as JSON)."""

    def __init__(self, status: int, message: str, close: bool = False) -> None:
        super().__init__(message)
        self.status = status
        self.close = close  # the body may be unread: end the connection after the answer


def error_response(status: int, message: str, headers: dict | None = None):
    from starlette.responses import JSONResponse

    return JSONResponse({"error": message}, status_code=status, headers=headers)


def _media_type(request) -> str:
    return (request.headers.get("content-type") or "").split(";", 1)[0].strip().lower()


def require_type(request, media: str, what: str) -> None:
    """Refuse (415) a body that is not of type ``media`` (a text/plain "JSON" body is how a form posts)."""
    got = _media_type(request)
    if got != media:
        raise RequestError(415, f"{what} must be sent as {media}, not {got or 'no content type'}", close=True)


def _too_large(cap: int) -> RequestError:
    return RequestError(413, f"the request is over {cap} bytes; the editor takes at most {cap} bytes", close=True)


def check_declared(request, cap: int) -> None:
    """Refuse at once a body whose Content-Length is over ``cap`` (the bytes read are counted anyway)."""
    size = request.headers.get("content-length")
    if size is not None and (not size.isdigit() or int(size) > cap):
        raise _too_large(cap)


def capped_receive(receive, cap: int):
    """``receive`` that counts the body bytes actually received and refuses (413) past ``cap``.

    Content-Length and Transfer-Encoding are not trusted: the count is of what arrives.
    """
    total = 0

    async def counted():
        nonlocal total
        message = await receive()
        if message["type"] == "http.request":
            total += len(message.get("body", b""))
            if total > cap:
                raise _too_large(cap)
        return message

    return counted


async def read_body(request, cap: int, keep: bool = True) -> bytes:
    """The request body, read until ``cap`` bytes and refused (413) past them (``keep=False``: dropped)."""
    from starlette.requests import ClientDisconnect, Request

    check_declared(request, cap)
    chunks = []
    try:
        async for chunk in Request(request.scope, capped_receive(request.receive, cap)).stream():
            if keep:
                chunks.append(chunk)
    except ClientDisconnect:
        raise RequestError(400, "the client went away before the request ended", close=True) from None
    return b"".join(chunks)


def _depth_ok(doc: Any, cap: int) -> bool:
    """Whether ``doc`` nests arrays and objects at most ``cap`` deep (an iterative walk: no recursion)."""
    stack = [(doc, 1)]
    while stack:
        value, depth = stack.pop()
        if isinstance(value, (dict, list)):
            if depth > cap:
                return False
            items = value.values() if isinstance(value, dict) else value
            stack.extend((v, depth + 1) for v in items if isinstance(v, (dict, list)))
    return True


def _parse(body: bytes) -> dict:
    """A JSON object from ``body``: 400 when it is not JSON, not an object, or nested too deep."""
    try:
        doc = json.loads(body)
    except RecursionError:
        doc = None
    except (ValueError, UnicodeDecodeError) as exc:
        raise RequestError(400, f"the request is not JSON ({exc})") from None
    if doc is None or not _depth_ok(doc, limits.MAX_JSON_DEPTH):
        raise RequestError(400, f"the request nests arrays or objects over {limits.MAX_JSON_DEPTH} deep")
    if not isinstance(doc, dict):
        raise RequestError(400, "the request must be a JSON object")
    return doc


async def run_cpu(request, fn, *args):
    """``fn(*args)`` in a thread, at most :data:`limits.CPU_THREADS` at once; 503 after waiting too long."""
    import anyio

    limiter = request.app.state.cpu
    try:
        with anyio.fail_after(limits.CPU_WAIT_S):
            await limiter.acquire()
    except TimeoutError:
        raise Busy(f"busy: the server computed other requests for {limits.CPU_WAIT_S:g} s; try again") from None
    try:
        return await anyio.to_thread.run_sync(_contained, fn, args)
    finally:
        limiter.release()


def _contained(fn, args):
    try:
        return fn(*args)
    except RecursionError:  # a structure the checks let through nests too deep for a reader
        raise RequestError(400, "the request nests too deeply for the editor") from None


async def compute(request, fn):
    """Read a JSON request and compute ``fn(doc)``, parsing and computing off the event loop."""
    require_type(request, "application/json", "the request")
    body = await read_body(request, limits.MAX_BODY_BYTES)
    return await run_cpu(request, lambda: fn(_parse(body)))


async def answer(request, fn):
    """Answer a JSON request with ``fn(doc)`` (a JSON value), rendered in the thread too.

    A 12 x 12 pose of 5,000-point tiles is megabytes of JSON: not for the event loop.
    """
    from starlette.responses import JSONResponse

    return await compute(request, lambda doc: JSONResponse(fn(doc)))

"""What keeps ``auxfab serve`` to its own origin and its connections short.

:class:`Guard` is the outermost ASGI layer: every request must name this
server in its ``Host`` header (a DNS-rebinding page names its own domain), and
every request that changes state or starts work (any method but GET and
HEAD) must come from the editor's own page: its ``Origin`` is this server and
it carries the per-launch token the page was served with
(``X-Auxfab-Token``).  A page on another origin can send a request
(``fetch(..., {mode: "no-cors"})``) but cannot read the page, so it has no
token, and its browser names its origin.

:func:`timed_protocol` is uvicorn's h11 protocol with a deadline for the
request head (:data:`limits.HEADER_TIMEOUT_S`, from the connection's opening
or the next request's first byte) and one for the body
(:data:`limits.BODY_TIMEOUT_S`): uvicorn 0.58 has only the keep-alive
timeout, which starts after a response, so a socket that never sends a whole
request would be held forever.  :func:`server_config` is the uvicorn
configuration with these and the other connection caps.
"""

from __future__ import annotations

import secrets
from collections.abc import Iterable
from typing import Any

from . import limits

__all__ = ["TOKEN_HEADER", "LOOPBACK", "Guard", "refusal", "timed_protocol", "server_config"]

#: The header the page sends its token in.
TOKEN_HEADER = "x-auxfab-token"
#: Host names that always mean this machine.
LOOPBACK = ("127.0.0.1", "localhost", "[::1]")
_SAFE = ("GET", "HEAD")


def _header(headers: Iterable[tuple[bytes, bytes]], name: bytes) -> str | None:
    for key, value in headers:
        if key.lower() == name:
            return value.decode("latin-1")
    return None


def _host_ok(host: str, server: tuple[str, int | None] | None, extra: tuple[str, ...]) -> bool:
    """``host`` (``name`` or ``name:port``) is one of this server's names with the port it listens on."""
    port = server[1] if server else None
    name, sep, given = host.rpartition(":") if not host.endswith("]") else (host, "", "")
    if not sep:
        name, given = host, ""
    names = {n.lower() for n in LOOPBACK + extra}
    if server and server[0] not in ("0.0.0.0", "::"):  # the address the connection arrived on
        names.add(server[0] if ":" not in server[0] else f"[{server[0]}]")
    if name.lower() not in names:
        return False
    return given == str(port) or (given == "" and port == 80)


def refusal(scope: dict[str, Any], token: str, extra_hosts: tuple[str, ...] = ()) -> tuple[int, str] | None:
    """Why the request of ``scope`` is refused (status and message), or None when it may go on.

    Parameters
    ----------
    scope : dict
        The ASGI HTTP scope (``method``, ``headers``, ``server``).
    token : str
        The app's per-launch token.
    extra_hosts : tuple of str
        Host names the server answers besides the loopback names (its ``--host``).
    """
    headers = scope.get("headers") or []
    host = _header(headers, b"host") or ""
    if not _host_ok(host, scope.get("server"), extra_hosts):
        return 421, (f"the request is for host {host[:80]!r}, not this server; open the editor at the address "
                     "auxfab serve printed (http://127.0.0.1:PORT/)")
    if scope.get("method") in _SAFE:
        return None
    origin = _header(headers, b"origin")
    if origin != f"http://{host}":
        return 403, (f"the request comes from origin {(origin or 'none')[:80]!r}; only the editor's own page "
                     f"(http://{host}) may change anything")
    if not secrets.compare_digest((_header(headers, TOKEN_HEADER.encode()) or "").encode(), token.encode()):
        return 403, f"the request has no valid {TOKEN_HEADER} header; reload the editor's page"
    return None


class Guard:
    """ASGI middleware: refuse (JSON, ``Connection: close``) what :func:`refusal` refuses."""

    def __init__(self, app: Any, token: str, extra_hosts: tuple[str, ...] = ()) -> None:
        self.app = app
        self.token = token
        self.extra_hosts = extra_hosts

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] == "http":
            refused = refusal(scope, self.token, self.extra_hosts)
            if refused is not None:
                from starlette.responses import JSONResponse

                status, message = refused
                await JSONResponse({"error": message}, status, headers={"Connection": "close"})(scope, receive, send)
                return
        await self.app(scope, receive, send)


def timed_protocol() -> type:
    """uvicorn's ``H11Protocol`` with deadlines for a request's head and body (see the module)."""
    import h11
    from uvicorn.protocols.http.h11_impl import H11Protocol

    class TimedH11Protocol(H11Protocol):
        _phase: str | None = None
        _timer: Any = None

        def connection_made(self, transport: Any) -> None:
            super().connection_made(transport)
            self._arm("head")  # a socket that opens and sends nothing is closed too

        def connection_lost(self, exc: Exception | None) -> None:
            self._arm(None)
            super().connection_lost(exc)

        def data_received(self, data: bytes) -> None:
            super().data_received(data)
            self._follow()

        def on_response_complete(self) -> None:
            super().on_response_complete()
            self._follow()  # a pipelined request may have started

        def _follow(self) -> None:
            state = self.conn.their_state
            if state is h11.SEND_BODY:
                self._arm("body")
            elif state is h11.IDLE and (self.conn.trailing_data[0] or self._phase == "head"):
                self._arm("head")
            else:
                self._arm(None)

        def _arm(self, phase: str | None) -> None:
            if phase == self._phase:
                return  # a deadline runs from the start of its phase, not from the last byte
            if self._timer is not None:
                self._timer.cancel()
                self._timer = None
            self._phase = phase
            if phase is not None:
                delay = limits.HEADER_TIMEOUT_S if phase == "head" else limits.BODY_TIMEOUT_S
                self._timer = self.loop.call_later(delay, self._expire, phase)

        def _expire(self, phase: str) -> None:
            if self._phase == phase and not self.transport.is_closing():
                self.transport.close()

    return TimedH11Protocol


def server_config(app: Any, host: str, port: int, **options: Any) -> Any:
    """The ``uvicorn.Config`` of ``auxfab serve``: the timed h11 protocol and the connection caps."""
    import uvicorn

    return uvicorn.Config(app, host=host, port=port, http=timed_protocol(), ws="none", lifespan="on",
                          log_level="warning", timeout_keep_alive=limits.KEEP_ALIVE_S,
                          limit_concurrency=limits.MAX_CONNECTIONS,
                          h11_max_incomplete_event_size=limits.MAX_HEADER_BYTES, **options)

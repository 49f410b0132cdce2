"""Issue 25, the server: nothing but its own page may drive ``auxfab serve``, and memory and sockets are bounded.

Each test reproduces one finding of the attack review against a real uvicorn
server started in this process on 127.0.0.1 (the configuration ``auxfab
serve`` uses, :func:`auxfab.server.guard.server_config`), through plain
sockets where the finding is about the HTTP layer, and shows it refused.  The
timeouts are lowered with ``monkeypatch`` so that every test ends within a few
seconds; the waits are bounded loops, and the only times asserted are
generous limits guarding against a hang.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import http.server
import io
import json
import os
import select
import socket
import threading
import time
import zipfile
from pathlib import Path

import pytest

from auxfab.server import app as server_app
from auxfab.server import editor, limits
from auxfab.server.jobs import JobManager

CHROMIUM = "/usr/bin/chromium"
DATA = Path(__file__).parents[1] / "data"


class Live:
    """A uvicorn server in a thread of this process: ``port``, ``token``, ``manager``."""

    def __init__(self, manager: JobManager) -> None:
        import uvicorn

        from auxfab.server import create_app
        from auxfab.server.guard import server_config

        self.manager = manager
        self.app = create_app(manager=manager)
        self.token = self.app.state.token
        self.server = uvicorn.Server(server_config(self.app, "127.0.0.1", 0))
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        end = time.monotonic() + 30
        while not self.server.started and time.monotonic() < end:
            time.sleep(0.02)
        assert self.server.started, "the server did not start within 30 s"
        self.port = self.server.servers[0].sockets[0].getsockname()[1]
        self.origin = f"http://127.0.0.1:{self.port}"

    def headers(self, **extra: str) -> dict:
        return {"origin": self.origin, "x-auxfab-token": self.token, **extra}

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(30)


@pytest.fixture(scope="module")
def live():
    server = Live(JobManager(max_jobs=1))
    yield server
    server.stop()


@pytest.fixture(scope="module")
def example_doc(live):
    import httpx

    return httpx.get(live.origin + "/api/example", timeout=60).json()["tessellation"]


def _request(port: int, head: str, body: bytes = b"", timeout: float = 10.0) -> tuple[int, bytes]:
    """One request on a plain socket: the status and the whole answer (the server closes, or ``timeout``)."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        s.sendall(head.encode("latin-1") + body)
        data = b""
        end = time.monotonic() + timeout
        while time.monotonic() < end:  # the requests say Connection: close
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    return int(data.split(b" ", 2)[1]), data


def _rss() -> int:
    import psutil

    return psutil.Process().memory_info().rss


# -- only its own origin -----------------------------------------------------------------------

def test_a_foreign_host_is_refused(live):
    status, answer = _request(live.port, "GET / HTTP/1.1\r\nHost: evil.example\r\nConnection: close\r\n\r\n")
    assert status == 421 and b"not this server" in answer  # a DNS-rebinding page reads nothing
    status, _ = _request(live.port, f"GET /api/example HTTP/1.1\r\nHost: evil.example:{live.port}\r\n"
                                    "Connection: close\r\n\r\n")
    assert status == 421
    status, _ = _request(live.port, f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{live.port + 1}\r\nConnection: close\r\n\r\n")
    assert status == 421  # another port is another origin
    for host in (f"127.0.0.1:{live.port}", f"localhost:{live.port}"):
        status, answer = _request(live.port, f"GET / HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n")
        assert status == 200 and f'<meta name="auxfab-token" content="{live.token}">'.encode() in answer


def test_state_changes_need_the_origin_the_token_and_json(live, example_doc):
    import httpx

    body = json.dumps({"tessellation": example_doc})
    url = live.origin + "/api/metric"
    ok = httpx.post(url, content=body, headers=live.headers(**{"content-type": "application/json"}), timeout=60)
    assert ok.status_code == 200 and "depdis" in ok.json()
    refusals = {
        "text/plain": live.headers(**{"content-type": "text/plain"}),  # what a form or a no-cors fetch sends
        "no token": {"origin": live.origin, "content-type": "application/json"},
        "wrong token": live.headers(**{"x-auxfab-token": "guess", "content-type": "application/json"}),
        "other origin": live.headers(origin="http://127.0.0.1:9", **{"content-type": "application/json"}),
        "no origin": {"x-auxfab-token": live.token, "content-type": "application/json"},
    }
    for what, headers in refusals.items():
        r = httpx.post(url, content=body, headers=headers, timeout=60)
        assert r.status_code in (403, 415), (what, r.status_code)
        assert r.json()["error"], what
    assert httpx.post(url, content=body, headers=refusals["text/plain"], timeout=60).status_code == 415
    assert "x-auxfab-token" in httpx.post(url, content=body, headers=refusals["wrong token"],
                                          timeout=60).json()["error"]
    job = httpx.delete(live.origin + "/api/jobs/abc", headers={"origin": "http://evil.example"}, timeout=60)
    assert job.status_code == 403
    upload = httpx.post(live.origin + "/api/upload", headers={"origin": live.origin},
                        files={"file": ("t.txt", (DATA / "golden_tessellation.txt").read_bytes(), "text/plain")})
    assert upload.status_code == 403
    assert live.manager.jobs == {}


def test_a_page_on_another_origin_cannot_start_a_job(live, example_doc):
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} is not installed (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    body = json.dumps({"kind": "run", "tessellation": example_doc, "form": {"grid": "150x150"}})
    page = (f"<!doctype html><title>attack</title><script>fetch('{live.origin}/api/jobs', {{method: 'POST', "
            f"mode: 'no-cors', body: {json.dumps(body)}}}).then(() => document.title = 'sent', "
            f"() => document.title = 'failed');</script>").encode()

    class Attacker(http.server.BaseHTTPRequestHandler):
        def do_GET(self):
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(page)))
            self.end_headers()
            self.wfile.write(page)

        def log_message(self, *args):
            pass

    evil = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Attacker)
    threading.Thread(target=evil.serve_forever, daemon=True).start()
    statuses: list[int] = []
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=[
                "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run"])
            try:
                pg = browser.new_page()
                pg.on("response", lambda r: statuses.append(r.status) if "/api/jobs" in r.url else None)
                pg.goto(f"http://127.0.0.1:{evil.server_address[1]}/")
                pg.wait_for_function("() => document.title !== 'attack'", timeout=30_000)
                title = pg.title()
            finally:
                browser.close()
    finally:
        evil.shutdown()
    assert title == "sent"  # the browser sent it (the answer is opaque to the page) ...
    assert statuses == [403]  # ... and the server refused it
    assert live.manager.jobs == {} and live.manager.reserved == 0  # no job started


def test_the_run_form_is_capped_as_the_page_is(live, example_doc):
    import httpx

    for form in ({"grid": "200x200"}, {"grid": "13x2"}):
        r = httpx.post(live.origin + "/api/jobs", json={"kind": "run", "tessellation": example_doc, "form": form},
                       headers=live.headers(), timeout=60)
        assert r.status_code == 422 and "at most 12x12" in r.json()["error"]
    assert editor.run_options({"grid": "12x12"})["grid"] == (12, 12)
    r = httpx.post(live.origin + "/api/jobs", json={"kind": "run", "tessellation": example_doc, "form": [1]},
                   headers=live.headers(), timeout=60)
    assert r.status_code == 400
    assert live.manager.jobs == {}


# -- malformed structure is a 4xx ---------------------------------------------------------------

def test_malformed_structure_is_a_4xx_not_a_traceback(live, example_doc):
    import httpx

    deep: dict = {}
    for _ in range(500):
        deep = {"a": deep}
    bodies = {
        "100k [": b"[" * 100_000,
        "report abc": json.dumps({"tessellation": {**example_doc, "report": "abc"}}).encode(),
        "report [1]": json.dumps({"tessellation": {**example_doc, "report": [1]}}).encode(),
        "report 500 deep": json.dumps({"tessellation": {**example_doc, "report": deep}}).encode(),
        "shape not an object": json.dumps({"tessellation": {**example_doc, "shapes": [1, 2]}}).encode(),
    }
    for what, body in bodies.items():
        for path in ("/api/metric", "/api/jobs", "/api/deploy"):
            t = time.monotonic()
            r = httpx.post(live.origin + path, content=body, headers=live.headers(**{"content-type":
                                                                                      "application/json"}),
                           timeout=30)
            assert 400 <= r.status_code < 500, (what, path, r.status_code, r.text)
            assert "error" in r.json() and "Traceback" not in r.text
            assert time.monotonic() - t < 10, (what, path)  # a guard against a hang, not a benchmark
    assert live.manager.jobs == {}


# -- memory bounded per request -----------------------------------------------------------------

def test_a_chunked_body_with_a_lying_length_stops_at_the_cap(live, monkeypatch):
    monkeypatch.setattr(limits, "MAX_BODY_BYTES", 2**20)
    before = _rss()
    chunk = b"%x\r\n%s\r\n" % (2**16, b"[" * 2**16)
    head = (f"POST /api/metric HTTP/1.1\r\nHost: 127.0.0.1:{live.port}\r\nOrigin: {live.origin}\r\n"
            f"X-Auxfab-Token: {live.token}\r\nContent-Type: application/json\r\nContent-Length: 10\r\n"
            "Transfer-Encoding: chunked\r\n\r\n").encode()
    sent, answer, limit = 0, b"", 256 * 2**20
    with socket.create_connection(("127.0.0.1", live.port), timeout=10) as s:
        s.sendall(head)
        end = time.monotonic() + 10
        while sent < limit and time.monotonic() < end:
            readable, writable, _ = select.select([s], [s], [], 1.0)
            if readable:
                answer = s.recv(65536)
                break
            if writable:
                try:
                    sent += s.send(chunk)
                except (BrokenPipeError, ConnectionResetError):
                    break
        while b"}" not in answer and time.monotonic() < end + 5:  # the rest of the answer
            try:
                more = s.recv(65536)
            except ConnectionResetError:
                break
            if not more:
                break
            answer += more
    assert answer.startswith(b"HTTP/1.1 413") and b"at most 1048576 bytes" in answer
    assert sent < 64 * 2**20  # the server stopped reading long before the 256 MiB the client had to send
    assert _rss() - before < 48 * 2**20  # and kept none of what it read


def test_an_upload_is_decoded_only_in_a_job_slot(live, monkeypatch):
    import httpx

    seen: list[int] = []
    real = server_app._readable

    def readable(paths, shown):
        seen.append(live.manager.reserved)  # the upload's own slot
        return real(paths, shown)

    monkeypatch.setattr(server_app, "_readable", readable)
    golden = (DATA / "golden_tessellation.txt").read_bytes()
    slot = live.manager.reserve()  # every slot taken (max_jobs = 1)
    try:
        busy = httpx.post(live.origin + "/api/upload", headers=live.headers(), timeout=60,
                          files={"file": ("golden.txt", golden, "text/plain")})
    finally:
        live.manager.release(slot)
    assert busy.status_code == 503 and "busy" in busy.json()["error"] and seen == []  # refused before decoding
    ok = httpx.post(live.origin + "/api/upload", headers=live.headers(), timeout=60,
                    files={"file": ("golden.txt", golden, "text/plain")})
    assert ok.status_code == 200 and seen == [1]
    assert live.manager.reserved == 0 and list(live.manager.root.iterdir()) == []
    monkeypatch.setattr(limits, "MAX_UPLOAD_BYTES", 4000)
    big = httpx.post(live.origin + "/api/upload", headers=live.headers(), timeout=60,
                     files={"file": ("big.txt", b" " * 20_000, "text/plain")})
    assert big.status_code == 413 and live.manager.reserved == 0


def test_the_caps_fit_under_the_stated_ceiling():
    assert limits.memory_ceiling() <= limits.MEMORY_CEILING_BYTES < 1.5e9


# -- timeouts --------------------------------------------------------------------------------

def _closed_within(s: socket.socket, seconds: float, drip: bytes = b"") -> bool:
    """Whether the server closes ``s`` within ``seconds`` while the client sends ``drip`` every 0.2 s."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        readable, _, _ = select.select([s], [], [], 0.2)
        if readable:
            try:
                data = s.recv(65536)
            except ConnectionResetError:
                return True
            if not data:
                return True
        if drip:
            try:
                s.sendall(drip)
            except (BrokenPipeError, ConnectionResetError):
                return True
    return False


def test_half_open_and_slow_sockets_are_closed(live, monkeypatch):
    monkeypatch.setattr(limits, "HEADER_TIMEOUT_S", 1.0)
    monkeypatch.setattr(limits, "BODY_TIMEOUT_S", 1.5)
    idle = [socket.create_connection(("127.0.0.1", live.port), timeout=10) for _ in range(20)]
    slow_head = socket.create_connection(("127.0.0.1", live.port), timeout=10)
    slow_head.sendall(b"GET / HTTP/1.1\r\n")
    slow_body = socket.create_connection(("127.0.0.1", live.port), timeout=10)
    slow_body.sendall(f"POST /api/metric HTTP/1.1\r\nHost: 127.0.0.1:{live.port}\r\nOrigin: {live.origin}\r\n"
                      f"X-Auxfab-Token: {live.token}\r\nContent-Type: application/json\r\n"
                      "Content-Length: 100000\r\n\r\n{".encode())
    try:
        assert _closed_within(slow_head, 5.0, drip=b"X-a: b\r\n")  # headers a line at a time: still closed
        assert _closed_within(slow_body, 5.0, drip=b" ")  # a body a byte at a time: closed
        assert all(_closed_within(s, 3.0) for s in idle)  # never a byte: closed
    finally:
        for s in [*idle, slow_head, slow_body]:
            s.close()
    status, _ = _request(live.port, f"GET /api/presets HTTP/1.1\r\nHost: 127.0.0.1:{live.port}\r\n"
                                    "Connection: close\r\n\r\n")
    assert status == 200  # the server still answers


# -- CPU work off the event loop, and downloads ---------------------------------------------

def test_the_metric_deploy_and_pose_run_off_the_event_loop(live, monkeypatch, square_tessellation):
    import httpx

    from auxfab.io import jsonfmt

    on_loop: dict[str, bool] = {}

    def spy(name):
        real = getattr(editor, name)

        def wrapped(*args, **kwargs):
            try:
                asyncio.get_running_loop()
                on_loop[name] = True
            except RuntimeError:
                on_loop[name] = False
            return real(*args, **kwargs)

        monkeypatch.setattr(editor, name, wrapped)

    for name in ("metric_view", "deploy_view", "pose_view"):
        spy(name)
    doc = jsonfmt.to_document(square_tessellation)
    for path, extra in (("/api/metric", {}), ("/api/deploy", {"grid": [3, 3]}),
                        ("/api/pose", {"grid": [3, 3], "angle_deg": 10})):
        r = httpx.post(live.origin + path, json={"tessellation": doc, **extra}, headers=live.headers(), timeout=60)
        assert r.status_code == 200, r.text
    assert on_loop == {"metric_view": False, "deploy_view": False, "pose_view": False}


def test_concurrent_downloads_of_one_job(live, example_doc):
    import httpx

    r = httpx.post(live.origin + "/api/jobs", json={"kind": "run", "tessellation": example_doc,
                                                    "form": {"joint": "bridge-pla", "grid": "2x2"}},
                   headers=live.headers(), timeout=60)
    assert r.status_code == 202, r.text
    job = r.json()["id"]
    end = time.monotonic() + 300
    while time.monotonic() < end:
        doc = httpx.get(f"{live.origin}/api/jobs/{job}", timeout=60).json()
        if doc["state"] != "running":
            break
        time.sleep(0.2)
    assert doc["state"] == "done", doc
    barrier = threading.Barrier(4)

    def download(_):
        barrier.wait(30)
        return httpx.get(f"{live.origin}/api/jobs/{job}/download", timeout=120)

    with concurrent.futures.ThreadPoolExecutor(4) as pool:
        answers = list(pool.map(download, range(4)))
    done = [a for a in answers if a.status_code == 200]
    assert done and all(a.status_code in (200, 404) for a in answers), [a.status_code for a in answers]
    assert all(a.json()["error"] for a in answers if a.status_code == 404)
    for a in done:
        z = zipfile.ZipFile(io.BytesIO(a.content))
        manifest = json.loads(z.read("manifest.json"))
        assert manifest["input"] == "design.json"  # not the server's temporary folder
        assert b"auxfab-serve-" not in z.read("manifest.json")
    end = time.monotonic() + 30
    while (live.manager.get(job) is not None or list(live.manager.root.iterdir())) and time.monotonic() < end:
        time.sleep(0.05)  # the last download's clean-up runs just after its last byte
    assert live.manager.get(job) is None and list(live.manager.root.iterdir()) == []

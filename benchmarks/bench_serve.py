"""Load on ``auxfab serve``: concurrent live-metric requests, and the memory of concurrent maximal uploads.

Starts ``python -m auxfab serve --port 0`` on 127.0.0.1 (or uses ``--url``),
reads the page's token as the page does, sends ``--requests`` metric requests
at once (the example, N = 100 points per shape, each with one point moved so
that no two are alike) and prints the p50/p95 latency and the failures.  With
``--uploads K`` (and a server it started) it then sends K uploads at once of a
6000 x 6000 PNG (36 megapixels, just under the readers' cap; made here) and
prints the server process's peak resident size, sampled every 10 ms, against
the ceiling of ``auxfab.server.limits``; the jobs it started are cancelled.
It exits 1 when a metric request failed or the peak is over the ceiling; it
asserts no time (tests/server/test_server_load.py runs it)::

    python benchmarks/bench_serve.py --requests 50 --uploads 10
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import copy
import re
import statistics
import subprocess
import sys
import threading
import time


@contextlib.contextmanager
def live_server(process: list | None = None):
    """``auxfab serve --port 0`` in a child process; yields its URL (and appends the process to ``process``)."""
    proc = subprocess.Popen([sys.executable, "-m", "auxfab", "serve", "--port", "0"], stdout=subprocess.PIPE,
                            text=True)
    if process is not None:
        process.append(proc)
    try:
        line = proc.stdout.readline()
        if " is at " not in line:
            raise RuntimeError(f"auxfab serve did not start: {line!r}")
        yield line.split(" is at ", 1)[1].split()[0]
    finally:
        proc.terminate()
        proc.wait(30)


async def _page_headers(client) -> dict:
    """What the editor's page sends with every change: its origin and the token in the page."""
    page = (await client.get("")).text
    token = re.search(r'<meta name="auxfab-token" content="([^"]+)">', page).group(1)
    return {"Origin": str(client.base_url).rstrip("/"), "X-Auxfab-Token": token}


async def _load(url: str, count: int) -> list[tuple[int, float]]:
    import httpx

    from auxfab.server.limits import MAX_CONNECTIONS

    # the requests share half the server's connections (uvicorn answers a connection over its cap with a plain
    # 503 at once): every request is sent at once, and the server queues them in its threads
    pool = httpx.Limits(max_connections=min(count, MAX_CONNECTIONS // 2))
    async with httpx.AsyncClient(base_url=url, timeout=60, limits=pool) as client:
        headers = await _page_headers(client)
        doc = (await client.get("api/example")).json()["tessellation"]
        bodies = []
        for k in range(count):
            d = copy.deepcopy(doc)
            d["shapes"][0]["points"][1 + k % 20][0] += 0.01 * (k + 1)
            bodies.append({"tessellation": d})

        async def one(body) -> tuple[int, float]:
            t = time.perf_counter()
            r = await client.post("api/metric", json=body, headers=headers)
            ok = r.status_code if "depdis" in r.json() else -r.status_code
            return ok, (time.perf_counter() - t) * 1000

        return list(await asyncio.gather(*(one(b) for b in bodies)))


def load(url: str, count: int = 50) -> list[tuple[int, float]]:
    """``count`` concurrent metric requests: ``(status, milliseconds)`` each (status < 0: no metric in it)."""
    return asyncio.run(_load(url, count))


def big_png(side: int = 6000) -> bytes:
    """A ``side`` x ``side`` grey PNG of one dark ellipse (about 60 KB for 36 megapixels)."""
    import io

    from PIL import Image, ImageDraw

    im = Image.new("L", (side, side), 255)
    ImageDraw.Draw(im).ellipse((side // 6, side // 4, side * 5 // 6, side * 3 // 4), fill=0)
    out = io.BytesIO()
    im.save(out, format="PNG", optimize=True)
    return out.getvalue()


async def _uploads(url: str, count: int, png: bytes) -> list[int]:
    import httpx

    async with httpx.AsyncClient(base_url=url, timeout=300, limits=httpx.Limits(max_connections=count)) as client:
        headers = await _page_headers(client)

        async def one(k: int):
            return await client.post("api/upload", headers=headers, files={"file": (f"big{k}.png", png, "image/png")})

        answers = await asyncio.gather(*(one(k) for k in range(count)))
        for a in answers:  # the jobs the accepted uploads started: not this benchmark's business
            if a.status_code == 202:
                await client.delete(f"api/jobs/{a.json()['id']}", headers=headers)
        return [a.status_code for a in answers]


def upload_memory(url: str, pid: int, count: int = 10) -> tuple[int, int, list[int]]:
    """``count`` concurrent 36-megapixel uploads: the server's peak RSS, its workers' peak RSS, the statuses."""
    import psutil

    png = big_png()
    server = psutil.Process(pid)
    peak = [server.memory_info().rss, 0]
    stop = threading.Event()

    def sample() -> None:
        while not stop.is_set():
            with contextlib.suppress(psutil.Error):
                peak[0] = max(peak[0], server.memory_info().rss)
                workers = sum(c.memory_info().rss for c in server.children(recursive=True))
                peak[1] = max(peak[1], workers)
            time.sleep(0.01)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    try:
        statuses = asyncio.run(_uploads(url, count, png))
        time.sleep(0.5)
    finally:
        stop.set()
        sampler.join(5)
    return peak[0], peak[1], statuses


def main(argv=None) -> int:
    from auxfab.server import limits

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--requests", type=int, default=50)
    ap.add_argument("--uploads", type=int, default=0, help="concurrent 6000 x 6000 PNG uploads (default none)")
    ap.add_argument("--url", default=None, help="a running server (default: start one)")
    args = ap.parse_args(argv)
    process: list = []
    with contextlib.ExitStack() as stack:
        url = args.url or stack.enter_context(live_server(process))
        results = load(url, args.requests)
        memory = upload_memory(url, process[0].pid, args.uploads) if args.uploads and process else None
    ms = sorted(t for _, t in results)
    failed = [s for s, _ in results if s != 200]
    p95 = ms[min(len(ms) - 1, int(round(0.95 * (len(ms) - 1))))]
    print(f"{len(results)} concurrent metric requests (N = 100): p50 {statistics.median(ms):.1f} ms, "
          f"p95 {p95:.1f} ms, max {ms[-1]:.1f} ms, failed {len(failed)}")
    over = False
    if memory is not None:
        server, workers, statuses = memory
        counts = {s: statuses.count(s) for s in sorted(set(statuses))}
        over = server > limits.MEMORY_CEILING_BYTES
        print(f"{args.uploads} concurrent 6000 x 6000 PNG uploads (answers {counts}): server peak RSS "
              f"{server / 2**20:.0f} MiB (ceiling {limits.MEMORY_CEILING_BYTES / 2**20:.0f} MiB), "
              f"its workers' peak {workers / 2**20:.0f} MiB")
    return 1 if failed or over else 0


if __name__ == "__main__":
    raise SystemExit(main())

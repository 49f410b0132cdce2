"""The caps of ``auxfab serve``: request sizes, points, jobs, time and memory.

They come on top of the readers' own caps (:mod:`auxfab.io.limits`), which
every upload still passes through.  Module constants read at call time, so
tests lower them with ``monkeypatch.setattr``; docs/editor.md ("Safety and
limits") lists them.

Memory is bounded per request, so the server's resident size has a ceiling
(:func:`memory_ceiling`): an image is decoded only while its request holds one
of the :data:`MAX_JOBS` job slots (a busy server answers 503 before reading the
upload), each decode is at most :data:`auxfab.io.limits.MAX_IMAGE_PIXELS`
pixels (checked from the header first) at about :data:`DECODE_BYTES_PER_PIXEL`
bytes each, a JSON body is read up to :data:`MAX_BODY_BYTES` from the bytes
actually received on at most :data:`MAX_CONNECTIONS` connections, and parsed
in one of :data:`CPU_THREADS` threads.
"""

from __future__ import annotations

__all__ = ["MAX_UPLOAD_BYTES", "MAX_BODY_BYTES", "MAX_POINTS", "MAX_JOBS", "JOB_TTL_S", "MAX_GRID",
           "MAX_GLYPH_CHARS", "MAX_JSON_DEPTH", "HEADER_TIMEOUT_S", "BODY_TIMEOUT_S", "KEEP_ALIVE_S",
           "MAX_HEADER_BYTES", "MAX_CONNECTIONS", "CPU_THREADS", "CPU_WAIT_S", "DECODE_BYTES_PER_PIXEL",
           "BASE_BYTES", "MEMORY_CEILING_BYTES", "memory_ceiling"]

#: Largest upload request (one or two files and the form) in bytes, counted as they arrive.
MAX_UPLOAD_BYTES = 8 * 2**20
#: Largest JSON request body (an edited tessellation) in bytes, counted as they arrive.
MAX_BODY_BYTES = 4 * 2**20
#: Points per contour the editor takes (an upload or an edit with more is refused).
MAX_POINTS = 5_000
#: Long jobs (optimize, tessellate, run) and upload decodes at once: the size of the worker pool.
MAX_JOBS = 2
#: Seconds a finished job's folder is kept when it is not downloaded (and the longest a job may run).
JOB_TTL_S = 15 * 60
#: Largest patch (rows or columns) the deploy view, the poses and a run from the page take.
MAX_GRID = 12
#: A glyph is one character (or U+XXXX); the font is always auxfab's default, never a path.
MAX_GLYPH_CHARS = 8
#: Deepest nesting of arrays and objects in a JSON request (a tessellation document needs 5).
MAX_JSON_DEPTH = 32
#: Seconds from a connection's first byte (or its opening) to the end of a request's headers.
HEADER_TIMEOUT_S = 10.0
#: Seconds from the end of a request's headers to the end of its body.
BODY_TIMEOUT_S = 60.0
#: Seconds an idle keep-alive connection is kept (uvicorn's ``timeout_keep_alive``).
KEEP_ALIVE_S = 5
#: Largest request head (request line and headers) in bytes (h11's incomplete-event cap).
MAX_HEADER_BYTES = 16 * 2**10
#: Connections at once; a request beyond them gets uvicorn's 503 (``limit_concurrency``).
MAX_CONNECTIONS = 32
#: Threads computing answers (metric, deploy, poses, parsing) at once; more requests wait.
CPU_THREADS = 2
#: Seconds a request waits for a computing thread before it gets 503.
CPU_WAIT_S = 30.0
#: Peak bytes per pixel of reading an image (PIL decode, grey array, trace); 9.6 measured at 6000 x 6000.
DECODE_BYTES_PER_PIXEL = 10
#: The server's own resident size with its modules loaded and idle (about 80 MiB measured), with margin.
BASE_BYTES = 200 * 2**20
#: The ceiling stated in docs/editor.md: :func:`memory_ceiling` of the defaults is below it.
MEMORY_CEILING_BYTES = 1280 * 2**20


def memory_ceiling() -> int:
    """The server process's resident size the caps allow at worst, in bytes.

    ``BASE_BYTES + MAX_JOBS * MAX_IMAGE_PIXELS * DECODE_BYTES_PER_PIXEL`` (the
    decodes) ``+ MAX_CONNECTIONS * MAX_BODY_BYTES`` (bodies being received)
    ``+ CPU_THREADS * 10 * MAX_BODY_BYTES`` (parsed documents, about ten times
    their text).  The worker processes are not counted: each runs one job.

    >>> memory_ceiling() <= MEMORY_CEILING_BYTES
    True
    """
    from ..io import limits as io_limits

    decodes = MAX_JOBS * io_limits.MAX_IMAGE_PIXELS * DECODE_BYTES_PER_PIXEL
    return BASE_BYTES + decodes + MAX_CONNECTIONS * MAX_BODY_BYTES + CPU_THREADS * 10 * MAX_BODY_BYTES

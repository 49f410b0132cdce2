"""The same input gives the same files, on an idle machine or a loaded one, with any ``--jobs`` (issue 26).

The anchor search's budgets count work (full optimizes), not seconds, so a
busy machine reaches the same finalists; the 3MF and DXF writers set what
their libraries would draw at random or from the clock.  Each command runs
as a child process, once alone and once beside two CPU-bound busy loops (and
with another hash seed, so no set order leaks into a file).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import run_process

#: The pair searched (DejaVu Sans ships with the test image, as for the other glyph tests).
PAIR = ("glyph:♥@DejaVu Sans", "glyph:★@DejaVu Sans")
#: A busy loop that ends by itself after 10 minutes should the test die before it kills it.
BUSY = "import time\nend = time.monotonic() + 600\nwhile time.monotonic() < end:\n    pass\n"
#: Fields that report how long a step took; they decide nothing and are left out of the comparison.
TIMING_KEYS = {"seconds"}


def _without_timings(doc):
    if isinstance(doc, dict):
        return {k: _without_timings(v) for k, v in doc.items() if k not in TIMING_KEYS}
    if isinstance(doc, list):
        return [_without_timings(v) for v in doc]
    return doc


def _commands(out: Path, seed: int, jobs: int) -> None:
    """tessellate the pair, optimize its file, run the optimized file on a 2x2 grid: in ``out``.

    The paths are relative to ``out``, so the manifests name the same input file."""
    out.mkdir()
    for argv in (("tessellate", *PAIR, "-o", "tess.json"), ("optimize", "tess.json", "-o", "opt.json"),
                 ("run", "opt.json", "--grid", "2x2", "--jobs", jobs, "-o", "run")):
        p = run_process(*argv, cwd=out, env={"PYTHONHASHSEED": str(seed)})
        assert p.returncode == 0, p.stderr


def _busy_loops(count: int = 2) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, "-c", BUSY]) for _ in range(count)]


@pytest.mark.slow
def test_tessellate_optimize_and_run_write_the_same_files_under_load_and_with_any_jobs(tmp_path):
    _commands(tmp_path / "idle", seed=1, jobs=1)
    loops = _busy_loops()
    try:
        _commands(tmp_path / "loaded", seed=2, jobs=2)
    finally:
        for p in loops:
            p.kill()
            p.wait()
    idle, loaded = tmp_path / "idle", tmp_path / "loaded"
    # the search's file holds the choice, not the time it took: byte for byte
    assert (idle / "tess.json").read_bytes() == (loaded / "tess.json").read_bytes()
    assert "seconds" not in json.loads((idle / "tess.json").read_text())["report"]["tessellate"]
    # optimize reports its timings in the file; everything else is equal, the geometry to the last bit
    opt = [json.loads((d / "opt.json").read_text()) for d in (idle, loaded)]
    assert "seconds" in opt[0]["report"]
    assert _without_timings(opt[0]) == _without_timings(opt[1])
    files = sorted(p.relative_to(idle / "run") for p in (idle / "run").rglob("*")
                   if p.is_file() and p.suffix in (".stl", ".3mf", ".dxf", ".svg", ".png"))
    assert {f.suffix for f in files} >= {".stl", ".3mf", ".dxf"}
    for f in files:
        assert (idle / "run" / f).read_bytes() == (loaded / "run" / f).read_bytes(), f
    manifests = [json.loads((d / "run" / "manifest.json").read_text()) for d in (idle, loaded)]
    assert _without_timings(manifests[0]) == _without_timings(manifests[1])

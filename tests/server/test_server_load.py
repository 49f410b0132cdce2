"""A live ``auxfab serve`` on 127.0.0.1: 50 concurrent metric requests all answer; 10 maximal uploads fit in memory.

The latency figures are the benchmark's (``benchmarks/bench_serve.py`` prints p50/p95); no time is asserted.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_serve.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_serve", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_fifty_concurrent_metric_requests_all_answer(capsys):
    bench = _bench()
    with bench.live_server() as url:
        results = bench.load(url, 50)
        assert bench.main(["--url", url, "--requests", "50"]) == 0
    assert len(results) == 50 and all(status == 200 for status, _ in results)
    assert "failed 0" in capsys.readouterr().out


def test_ten_concurrent_maximal_uploads_stay_under_the_memory_ceiling(capsys):
    from auxfab.server import limits

    assert _bench().main(["--requests", "5", "--uploads", "10"]) == 0  # 1 when the peak is over the ceiling
    line = next(x for x in capsys.readouterr().out.splitlines() if "PNG uploads" in x)
    peak_mib = float(line.split("server peak RSS ")[1].split()[0])
    assert peak_mib * 2**20 < limits.MEMORY_CEILING_BYTES < 1.5e9
    assert "202: " in line and "503: " in line  # two decoded in their job slots, the rest refused before

"""auxfab.inputs: reading, tessellating and optimizing composed once."""

from __future__ import annotations

import numpy as np
import pytest

from auxfab import inputs
from auxfab.core.errors import InputFormatError
from auxfab.core.model import Tessellation
from auxfab.core.records import OptimizeOptions, SearchOptions

GLYPH = "glyph:♠@DejaVu Sans"


@pytest.fixture(scope="module")
def spade():
    return inputs.resolve(GLYPH)


def _count_optimizes(monkeypatch) -> list[int]:
    import auxfab.design.optimization as opt

    calls: list[int] = []
    real = opt.optimize_stages

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(opt, "optimize_stages", counting)
    return calls


def test_tessellation_file_is_read_as_it_is(example_tessellation):
    got = inputs.resolve("example:")
    assert got.tessellated is None
    assert np.array_equal(got.tessellation.t1.points, example_tessellation.t1.points)


def test_silhouette_winner_is_optimized_once(monkeypatch):
    calls = _count_optimizes(monkeypatch)
    source = inputs.resolve(GLYPH)
    during_search = len(calls)
    # every finalist optimized within the search's budget (at least one), each once, as the merge leaves
    # it; then the winner (a pair of figures: the shape and its library partner) once more, fitted to both
    optimized = [c for c in source.tessellation.metadata["tessellate"]["candidates"] if c["e_sim"] is not None]
    assert during_search == len(optimized) + 1 >= 2
    assert source.tessellated.optimized.report.fit == "inputs"
    out = inputs.optimize(source)
    assert len(calls) == during_search  # the search's result of the winner, not a new optimize
    assert out.metadata["tessellate"]["inputs"] == [GLYPH]
    assert out.metadata["report"]["cdd_after"] == [0.0, 0.0]


def test_reused_result_is_the_optimize_of_the_winner(spade):
    from auxfab.design.optimization import optimize

    again = optimize(spade.tessellation, frame="auto", rotation=spade.tessellation.rotation)
    reused = inputs.optimize(spade)
    for a, b in ((reused.t1, again.t1), (reused.t2, again.t2)):
        assert np.array_equal(a.points, b.points) and a.anchors == b.anchors
    assert reused.frame.family == again.frame.family


def test_other_options_optimize_the_winner_again(spade, monkeypatch):
    calls = _count_optimizes(monkeypatch)
    out = inputs.optimized(spade, OptimizeOptions(points=120))
    assert len(calls) == 1 and out.tessellation.t1.n == 2 * 120  # the fit works on (and keeps) twice the points
    plain = inputs.optimized(spade, OptimizeOptions(points=120, fit="none"))
    assert len(calls) == 2 and plain.tessellation.t1.n == 120 and plain.report.fit == "none"


def test_tessellate_records_inputs_and_read_time():
    found = inputs.tessellate([GLYPH], SearchOptions(candidates=1, optimize=False))
    info = found.tessellation.metadata["tessellate"]
    assert found.optimized is None and info["inputs"] == [GLYPH] and info["names"][0] == "U+2660"
    assert info["names"][1:] == [info["partner"]]  # the single shape's partner figure from the library
    sec = info["seconds"]
    assert list(sec) == ["read", "search", "optimize", "total"]
    assert sec["total"] == pytest.approx(sec["read"] + sec["search"] + sec["optimize"])


def test_counts_and_options_are_checked_before_reading(tmp_path):
    missing = str(tmp_path / "missing.svg")
    with pytest.raises(InputFormatError, match="not 3 inputs"):
        inputs.resolve([missing] * 3)
    with pytest.raises(InputFormatError, match="not 3"):
        inputs.tessellate([missing] * 3)
    with pytest.raises(Exception, match="rotation 'sideways' is unknown"):
        inputs.tessellate([missing], SearchOptions(rotation="sideways"))
    with pytest.raises(InputFormatError, match="no such file"):
        inputs.tessellate([missing])


def test_a_tessellation_is_not_a_shape_to_tessellate():
    with pytest.raises(InputFormatError, match="is a tessellation"):
        inputs.tessellate(["example:"])
    assert isinstance(inputs.load("example:"), Tessellation)

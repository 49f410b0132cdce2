"""Text outlines and fitting them into a region."""

from __future__ import annotations

import pytest
import shapely

from auxfab.fab.lettering import fit_text, text_outline


@pytest.mark.parametrize("text", ["T1-A", "T2-AB", "0.25"])
def test_outline_height_and_counters(text):
    g = text_outline(text, 4.0)
    x0, y0, x1, y1 = g.bounds
    assert (x0 + x1) == pytest.approx(0.0, abs=1e-9) and (y0 + y1) == pytest.approx(0.0, abs=1e-9)
    assert g.is_valid and g.area > 0
    # letters with counters (A, B, 0) have holes: the even-odd rule kept them open
    assert sum(len(p.interiors) for p in getattr(g, "geoms", [g])) >= 1


def test_fit_picks_the_largest_size_and_stays_inside():
    room = shapely.box(0, 0, 30, 8)
    text, cap = fit_text("T2-B", room)
    assert room.contains(text)
    assert cap == pytest.approx(5.0)
    narrow = shapely.box(0, 0, 8, 30)  # turned: the text runs along the long side
    text, cap = fit_text("T2-B", narrow)
    assert narrow.contains(text) and cap == pytest.approx(5.0)
    small = shapely.box(0, 0, 14, 3.2)
    text, cap = fit_text("T2-B", small)
    assert small.contains(text) and 2.5 <= cap < 3.2


def test_fit_refuses_when_there_is_no_room():
    assert fit_text("T1-A", shapely.box(0, 0, 3, 3)) is None
    assert fit_text("T1-A", shapely.Polygon()) is None

"""Issue 26: the joints' defaults write files on ordinary inputs, choosing the range or the cell they can hold.

The tessellations are frozen (``tests/data/issue26_*.json``, written by ``auxfab tessellate`` of the glyph pairs):
the anchor search runs within a CPU-time budget, so the same glyphs can give another tessellation on a busy machine.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from auxfab.pipeline import RunConfig, run

DATA = Path(__file__).parents[1] / "data"


@pytest.mark.slow
def test_issue_26_the_readme_knight_plane_pla_example_writes_its_files_at_5x5(tmp_path):
    """``auxfab run "glyph:♞" "glyph:✈" --joint bridge-pla --grid 5x5``: the 40 mm sheet is larger than the bed."""
    out = tmp_path / "out"
    run(RunConfig.of(inputs=(str(DATA / "issue26_knight_plane.json"),), joint="bridge-pla", grid=(5, 5),
                     output=str(out), progress=False))
    manifest = json.loads((out / "manifest.json").read_text())
    assert (out / "layout.dxf").exists() and any(out.glob("plate*.stl"))
    choice = manifest["cell_choice"]
    assert choice["reason"] == "bed" and choice["requested_mm"] == 40.0 and manifest["cell_mm"] == choice["chosen_mm"]
    lo, hi = manifest["angle_range_deg"]
    assert hi - lo >= 10.0 - 1e-6  # the preset's whole 10 degrees, moved where the gaps stay open
    assert all(n["fe_over_beam"] <= 3.0 for n in manifest["necks"])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["issue26_star_heart", "issue26_knight_plane"])
def test_issue_26_a_leather_sheet_writes_its_files_at_3x3(tmp_path, name):
    """bridge-leather defaults at 3x3: one connected sheet, every neck within its beam estimate x 3.

    The knight/plane sheet is the one whose root fillet, cut off at the trim disc, left a corner (3.5 x its beam).
    """
    out = tmp_path / "out"
    run(RunConfig.of(inputs=(str(DATA / f"{name}.json"),), joint="bridge-leather", grid=(3, 3),
                     output=str(out), progress=False))
    manifest = json.loads((out / "manifest.json").read_text())
    assert (out / "layout.dxf").exists() and manifest["checks"]["components"] == 1
    assert all(n["fe_over_beam"] <= 3.0 and n["peak_strain"] <= n["allowable_strain"] for n in manifest["necks"])

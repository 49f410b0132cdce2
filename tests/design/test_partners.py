"""The partner library (auxfab.design.tessellate.partners) and ``auxfab library``."""

from __future__ import annotations

import json

import numpy as np
import pytest
import shapely

from auxfab.core.errors import InputFormatError
from auxfab.core.geometry import is_simple, signed_area
from auxfab.design.tessellate.partners import find_partner, library, rank_partners
from conftest import run_main


def test_library_holds_over_a_hundred_free_figures():
    shapes = library()
    assert len(shapes) >= 100
    kinds = {k: sum(p.kind == k for p in shapes) for k in ("animal", "plant", "object")}
    assert kinds["animal"] >= 50 and kinds["plant"] >= 10 and kinds["object"] >= 10
    assert len({p.label for p in shapes}) == len(shapes)
    for p in shapes:
        assert p.points.shape == (160, 2) and not p.points.flags.writeable
        assert is_simple(p.points) and signed_area(p.points) == pytest.approx(1.0, rel=0.01)
        assert np.allclose(shapely.Polygon(p.points).centroid.coords[0], 0.0, atol=1e-3)
    from importlib.resources import files

    doc = json.loads(files("auxfab").joinpath("data/partners.json").read_text(encoding="utf-8"))
    assert "SIL Open Font License" in doc["licence"] and {s["font"] for s in doc["shapes"]} <= {
        "Noto Sans Egyptian Hieroglyphs", "Noto Sans Symbols2"}


def test_find_and_rank_partners():
    owl = find_partner("owl")
    assert find_partner(owl.codepoint) is owl and find_partner(chr(int(owl.codepoint[2:], 16))) is owl
    with pytest.raises(InputFormatError, match="not in the library; see `auxfab library`"):
        find_partner("unicorn")
    # ranked by likeness: a figure comes first for a rotated, scaled copy of itself, unless excluded
    moved = owl.points[::-1][:, ::-1] * 7.0 + 3.0
    assert rank_partners(moved, 3)[0] is owl
    assert owl not in rank_partners(moved, 3, exclude=owl.points)


def test_library_command_lists_the_figures(capsys):
    code, out, _ = run_main(capsys, "library", "--kind", "plant")
    lines = out.strip().splitlines()
    plants = [p for p in library() if p.kind == "plant"]
    assert code == 0 and len(lines) == len(plants) + 2 and "SIL Open Font License" in lines[-1]
    code, out, _ = run_main(capsys, "library", "--json")
    doc = json.loads(out)
    assert code == 0 and len(doc["shapes"]) == len(library()) and doc["shapes"][0]["codepoint"].startswith("U+")


@pytest.mark.slow
def test_a_bat_with_default_options_gets_a_partner_figure(tmp_path, capsys):
    from auxfab.mechanism.kinematics import require_exact_dual

    out = tmp_path / "bat.json"
    code, text, err = run_main(capsys, "tessellate", "tests/data/bat.svg", "-o", out)
    assert code == 0, err
    assert "partner " in text
    doc = json.loads(out.read_text())
    info = doc["report"]["tessellate"]
    assert info["partner"] in {p.label for p in library()}
    assert len(info["iou"]) == 2 and min(info["iou"]) > 0.6
    from auxfab.design.optimization import optimize
    from auxfab.io import read

    require_exact_dual(optimize(read(out)))
    assert len(doc["silhouettes"]) == 2  # the bat and its partner, which the fit weighs below the bat
    code, text, _ = run_main(capsys, "tessellate", "tests/data/bat.svg", "--partner", "none", "-o", out)
    assert code == 0 and "partner" not in text
    alone = json.loads(out.read_text())
    # one figure recorded (T2 is only the bat's dual): optimizing the file fits T1 to the bat again
    assert len(alone["silhouettes"]) == 1
    again = optimize(read(out))
    assert again.metadata["report"]["fit"] == "inputs"
    assert again.metadata["report"]["iou"][0] > 0.85

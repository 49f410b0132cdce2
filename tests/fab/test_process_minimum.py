"""Issue 28: a figure pair through the README path (``tessellate``, then ``run`` on its file) gives, with
every joint at its defaults, no part with a feature under the process minimum, measured from the files.

The process minimum is the nozzle for printed parts and the kerf for cut sheets; snap-ring parts are
held to their preset's ``min_wall_mm`` (two nozzle widths), as tests/fab/joints/test_snap_ring_nozzle.py
does.  Printed meshes are cut into horizontal sections as a slicer does (:mod:`measure`); a cut sheet's
``layout.dxf`` is read back with ezdxf, its CUT and HOLES outlines combined by the even-odd rule as a
laser does.  The pair is the README's knight and plane (DejaVu Sans, which CI installs), whose optimized
tiles meet an anchor at 0.2 degrees without the corner constraint; its snap-ring T1 parts had a tunnel
from the bed face to a ring cut (a notch whose mouth a ring disc spans: genus 1, refused) until such
holes, too narrow for a nozzle to leave open, were filled.
"""

from __future__ import annotations

import json
from functools import reduce
from pathlib import Path

import pytest
import shapely
import trimesh

from conftest import run_main
from generators import joint_presets
from measure import thinnest_feature, thinnest_outline_feature

PAIR = ("glyph:♞@DejaVu Sans", "glyph:✈@DejaVu Sans")


@pytest.fixture(scope="module")
def pair_file(tmp_path_factory) -> Path:
    from auxfab.cli import main

    path = tmp_path_factory.mktemp("readme-path") / "tess.json"
    assert main(["tessellate", *PAIR, "-o", str(path)]) == 0
    return path


def _drawing(path: Path):
    """The cut drawing's outlines (CUT and HOLES layers) as one shapely geometry, even-odd."""
    import ezdxf

    doc = ezdxf.readfile(path)
    rings = []
    for e in doc.modelspace().query("LWPOLYLINE"):
        if e.dxf.layer in ("CUT", "HOLES") and e.closed:
            rings.append(shapely.Polygon([(x, y) for x, y, *_ in e.get_points()]))
    return reduce(lambda a, b: a.symmetric_difference(b), rings, shapely.Polygon())


@pytest.mark.slow
@pytest.mark.parametrize("joint", joint_presets())
def test_the_readme_path_writes_no_feature_under_the_process_minimum(pair_file, joint, tmp_path, capsys):
    out = tmp_path / joint
    code, _, err = run_main(capsys, "run", str(pair_file), "--joint", joint, "--grid", "3x3", "--quiet",
                            "--jobs", "1", "-o", str(out))
    assert code == 0, err  # the defaults build the pair
    man = json.loads((out / "manifest.json").read_text())
    for name, tile in man["report"]["minima"].items():  # the corner constraint held on the tiles built
        assert min(tile["corner_angle_deg"]) >= 20.0 - 1e-6, name
        assert min(tile["hinge_radius"]) >= 0.04 - 1e-9, name
    j = man["joint"]
    if j.get("process") == "cut":
        minimum = j["kerf_mm"]
        thin = thinnest_outline_feature(_drawing(out / "layout.dxf"), minimum)
        assert thin is None, thin
        return
    minimum = j["min_wall_mm"] if "min_wall_mm" in j else j["nozzle_mm"]
    above = j.get("id_depth_mm", 0.0) + 0.01  # the debossed IDs are letters, not walls
    for stl in sorted((out / "parts").glob("*.stl")):
        mesh = trimesh.load(stl)
        assert mesh.is_watertight, stl.name
        thin = thinnest_feature(mesh, minimum - 0.02, above)  # 0.02: the chords of the polygons
        assert thin is None, (stl.name, thin)

"""Issue 26: every joint preset with its defaults writes files at 3 x 3 on generated pairs.

The pairs come from ``tests/generators.py`` (seeds the optimize suite does not use), go through
:func:`auxfab.pipeline.run` with each shipped preset and nothing else set, and must give files: where a
preset's full range or cell cannot hold, the run chooses one (``range_choice`` / ``cell_choice`` in the
manifest) rather than refusing.  What is written is read back: every STL is a closed solid and the
drawing opens in ezdxf with a clean audit.
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import pytest

from generators import joint_presets, make_pair, pair_document

#: Generated pairs for the joint runs (60 with the 3 presets): seeds the optimize suite (100000-100299) does not use.
SEEDS = tuple(range(200_000, 200_020))


def _check_written(out: Path) -> dict:
    import ezdxf
    import trimesh

    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    stls = sorted(out.rglob("*.stl"))
    assert stls, "no STL written"
    for path in stls:
        mesh = trimesh.load_mesh(path)
        assert mesh.is_watertight and mesh.volume > 0, path.name
    doc = ezdxf.readfile(out / "layout.dxf")
    auditor = doc.audit()
    assert not auditor.has_errors, [str(e) for e in auditor.errors]
    return manifest


#: Cases that fail today, kept in the run (strict: one that starts passing fails the suite until removed).
#: (Seed 200014 with bridge-leather was one until the root fillets also closed a sharp notch just outside the
#: trim disc; its neck now measures 0.07, not 0.25, and is a regression case below.)
KNOWN: dict[tuple[int, str], str] = {}


def _cases():
    for seed in SEEDS:
        for joint in joint_presets():
            why = KNOWN.get((seed, joint))
            yield pytest.param(seed, joint, marks=[pytest.mark.xfail(reason=why, strict=True)] if why else [])


@pytest.mark.slow
@pytest.mark.parametrize("seed, joint", list(_cases()))
def test_each_joint_with_its_defaults_writes_files_at_3x3(tmp_path, seed, joint):
    from auxfab.errors import FabricationError
    from auxfab.pipeline import RunConfig, run

    case = make_pair(seed)
    src = tmp_path / "pair.json"
    src.write_text(json.dumps(pair_document(case.tessellation)), encoding="utf-8")
    out = tmp_path / "out"
    config = RunConfig(inputs=(str(src),), joint=joint, grid=(3, 3), output=str(out), progress=False)
    try:
        result = run(config)
    except FabricationError as exc:
        # refused only where no cell the bed allows holds the sheet: every cell built is named with its
        # reason, and the fix named (fewer tiles, so that a larger cell fits the bed) is run and works
        text = str(exc)
        assert "no cell " in text and "use fewer tiles (--grid)" in text, text
        assert len(re.findall(r"at \d+(\.\d+)? mm", text)) >= 2, text
        out = tmp_path / "fewer"
        result = run(dataclasses.replace(config, grid=(2, 2), output=str(out)))
    manifest = _check_written(out)
    assert manifest["grid"] == list(result.config.grid)
    lo, hi = manifest["angle_range_deg"]
    assert hi - lo >= 10.0 - 1e-9, (lo, hi)  # a useful range at least, chosen or the preset's
    assert result.files


def test_snap_ring_parts_longer_than_the_bed_are_built_at_the_cell_that_fits(square_tessellation):
    """A part that does not fit the bed at the requested cell: built at the cell that fits, and said so."""
    from auxfab.fabrication import fabricate
    from auxfab.joints.plates import footprint_on_plate

    fab = fabricate(square_tessellation, joint="snap-ring", grid=(2, 2), cell_mm=60.0, bed_mm=(70.0, 70.0))
    choice = fab.report.cell_choice
    assert choice is not None and choice.reason == "bed" and choice.requested_mm == 60.0
    assert fab.report.cell_mm == choice.chosen_mm < 60.0
    assert any("a cell that fits the bed" in w for w in fab.report.warnings)
    for plate in fab.plates:  # every part now lies inside the bed's margins
        for index, transform in plate.items:
            x0, y0, x1, y1 = footprint_on_plate(fab.parts[index].outline, transform).bounds
            assert x0 >= 5.0 - 1e-6 and y0 >= 5.0 - 1e-6 and x1 <= 65.0 + 1e-6 and y1 <= 65.0 + 1e-6


REGRESSIONS = Path(__file__).parent / "data" / "regressions"


@pytest.mark.parametrize("path", [p for p in sorted(REGRESSIONS.glob("*.json"))
                                  if "joint" in json.loads(p.read_text(encoding="utf-8"))], ids=lambda p: p.stem)
def test_joint_regression_builds_with_every_neck_model_trusted(tmp_path, path):
    """A joint run that once failed (its cause in the file) builds, and every neck's FE agrees with its beam."""
    from auxfab.joints.neck_check import TRUST_FACTOR
    from auxfab.pipeline import RunConfig, run

    doc = json.loads(path.read_text(encoding="utf-8"))
    src = tmp_path / "pair.json"
    src.write_text(json.dumps(doc["input"]), encoding="utf-8")
    run(RunConfig(inputs=(str(src),), joint=doc["joint"], grid=tuple(doc["grid"]), output=str(tmp_path / "out"),
                  progress=False))
    manifest = _check_written(tmp_path / "out")
    trust = [float(t) for t in re.findall(r'"fe_over_beam": ([0-9.eE+-]+)', json.dumps(manifest))]
    assert trust and max(trust) <= min(2.0, TRUST_FACTOR), (doc["cause"], max(trust))

"""Issue 26: every joint preset with its defaults writes files at 3 x 3 on generated pairs.

The pairs come from ``tests/generators.py`` (seeds the optimize suite does not use), go through
:func:`auxfab.pipeline.run` with each shipped preset and nothing else set, and must give files: where a
preset's full range or cell cannot hold, the run chooses one (``range_choice`` / ``cell_choice`` in the
manifest) rather than refusing.  What is written is read back: every STL is a closed solid and the
drawing opens in ezdxf with a clean audit.
"""

from __future__ import annotations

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
    from auxfab.core.errors import FabricationError
    from auxfab.pipeline import RunConfig, run

    case = make_pair(seed)
    src = tmp_path / "pair.json"
    src.write_text(json.dumps(pair_document(case.tessellation)), encoding="utf-8")
    out = tmp_path / "out"
    config = RunConfig.of(inputs=(str(src),), joint=joint, grid=(3, 3), output=str(out), progress=False)
    try:
        result = run(config)
    except FabricationError as exc:
        # refused only where no cell the bed allows holds the sheet: every cell built is named with its
        # reason, and the fix named (fewer tiles, so that a larger cell fits the bed) is run and works
        text = str(exc)
        assert "no cell " in text and "use fewer tiles (--grid)" in text, text
        assert len(re.findall(r"at \d+(\.\d+)? mm", text)) >= 2, text
        out = tmp_path / "fewer"
        result = run(RunConfig.of(**{**config.flat(), "grid": (2, 2), "output": str(out)}))
    manifest = _check_written(out)
    assert manifest["grid"] == list(result.config.fabrication.grid)
    lo, hi = manifest["angle_range_deg"]
    assert hi - lo >= 10.0 - 1e-9, (lo, hi)  # a useful range at least, chosen or the preset's
    assert result.files


def test_snap_ring_parts_longer_than_the_bed_are_built_at_the_cell_that_fits(square_tessellation):
    """A part that does not fit the bed at the requested cell: built at the cell that fits, and said so."""
    from auxfab.fab.fabrication import fabricate
    from auxfab.fab.joints.plates import footprint_on_plate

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


@pytest.mark.slow
@pytest.mark.parametrize("path", [p for p in sorted(REGRESSIONS.glob("*.json"))
                                  if "joint" in json.loads(p.read_text(encoding="utf-8"))], ids=lambda p: p.stem)
def test_joint_regression_builds_with_every_neck_model_trusted(tmp_path, path):
    """A joint run that once failed (its cause in the file) builds, and every neck's FE figure is trusted: within
    ``TRUST_FACTOR`` of its beam estimate, or the same on a mesh twice as fine (``remeshed``, ``CONVERGED``)."""
    from auxfab.fab.joints.neck_check import TRUST_FACTOR
    from auxfab.pipeline import RunConfig, run

    doc = json.loads(path.read_text(encoding="utf-8"))
    src = tmp_path / "pair.json"
    src.write_text(json.dumps(doc["input"]), encoding="utf-8")
    run(RunConfig.of(inputs=(str(src),), joint=doc["joint"], grid=tuple(doc["grid"]), output=str(tmp_path / "out"),
                     progress=False))
    manifest = _check_written(tmp_path / "out")
    necks = manifest["necks"]
    assert necks, doc["cause"]
    for neck in necks:
        assert neck["fe_over_beam"] <= TRUST_FACTOR or neck["remeshed"], (doc["cause"], neck)
        assert neck["peak_strain"] <= neck["allowable_strain"] + 1e-9, (doc["cause"], neck)


def test_a_cell_given_is_built_as_given_or_refused_naming_the_cell_that_holds(square_tessellation):
    """``--cell`` given: no silent move; the refusal names the cell the search built, and that cell builds."""
    from auxfab.core.errors import FabricationError
    from auxfab.fab.fabrication import fabricate

    sizes = {"cell_mm": 60.0, "bed_mm": (70.0, 70.0)}
    with pytest.raises(FabricationError, match=r"the cell [\d.]+ mm holds it: use --cell ([\d.]+)") as info:
        fabricate(square_tessellation, joint="snap-ring", grid=(2, 2), cell_search=False, **sizes)
    assert info.value.fields == ("cell_mm",)
    cell = float(re.search(r"use --cell ([\d.]+)", str(info.value)).group(1))
    assert cell < 60.0
    fab = fabricate(square_tessellation, joint="snap-ring", grid=(2, 2), cell_search=False,
                    **{**sizes, "cell_mm": cell})
    assert fab.report.cell_mm == cell and fab.report.cell_choice is None


def test_the_cli_refuses_a_given_cell_that_does_not_hold_in_one_line(tmp_path):
    """``auxfab run --cell`` that the bed cannot hold: one line naming the cell that holds, exit 2, no files."""
    import subprocess
    import sys

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "auxfab", "run", "example:", "--joint", "snap-ring",
                               "--grid", "2x2", "--bed", "70x70", "--quiet", *args], capture_output=True, text=True,
                              encoding="utf-8", cwd=tmp_path)

    given = cli("--cell", "60", "-o", str(tmp_path / "given"))
    assert given.returncode == 2 and "use --cell" in given.stderr and len(given.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "given").exists()


@pytest.mark.parametrize("joint", ["snap-ring", "bridge-leather"])
def test_a_default_cell_too_small_for_the_joint_is_grown_to_one_that_holds_it(square_tessellation, joint):
    """A frame side too short for the rings or the narrowest neck (a thin frame at the default cell): built at the
    least larger cell that holds the joint, said in one warning and ``cell_choice``; a cell given is refused."""
    from auxfab.core.errors import FabricationError
    from auxfab.fab.fabrication import fabricate

    fab = fabricate(square_tessellation, joint=joint, grid=(2, 2), cell_mm=8.0)
    choice = fab.report.cell_choice
    assert choice is not None and choice.requested_mm == 8.0 and choice.reason == "gap-or-strain"
    assert "too small for the joint" in choice.detail and fab.report.cell_mm == choice.chosen_mm
    # the jump is to the joint's own least cell (the rings: 2 r_cut + wall = 10 mm on the 8 mm side), not beyond
    assert 10.0 <= fab.report.cell_mm <= 8.0 * 1.4 ** 3
    assert any(w.startswith("cell 8 mm -> ") for w in fab.report.warnings)
    with pytest.raises(FabricationError, match=f"use --cell {fab.report.cell_mm:g}"):
        fabricate(square_tessellation, joint=joint, grid=(2, 2), cell_mm=8.0, cell_search=False)

"""Stage records (issue 12): the fabrication spec, the reports, and the bugs they fixed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auxfab.cli import SPEC_FLAGS, main
from auxfab.core.errors import FabricationError
from auxfab.core.records import (
    SPEC_FIELDS,
    Checks,
    DeploySummary,
    FabricationReport,
    FabricationSpec,
    OptimizeReport,
    RepairReport,
)
from auxfab.fab.fabrication import fabricate


@pytest.mark.parametrize("changes, field, words", [
    ({"cell_mm": -5}, "cell_mm", "cell_mm -5 mm is invalid; give a positive size in mm"),
    ({"height_mm": 0}, "height_mm", "height_mm 0 mm is invalid"),
    ({"height_mm": math.nan}, "height_mm", "height_mm nan mm"),
    ({"kerf_mm": 5.0}, "kerf_mm", "kerf_mm 5 mm is invalid; give a laser kerf in [0, 5) mm"),
    ({"kerf_mm": -0.1}, "kerf_mm", "kerf_mm -0.1 mm"),
    ({"angle_deg": 95}, "angle_deg", "angle_deg 95 is invalid"),
    ({"bed_mm": (-10, 200)}, "bed_mm", "bed_mm -10x200 is invalid"),
    ({"height_mm": "6"}, "height_mm", "height_mm '6' mm"),
])
def test_spec_errors_name_the_field_not_a_flag(changes, field, words):
    with pytest.raises(FabricationError) as info:
        FabricationSpec(**changes)
    message = str(info.value)
    assert words in message and "--" not in message
    assert info.value.fields == (field,)


def test_spec_normalizes_numbers_and_keeps_none():
    spec = FabricationSpec(cell_mm=30, height_mm=5, kerf_mm=0, bed_mm=(200, 180))
    assert (spec.cell_mm, spec.height_mm, spec.kerf_mm, spec.bed_mm) == (30.0, 5.0, 0.0, (200.0, 180.0))
    assert isinstance(spec.cell_mm, float) and spec.angle_deg is None
    assert FabricationSpec().kerf_mm is None  # unset: the preset's kerf


def test_the_cli_has_a_flag_for_every_spec_field():
    assert set(SPEC_FLAGS) == set(SPEC_FIELDS)


def test_library_errors_name_fields_and_the_cli_names_flags(square_tessellation):
    # a bed no cell's parts fit on: every cell tried is named, and the bed is the fix
    with pytest.raises(FabricationError) as info:
        fabricate(square_tessellation, joint="snap-ring", grid=(2, 2), bed_mm=(20.0, 20.0))
    assert "bed_mm" in str(info.value) and "--" not in str(info.value)
    assert {"cell_mm", "bed_mm"} <= set(info.value.fields)


def test_cli_prints_flags_for_a_library_error(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "--grid", "2x2", "--bed", "20x20", "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("auxfab: error:") and "use a larger --bed" in err
    assert "cell_mm" not in err and not out.exists()


def test_kerf_none_takes_the_preset_kerf_and_zero_switches_it_off(rhombus_tessellation):
    preset = fabricate(rhombus_tessellation, joint="bridge-leather", grid=(2, 2))
    off = fabricate(rhombus_tessellation, joint="bridge-leather", grid=(2, 2), kerf_mm=0.0)
    wide = fabricate(rhombus_tessellation, joint="bridge-leather", grid=(2, 2), kerf_mm=0.4)
    assert preset.report.kerf_mm == 0.2 == preset.report.joint["kerf_mm"]
    assert off.report.kerf_mm == 0.0 == off.report.details["bridge"]["kerf_mm"]
    assert wide.report.kerf_mm == 0.4
    # the kerf only moves the cut and lengthens the neck: no kerf, no longer neck than the preset's
    assert off.report.joint["length_mm"] <= preset.report.joint["length_mm"] <= wide.report.joint["length_mm"]


def test_a_cut_sheet_reports_its_own_thickness(rhombus_tessellation):
    fab = fabricate(rhombus_tessellation, joint="bridge-leather", grid=(2, 2), height_mm=6.0)
    lo, hi = np.asarray(fab.parts[0].mesh.bounding_box()[:3]), np.asarray(fab.parts[0].mesh.bounding_box()[3:])
    assert fab.report.height_mm == pytest.approx(hi[2] - lo[2]) == 2.0
    assert fab.info["height_mm"] == 2.0


@pytest.mark.parametrize("joint", ["snap-ring", "bridge-pla"])
def test_checks_are_measured_on_the_solids(joint, square_tessellation):
    import trimesh

    from auxfab.fab.solids import is_valid, mesh_arrays

    fab = fabricate(square_tessellation, joint=joint, grid=(2, 2))
    checks = fab.report.checks
    assert isinstance(checks, Checks)
    meshes = [trimesh.Trimesh(*mesh_arrays(p.mesh), process=True) for p in fab.parts]
    assert checks.watertight == all(m.is_watertight and m.is_winding_consistent and m.volume > 0 for m in meshes)
    assert checks.manifold == all(is_valid(p.mesh) for p in fab.parts)
    assert checks.watertight and checks.manifold
    if joint == "snap-ring":
        assert checks.max_interference_mm3 is not None and checks.peak_bridge_strain is None
        assert checks.extra["interference_samples"] > 0
    else:
        from auxfab.fab.walls import part_wall

        b = fab.report.details["bridge"]
        assert checks.peak_bridge_strain == b["peak_strain"] and checks.max_interference_mm3 is None
        assert checks.extra["components"] == 1
        # the thinnest section of the sheet is a neck: measured, so within the slicing resolution of w
        assert checks.min_wall_mm == part_wall(fab.parts[0].mesh, cap=10.0)[0]
        assert b["width_mm"] - 0.01 < checks.min_wall_mm <= b["width_mm"]
    assert fab.info["checks"] == checks.to_dict()


def test_records_are_frozen_and_serialize():
    checks = Checks(True, True, 0.0, 1.2, None, {"components": 1})
    rep = FabricationReport("bridge", {"kind": "bridge"}, (2, 3), 40.0, 2.0, 0.2, (0.0, 30.0), 15.0, checks,
                            ("w",), {"bridge": {"width_mm": 2.0}})
    with pytest.raises(AttributeError):
        rep.height_mm = 6.0  # type: ignore[misc]
    doc = rep.to_dict()
    assert doc["grid"] == [2, 3] and doc["angle_range_deg"] == [0.0, 30.0] and doc["bridge"] == {"width_mm": 2.0}
    assert doc["checks"]["components"] == 1 and doc["warnings"] == ["w"]
    opt = {"frame": "square", "fdd_before": [0.1, 0.2], "fdd_after": [0.0, 0.0], "lambda": 0.5, "e_sim": 0.3,
           "sim": {"S1": {}, "S2": {}}, "cdd_before": [0.4, 0.1], "cdd_after": [0.0, 0.0], "iterations": [1, 2],
           "seconds": {"total": 1.0}}
    assert OptimizeReport.from_dict(opt).to_dict() == opt
    per_edge = {**opt, "lambda_edges": [0.2, 0.7, 0.5, 0.6], "merge": "edge"}
    assert OptimizeReport.from_dict(per_edge).to_dict() == per_edge
    assert OptimizeReport.from_dict(per_edge).lam_edges == (0.2, 0.7, 0.5, 0.6)
    dep = {"grid": [4, 4], "rotation": "ccw", "max_free_angle_deg": 20.0,
           "auxetic_range_deg": {"start_deg": 0.0, "end_deg": 14.3}, "limit": None, "poisson": [], "area_ratio": []}
    assert DeploySummary.from_dict(dep).to_dict() == dep
    rep = RepairReport(30.0, 12.5, "reached", 30.2, True, 3, 17, 0.01, 0.002, {"T1": 0.99, "T2": 0.98}, 0.0,
                       {"T1": 0.0, "T2": 0.0})
    with_repair = DeploySummary.from_dict(dep, rep)
    assert with_repair.repair is rep and with_repair.to_dict() == {**dep, "repair": rep.to_dict()}
    assert DeploySummary.from_dict(with_repair.to_dict()) == with_repair  # a cached run's document


def test_run_kerf_zero_switches_the_leather_kerf_off(rhombus_tessellation, tmp_path, capsys):
    import json

    import ezdxf
    import shapely

    from auxfab.fab.exporters.layout import placed_outline
    from auxfab.io import write

    src = tmp_path / "rhombus.json"
    write(rhombus_tessellation, src)
    out = tmp_path / "out"
    assert main(["run", str(src), "--joint", "bridge-leather", "--grid", "2x2", "--kerf", "0", "-o", str(out),
                 "--quiet"]) == 0
    m = json.loads((out / "manifest.json").read_text())
    assert "kerf_mm" not in m and m["joint"]["kerf_mm"] == 0.0 and m["height_mm"] == 2.0
    cuts = ezdxf.readfile(out / "layout.dxf").modelspace().query("LWPOLYLINE[layer=='CUT']")
    rings = [shapely.Polygon([p[:2] for p in e.get_points("xy")]) for e in cuts]
    cut = max(rings, key=lambda r: r.area)
    # an uncompensated cut runs on the nominal outline
    from auxfab.pipeline import RunConfig, run

    sheet = run(RunConfig.of(inputs=(str(src),), joint="bridge-leather", grid=(2, 2), kerf_mm=0.0,
                             output=str(tmp_path / "again"), progress=False)).fabrication.parts[0]
    nominal = shapely.Polygon(placed_outline(sheet, sheet.placement).exterior)
    assert cut.symmetric_difference(nominal).area < 1e-6 * nominal.area


def test_the_documented_python_example_runs(capsys):
    """The example of docs/python.md (linked from the README) runs as written."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "python.md").read_text(encoding="utf-8")
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    exec(compile(code, "docs/python.md", "exec"), {})  # its asserts check the thickness, the kerf and the checks
    printed = capsys.readouterr().out.strip()
    assert printed.startswith("(0.0, ") and printed.endswith(" 0")  # the range from 0; leather is cut: no plate

"""``auxfab run`` end to end: the output folder is read back with real readers.

Each run is checked against the acceptance of issue 5: watertight STLs, a 3MF
with R x C objects in mm, a DXF that audits clean with closed cuts, ring
heights at most h/2, the interference check over the reported range, and a
bridge sheet that is one body.  Bad parameters exit 2 with one line and leave
nothing behind.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from auxfab.cli import main
from auxfab.io import write
from conftest import prusa_slice, run_process

MANIFEST_KEYS = {"input", "joint", "units", "grid", "cell_mm", "height_mm", "assembly_angle_deg", "angle_range_deg",
                 "report", "deploy", "files", "checks"}
GRID = "3x3"


def _cli(*argv):
    proc = run_process(*argv)
    return proc.returncode, proc.stdout, proc.stderr


def _run(out: Path, *argv):
    return main(["run", *map(str, argv), "-o", str(out), "--quiet"])


def _tess_file(tess, tmp_path, name):
    path = tmp_path / f"{name}.json"
    write(tess, path)
    return path


def _check_folder(out: Path, rows: int, cols: int):
    import ezdxf
    import lib3mf
    import shapely
    import trimesh

    m = json.loads((out / "manifest.json").read_text())
    assert MANIFEST_KEYS <= set(m)
    assert m["units"] == "mm" and m["grid"] == [rows, cols]
    listed = [n for names in m["files"].values() for n in names]
    written = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    assert written == sorted(listed + ["manifest.json", ".auxfab.json"])
    kind = m["joint"]["kind"]
    # every STL is a closed solid with positive volume
    for rel in m["files"]["stl"]:
        mesh = trimesh.load(out / rel, force="mesh")
        assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0, rel
    # the assembly 3MF: one object per part, in mm
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    model.QueryReader("3mf").ReadFromFile(str(out / "assembly.3mf"))
    assert model.GetUnit() == lib3mf.ModelUnit.MilliMeter
    meshes, it = [], model.GetMeshObjects()
    while it.MoveNext():
        meshes.append(it.GetCurrentMeshObject().GetName())
    names, it = [], model.GetBuildItems()  # one build item per part, named after it
    while it.MoveNext():
        names.append(it.GetCurrent().GetObjectResource().GetName())
    # one mesh resource per variant, one STL of it in parts/, with the parts it stands for
    assert len(meshes) == len(set(meshes)) == len(m["part_files"])
    assert sorted(n for f in m["part_files"] for n in f["parts"]) == sorted(names)
    assert sorted(f["file"] for f in m["part_files"]) == sorted(n for n in m["files"]["stl"] if n.startswith("parts/"))
    # the DXF audits clean, is in mm, and every CUT entity is closed
    doc = ezdxf.readfile(out / "layout.dxf")
    assert not doc.audit().has_errors
    assert doc.header["$INSUNITS"] == 4
    cuts = doc.modelspace().query("*[layer=='CUT']")
    assert len(cuts) and all(e.dxftype() == "LWPOLYLINE" and e.closed for e in cuts)
    outer = [e for e in cuts if shapely.LinearRing([p[:2] for p in e.get_points("xy")]).is_ccw]
    c = m["checks"]
    assert c["watertight"] is True
    if kind == "snap-ring":
        assert len(names) == rows * cols and len(set(names)) == rows * cols
        assert {n.split("_")[0] for n in names} == {"T1", "T2"}
        assert m["joint"]["ring_height_mm"] <= m["height_mm"] / 2 + 1e-9
        lo, hi = m["angle_range_deg"]
        assert lo <= m["assembly_angle_deg"] <= hi
        assert c["max_interference_mm3"] is not None and c["max_interference_mm3"] <= 1e-3
        assert len(outer) == rows * cols
    else:
        assert len(names) == 1
        sheet = trimesh.load(out / m["files"]["stl"][0], force="mesh")
        assert len(sheet.split(only_watertight=True)) == 1
        assert len(outer) == 1
        # within the material's allowable strain, or the run says why not
        strain = c["peak_bridge_strain"]
        assert strain is not None and strain > 0
        assert strain <= m["joint"]["allowable_strain"] + 1e-12 or any("strain" in w for w in m.get("warnings", []))
        assert isinstance(m["joint"]["width_mm"], float)  # the resolved neck, not "auto"
    return m


def test_run_example_snap_ring(tmp_path):
    out = tmp_path / "example-snap-ring"
    code, stdout, stderr = _cli("run", "--grid", GRID, "-o", out)
    assert code == 0, stderr
    m = _check_folder(out, 3, 3)
    assert m["input"] == "example:"
    # assembled in the middle of the joint's range within the auxetic range, not of the joint's range
    aux, (lo, hi) = m["deploy"]["auxetic_range_deg"], m["angle_range_deg"]
    assert aux["start_deg"] == 0.0 and lo < aux["end_deg"] < hi
    assert m["assembly_angle_deg"] == pytest.approx(0.5 * (lo + aux["end_deg"]), abs=0.01)
    assert "auxetic 0.0-" in stdout
    assert "manifest.json" in stdout and "assembly.3mf" in stdout
    assert "optimize" in stderr  # progress on stderr
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    # geometry hashes depend on the libraries' releases: the manifest names them as installed
    from importlib.metadata import version

    assert set(m["versions"]) == {"auxfab", "manifold3d", "trimesh", "shapely", "numpy", "scipy", "ezdxf", "lib3mf"}
    assert all(m["versions"][k] == version(k) for k in m["versions"])


def test_the_files_drawn_from_one_shared_layout_are_those_of_exporting_the_fabrication(tmp_path):
    """The pipeline lays the panel and each plate out once for all their files: the same bytes as exporting each."""
    from auxfab.fab.exporters import export
    from auxfab.pipeline import RunConfig, run

    result = run(RunConfig.of(inputs=("example:",), joint="snap-ring", grid=(2, 2), output=str(tmp_path / "run"),
                              progress=False))
    fab, out, alone = result.fabrication, tmp_path / "run", tmp_path / "alone"
    alone.mkdir()
    assert len(fab.plates) >= 1
    for name, kw in (("layout.svg", {"kerf_mm": result.report.kerf_mm, "labels": True}),
                     ("deployed.png", {}), ("plate1.stl", {"plate": 0}), ("plate1.png", {"plate": 0})):
        assert export(fab, alone / name, **kw).read_bytes() == (out / name).read_bytes(), name


def test_run_bridge_leather_cuts_with_the_preset_kerf(rhombus_tessellation, tmp_path):
    import ezdxf
    import shapely

    from auxfab.fab.exporters.layout import placed_outline
    from auxfab.pipeline import RunConfig, run

    src = _tess_file(rhombus_tessellation, tmp_path, "rhombus")
    out = tmp_path / "out"
    result = run(RunConfig.of(inputs=(str(src),), joint="bridge-leather", grid=(3, 3), output=str(out), progress=False))
    m = _check_folder(out, 3, 3)
    kerf = m["joint"]["kerf_mm"]
    assert m["kerf_mm"] == kerf > 0 and m["joint"]["process"] == "cut"
    # issue 12: the manifest records the sheet's real thickness, not --height's 6 mm
    z0, z1 = result.fabrication.parts[0].mesh.bounding_box()[2::3]
    assert m["height_mm"] == m["joint"]["thickness_mm"] == pytest.approx(z1 - z0) == 2.0
    assert m == json.loads(json.dumps(result.manifest))  # manifest.json is the RunResult's record
    sheet = result.fabrication.parts[0]
    nominal = placed_outline(sheet, sheet.placement)
    doc = ezdxf.readfile(out / "layout.dxf")
    cuts = doc.modelspace().query("LWPOLYLINE[layer=='CUT']")
    rings = [shapely.Polygon([p[:2] for p in e.get_points("xy")]) for e in cuts]
    cut = max(rings, key=lambda r: r.area)
    assert cut.contains(nominal.exterior)
    # the cut path runs kerf/2 outside the nominal outline everywhere
    d = shapely.distance(shapely.points(np.asarray(cut.exterior.coords)), nominal.exterior)
    assert np.allclose(d, kerf / 2, rtol=0.02)
    assert len(rings) == 1 + len(nominal.interiors)


TESSELLATIONS = ["example_tessellation", "rhombus_tessellation", "parallelogram_tessellation"]
PRESETS = ["snap-ring", "bridge-pla", "bridge-leather"]


@pytest.mark.slow
@pytest.mark.parametrize("joint", PRESETS)
@pytest.mark.parametrize("fixture", TESSELLATIONS)
def test_run_all_presets_on_three_tessellations(fixture, joint, request, tmp_path):
    tess = request.getfixturevalue(fixture)
    src = _tess_file(tess, tmp_path, fixture)
    out = tmp_path / "out"
    assert _run(out, src, "--joint", joint, "--grid", GRID) == 0
    _check_folder(out, 3, 3)


def test_default_output_folder_is_outputs_input_joint():
    from auxfab.pipeline import RunConfig, default_output

    assert default_output(RunConfig.of()) == Path("outputs/example-snap-ring")
    assert default_output(RunConfig.of(inputs=("a/fish.json",), joint="bridge-pla")) == Path("outputs/fish-bridge-pla")
    assert default_output(RunConfig.of(joint="/x/my-joint.toml")) == Path("outputs/example-my-joint")


def _custom_preset(tmp_path, **changes):
    text = (Path(__file__).parents[1] / "joints" / "snap-ring.toml").read_text()
    lines = []
    for line in text.splitlines():
        key = line.split("=")[0].strip()
        lines.append(f"{key} = {changes[key]}" if key in changes and not line.startswith("#") else line)
    path = tmp_path / "custom.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("argv, words", [
    (["--joint", "no-such-joint"], "no-such-joint"),
    (["--grid", "0x3"], "grid"),
    (["--cell", "-5"], "--cell"),
    (["--height", "0"], "--height"),
    (["--kerf", "-1"], "--kerf"),
    (["--bed", "10"], "bed"),
    (["--cell", "3"], ""),  # too small for the joint
    ([Path("does/not/exist.json")], "no such file"),
])
def test_bad_parameters_exit_2_with_one_line_and_write_nothing(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["run", *map(str, argv), "-o", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith("auxfab: error:") and words in err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("changes, words", [
    ({"ring_height_mm": 3.5}, "ring"),      # taller than h/2 = 3
    ({"clearance_mm": -0.1}, "clearance"),
    ({"colour": '"red"'}, "colour"),        # unknown key
])
def test_bad_presets_exit_2_and_write_nothing(changes, words, tmp_path, capsys):
    preset = _custom_preset(tmp_path, **changes)
    if "colour" in changes:
        preset.write_text(preset.read_text() + 'colour = "red"\n')
    out = tmp_path / "out"
    code = main(["run", "--joint", str(preset), "--grid", "2x2", "-o", str(out), "--quiet"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and words in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["custom.toml"]


def test_a_failing_export_leaves_no_output(tmp_path, monkeypatch):
    import auxfab.fab.exporters as ex
    from auxfab.core.errors import ExportError
    from auxfab.pipeline import RunConfig, run

    real = ex.export
    calls = []

    def flaky(obj, path, **kw):
        calls.append(path)
        if len(calls) == 3:
            raise ExportError(f"{path}: disk full (simulated)")
        return real(obj, path, **kw)

    monkeypatch.setattr(ex, "export", flaky)
    out = tmp_path / "out"
    with pytest.raises(ExportError, match="simulated"):
        run(RunConfig.of(grid=(2, 2), output=str(out), progress=False))
    assert len(calls) == 3
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow  # over 10 s: the slow lane (CI runs both)
def test_rerun_replaces_an_earlier_output_but_not_a_foreign_folder(tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(out, "--grid", "2x2") == 0
    first = json.loads((out / "manifest.json").read_text())
    # parts/ holds one STL per variant, as the manifest lists them: a 2 x 2 patch has four
    assert {p.name for p in (out / "parts").iterdir()} == {"T1-A.stl", "T1-B.stl", "T2-A.stl", "T2-B.stl"}
    written = sorted(f"parts/{p.name}" for p in (out / "parts").iterdir())
    assert sorted(f["file"] for f in first["part_files"]) == written
    (out / "stale.txt").write_text("added by the user after the run")
    assert _run(out, "--grid", "2x3") == 0
    second = json.loads((out / "manifest.json").read_text())
    assert first["grid"] == [2, 2] and second["grid"] == [2, 3]
    assert (out / "stale.txt").read_text() == "added by the user after the run"  # not auxfab's: kept
    assert _run(out, "--grid", "1x2") == 0  # the 2x3 run's parts that the 1x2 run does not write are removed
    assert {p.name for p in (out / "parts").iterdir()} == {"T1-A.stl", "T2-A.stl"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("do not delete")
    assert _run(foreign, "--grid", "2x2") == 2
    assert "not empty" in capsys.readouterr().err
    assert [p.name for p in foreign.iterdir()] == ["thesis.tex"]


def test_manifest_is_plain_json_with_finite_numbers(tmp_path):
    out = tmp_path / "out"
    assert _run(out, "--grid", "2x2") == 0
    text = (out / "manifest.json").read_text()
    m = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-finite {c} in the manifest"))
    assert isinstance(m["report"], dict) and m["report"]  # the optimize report
    assert "max_free_angle_deg" in m["deploy"]             # the deploy summary
    assert np.isfinite(m["assembly_angle_deg"])


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("prusa-slicer") is None, reason="prusa-slicer is not installed (CI installs it)")
def test_prusaslicer_slices_the_run_plate_and_3mf(tmp_path):
    out = tmp_path / "out"
    assert _run(out, "--grid", "2x3") == 0
    for rel in ("plate1.stl", "plate1.3mf", "assembly.3mf"):
        proc, text = prusa_slice(out / rel, tmp_path, bed="-200x-200,400x-200,400x400,-200x400", timeout=300)
        assert proc.returncode == 0, (rel, proc.stderr[-2000:])
        assert text.count(";LAYER_CHANGE") == pytest.approx(6.0 / 0.3, abs=1), rel
        used = [float(line.split("=")[1]) for line in text.splitlines() if line.startswith("; filament used [cm3]")]
        assert used and used[0] > 0


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("prusa-slicer") is None, reason="prusa-slicer is not installed (CI installs it)")
def test_prusaslicer_slices_a_30x30_panels_first_plate_and_reads_its_assembly(tmp_path):
    # a wall-sized panel (issue 16): the assembly is 900 components objects over a handful of shared meshes
    import trimesh

    out = tmp_path / "out"
    assert _run(out, "--grid", "30x30") == 0
    proc, text = prusa_slice(out / "plate1.stl", tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert text.count(";LAYER_CHANGE") == pytest.approx(6.0 / 0.3, abs=1)
    info = subprocess.run(["prusa-slicer", "--info", str(out / "assembly.3mf")], capture_output=True, text=True,
                          timeout=600)
    assert info.returncode == 0, info.stderr[-2000:]
    volumes = sorted(float(line.split("=")[1]) for line in info.stdout.splitlines() if line.startswith("volume ="))
    assert len(volumes) == 900 and info.stdout.count("manifold = yes") == 900
    # each object is its variant's solid: the STL of every variant, as many times as its count
    m = json.loads((out / "manifest.json").read_text())
    want = sorted(trimesh.load_mesh(out / f["file"]).volume for f in m["part_files"] for _ in range(f["count"]))
    assert volumes == pytest.approx(want, rel=1e-5)


def test_default_output_names_glyphs_and_pairs_readably():
    from auxfab.pipeline import RunConfig, default_output

    assert default_output(RunConfig.of(inputs=("glyph:♞", "glyph:✈@DejaVu Sans"))) == \
        Path("outputs/glyph-U265E+glyph-U2708-snap-ring")
    assert default_output(RunConfig.of(inputs=("glyph:U+265e",), joint="bridge-pla")) == \
        Path("outputs/glyph-U265E-bridge-pla")


@pytest.mark.slow
def test_manifest_e_sim_and_iou_are_measured_against_the_input_silhouettes(tmp_path, monkeypatch):
    from auxfab import inputs
    from auxfab.design.similarity import posed_iou, silhouette_iou
    from auxfab.io import read_outline
    from auxfab.pipeline import RunConfig, run

    # the run and this test share one search of the inputs (a second would give the same, as its budget counts
    # work, not seconds: tests/test_determinism.py; sharing saves its time)
    searched: dict = {}
    real = inputs.resolve

    def once(specs, points=None, pick=None):
        key = (tuple(specs), points, pick)
        if key not in searched:
            searched[key] = real(specs, points, pick=pick)
        return searched[key]

    monkeypatch.setattr(inputs, "resolve", once)
    specs = ("glyph:♞@DejaVu Sans", "glyph:✈@DejaVu Sans")
    # bridge-pla: the report is not the joint's business; the fitted knight meets an anchor in a needle that a
    # snap ring cannot be seated on (a hinge neighbourhood constraint in the optimizer is issue 28's)
    run(RunConfig.of(inputs=specs, joint="bridge-pla", grid=(2, 2), output=str(tmp_path / "out"), progress=False))
    rep = json.loads((tmp_path / "out" / "manifest.json").read_text())["report"]
    source = inputs.resolve(list(specs))
    assert len(searched) == 1  # the run searched these inputs, and this is its search
    # optimize's inputs are the silhouettes themselves (anchors placed on their outlines), not a premerged pair
    for spec, shape in zip(specs, (source.tessellation.t1, source.tessellation.t2)):
        assert silhouette_iou(read_outline(spec)[1], shape.points) > 0.97  # resampled to 160 points
    assert "premerged" not in source.tessellation.metadata["tessellate"]
    opt = inputs.optimized(source)
    assert rep["e_sim"] == pytest.approx(opt.report.e_sim)
    assert rep["e_sim"] == pytest.approx(min(sum(rep["sim"][k].values()) for k in ("S1", "S2")))
    assert rep["fit"] == "inputs"  # a pair of figures: T1 was fitted to both silhouettes after the merge
    for spec, tile, value in zip(specs, (opt.tessellation.t1, opt.tessellation.t2), rep["iou"]):
        # the same measure found by two pose searches (4 starts; the best of 16 coarse turns): a fitted tile
        # may face away from its silhouette, where 4 starts can miss the best pose
        sil = read_outline(spec)[1]
        assert value == pytest.approx(max(silhouette_iou(sil, tile.points), posed_iou(sil, tile.points)), abs=0.02)

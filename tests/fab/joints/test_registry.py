"""Joint kinds behind one registry: a kind is one module and a preset TOML (issue 27, parts 1 and 2).

The throwaway kind here builds every tile as a plain slab without hinges, from
helpers auxfab has anyway; registered in a fixture, a preset TOML naming it runs
through the whole pipeline without any other module knowing it.
"""

from __future__ import annotations

import json
from types import MappingProxyType

import numpy as np
import pytest

from auxfab.core.errors import JointError
from auxfab.fab.joints import SCHEMAS, Key, load_preset
from auxfab.fab.joints.registry import BUILTIN, JointKind, get, kind_of, names, register, unregister


class Slab(JointKind):
    """Each tile a slab of the unit height, laid out at the middle of a fixed range: no hinges at all."""

    name = "test-slab"
    schema = MappingProxyType({
        "max_angle_deg": Key(20.0, "upper end of the range", lo=0.0, lo_open=True, hi=89.0),
        "min_angle_deg": Key(0.0, "lower end of the range", lo=0.0, hi=89.0),
    })

    def check(self, p, where):
        if p["min_angle_deg"] >= p["max_angle_deg"]:
            raise JointError(f"{where}: min_angle_deg must be below max_angle_deg")

    def free_range(self, geom, preset, spec):
        return float(preset["min_angle_deg"]), float(preset["max_angle_deg"])

    def build(self, geom, preset, spec, *, free=None, jobs=1):
        from auxfab.core.records import Checks, FabricationReport
        from auxfab.fab.parts import Part
        from auxfab.fab.solids import extrude, planar_to_3d

        lo, hi = free or self.free_range(geom, preset, spec)
        angle = round(0.5 * (lo + hi), 2) if spec.angle_deg is None else spec.angle_deg
        mats = geom.matrices(np.deg2rad(angle))  # tile -> deployed patch, per cell
        parts = []
        for i, (r, c, k) in enumerate(geom.cells):
            poly, name = geom.polygons[k], f"T{k + 1}_r{r}c{c}"
            at = poly.representative_point()
            parts.append(Part(name, k, extrude(poly, spec.height_mm), poly, planar_to_3d(mats[i]),
                              marks=((float(at.x), float(at.y), name),)))
        checks = Checks(watertight=True, manifold=True)
        report = FabricationReport(self.name, preset.as_dict(), (geom.rows, geom.cols), spec.cell_mm,
                                   spec.height_mm, 0.0, (lo, hi), float(angle), checks)
        return tuple(parts), report


@pytest.fixture
def slab():
    kind = register(Slab())
    try:
        yield kind
    finally:
        unregister(kind.name)


def test_the_shipped_kinds_are_the_registry_s(slab):
    assert names()[:2] == tuple(BUILTIN) == ("snap-ring", "bridge")
    assert "test-slab" in names() and get("test-slab") is slab
    assert kind_of(load_preset("snap-ring")) is get("snap-ring")
    assert kind_of(load_preset("bridge-pla")).one_piece and not get("snap-ring").one_piece
    assert set(SCHEMAS) == set(names()) and SCHEMAS["test-slab"] is slab.schema


def test_a_name_is_registered_once(slab):
    with pytest.raises(ValueError, match="registered already"):
        register(Slab())
    with pytest.raises(ValueError, match="registered already"):
        register(type("Rings", (Slab,), {"name": "snap-ring"})())


def test_an_unknown_kind_lists_the_known_ones():
    with pytest.raises(JointError, match="test-slab.* is unknown; use one of snap-ring, bridge$"):
        get("test-slab")
    assert "test-slab" not in names()


def test_the_kind_s_schema_and_checks_validate_its_presets(slab, tmp_path):
    path = tmp_path / "slab.toml"
    path.write_text('kind = "test-slab"\nmax_angle_deg = 30\n')
    assert dict(load_preset(path).params) == {"max_angle_deg": 30.0, "min_angle_deg": 0.0}
    path.write_text('kind = "test-slab"\nmin_angle_deg = 40\nmax_angle_deg = 30\n')
    with pytest.raises(JointError, match="must be below"):
        load_preset(path)
    path.write_text('kind = "test-slab"\nclearance_mm = 0.3\n')
    with pytest.raises(JointError, match="unknown key 'clearance_mm' for kind 'test-slab'"):
        load_preset(path)


def test_a_kind_defined_in_a_test_runs_through_the_pipeline(slab, tmp_path):
    import trimesh

    from auxfab.pipeline import RunConfig, run

    preset = tmp_path / "slab.toml"
    preset.write_text('kind = "test-slab"\nmax_angle_deg = 25.0\n')
    out = tmp_path / "out"
    result = run(RunConfig.of(inputs=("example:",), joint=str(preset), grid=(2, 2), output=str(out), progress=False))
    assert result.fabrication.kind == "test-slab" and len(result.fabrication.parts) == 4
    for path in result.files:
        assert path.is_file() and path.stat().st_size > 0, path
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["joint"]["kind"] == "test-slab" and manifest["joint"]["max_angle_deg"] == 25.0
    assert 0.0 <= manifest["assembly_angle_deg"] <= 25.0
    stls = sorted((out / "parts").glob("*.stl"))
    assert len(stls) == 4
    for stl in stls:
        mesh = trimesh.load(stl, force="mesh")
        assert mesh.is_watertight and mesh.volume > 0, stl.name
        assert mesh.bounds[1][2] == pytest.approx(manifest["height_mm"])  # a slab of the unit height
    assert not (out / "assembly.svg").exists()  # no guide: the default kind has nothing to assemble
    assert {"layout.dxf", "layout.svg", "assembly.3mf", "deployed.png"} <= {p.name for p in out.iterdir()}

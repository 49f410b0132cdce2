"""Issue 26: every joint preset with its defaults writes files at 3 x 3 on generated pairs.

The pairs come from ``tests/generators.py`` (seeds the optimize suite does not use), go through
:func:`auxfab.pipeline.run` with each shipped preset and nothing else set, and must give files: where a
preset's full range or cell cannot hold, the run chooses one (``range_choice`` / ``cell_choice`` in the
manifest) rather than refusing.  What is written is read back: every STL is a closed solid and the
drawing opens in ezdxf with a clean audit.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from generators import joint_presets, make_pair, pair_document

#: Generated pairs for the joint runs: 10 seeds the optimize suite (100000-100299) does not use.
SEEDS = tuple(range(200_000, 200_010))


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


@pytest.mark.slow
@pytest.mark.parametrize("joint", joint_presets())
@pytest.mark.parametrize("seed", SEEDS)
def test_each_joint_with_its_defaults_writes_files_at_3x3(tmp_path, seed, joint):
    from auxfab.pipeline import RunConfig, run

    case = make_pair(seed)
    src = tmp_path / "pair.json"
    src.write_text(json.dumps(pair_document(case.tessellation)), encoding="utf-8")
    out = tmp_path / "out"
    result = run(RunConfig(inputs=(str(src),), joint=joint, grid=(3, 3), output=str(out), progress=False))
    manifest = _check_written(out)
    assert manifest["grid"] == [3, 3]
    lo, hi = manifest["angle_range_deg"]
    assert hi - lo >= 10.0 - 1e-9, (lo, hi)  # a useful range at least, chosen or the preset's
    assert result.files

"""Issue 26: tessellate and sweep on generated inputs give a valid result or a true error.

- 20 generated silhouettes (blobs with limbs, and partner-library outlines) written as PNGs and SVGs
  with arcs, a transform and a hole go through ``tessellate``, alone (with the partner library) and in
  pairs: each gives an exact, deployable pair whose reported IoU is what the silhouettes measure;
- 10 sweeps over generated dihedral pairs (two values of a preset key, a 2 x 2 patch) write every point.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from generators import make_pair, make_silhouette, pair_document, partner_outlines, write_png, write_svg
from test_acceptance import check_exact

#: 20 tessellate cases: (seed, kind), kind "png", "svg" or "pair" (two figures, one PNG and one SVG).
TESSELLATE_CASES = [(300_000 + i, ("png", "svg", "pair", "library")[i % 4]) for i in range(20)]
#: 10 sweeps: generated pairs from seeds the other suites do not use.
SWEEP_SEEDS = tuple(range(400_000, 400_010))


def _outline(seed: int, library: bool) -> np.ndarray:
    if not library:
        return make_silhouette(seed)
    names = sorted(partner_outlines())
    return partner_outlines()[names[seed * 37 % len(names)]]


def _specs(tmp_path, seed: int, kind: str) -> list[str]:
    if kind == "png":
        return [str(write_png(_outline(seed, False), tmp_path / "a.png", 300))]
    if kind == "svg":
        return [str(write_svg(_outline(seed, False), tmp_path / "a.svg", seed))]
    if kind == "library":
        return [str(write_svg(_outline(seed, True), tmp_path / "a.svg", seed))]
    return [str(write_png(_outline(seed, False), tmp_path / "a.png", 300)),
            str(write_svg(_outline(seed + 1, True), tmp_path / "b.svg", seed))]


@pytest.mark.slow
@pytest.mark.parametrize("seed, kind", TESSELLATE_CASES, ids=[f"{s}-{k}" for s, k in TESSELLATE_CASES])
def test_tessellate_gives_an_exact_pair_that_reads_as_its_figures(tmp_path, seed, kind):
    from auxfab.design.similarity import posed_iou
    from auxfab.inputs import tessellate
    from auxfab.io import read_outline

    specs = _specs(tmp_path, seed, kind)
    found = tessellate(specs)
    out = found.optimized.tessellation if found.optimized is not None else None
    assert out is not None, "the search returned no optimized pair"
    check_exact(out, out.rotation)
    report = out.metadata["report"]
    # the IoU it reports is measured against the silhouettes it was given (first input against T1)
    first = read_outline(specs[0])[1]
    assert report["iou"][0] == pytest.approx(posed_iou(first, out.t1.points), abs=0.05)
    assert all(0.3 < x <= 1.0 for x in report["iou"]), report["iou"]


@pytest.mark.slow
@pytest.mark.parametrize("seed", SWEEP_SEEDS)
def test_a_sweep_over_a_generated_pair_writes_every_point(tmp_path, seed):
    from auxfab.sweep import SweepExecution, sweep

    src = tmp_path / "pair.json"
    src.write_text(json.dumps(pair_document(make_pair(seed).tessellation)), encoding="utf-8")
    out = tmp_path / "sweep"
    rows = sweep([str(src)], "snap-ring", [("clearance_mm", [0.3, 0.4])], out, grid_size=(2, 2),
                 execution=SweepExecution(workers=1, progress=False))
    assert [r["status"] for r in rows] == ["ok", "ok"], rows
    with open(out / "results.csv", encoding="utf-8", newline="") as f:
        listed = list(csv.DictReader(f))
    assert [r["clearance_mm"] for r in listed] == ["0.3", "0.4"]
    for r in listed:
        manifest = json.loads((out / r["folder"] / "manifest.json").read_text(encoding="utf-8"))
        assert manifest["joint"]["clearance_mm"] == float(r["clearance_mm"])

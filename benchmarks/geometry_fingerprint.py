"""Per-part fingerprints of `auxfab run`, to show that a change or a library release keeps the geometry.

    python benchmarks/geometry_fingerprint.py > a.json             # writes volume, area, bounds per part
    python benchmarks/geometry_fingerprint.py --compare a.json b.json

The first form runs the example (and any tessellation files given with --input) with each joint
preset and prints JSON: per part its volume, area and bounds, and the SHA-256 of every file the run
wrote (``manifest.json`` without its timings and library versions), so that a refactor is shown to
keep the outputs byte for byte; the second prints the largest relative difference per joint (1e-9 or less:
the same solids to rounding within one library release; across manifold3d releases the booleans place
some vertices differently, and 3.5.5 against 4.0.0 differs by up to 1.3e-8: pass --rtol 1e-7).
Used to compare manifold3d 3.5.5 with 4.0.0 (issue 10) and the code
before and after a refactor.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

JOINTS = ("snap-ring", "bridge-pla", "bridge-leather")


def fingerprint(inputs: list[str], grid: tuple[int, int]) -> dict:
    from auxfab.core.provenance import library_versions
    from auxfab.fab import solids
    from auxfab.pipeline import RunConfig, run

    out: dict = {"versions": library_versions(), "runs": {}}
    for source in inputs:
        for joint in JOINTS:
            with tempfile.TemporaryDirectory() as d:
                res = run(RunConfig.of(inputs=(source,), joint=joint, grid=grid, output=f"{d}/o", progress=False))
                files = file_hashes(Path(d) / "o")
            out["runs"][f"{source} {joint}"] = {
                p.name: [solids.volume(p.mesh), solids.surface_area(p.mesh), *solids.bounds(p.mesh).tolist()]
                for p in res.fabrication.parts}
            out.setdefault("files", {})[f"{source} {joint}"] = files
    return out


def _stable(value):
    """A manifest without what differs between runs of the same input (timings, library versions)."""
    if isinstance(value, dict):
        return {k: _stable(v) for k, v in value.items() if k not in ("seconds", "versions")}
    if isinstance(value, list):
        return [_stable(v) for v in value]
    return value


def file_hashes(folder: Path) -> dict[str, str]:
    """SHA-256 of every file under ``folder`` but the marker, by relative path (the manifest as :func:`_stable`
    keeps it)."""
    hashes = {}
    # the marker is left out: it records the manifest's hash, timings included (every other file is here)
    for path in sorted(p for p in folder.rglob("*") if p.is_file() and p.name != ".auxfab.json"):
        data = path.read_bytes()
        if path.name == "manifest.json":
            data = json.dumps(_stable(json.loads(data)), sort_keys=True).encode()
        hashes[path.relative_to(folder).as_posix()] = hashlib.sha256(data).hexdigest()
    return hashes


def compare(a: dict, b: dict) -> float:
    worst_all = 0.0
    for run, parts in a["runs"].items():
        other = b["runs"].get(run)
        if other is None or set(other) != set(parts):
            print(f"{run}: different parts")
            worst_all = float("inf")
            continue
        worst = max(abs(x - y) / max(abs(x), 1.0) for n in parts for x, y in zip(parts[n], other[n]))
        worst_all = max(worst_all, worst)
        print(f"{run}: {len(parts)} parts, largest relative difference {worst:.2e}")
    for run, files in a.get("files", {}).items():
        other = b.get("files", {}).get(run, {})
        changed = sorted(n for n in set(files) | set(other) if files.get(n) != other.get(n))
        print(f"{run}: {len(files)} files, " + (f"differ: {', '.join(changed)}" if changed else "byte-identical"))
        if changed:
            worst_all = float("inf")
    print(f"versions: {a['versions']} vs {b['versions']}")
    return worst_all


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--compare", nargs=2, metavar="JSON")
    ap.add_argument("--input", action="append", default=[], help="a tessellation file (default: example:)")
    ap.add_argument("--grid", default="4x4")
    ap.add_argument("--rtol", type=float, default=1e-9, help="largest relative difference that passes")
    args = ap.parse_args()
    if args.compare:
        a, b = (json.load(open(p)) for p in args.compare)
        return 0 if compare(a, b) <= args.rtol else 1
    r, c = (int(x) for x in args.grid.split("x"))
    json.dump(fingerprint(args.input or ["example:"], (r, c)), sys.stdout)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Shared fixtures: exact tessellations of each frame family and the built-in example."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from auxfab.core.examples import edge_curve
from auxfab.core.geometry import resample_polyline
from auxfab.core.model import Shape, Tessellation
from auxfab.core.tiling import dual_tessellation


def wavy_tile(u, v, amplitude=0.06, per_edge=25, seed=0, name="T1") -> Shape:
    """A T1 on the parallelogram frame ``(0, u, u + v, v)`` with gentle wavy edges.

    The waves are small so that every edge stays radially monotone from both
    ends (CDD = 0) and the tile stays simple.
    """
    rng = np.random.default_rng(seed)
    u, v = np.asarray(u, float), np.asarray(v, float)
    corners = np.array([[0.0, 0.0], u, u + v, v])
    edges = []
    for k in range(4):
        c = rng.uniform(0.3, 0.7)
        amp = amplitude * rng.choice([-1.0, 1.0])
        e = edge_curve(corners[k], corners[(k + 1) % 4], [(amp, c, 0.15)])
        edges.append(resample_polyline(e, per_edge + 1))
    return Shape.from_edges(edges, name)


def exact(u, v, rotation="ccw", **kw) -> Tessellation:
    return dual_tessellation(wavy_tile(u, v, **kw), rotation=rotation)


@pytest.fixture
def square_tessellation() -> Tessellation:
    return exact((1.0, 0.0), (0.0, 1.0))


@pytest.fixture
def rectangle_tessellation() -> Tessellation:
    return exact((1.6, 0.0), (0.0, 1.0))


@pytest.fixture
def rhombus_tessellation() -> Tessellation:
    a = np.deg2rad(70.0)
    return exact((1.0, 0.0), (np.cos(a), np.sin(a)))


@pytest.fixture
def parallelogram_tessellation() -> Tessellation:
    return exact((1.5, 0.1), (0.35, 1.0))


@pytest.fixture
def example_tessellation() -> Tessellation:
    from auxfab.io import read

    return read("example:")


# -- running the CLI: the one helper every test module uses -----------------------------------
def run_main(capsys, *argv) -> tuple[int, str, str]:
    """Run ``auxfab ARGV...`` in this process: ``(exit code, stdout, stderr)``."""
    from auxfab.cli import main

    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def run_process(*argv, cwd=None, env=None, timeout: float = 600, **kwargs) -> subprocess.CompletedProcess:
    """Run ``python -m auxfab ARGV...`` in a child process (text output captured, warnings off)."""
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONWARNINGS="ignore", **(env or {}))
    # auxfab writes UTF-8 (PYTHONUTF8 below); read it so whatever locale the test process was left in
    env.setdefault("PYTHONUTF8", "1")
    return subprocess.run([sys.executable, "-m", "auxfab", *map(str, argv)], cwd=cwd, capture_output=True,
                          text=True, encoding="utf-8", env=env, timeout=timeout, **kwargs)


def prusa_slice(model, tmp_path, *, bed: str = "0x0,256x0,256x256,0x256", layer: float = 0.3,
                timeout: float = 600) -> tuple[subprocess.CompletedProcess, str]:
    """Slice ``model`` with PrusaSlicer's CLI on a plain 0.4 mm printer: ``(process, G-code text)``.

    ``bed`` is PrusaSlicer's ``bed_shape`` (corners in mm); the G-code is
    empty when slicing failed.
    """
    from pathlib import Path

    ini = tmp_path / "printer.ini"
    ini.write_text(f"bed_shape = {bed}\nmax_print_height = 200\nlayer_height = {layer}\n"
                   f"first_layer_height = {layer}\nnozzle_diameter = 0.4\nfill_density = 15%\n")
    gcode = tmp_path / (Path(model).stem + ".gcode")
    proc = subprocess.run(["prusa-slicer", "--export-gcode", "--load", str(ini), "--dont-arrange", "--output",
                           str(gcode), str(model)], capture_output=True, text=True, timeout=timeout)
    return proc, gcode.read_text() if proc.returncode == 0 and gcode.exists() else ""


def mesh_section(mesh, z: float):
    """A trimesh's horizontal section at ``z`` as a shapely geometry, measured as a caliper would.

    Its cut segments are polygonized and nested faces combined by the
    even-odd rule (no rtree, no trimesh path machinery).
    """
    from functools import reduce

    import shapely
    import trimesh

    segs = trimesh.intersections.mesh_plane(mesh, (0, 0, 1), (0, 0, z))
    # rounded so that the two faces at an edge give the same end point
    noded = shapely.node(shapely.MultiLineString([np.round(s[:, :2], 5) for s in segs]))
    faces = shapely.polygonize(shapely.get_parts(noded)).geoms
    return reduce(lambda a, b: a.symmetric_difference(b), (shapely.Polygon(f.exterior) for f in faces),
                  shapely.Polygon())


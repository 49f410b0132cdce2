"""STEP (AP214, mm) via build123d: one labelled, coloured B-rep solid per part.

A part's solid is its manifold3d mesh turned into a B-rep with one planar
face per triangle.  The faces share their vertices and edges, so the shell is
closed without sewing; each face is oriented along its triangle's outward
normal.  This keeps every feature of the joint (rings, pins, snap lips) exactly
as printed; CAD tools open it as a faceted solid.  build123d and OCP are
imported here only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ExportError
from .layout import Layout, mesh_arrays, placed_vertices

__all__ = ["write", "brep_solid"]


def brep_solid(vertices: np.ndarray, faces: np.ndarray, name: str = "part"):
    """A ``build123d.Solid`` from a closed, outward-oriented triangle mesh.

    Parameters
    ----------
    vertices : (V, 3) float
    faces : (F, 3) int
        Counter-clockwise seen from outside (manifold3d's convention).
    name : str
        Used in error messages and as the solid's label.

    Raises
    ------
    ExportError
        When a triangle is degenerate or the result is not a valid solid.
    """
    import build123d as bd
    from OCP.BRep import BRep_Builder, BRep_Tool
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeVertex, BRepBuilderAPI_MakeWire
    from OCP.gp import gp_Pnt
    from OCP.ShapeFix import ShapeFix_Solid
    from OCP.TopAbs import TopAbs_REVERSED
    from OCP.TopoDS import TopoDS_Shell, TopoDS_Solid

    v = np.asarray(vertices, float)
    occ_vertices = [BRepBuilderAPI_MakeVertex(gp_Pnt(*map(float, p))).Vertex() for p in v]
    edges: dict[tuple[int, int], object] = {}

    def edge(a: int, b: int):
        key = (a, b) if a < b else (b, a)
        e = edges.get(key)
        if e is None:
            e = edges[key] = BRepBuilderAPI_MakeEdge(occ_vertices[key[0]], occ_vertices[key[1]]).Edge()
        return e

    builder = BRep_Builder()
    shell = TopoDS_Shell()
    builder.MakeShell(shell)
    normals = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    for (a, b, c), want in zip(np.asarray(faces, int).tolist(), normals):
        wire = BRepBuilderAPI_MakeWire(edge(a, b), edge(b, c), edge(c, a))
        face = BRepBuilderAPI_MakeFace(wire.Wire(), True) if wire.IsDone() else None
        if face is None or not face.IsDone():
            raise ExportError(f"part {name!r}: degenerate triangle {a}, {b}, {c}; cannot build a STEP solid")
        f = face.Face()
        d = BRep_Tool.Surface_s(f).Pln().Axis().Direction()
        n = np.array([d.X(), d.Y(), d.Z()]) * (-1.0 if f.Orientation() == TopAbs_REVERSED else 1.0)
        builder.Add(shell, f.Reversed() if float(np.dot(n, want)) < 0 else f)
    solid = TopoDS_Solid()
    builder.MakeSolid(solid)
    builder.Add(solid, shell)
    out = bd.Solid(solid)
    if not out.is_valid:
        out = bd.Solid(ShapeFix_Solid().SolidFromShell(shell))
    if not out.is_valid or out.volume <= 0:
        raise ExportError(f"part {name!r}: its mesh does not make a valid closed solid for STEP")
    out.label = name
    return out


def write(lay: Layout, path: Path) -> None:
    """Write ``lay`` as a STEP assembly: one labelled solid per part, placed."""
    import build123d as bd

    solids = []
    for part, m in lay.items:
        v, f = mesh_arrays(part.mesh)
        if np.linalg.det(np.asarray(m, float)[:3, :3]) < 0:
            f = f[:, ::-1]
        s = brep_solid(placed_vertices(v, m), f, part.name)
        s.color = bd.Color(*(c / 255.0 for c in part.color))
        solids.append(s)
    shape = solids[0] if len(solids) == 1 else bd.Compound(label=lay.name, children=solids)
    if not bd.export_step(shape, str(path)):
        raise ExportError(f"{path}: build123d could not write the STEP file")

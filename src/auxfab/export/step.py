"""STEP (AP214, mm) via build123d: one labelled, coloured B-rep solid per part.

A part's solid is its manifold3d mesh turned into a B-rep of planar faces:
one per region of coplanar triangles (a tile's top is one face with its
holes), one per remaining triangle.  The faces share their vertices and
edges, so the shell is closed without sewing; each face is oriented along its
triangles' outward normal.  This keeps every feature of the joint (rings, pins, snap lips) exactly
as printed; CAD tools open it as a faceted solid.  build123d and OCP are
imported here only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ExportError
from .layout import Layout, placed_mesh

__all__ = ["write", "brep_solid"]


def _loops(edges: np.ndarray) -> list[list[int]] | None:
    """Closed vertex loops from boundary edges ``(E, 2)``; None when a vertex joins more than two."""
    nxt: dict[int, list[int]] = {}
    for a, b in edges.tolist():
        nxt.setdefault(a, []).append(b)
        nxt.setdefault(b, []).append(a)
    if any(len(n) != 2 for n in nxt.values()):
        return None
    loops, seen = [], set()
    for start in nxt:
        if start in seen:
            continue
        loop, prev, cur = [start], None, start
        seen.add(start)
        while True:
            a, b = nxt[cur]
            step = a if a != prev else b
            if step == start:
                break
            prev, cur = cur, step
            loop.append(cur)
            seen.add(cur)
        loops.append(loop)
    return loops


def _polygon_area(points: np.ndarray, normal: np.ndarray) -> float:
    """Signed area of a planar 3D loop ``(M, 3)`` seen along ``normal``."""
    c = np.cross(points, np.roll(points, -1, axis=0)).sum(axis=0)
    return 0.5 * float(np.dot(c, normal))


def brep_solid(vertices: np.ndarray, faces: np.ndarray, name: str = "part"):
    """A ``build123d.Solid`` from a closed, outward-oriented triangle mesh.

    Coplanar neighbouring triangles are merged into one planar face (with
    inner loops where the region has holes), so a tile's top and bottom are
    one face each; the other triangles stay triangular faces.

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
    import trimesh
    from OCP.BRep import BRep_Builder, BRep_Tool
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeVertex, BRepBuilderAPI_MakeWire
    from OCP.gp import gp_Pnt
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.ShapeFix import ShapeFix_Face, ShapeFix_Solid
    from OCP.TopAbs import TopAbs_REVERSED
    from OCP.TopoDS import TopoDS_Shell, TopoDS_Solid

    v = np.asarray(vertices, float)
    faces = np.asarray(faces, np.int64)
    occ_vertices = [BRepBuilderAPI_MakeVertex(gp_Pnt(*map(float, p))).Vertex() for p in v]
    edges: dict[tuple[int, int], object] = {}

    def edge(a: int, b: int):
        key = (a, b) if a < b else (b, a)
        e = edges.get(key)
        if e is None:
            e = edges[key] = BRepBuilderAPI_MakeEdge(occ_vertices[key[0]], occ_vertices[key[1]]).Edge()
        return e

    def wire(loop: list[int]):
        w = BRepBuilderAPI_MakeWire()
        for a, b in zip(loop, loop[1:] + loop[:1]):
            w.Add(edge(a, b))
        return w.Wire() if w.IsDone() else None

    def oriented(face, want: np.ndarray):
        d = BRep_Tool.Surface_s(face).Pln().Axis().Direction()
        n = np.array([d.X(), d.Y(), d.Z()]) * (-1.0 if face.Orientation() == TopAbs_REVERSED else 1.0)
        return face.Reversed() if float(np.dot(n, want)) < 0 else face

    builder = BRep_Builder()
    shell = TopoDS_Shell()
    builder.MakeShell(shell)
    mesh = trimesh.Trimesh(v, faces, process=False)
    done = np.zeros(len(faces), bool)
    for facet, boundary in zip(mesh.facets, mesh.facets_boundary):
        normal = mesh.face_normals[facet[0]]
        loops = _loops(np.asarray(boundary))
        if not loops:
            continue
        areas = [_polygon_area(v[lp], normal) for lp in loops]
        outer = int(np.argmax(np.abs(areas)))
        order = [outer] + [i for i in range(len(loops)) if i != outer]
        wires = [wire(loops[i] if (areas[i] > 0) == (i == outer) else loops[i][::-1]) for i in order]
        if any(w is None for w in wires):
            continue
        mk = BRepBuilderAPI_MakeFace(wires[0], True)
        for w in wires[1:]:
            mk.Add(w)
        if not mk.IsDone():
            continue
        face = mk.Face()
        if len(wires) > 1:  # let OCC orient the inner loops against the outer one
            fix = ShapeFix_Face(face)
            fix.FixOrientation()
            face = fix.Face()
        if not BRepCheck_Analyzer(face).IsValid():
            continue
        builder.Add(shell, oriented(face, normal))
        done[facet] = True
    normals = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    for (a, b, c), want in zip(faces[~done].tolist(), normals[~done]):
        w = wire([a, b, c])
        mk = BRepBuilderAPI_MakeFace(w, True) if w is not None else None
        if mk is None or not mk.IsDone():
            raise ExportError(f"part {name!r}: degenerate triangle {a}, {b}, {c}; cannot build a STEP solid")
        builder.Add(shell, oriented(mk.Face(), want))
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
        s = brep_solid(*placed_mesh(part, m), part.name)
        s.color = bd.Color(*(c / 255.0 for c in part.color))
        solids.append(s)
    shape = solids[0] if len(solids) == 1 else bd.Compound(label=lay.name, children=solids)
    if not bd.export_step(shape, str(path)):
        raise ExportError(f"{path}: build123d could not write the STEP file")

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
from typing import Any

import numpy as np

from ...core.errors import ExportError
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
    import trimesh

    v = np.asarray(vertices, float)
    faces = np.asarray(faces, np.int64)
    shell = _Shell(v)
    mesh = trimesh.Trimesh(v, faces, process=False)
    done = np.zeros(len(faces), bool)
    for facet, boundary in zip(mesh.facets, mesh.facets_boundary):
        loops = _loops(np.asarray(boundary))
        if loops and shell.add_planar(loops, mesh.face_normals[facet[0]]):
            done[facet] = True
    normals = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
    for (a, b, c), want in zip(faces[~done].tolist(), normals[~done]):
        if not shell.add_triangle([a, b, c], want):
            raise ExportError(f"part {name!r}: degenerate triangle {a}, {b}, {c}; cannot build a STEP solid")
    out = shell.solid()
    if out is None:
        raise ExportError(f"part {name!r}: its mesh does not make a valid closed solid for STEP")
    out.label = name
    return out


class _Shell:
    """An OCC shell built face by face over shared vertices and edges (so it closes into a solid)."""

    def __init__(self, vertices: np.ndarray):
        from OCP.BRep import BRep_Builder
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
        from OCP.gp import gp_Pnt
        from OCP.TopoDS import TopoDS_Shell

        self.v = vertices
        self.vertices = [BRepBuilderAPI_MakeVertex(gp_Pnt(*map(float, p))).Vertex() for p in vertices]
        self.edges: dict[tuple[int, int], Any] = {}
        self.builder = BRep_Builder()
        self.shell = TopoDS_Shell()
        self.builder.MakeShell(self.shell)

    def edge(self, a: int, b: int):
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge

        key = (a, b) if a < b else (b, a)
        e = self.edges.get(key)
        if e is None:
            e = self.edges[key] = BRepBuilderAPI_MakeEdge(self.vertices[key[0]], self.vertices[key[1]]).Edge()
        return e

    def wire(self, loop: list[int]):
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeWire

        w = BRepBuilderAPI_MakeWire()
        for a, b in zip(loop, loop[1:] + loop[:1]):
            w.Add(self.edge(a, b))
        return w.Wire() if w.IsDone() else None

    def _add(self, face, want: np.ndarray) -> None:
        """Add ``face`` with its normal turned to ``want`` (outward)."""
        from OCP.BRep import BRep_Tool
        from OCP.TopAbs import TopAbs_REVERSED

        d = BRep_Tool.Surface_s(face).Pln().Axis().Direction()
        n = np.array([d.X(), d.Y(), d.Z()]) * (-1.0 if face.Orientation() == TopAbs_REVERSED else 1.0)
        self.builder.Add(self.shell, face.Reversed() if float(np.dot(n, want)) < 0 else face)

    def add_planar(self, loops: list[list[int]], normal: np.ndarray) -> bool:
        """One planar face bounded by ``loops`` (the largest is the outer one); False if OCC refuses it."""
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
        from OCP.BRepCheck import BRepCheck_Analyzer
        from OCP.ShapeFix import ShapeFix_Face

        if not loops:
            return False
        areas = [_polygon_area(self.v[lp], normal) for lp in loops]
        outer = int(np.argmax(np.abs(areas)))
        order = [outer] + [i for i in range(len(loops)) if i != outer]
        wires = [self.wire(loops[i] if (areas[i] > 0) == (i == outer) else loops[i][::-1]) for i in order]
        if any(w is None for w in wires):
            return False
        mk = BRepBuilderAPI_MakeFace(wires[0], True)
        for w in wires[1:]:
            mk.Add(w)
        if not mk.IsDone():
            return False
        face = mk.Face()
        if len(wires) > 1:  # let OCC orient the inner loops against the outer one
            fix = ShapeFix_Face(face)
            fix.FixOrientation()
            face = fix.Face()
        if not BRepCheck_Analyzer(face).IsValid():
            return False
        self._add(face, normal)
        return True

    def add_triangle(self, tri: list[int], want: np.ndarray) -> bool:
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace

        w = self.wire(tri)
        mk = BRepBuilderAPI_MakeFace(w, True) if w is not None else None
        if mk is None or not mk.IsDone():
            return False
        self._add(mk.Face(), want)
        return True

    def solid(self):
        """The closed solid of the shell (fixed by OCC if needed), or None when it is not valid."""
        import build123d as bd
        from OCP.ShapeFix import ShapeFix_Solid
        from OCP.TopoDS import TopoDS_Solid

        solid = TopoDS_Solid()
        self.builder.MakeSolid(solid)
        self.builder.Add(solid, self.shell)
        out = bd.Solid(solid)
        if not out.is_valid:
            out = bd.Solid(ShapeFix_Solid().SolidFromShell(self.shell))
        return out if out.is_valid and out.volume > 0 else None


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

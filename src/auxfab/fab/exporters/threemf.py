"""3MF (unit millimeter): one named, coloured mesh object per part.

Each part is stored once in its own coordinates and placed by its build
item's transform: the deployed assembly for a fabrication, the bed
positions for a plate.  T1 and T2 carry their display colours through a
``basematerials`` group; objects are named after the parts (``T1_r0c1``).

Parts that share one solid (the instances of a part variant,
:mod:`auxfab.fab.joints.neighbourhood`) share one mesh resource: the mesh
object is written once, named after its variant (``T1-A``), and each part
is a *components* object of its own name that references it.  A 30 x 30
assembly thus holds a handful of meshes, not 900 copies.

trimesh's 3MF writer keeps names but drops colours, so this writer uses
lib3mf, the 3MF Consortium's reference library.  lib3mf draws a random UUID
for every object, component and build item; this writer sets them from a
digest of the package's content instead, so the same layout gives the same
file byte for byte (issue 26).
"""

from __future__ import annotations

import ctypes
import hashlib
import uuid
from pathlib import Path

import numpy as np

from ...core.errors import ExportError
from ..solids import mesh_arrays
from .layout import Layout

__all__ = ["write"]


def _lib3mf():
    try:
        import lib3mf
    except ImportError as exc:  # a real dependency: say so, never skip silently
        raise ImportError(f"writing 3MF needs lib3mf (pip install lib3mf): {exc}") from exc
    return lib3mf


def _transform(lib3mf, m: np.ndarray):
    # 3MF multiplies row vectors: p' = p @ M with M (4, 3) = [R^T ; t]
    t = lib3mf.Transform()
    a = np.asarray(m, float)
    for i in range(3):
        for j in range(3):
            t.Fields[i][j] = a[j, i]
    for j in range(3):
        t.Fields[3][j] = a[j, 3]
    return t


def _set_geometry(lib3mf, obj, vertices: np.ndarray, faces: np.ndarray) -> None:
    # build the ctypes buffers straight from numpy: element-wise Python loops are slow
    v = np.ascontiguousarray(vertices, dtype=np.float32)
    f = np.ascontiguousarray(faces, dtype=np.uint32)
    pos = (lib3mf.Position * len(v)).from_buffer_copy(v.tobytes())
    tri = (lib3mf.Triangle * len(f)).from_buffer_copy(f.tobytes())
    w = obj._wrapper
    w.checkError(obj, w.lib.lib3mf_meshobject_setgeometry(
        obj._handle, ctypes.c_uint64(len(v)), pos, ctypes.c_uint64(len(f)), tri))


def write(lay: Layout, path: Path, *, title: str | None = None) -> None:
    """Write ``lay`` as a 3MF package to ``path``.

    Parameters
    ----------
    lay : Layout
    path : Path
    title : str, optional
        ``Title`` metadata (default: the layout's name).
    """
    lib3mf = _lib3mf()
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    model.SetUnit(lib3mf.ModelUnit.MilliMeter)
    meta = model.GetMetaDataGroup()
    meta.AddMetaData("", "Title", title or lay.name, "string", False)
    meta.AddMetaData("", "Application", "auxfab", "string", False)
    materials = model.AddBaseMaterialGroup()
    slots: dict[tuple, int] = {}
    uses: dict[int, int] = {}
    for part, _ in lay.items:
        uses[id(part.mesh)] = uses.get(id(part.mesh), 0) + 1
    meshes: dict[int, object] = {}
    digest = hashlib.sha256((title or lay.name).encode())
    holders: list = []  # what carries a UUID, in the order it was made
    identity = _transform(lib3mf, np.eye(4))
    for part, m in lay.items:
        if np.linalg.det(np.asarray(m, float)[:3, :3]) <= 0:
            raise ExportError(f"part {part.name!r}: 3MF build transforms must keep orientation (no mirror)")
        color = tuple(int(c) for c in part.color)
        if color not in slots:
            label = {0: "T1", 1: "T2", 2: "pin"}.get(part.kind, "sheet")
            slots[color] = materials.AddMaterial(label, wrapper.RGBAToColor(*color))
        shared = uses[id(part.mesh)] > 1
        if id(part.mesh) not in meshes:
            meshes[id(part.mesh)] = _mesh_object(lib3mf, model, part, part.variant or part.name if shared
                                                 else part.name, (materials.GetResourceID(), slots[color]), digest)
            holders.append(meshes[id(part.mesh)])
        obj = meshes[id(part.mesh)]
        if shared:  # a components object per part keeps its name; the mesh resource is shared
            comp = model.AddComponentsObject()
            comp.SetName(part.name)
            holders += [comp, comp.AddComponent(obj, identity)]
            obj = comp
        digest.update(part.name.encode() + np.ascontiguousarray(m, float).tobytes())
        holders.append(model.AddBuildItem(obj, _transform(lib3mf, m)))
    seed = digest.hexdigest()
    for k, holder in enumerate(holders):
        holder.SetUUID(str(uuid.uuid5(uuid.NAMESPACE_OID, f"auxfab.3mf/{seed}/{k}")))
    model.SetBuildUUID(str(uuid.uuid5(uuid.NAMESPACE_OID, f"auxfab.3mf/{seed}/build")))
    model.QueryWriter("3mf").WriteToFile(str(path))


def _mesh_object(lib3mf, model, part, name: str, material: tuple[int, int], digest):
    """A named, coloured mesh object of ``part``'s solid; its vertices and faces added to ``digest``."""
    v, f = mesh_arrays(part.mesh)
    digest.update(np.ascontiguousarray(v, float).tobytes() + np.ascontiguousarray(f, np.int64).tobytes())
    if len(f) == 0:
        raise ExportError(f"part {part.name!r} has an empty mesh; nothing to write")
    obj = model.AddMeshObject()
    obj.SetName(name)
    _set_geometry(lib3mf, obj, v, f)
    obj.SetObjectLevelProperty(*material)
    return obj

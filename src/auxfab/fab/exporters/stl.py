"""Binary STL: every part of a layout merged into one triangle soup (mm).

STL has no objects, names or colours; write one file per part
(``export(part, ...)``) or one file per print plate
(``export(fab, ..., plate=i)``).  A bridged sheet is a single part, so its
file holds the one connected body.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...core.errors import ExportError
from .layout import Layout, placed_mesh

__all__ = ["write", "layout_mesh"]


def layout_mesh(lay: Layout):
    """One ``trimesh.Trimesh`` of every part at its layout transform (vertices not merged)."""
    import trimesh

    verts, faces, base = [], [], 0
    for part, m in lay.items:
        pv, f = placed_mesh(part, m)
        if len(f) == 0:
            raise ExportError(f"part {part.name!r} has an empty mesh; nothing to write")
        verts.append(pv)
        faces.append(f + base)
        base += len(pv)
    return trimesh.Trimesh(np.vstack(verts), np.vstack(faces), process=False)


def write(lay: Layout, path: Path) -> None:
    """Write ``lay`` as binary STL to ``path``."""
    from trimesh.exchange.stl import export_stl

    Path(path).write_bytes(export_stl(layout_mesh(lay)))

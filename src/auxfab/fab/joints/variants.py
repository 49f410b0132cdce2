"""Part variants: geometrically identical parts are interchangeable and share an ID.

In a checkerboard patch every interior T1 part is the same solid, and so is
every T2 part of the same boundary case; a maker sorts parts by *variant*
(``T1-A``, ``T1-B``, ``T2-A`` ...), not by position.  Two parts are the same
variant when their solids, in part (print) coordinates, coincide: same
kind, same mesh size and measures, and a symmetric difference below
``tol`` of the volume (a boolean on the solids, not a comparison of files).
"""

from __future__ import annotations

import string
from dataclasses import dataclass

import numpy as np

__all__ = ["Variant", "part_variants"]


@dataclass(frozen=True)
class Variant:
    """One variant: its ID, part kind (0 = T1, 1 = T2) and the parts (names) that are it."""

    id: str
    kind: int
    parts: tuple[str, ...]

    @property
    def count(self) -> int:
        return len(self.parts)

    def as_dict(self) -> dict:
        return {"id": self.id, "kind": f"T{self.kind + 1}", "count": self.count, "parts": list(self.parts)}


def _letters(i: int) -> str:
    """``A`` ... ``Z``, ``AA`` ... (spreadsheet column names)."""
    out = ""
    i += 1
    while i:
        i, r = divmod(i - 1, 26)
        out = string.ascii_uppercase[r] + out
    return out


def _signature(part) -> tuple:
    from ..solids import bounds, mesh_arrays, surface_area, volume

    v, f = mesh_arrays(part.mesh)
    return (part.kind, len(v), len(f), round(volume(part.mesh), 2), round(surface_area(part.mesh), 2),
            tuple(np.round(bounds(part.mesh), 3)))


def _same(a, b, tol: float) -> bool:
    from ..solids import volume

    va, vb = volume(a), volume(b)
    common = volume(a ^ b)
    return va + vb - 2 * common <= tol * max(va, vb)


def part_variants(parts, *, tol: float = 1e-6) -> tuple[Variant, ...]:
    """Group ``parts`` (with ``name``, ``kind``, ``mesh``) into variants, the most numerous first per kind.

    Returns
    -------
    tuple of Variant
        Every part is in exactly one variant; IDs are ``T<kind + 1>-<letters>``.
    """
    groups: list[list] = []  # [representative, members...]
    by_sig: dict[tuple, list[int]] = {}
    by_mesh: dict[int, int] = {}  # parts built once and shared (joints.neighbourhood) are one variant
    for part in parts:
        if id(part.mesh) in by_mesh:
            groups[by_mesh[id(part.mesh)]].append(part)
            continue
        sig = _signature(part)
        for g in by_sig.get(sig, []):
            if _same(groups[g][0].mesh, part.mesh, tol):
                groups[g].append(part)
                by_mesh[id(part.mesh)] = g
                break
        else:
            by_sig.setdefault(sig, []).append(len(groups))
            by_mesh[id(part.mesh)] = len(groups)
            groups.append([part])
    out = []
    for kind in sorted({p.kind for p in parts}):
        mine = sorted((g for g in groups if g[0].kind == kind), key=lambda g: (-len(g), g[0].name))
        out += [Variant(f"T{kind + 1}-{_letters(i)}", kind, tuple(p.name for p in g)) for i, g in enumerate(mine)]
    return tuple(out)

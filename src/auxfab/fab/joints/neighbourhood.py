"""Neighbourhoods of a patch: which tiles are the same part, and which pairs of parts meet alike.

In the deployed state every T1 tile of a patch turns by the same angle, and so
does every T2 (:mod:`auxfab.core.tiling`): the patch is a lattice.  A tile's part
depends only on its kind, its own hinges and the hinges of its neighbours
that sweep past it, all seen in the tile's own coordinates.  Two tiles whose
such *neighbourhoods* coincide are the same part: it is built once.  Likewise
the overlap of two parts over the range depends only on their two parts and
their relative placement, which the lattice fixes by their kinds and their
row and column offset: each class of pairs is checked once.

Both classifications are made from the geometry itself (the foreign hinges'
positions in tile coordinates, the relative transforms of pairs, at sample
angles, rounded to 1e-6 mm), not assumed from the grid, so they hold for any
patch the placements produce.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Neighbourhoods", "neighbourhoods", "motion", "sweep_region", "pair_classes"]

#: Rounding (mm, and for the rotation entries) of the geometry that classifies tiles and pairs.
_DECIMALS = 6


@dataclass(frozen=True, eq=False)
class Neighbourhoods:
    """Tiles of a patch grouped by neighbourhood.

    Attributes
    ----------
    classes : tuple of int
        Class of each cell (row-major), numbered in order of first cell.
    representatives : tuple of int
        First cell of each class.
    foreign : tuple of tuple of int
        For each cell, the hinges not its own (of tiles at most one row and
        column away) whose discs sweep over it.
    samples : (S,) float
        The angles (rad) the classification was made at.
    """

    classes: tuple[int, ...]
    representatives: tuple[int, ...]
    foreign: tuple[tuple[int, ...], ...]
    samples: np.ndarray


def _foreign_hinges(geom) -> list[tuple[int, ...]]:
    """Per cell, the hinges of the 3 x 3 cells around it that are not its own."""
    at: dict[tuple[int, int], list[int]] = {}
    for h in geom.hinge_list:
        for cell in (h.t1, h.t2):
            r, c, _ = geom.cells[cell]
            at.setdefault((r, c), []).append(h.index)
    out = []
    for i, (r, c, _) in enumerate(geom.cells):
        own = {h.index for h, _ in geom.tile_hinges(i)}
        near = {j for dr in (-1, 0, 1) for dc in (-1, 0, 1) for j in at.get((r + dr, c + dc), ())}
        out.append(tuple(sorted(near - own)))
    return out


def _local_paths(geom, i: int, hinges, moved) -> np.ndarray:
    """``(T, len(hinges), 2)``: the ``hinges``' positions along ``moved`` in cell ``i``'s coordinates."""
    _, mats, hps = moved
    inv = np.linalg.inv(mats[:, i])  # (T, 3, 3)
    return np.einsum("tij,thj->thi", inv[:, :2, :2], hps[:, list(hinges)]) + inv[:, None, :2, 2]


def neighbourhoods(geom, moved, radius: float) -> Neighbourhoods:
    """Group the cells of ``geom`` by neighbourhood along ``moved`` (:func:`motion`); see the module docstring.

    A foreign hinge belongs to a cell's neighbourhood when its disc of
    ``radius`` comes over the tile somewhere along the motion (the rest cut
    nothing from it).
    """
    import shapely

    ts = moved[0]
    pick = sorted({0, len(ts) // 2, len(ts) - 1})  # sample angles for the keys
    keys: dict[tuple, int] = {}
    classes: list[int] = []
    reps: list[int] = []
    relevant: list[tuple[int, ...]] = []
    for i, near in enumerate(_foreign_hinges(geom)):
        k = geom.cells[i][2]
        paths = _local_paths(geom, i, near, moved) if near else np.zeros((len(ts), 0, 2))
        poly = geom.polygons[k]
        keep = [n for n in range(len(near)) if shapely.distance(
            shapely.LineString(paths[:, n]) if len(ts) > 1 else shapely.Point(paths[0, n]), poly) < radius]
        relevant.append(tuple(near[n] for n in keep))
        own = tuple(sorted(tuple(np.round(q, _DECIMALS) + 0.0) for _, q in geom.tile_hinges(i)))
        seen = tuple(tuple(sorted(map(tuple, np.round(paths[t, keep], _DECIMALS) + 0.0))) for t in pick)
        key = (k, own, seen)
        if key not in keys:
            keys[key] = len(reps)
            reps.append(i)
        classes.append(keys[key])
    return Neighbourhoods(tuple(classes), tuple(reps), tuple(relevant), ts[pick])


def motion(geom, lo: float, hi: float, step: float = np.deg2rad(0.25)):
    """``(angles (T,), matrices (T, n_cells, 3, 3), hinge points (T, n_hinges, 2))`` over ``[lo, hi]`` (rad)."""
    ts = np.append(np.arange(lo, hi, step), hi)
    mats = np.stack([geom.matrices(t) for t in ts])
    hps = np.stack([geom.hinge_points(t, m) for t, m in zip(ts, mats)])
    return ts, mats, hps


def sweep_region(geom, i: int, hood: Neighbourhoods, moved, radius: float):
    """The union of cell ``i``'s neighbourhood hinges' discs of ``radius`` swept along ``moved``
    (:func:`motion`), in the cell's coordinates (shapely), or ``None`` when no disc comes over the tile."""
    import shapely

    hinges = hood.foreign[i]
    if not hinges:
        return None
    paths = _local_paths(geom, i, hinges, moved)
    pieces = [(shapely.LineString(paths[:, n]) if len(paths) > 1 else shapely.Point(paths[0, n]))
              .buffer(radius, quad_segs=12) for n in range(len(hinges))]
    return shapely.union_all(pieces)


def pair_classes(geom, hood: Neighbourhoods, reach: int = 2) -> list[list[tuple[int, int]]]:
    """The pairs of cells at most ``reach`` rows and columns apart, grouped by (classes, relative placement).

    Two pairs of one group are the same two parts in the same relative
    placement at every sampled angle, so their overlap is the same over the
    whole range: checking the first pair of each group checks them all.
    """
    mats = [geom.matrices(t) for t in hood.samples]
    groups: dict[tuple, list[tuple[int, int]]] = {}
    for i, j in geom.nearby_pairs(reach):
        rel = tuple(tuple(np.round(np.linalg.inv(m[i]) @ m[j], _DECIMALS).ravel() + 0.0) for m in mats)
        groups.setdefault((hood.classes[i], hood.classes[j], rel), []).append((i, j))
    return list(groups.values())

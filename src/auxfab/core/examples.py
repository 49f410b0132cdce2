"""The built-in example: an imperfect, hand-drawn-like dihedral tessellation.

Its anchor frames are irregular (no family fits exactly), the two shapes'
shared edges differ (as when drawn by hand), S2 sits beside S1 at its own
rotation and scale, and two edges carry hooks that obstruct rotation.
"""

from __future__ import annotations

import numpy as np

from .errors import InputFormatError
from .geometry import resample_polyline, rotation_matrix
from .model import Shape, Tessellation

__all__ = ["example", "EXAMPLES", "edge_curve"]


def edge_curve(a: np.ndarray, b: np.ndarray, bumps: list[tuple[float, float, float]], hook: float = 0.0,
               count: int = 200) -> np.ndarray:
    """A wavy curve from ``a`` to ``b``.

    ``bumps`` are ``(amplitude, centre, width)`` Gaussian offsets along the
    left normal, in units of the chord length.  ``hook`` adds a tangential
    back-and-forth ``hook * sin(2 pi t)``; above ``1 / (2 pi)`` it turns back
    toward the start and obstructs rotation about that end.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    length = np.hypot(*d)
    t = np.linspace(0.0, 1.0, count)
    n = np.array([-d[1], d[0]]) / length
    off = np.zeros_like(t)
    for amp, c, w in bumps:
        g = np.exp(-0.5 * ((t - c) / w) ** 2)
        off += amp * (g - ((1 - t) * np.exp(-0.5 * (c / w) ** 2) + t * np.exp(-0.5 * ((1 - c) / w) ** 2)))
    s = t + hook * np.sin(2 * np.pi * t) * np.sin(np.pi * t)
    pts = a + np.outer(s, d) + np.outer(off * length, n)
    pts[0], pts[-1] = a, b
    return pts


def _shape(corners: np.ndarray, specs, name: str, per_edge: int = 25) -> Shape:
    edges = []
    for k in range(4):
        bumps, hook = specs[k]
        e = edge_curve(corners[k], corners[(k + 1) % 4], bumps, hook)
        edges.append(resample_polyline(e, per_edge + 1))
    return Shape.from_edges(edges, name)


def _fish_bird() -> Tessellation:
    # S1 ("fish"): an irregular anchor frame, a fin with a hook on edge 0
    p = np.array([[0.0, 0.0], [100.0, 9.0], [110.0, 97.0], [4.0, 86.0]])
    fish = [
        ([(0.16, 0.38, 0.11), (-0.07, 0.78, 0.08)], 0.22),   # hooked fin
        ([(-0.12, 0.55, 0.15)], 0.0),                         # tail notch
        ([(0.10, 0.30, 0.10), (-0.14, 0.70, 0.12)], 0.0),
        ([(0.09, 0.5, 0.18)], 0.18),                          # hooked head
    ]
    s1 = _shape(p, fish, "fish")
    # S2 ("bird"): drawn on its own, slightly different frame; its edge k
    # mirrors S1's opposite edge (the swap) with hand-drawn deviations
    q = np.array([[0.0, 0.0], [97.0, 12.0], [112.0, 92.0], [8.0, 84.0]])
    bird = [
        ([(a * 1.08, 1 - c, w * 0.9) for a, c, w in fish[2][0]], 0.0),
        ([(a * 0.95, 1 - c + 0.03, w) for a, c, w in fish[3][0]], 0.19),
        ([(a * 1.05, 1 - c - 0.02, w * 1.1) for a, c, w in fish[0][0]], 0.03),
        ([(a * 0.9, 1 - c, w) for a, c, w in fish[1][0]], 0.0),
    ]
    # opposite edges of the dual bulge the other way: flip amplitudes
    bird = [([(-a, c, w) for a, c, w in bumps], hook) for bumps, hook in bird]
    s2 = _shape(q, bird, "bird")
    # S2 sits beside S1, turned and scaled as in a drawing
    s2 = s2.transformed(rotation_matrix(np.deg2rad(12.0)) * 0.8, np.array([170.0, 20.0]))
    return Tessellation(s1, s2, rotation="ccw", metadata={"source": "example:"})


#: Built-in examples by name (``example:NAME``; ``example:`` is the first).
EXAMPLES = {"fish-bird": _fish_bird}


def example(name: str = "") -> Tessellation:
    """The built-in example tessellation ``name`` (default: the first)."""
    key = name or next(iter(EXAMPLES))
    if key not in EXAMPLES:
        raise InputFormatError(f"unknown example {name!r}; available: {', '.join(EXAMPLES)}")
    return EXAMPLES[key]()

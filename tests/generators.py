"""Seeded generators of realistic auxfab inputs (issue 26), and hypothesis strategies built on them.

Every ``make_*`` function takes a :class:`numpy.random.Generator` (or a seed)
and returns an input that auxfab's own validation accepts: a dihedral pair is
built as a :class:`~auxfab.core.model.Tessellation` (so the two contours are simple
polygons with four distinct anchors on them), a silhouette is checked by the
reader that will read it.  A draw that the validation refuses is not handed
out: the generator draws again (with gentler features), so a test that
receives an input may assume it is valid and blame auxfab for what follows.

What the pairs cover (:func:`make_pair`):

- the four frame families (square, rectangle, rhombus, parallelogram) and
  both rotations, with near-degenerate frames (long and thin, nearly
  collinear anchors) some of the time;
- 20-400 points per contour, spaced very unevenly some of the time;
- edges with bumps, hooks and undercuts (the curve runs back along its
  chord), hand-drawn noise on both shapes, S2 turned, scaled, moved,
  labelled from another corner and sometimes drawn clockwise.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from hypothesis import strategies as st

from auxfab.core.errors import AuxfabError
from auxfab.core.model import FAMILIES, ROTATIONS, Shape, Tessellation
from auxfab.core.tiling import swap_edges

__all__ = ["PairCase", "make_frame", "make_edge", "make_pair", "pair_document", "pair_from_document",
           "make_silhouette", "partner_outlines", "write_png", "write_svg", "make_joint_config",
           "pairs", "pair_seeds", "silhouettes", "joint_configs"]

#: Tries before a generator gives up on one seed (a draw whose contour crosses itself is drawn again).
TRIES = 60


def _rng(seed_or_rng: int | np.random.Generator) -> np.random.Generator:
    if isinstance(seed_or_rng, np.random.Generator):
        return seed_or_rng
    return np.random.default_rng(seed_or_rng)


# -- frames ---------------------------------------------------------------------------

def make_frame(rng: np.random.Generator, family: str, degenerate: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Frame vectors ``u, v (2,)`` of ``family``, turned by a random angle.

    ``degenerate``: long and thin (aspect 6-25) or nearly collinear anchors
    (a rhombus or parallelogram of 12-25 degrees), still above the
    sliver limit of :func:`auxfab.design.optimization.check_frame`.
    """
    a = 1.0
    if family == "square":
        u, v = np.array([a, 0.0]), np.array([0.0, a])
    elif family == "rectangle":
        b = rng.uniform(6.0, 25.0) if degenerate else rng.uniform(0.4, 2.5)
        u, v = np.array([a, 0.0]), np.array([0.0, a * b])
        if rng.random() < 0.5:
            u, v = u * b, v / b
    elif family == "rhombus":
        ang = np.radians(rng.uniform(12.0, 25.0) if degenerate else rng.uniform(45.0, 135.0))
        u, v = np.array([a, 0.0]), a * np.array([np.cos(ang), np.sin(ang)])
    elif family == "parallelogram":
        ang = np.radians(rng.uniform(12.0, 25.0) if degenerate else rng.uniform(45.0, 135.0))
        b = rng.uniform(3.0, 8.0) if degenerate else rng.uniform(0.5, 2.0)
        u, v = np.array([a, 0.0]), a * b * np.array([np.cos(ang), np.sin(ang)])
    else:
        raise ValueError(f"unknown family {family!r}")
    turn = rng.uniform(0.0, 2 * np.pi)
    rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    return rot @ u, rot @ v


# -- edges ----------------------------------------------------------------------------

def _spacing(rng: np.random.Generator, m: int, uneven: bool) -> np.ndarray:
    """``m`` interior curve parameters in (0, 1), increasing; clustered when ``uneven``."""
    if not uneven:
        s = np.linspace(0.0, 1.0, m + 2)[1:-1]
        return s + rng.uniform(-0.3, 0.3, m) / (m + 1)
    # a random warp: most points in one or two clusters, long empty stretches elsewhere
    w = rng.gamma(0.25, 1.0, m + 1) + 1e-3
    return np.cumsum(w)[:-1] / w.sum()


def make_edge(rng: np.random.Generator, p: np.ndarray, q: np.ndarray, m: int, *, amp: float, hooks: bool,
              uneven: bool) -> np.ndarray:
    """A curve ``(m + 2, 2)`` from ``p`` to ``q`` (both included) with ``m`` interior points.

    Its offset from the chord is a few random sine harmonics (``amp`` of the
    chord length); with ``hooks`` a Gaussian bump also pushes the curve back
    along the chord (an undercut: the curve overhangs itself, as a hook or a
    finger does).
    """
    s = np.concatenate([[0.0], _spacing(rng, m, uneven), [1.0]])
    env = np.sin(np.pi * s)
    y = np.zeros_like(s)
    for h in range(1, int(rng.integers(1, 4)) + 1):
        y += rng.normal(0.0, amp / h) * np.sin(np.pi * h * s)
    t = s.copy()
    if hooks:
        c, w = rng.uniform(0.25, 0.75), rng.uniform(0.06, 0.15)
        bump = np.exp(-(((s - c) / w) ** 2))
        height = rng.uniform(0.2, 0.45) * rng.choice([-1.0, 1.0])
        back = rng.uniform(1.0, 2.5) * w  # how far the bump's top leans back along the chord
        y += height * bump
        t += -back * bump * (s - c) / w * np.sign(height) * env
    d = q - p
    nrm = np.array([-d[1], d[0]])
    e = p + t[:, None] * d + (y * env)[:, None] * nrm
    e[0], e[-1] = p, q
    return e


def _counts(rng: np.random.Generator, total: int) -> list[int]:
    """Interior points per edge (each at least 1) for a contour of ``total`` points."""
    w = rng.dirichlet(np.full(4, 2.0))
    inner = total - 4
    c = np.maximum(1, np.floor(w * inner).astype(int))
    c[int(np.argmax(c))] += inner - int(c.sum())
    return [int(x) for x in c]


def _hand_noise(rng: np.random.Generator, pts: np.ndarray, anchors, level: float) -> np.ndarray:
    """Jitter ``(N, 2)`` of about ``level`` times the size, smoothed, zero at the anchors' neighbours too."""
    n = len(pts)
    size = float(np.ptp(pts, axis=0).max())
    # a drawn line: each point moves by at most a fraction of its distance to its neighbours, so that noise
    # alone never folds the contour (real drawings are simple; the tests are about auxfab, not the noise)
    gap = np.minimum(np.hypot(*(pts - np.roll(pts, 1, axis=0)).T), np.hypot(*(pts - np.roll(pts, -1, axis=0)).T))
    noise = rng.normal(0.0, level * size, (n, 2))
    noise = 0.5 * noise + 0.25 * np.roll(noise, 1, axis=0) + 0.25 * np.roll(noise, -1, axis=0)
    scale = np.minimum(1.0, 0.3 * gap / np.maximum(np.hypot(*noise.T), 1e-300))
    return pts + noise * scale[:, None]


# -- pairs ----------------------------------------------------------------------------

@dataclass(frozen=True)
class PairCase:
    """A generated dihedral pair and how it was drawn (for messages and regression files)."""

    tessellation: Tessellation
    family: str
    rotation: str
    seed: int | None
    features: dict[str, Any] = field(default_factory=dict)

    def label(self) -> str:
        return f"seed={self.seed} {self.family} {self.rotation} {self.features}"


def _t1(rng: np.random.Generator, family: str, total: int, features: dict[str, Any]) -> Shape:
    u, v = make_frame(rng, family, features["degenerate"])
    corners = [np.zeros(2), u, u + v, v]
    counts = _counts(rng, total)
    edges = [make_edge(rng, corners[k], corners[(k + 1) % 4], counts[k], amp=features["amp"],
                       hooks=bool(features["hooks"][k]), uneven=features["uneven"]) for k in range(4)]
    return Shape.from_edges(edges, name="T1")


def _posed(rng: np.random.Generator, pts: np.ndarray) -> np.ndarray:
    turn = rng.uniform(0.0, 2 * np.pi)
    rot = np.array([[np.cos(turn), -np.sin(turn)], [np.sin(turn), np.cos(turn)]])
    return pts @ rot.T * rng.choice([1.0, 0.5, 3.0]) + rng.uniform(-5.0, 5.0, 2)


def _drawn(pts: np.ndarray, anchors, clockwise: bool) -> tuple[np.ndarray, list[int]]:
    """The contour as a user would give it: CCW as is, or clockwise with anchors in the order it passes them."""
    a = [int(x) for x in anchors]
    if not clockwise:
        return pts, a
    n = len(pts)
    r = [n - 1 - x for x in a]
    return pts[::-1].copy(), [r[0], r[3], r[2], r[1]]


def _features(rng: np.random.Generator, total: int | None) -> dict[str, Any]:
    return {
        "total": int(total if total is not None else rng.integers(20, 401)),
        "degenerate": bool(rng.random() < 0.2),
        "amp": float(rng.choice([0.0, 0.04, 0.1, 0.2])),
        "hooks": [bool(x) for x in rng.random(4) < 0.35],
        "uneven": bool(rng.random() < 0.3),
        "noise": float(rng.choice([0.0, 0.002, 0.006])),
        "shift": int(rng.integers(0, 4)),
        "clockwise": bool(rng.random() < 0.25),
    }


def make_pair(seed: int | np.random.Generator, family: str | None = None, rotation: str | None = None,
              total: int | None = None) -> PairCase:
    """A valid hand-drawn-like dihedral pair S1/S2 (see the module docstring).

    ``family`` and ``rotation`` are drawn when not given; ``total`` is the
    number of points of T1 before noise (20-400 when not given; S2 has
    about as many).  A draw whose contours cross themselves is drawn again
    with gentler edges.
    """
    rng = _rng(seed)
    fam = family or str(rng.choice(FAMILIES))
    rot = rotation or str(rng.choice(ROTATIONS))
    feats = _features(rng, total)
    for attempt in range(TRIES):
        try:
            t1 = _t1(rng, fam, feats["total"], feats)
            t2 = swap_edges(t1)
            p1 = _hand_noise(rng, t1.points, t1.anchors, feats["noise"])
            p2 = _posed(rng, _hand_noise(rng, t2.points, t2.anchors, feats["noise"]))
            a2 = list(np.roll(t2.anchors, -feats["shift"]))
            p1, a1 = _drawn(p1, t1.anchors, feats["clockwise"])
            p2, a2 = _drawn(p2, a2, feats["clockwise"] and attempt % 2 == 0)
            tess = Tessellation(Shape(p1, a1, "S1"), Shape(p2, a2, "S2"), rotation=rot)
        except AuxfabError:
            # gentler: smaller bumps, then no hooks (a simple pair always exists: the frame itself)
            feats["amp"] *= 0.7
            if attempt >= TRIES // 2:
                feats["hooks"] = [False] * 4
            continue
        return PairCase(tess, fam, rot, seed if isinstance(seed, int) else None, feats)
    raise RuntimeError(f"make_pair({seed!r}) drew no valid pair in {TRIES} tries")  # pragma: no cover


def pair_document(tess: Tessellation) -> dict[str, Any]:
    """An ``auxfab.tessellation/1`` document of the input pair (exact: floats round-trip through JSON)."""
    return {"format": "auxfab.tessellation/1", "rotation": tess.rotation,
            "shapes": [{"name": s.name, "points": s.points.tolist(), "anchors": list(s.anchors)}
                       for s in tess.shapes]}


def pair_from_document(doc: dict[str, Any]) -> Tessellation:
    """The pair of :func:`pair_document`, read by auxfab's own JSON reader."""
    from auxfab.io import jsonfmt

    obj = jsonfmt.loads(json.dumps(doc))
    assert isinstance(obj, Tessellation)
    return obj


# -- silhouettes ----------------------------------------------------------------------

def partner_outlines() -> dict[str, np.ndarray]:
    """The partner library's outlines (``src/auxfab/data/partners.json``), name -> ``(K, 2)``."""
    from auxfab.design.tessellate.partners import library

    return {p.name: np.asarray(p.points, float) for p in library()}


def make_silhouette(seed: int | np.random.Generator) -> np.ndarray:
    """A simple blob-with-limbs outline ``(K, 2)`` (a star polygon with a few long arms), CCW."""
    from auxfab.core.geometry import is_simple, signed_area

    rng = _rng(seed)
    for _ in range(TRIES):
        k = int(rng.integers(40, 240))
        ang = np.sort(rng.uniform(0.0, 2 * np.pi, k))
        r = np.ones(k)
        for h in range(2, 7):
            r += rng.normal(0.0, 0.25 / h) * np.cos(h * ang + rng.uniform(0, 2 * np.pi))
        for _arm in range(int(rng.integers(0, 4))):
            c = rng.uniform(0, 2 * np.pi)
            r += rng.uniform(0.3, 0.9) * np.exp(-(np.angle(np.exp(1j * (ang - c))) / 0.15) ** 2)
        pts = np.column_stack([r * np.cos(ang), r * np.sin(ang)]) * rng.uniform(20, 200)
        if r.min() > 0.2 and is_simple(pts) and signed_area(pts) > 0:
            return pts
    raise RuntimeError("make_silhouette drew no simple outline")  # pragma: no cover


def write_png(outline: np.ndarray, path: Path, size: int) -> Path:
    """Rasterize ``outline (K, 2)`` filled black on white into a ``size`` x ``size`` PNG."""
    from PIL import Image, ImageDraw

    p = np.asarray(outline, float)
    lo, span = p.min(axis=0), float(np.ptp(p, axis=0).max())
    q = (p - lo) / span * (0.8 * size) + 0.1 * size
    img = Image.new("L", (size, size), 255)
    ImageDraw.Draw(img).polygon([(float(x), float(size - y)) for x, y in q], fill=0)
    img.save(path)
    return path


def write_svg(outline: np.ndarray, path: Path, rng: np.random.Generator | int = 0) -> Path:
    """An SVG of ``outline``: a path of lines and arcs under a group transform, with a hole (evenodd).

    The arcs replace some of the straight steps by small circular arcs (a
    drawing program's output); the hole is a small circle inside the
    outline, which a silhouette reader must ignore or refuse in words.
    """
    from shapely.geometry import Point, Polygon

    rng = _rng(rng)
    p = np.asarray(outline, float)
    d = [f"M {p[0, 0]:.6g} {-p[0, 1]:.6g}"]
    for i in range(1, len(p)):
        x, y = p[i, 0], -p[i, 1]
        if rng.random() < 0.2:
            r = 2.0 * float(np.hypot(*(p[i] - p[i - 1])))
            d.append(f"A {r:.6g} {r:.6g} 0 0 1 {x:.6g} {y:.6g}")
        else:
            d.append(f"L {x:.6g} {y:.6g}")
    d.append("Z")
    poly = Polygon(p)
    centre = poly.representative_point()
    radius = 0.3 * float(poly.exterior.distance(Point(centre)))
    cx, cy = centre.x, -centre.y
    d.append(f"M {cx + radius:.6g} {cy:.6g} A {radius:.6g} {radius:.6g} 0 1 0 {cx - radius:.6g} {cy:.6g} "
             f"A {radius:.6g} {radius:.6g} 0 1 0 {cx + radius:.6g} {cy:.6g} Z")
    angle = float(rng.uniform(-30, 30))
    scale = float(rng.choice([0.5, 1.0, 2.0]))
    svg = (f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="-1000 -1000 2000 2000">'
           f'<g transform="translate(10 20) rotate({angle:.3f}) scale({scale})">'
           f'<path fill-rule="evenodd" d="{" ".join(d)}"/></g></svg>')
    path.write_text(svg)
    return path


# -- joints ---------------------------------------------------------------------------

def joint_presets() -> list[str]:
    """Names of the joint presets shipped in ``joints/*.toml``."""
    from auxfab.fab.joints import preset_names

    return list(preset_names())


def make_joint_config(seed: int | np.random.Generator) -> dict[str, Any]:
    """A fabrication request: a preset, a height of 4-12 mm, a cell of 15-40 mm and a small grid."""
    rng = _rng(seed)
    return {"joint": str(rng.choice(joint_presets())), "height_mm": float(rng.uniform(4.0, 12.0)),
            "cell_mm": float(rng.uniform(15.0, 40.0)), "grid": (int(rng.integers(2, 4)), int(rng.integers(2, 4)))}


# -- hypothesis strategies --------------------------------------------------------------

pair_seeds = st.integers(0, 2**31 - 1)


@st.composite
def pairs(draw, families=FAMILIES, rotations=ROTATIONS, max_points: int = 400) -> PairCase:
    """Hypothesis strategy of :func:`make_pair` cases (shrinks by seed, family, rotation, size)."""
    return make_pair(draw(pair_seeds), draw(st.sampled_from(families)), draw(st.sampled_from(rotations)),
                     draw(st.integers(20, max_points)))


silhouettes = st.builds(make_silhouette, st.integers(0, 2**31 - 1))
joint_configs = st.builds(make_joint_config, st.integers(0, 2**31 - 1))


def angle_of(u: np.ndarray, v: np.ndarray) -> float:
    """Degrees between ``u`` and ``v`` (for messages)."""
    return math.degrees(math.acos(float(np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v)))))

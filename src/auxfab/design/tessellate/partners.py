"""The partner library: figure silhouettes that pair with a single shape (T2 as a second figure).

The paper pairs a single shape with a figure from a shape database; auxfab ships
``auxfab/data/partners.json``: over 200 outlines of animals, plants and objects
derived from the pictographs of two fonts under the SIL Open Font License
(Noto Sans Egyptian Hieroglyphs and Noto Sans Symbols2; the licence and the
font of every shape are recorded in the file), built once by
``docs/build_partners.py``.

:func:`rank_partners` orders the library for a shape cheaply (how alike each
figure is to the dual tile the shape leaves alone); the anchor search then
pairs the shape with the best few (:func:`auxfab.design.tessellate.from_outlines`,
``partner="auto"``).
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass

import numpy as np

from ...core.errors import InputFormatError
from ..similarity import closed_resample

__all__ = ["Partner", "library", "find_partner", "rank_partners", "LICENCE"]


@dataclass(frozen=True, eq=False)
class Partner:
    """One figure of the library.

    Attributes
    ----------
    name : str
        Common name (``"owl"``) or group and Gardiner number (``"animal G009"``).
    kind : {"animal", "plant", "object"}
    codepoint : str
        ``U+XXXX`` of the glyph it was drawn from.
    font : str
        The font family of that glyph.
    points : (160, 2) float
        Closed outline, CCW, centred, unit area (read-only).
    """

    name: str
    kind: str
    codepoint: str
    font: str
    points: np.ndarray

    @property
    def label(self) -> str:
        """``name (U+XXXX)``, unique in the library."""
        return f"{self.name} ({self.codepoint})"


@functools.cache
def _document() -> dict:
    from importlib.resources import files

    return json.loads(files("auxfab").joinpath("data/partners.json").read_text(encoding="utf-8"))


#: The licence of the library's outlines, as recorded in the data file.
LICENCE = "SIL Open Font License 1.1 (Noto fonts, Copyright 2017 Google Inc.)"


@functools.cache
def library() -> tuple[Partner, ...]:
    """Every figure of the partner library, in the file's order.

    >>> shapes = library()
    >>> len(shapes) >= 100, {p.kind for p in shapes} == {"animal", "plant", "object"}
    (True, True)
    """
    out = []
    for e in _document()["shapes"]:
        pts = np.asarray(e["points"], float)
        pts.setflags(write=False)
        out.append(Partner(e["name"], e["kind"], e["codepoint"], e["font"], pts))
    return tuple(out)


def find_partner(text: str) -> Partner:
    """The library figure named ``text`` (a name, ``U+XXXX`` or its character).

    >>> find_partner("owl").codepoint
    'U+13153'
    """
    key = text.strip().lower()
    for p in library():
        if key in (p.name.lower(), p.codepoint.lower()) or (len(text) == 1 and f"U+{ord(text):04X}" == p.codepoint):
            return p
    raise InputFormatError(f"partner {text!r} is not in the library; see `auxfab library` for the names")


def _profile(points: np.ndarray, count: int = 64, harmonics: int = 12) -> np.ndarray:
    """``(harmonics,)`` Fourier magnitudes of the centroid distance (invariant to pose, size and start)."""
    p = closed_resample(points, 0, count)
    r = np.hypot(*(p - p.mean(axis=0)).T)
    f = np.abs(np.fft.rfft(r / max(r.mean(), 1e-300)))
    return f[1: harmonics + 1]


@functools.cache
def _profiles() -> np.ndarray:
    return np.array([_profile(p.points) for p in library()])


def rank_partners(dual: np.ndarray, count: int = 4, exclude: np.ndarray | None = None) -> list[Partner]:
    """The ``count`` library figures most alike ``dual``, the tile a single shape leaves between its copies.

    Alike by the Fourier magnitudes of the centroid distance, a cheap,
    pose-invariant measure: a partner close to that dual needs the least
    deformation to fill it.  ``exclude``: an outline whose twin (the same
    profile) is left out, so that a shape is not paired with itself.

    Parameters
    ----------
    dual : (N, 2) float
        Closed outline.
    count : int
    exclude : (M, 2) float, optional
    """
    prof = _profiles()
    d = np.abs(prof - _profile(dual)).sum(axis=1)
    if exclude is not None:
        d[np.abs(prof - _profile(exclude)).sum(axis=1) < 1e-3] = np.inf
    order = [i for i in np.argsort(d) if np.isfinite(d[i])]
    return [library()[i] for i in order[:count]]

"""Poisson's ratio of the deploying lattice: numeric, closed forms, area ratio, the auxetic range.

The lattice of a deployed tessellation is spanned by the T1-to-T1 vectors
``L(theta) = [a b]`` (:func:`auxfab.core.tiling.lattice_vectors`).  Its velocity
gradient ``G = (dL/dtheta) L^-1`` has a symmetric part ``E``, the strain rate
per unit of per-tile angle; the incremental Poisson's ratios are

``nu_xy = -E_yy / E_xx`` (pull along x) and ``nu_yx = -E_xx / E_yy``.

Closed forms
------------
From the placement rule (``docs/geometry.md``) the lattice vectors are, for
rotation ``"ccw"`` and any parallelogram frame ``u, v`` (``R`` a rotation),

``a = R(theta) u + R(-theta) v``,  ``b = R(-theta) u - R(theta) v``

(``"cw"`` swaps ``theta -> -theta``).  With ``a', b'`` their derivatives,
``G = (a' b*^T - b' a*^T) / (a x b)`` where ``w* = (w_y, -w_x)``, hence the
parallelogram closed form, our derivation of the paper's Eq. 12:

``nu_xy = (a'_y b_x - b'_y a_x) / (a'_x b_y - b'_x a_y)``, ``nu_yx`` its inverse,

with, for ``u = p (cos beta, sin beta)``, ``v = q (cos(beta + phi), sin(beta + phi))``::

    a  = ( p cos(beta+t) + q cos(beta+phi-t),  p sin(beta+t) + q sin(beta+phi-t))
    a' = (-p sin(beta+t) + q sin(beta+phi-t),  p cos(beta+t) - q cos(beta+phi-t))
    b  = ( p cos(beta-t) - q cos(beta+phi+t),  p sin(beta-t) - q sin(beta+phi+t))
    b' = ( p sin(beta-t) + q sin(beta+phi+t), -p cos(beta-t) - q cos(beta+phi+t))

The paper's Eq. 12 uses ``l1, l2, l3, A`` without defining them, so it
cannot be checked; :func:`nu_parallelogram` replaces it.

Angle convention of the paper's Eqs. 9-11 (verified numerically in
``tests/mechanism/test_poisson.py``): their ``theta`` is the angle between
neighbouring units, ``2 theta`` here, and their right-hand side equals our
``nu_yx`` (Grima's ``nu_21``), with

* Eq. 9 (rectangles): ``a = |u|`` along x, ``b = |v|`` along y;
* Eqs. 10/11 (rhombi): ``phi`` the frame angle at ``P0`` (between ``u`` and
  ``v``), x along the diagonal ``u + v``.

Equivalently their ``nu_xy`` is ours with x and y exchanged.  The paper
states ``nu_xy = (nu_yx)^-1``, which holds for these symmetric frames; for
a general parallelogram the strain rate has a shear part and the two are
not reciprocal in fixed axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.model import Tessellation
from ..core.tiling import lattice_vectors

__all__ = [
    "strain_rate",
    "poisson_ratio",
    "area_ratio",
    "nu_square",
    "nu_rectangle",
    "nu_rhombus",
    "nu_parallelogram",
    "paper_eq9",
    "paper_eq11",
    "closed_form",
    "AuxeticRange",
    "auxetic_range",
]


def strain_rate(tess: Tessellation, theta: float, h: float = 1e-4) -> np.ndarray:
    """``(2, 2)`` symmetric part of ``(dL/dtheta) L^-1`` at per-tile angle ``theta`` (radians).

    ``dL/dtheta`` by a fourth-order central difference of
    :func:`auxfab.core.tiling.lattice_vectors` (error ~ ``h^4``).
    """
    lv = lambda t: lattice_vectors(tess, t)  # noqa: E731
    dl = (-lv(theta + 2 * h) + 8 * lv(theta + h) - 8 * lv(theta - h) + lv(theta - 2 * h)) / (12 * h)
    g = dl @ np.linalg.inv(lv(theta))
    return 0.5 * (g + g.T)


def _ratios(e: np.ndarray) -> tuple[float, float]:
    with np.errstate(divide="ignore", invalid="ignore"):
        nxy = -e[1, 1] / e[0, 0] if e[0, 0] != 0 else float("inf")
        nyx = -e[0, 0] / e[1, 1] if e[1, 1] != 0 else float("inf")
    return float(nxy), float(nyx)


def poisson_ratio(tess: Tessellation, theta: float) -> tuple[float, float]:
    """Incremental ``(nu_xy, nu_yx)`` of the lattice at per-tile angle ``theta`` (radians).

    In the fixed x, y axes of the tessellation's coordinates.  Rotating
    squares give ``(-1, -1)``.
    """
    return _ratios(strain_rate(tess, theta))


def area_ratio(tess: Tessellation, theta: float) -> float:
    """Area of a deployed lattice cell over the closed one."""
    return float(abs(np.linalg.det(lattice_vectors(tess, theta))) / abs(np.linalg.det(lattice_vectors(tess, 0.0))))


# -- closed forms -------------------------------------------------------------

def nu_square(theta: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotating squares: ``nu_xy = nu_yx = -1`` at every angle."""
    t = np.asarray(theta, float)
    return -np.ones_like(t), -np.ones_like(t)


def nu_rectangle(a: float, b: float, theta: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotating rectangles ``a x b`` (``u = (a, 0)``, ``v = (0, b)``) at per-tile angle ``theta``.

    The cell spans ``X = a cos t + b sin t`` by ``Y = a sin t + b cos t``, so

    ``nu_xy = (a^2 cos^2 t - b^2 sin^2 t) / (a^2 sin^2 t - b^2 cos^2 t)``

    and ``nu_yx = 1 / nu_xy``; ``nu_yx`` is the paper's Eq. 9 with its angle
    ``2 t``.  Independent of the rotation direction.
    """
    t = np.asarray(theta, float)
    c2, s2 = np.cos(t) ** 2, np.sin(t) ** 2
    num, den = a * a * c2 - b * b * s2, a * a * s2 - b * b * c2
    with np.errstate(divide="ignore", invalid="ignore"):
        return num / den, den / num


def nu_rhombus(phi: float, theta: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotating rhombi with frame angle ``phi`` (radians, at ``P0``), x along the diagonal ``u + v``.

    The cell spans ``X ~ cos(t - phi/2)`` by ``Y ~ sin(t + phi/2)``, so

    ``nu_yx = tan(t - phi/2) tan(t + phi/2)`` (the paper's Eq. 11 with its
    angle ``2 t``) and ``nu_xy = 1 / nu_yx``.
    """
    t = np.asarray(theta, float)
    nyx = np.tan(t - phi / 2) * np.tan(t + phi / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        return 1.0 / nyx, nyx


def nu_parallelogram(u, v, theta: float | np.ndarray, rotation: str = "ccw") -> tuple[np.ndarray, np.ndarray]:
    """Closed form ``(nu_xy, nu_yx)`` for any parallelogram frame ``u, v`` (fixed x, y axes).

    Derived from the lattice vectors (module docstring); it contains the
    square, rectangle and rhombus forms as special cases.
    """
    u, v = np.asarray(u, float), np.asarray(v, float)
    t = np.asarray(theta, float) * (1.0 if rotation == "ccw" else -1.0)
    p, q = np.hypot(*u), np.hypot(*v)
    be = np.arctan2(u[1], u[0])
    bv = np.arctan2(v[1], v[0])
    ax = p * np.cos(be + t) + q * np.cos(bv - t)
    ay = p * np.sin(be + t) + q * np.sin(bv - t)
    dax = -p * np.sin(be + t) + q * np.sin(bv - t)
    day = p * np.cos(be + t) - q * np.cos(bv - t)
    bx = p * np.cos(be - t) - q * np.cos(bv + t)
    by = p * np.sin(be - t) - q * np.sin(bv + t)
    dbx = p * np.sin(be - t) + q * np.sin(bv + t)
    dby = -p * np.cos(be - t) - q * np.cos(bv + t)
    # G = (a' b*^T - b' a*^T) / det, b* = (b_y, -b_x)
    gxx = dax * by - dbx * ay
    gyy = -day * bx + dby * ax
    with np.errstate(divide="ignore", invalid="ignore"):
        return -gyy / gxx, -gxx / gyy


def paper_eq9(a: float, b: float, angle_between: float | np.ndarray) -> np.ndarray:
    """The paper's Eq. 9, literally: ``angle_between`` is the angle between units (``2 theta``)."""
    h = np.asarray(angle_between, float) / 2
    return (a**2 * np.sin(h) ** 2 - b**2 * np.cos(h) ** 2) / (a**2 * np.cos(h) ** 2 - b**2 * np.sin(h) ** 2)


def paper_eq11(angle_between: float | np.ndarray, phi: float) -> np.ndarray:
    """The paper's Eqs. 10/11, literally: ``tan((T - phi)/2) tan((T + phi)/2)`` with ``T = angle_between``."""
    t = np.asarray(angle_between, float)
    return np.tan((t - phi) / 2) * np.tan((t + phi) / 2)


def closed_form(tess: Tessellation, theta: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form ``(nu_xy, nu_yx)`` of the tessellation's frame (fixed axes), see :func:`nu_parallelogram`."""
    return nu_parallelogram(tess.u, tess.v, theta, tess.rotation)


# -- the auxetic range -------------------------------------------------------

@dataclass(frozen=True)
class AuxeticRange:
    """Result of :func:`auxetic_range`: the per-tile angles at which the lattice widens in every direction.

    Attributes
    ----------
    start_deg, end_deg : float
        The first interval ``[start_deg, end_deg]`` of ``[0, max_angle_deg]``
        on which the strain rate is positive definite (degrees); both 0 when
        there is none.
    max_angle_deg : float
        End of the searched range.
    """

    start_deg: float
    end_deg: float
    max_angle_deg: float

    @property
    def empty(self) -> bool:
        """True when no angle of the searched range is auxetic."""
        return not self.end_deg > self.start_deg

    def contains(self, angle_deg: float) -> bool:
        """True when ``angle_deg`` lies in ``[start_deg, end_deg]``."""
        return not self.empty and self.start_deg <= angle_deg <= self.end_deg

    def to_dict(self) -> dict | None:
        """``{"start_deg", "end_deg"}`` rounded to 1e-4 degree, None when empty."""
        if self.empty:
            return None
        return {"start_deg": round(self.start_deg, 4), "end_deg": round(self.end_deg, 4)}


def _lattice_basis(tess: Tessellation) -> tuple[np.ndarray, np.ndarray]:
    """``(C, S)``, each ``(2, 2)``, with lattice vectors ``L(t) = cos(t) C + sin(t) S``.

    Every tile turns by ``+t`` or ``-t``, so each lattice vector is a sum of
    ``R(t) w`` and ``R(-t) w'`` terms, which is exactly of this form; two
    evaluations of :func:`auxfab.core.tiling.lattice_vectors` give it.
    """
    return lattice_vectors(tess, 0.0), lattice_vectors(tess, 0.5 * math.pi)


def _min_strain_rate(c: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``(n,)`` smallest eigenvalue of the symmetric strain rate ``sym(L' L^-1)`` at angles ``t`` ``(n,)``."""
    cos, sin = np.cos(t)[:, None, None], np.sin(t)[:, None, None]
    lat, dlat = cos * c + sin * s, cos * s - sin * c
    with np.errstate(divide="ignore", invalid="ignore"):
        g = dlat @ np.linalg.inv(lat)
    exx, eyy, exy = g[:, 0, 0], g[:, 1, 1], 0.5 * (g[:, 0, 1] + g[:, 1, 0])
    return 0.5 * (exx + eyy) - np.hypot(0.5 * (exx - eyy), exy)


def auxetic_range(tess: Tessellation, max_angle_deg: float = 45.0, *, tol_deg: float = 1e-6) -> AuxeticRange:
    """The per-tile angles at which the deploying lattice widens in every direction.

    The lattice is auxetic at angle ``theta`` when its strain rate ``E``
    (the symmetric part of ``(dL/dtheta) L^-1``, see :mod:`auxfab.mechanism.poisson`)
    is positive definite: every line of the plane lengthens as the structure
    opens, so the Poisson's ratio is negative in every direction.  It usually
    holds from the closed state on and ends well before the free angle
    (:func:`auxfab.mechanism.kinematics.max_free_angle`): rotating ``a x b`` rectangles are auxetic up
    to ``atan(min(a/b, b/a))``.

    Parameters
    ----------
    tess : Tessellation
        Only its frame and rotation matter.
    max_angle_deg : float
        End of the searched range ``[0, max_angle_deg]``, degrees.
    tol_deg : float
        Accuracy of the interval's ends, degrees.

    Returns
    -------
    AuxeticRange
        The first auxetic interval of the range (``start_deg`` is 0 unless
        the closed lattice shears).

    Examples
    --------
    >>> from auxfab.design.optimization import optimize
    >>> from auxfab.core.examples import example
    >>> from auxfab.mechanism.kinematics import max_free_angle
    >>> tess = optimize(example())
    >>> r = auxetic_range(tess)
    >>> r.start_deg, 0 < r.end_deg < max_free_angle(tess).angle_deg
    (0.0, True)
    """
    c, s = _lattice_basis(tess)
    top = math.radians(max_angle_deg)
    n = max(2, int(math.ceil(max_angle_deg / 0.05)) + 1)
    t = np.linspace(0.0, top, n)
    pos = _min_strain_rate(c, s, t) > 0
    if not pos.any():
        return AuxeticRange(0.0, 0.0, float(max_angle_deg))
    i = int(np.argmax(pos))
    j = i + int(np.argmin(pos[i:])) - 1 if not pos[i:].all() else n - 1

    def edge(lo: float, hi: float, inside_lo: bool) -> float:
        while math.degrees(hi - lo) > tol_deg:
            mid = 0.5 * (lo + hi)
            if (_min_strain_rate(c, s, np.array([mid]))[0] > 0) == inside_lo:
                lo = mid
            else:
                hi = mid
        return lo if inside_lo else hi

    start = 0.0 if i == 0 else edge(float(t[i - 1]), float(t[i]), False)
    end = top if j == n - 1 else edge(float(t[j]), float(t[j + 1]), True)
    return AuxeticRange(math.degrees(start), math.degrees(end), float(max_angle_deg))

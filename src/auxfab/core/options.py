"""The options of the design stages as frozen records (``auxfab.core.records`` re-exports them).

More than 8 parameters travel as one of these (ruff's ``PLR0913``): :class:`OptimizeOptions` for
:func:`auxfab.design.optimization.optimize_stages`, :class:`SearchOptions` for the anchor search.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["OptimizeOptions", "SearchOptions", "CornerLimits"]


@dataclass(frozen=True)
class OptimizeOptions:
    """The options of the optimize stage (:func:`auxfab.design.optimization.optimize_stages`).

    Attributes
    ----------
    frame : {"auto", "square", "rectangle", "rhombus", "parallelogram"}
        The template's frame family (``auto``: the nearest by FDD).
    rotation : {"ccw", "cw", "auto"} or None
        T1's direction of rotation (None: the input's).
    points : int or None
        Points of T1's contour (None: as many as the input has).
    prefer : {"regular", "auxetic"}
        With ``frame="auto"``: the nearest family, or the one whose lattice stays auxetic longest.
    merge : {"scalar", "edge"}
        One λ for the whole contour (the paper's), or one per edge.
    fit : {"auto", "inputs", "none"}
        Fit T1 to the figures after the merge (``auto``: when they are known).
    s2_anchor_shift : int or None
        Relabel S2's anchors by this shift (None: the best match).
    target_angle : float or None
        Degrees: run the non-adjacent edge repair so the patch deploys freely that far.
    min_anchor_angle : float
        Least interior angle of T1 and T2 at each anchor, degrees (0: no constraint); a needle there
        cannot carry a ring seat or a bridge root (:mod:`auxfab.design.fabricable`).
    min_hinge_radius : float
        Least hinge neighbourhood of each tile, times ``sqrt(A)``: a disc of this radius inside the
        tile near each anchor (0: only the angle).
    fit_keep_range : float
        The share of the unfitted contour's collision-free range the fit must keep (0: any); the fit
        is weakened until it does.
    """

    frame: str = "auto"
    rotation: str | None = None
    points: int | None = 100
    prefer: str = "regular"
    merge: str = "scalar"
    fit: str = "auto"
    s2_anchor_shift: int | None = None
    target_angle: float | None = None
    min_anchor_angle: float = 20.0
    min_hinge_radius: float = 0.04
    fit_keep_range: float = 0.9

    def __post_init__(self) -> None:
        from .errors import InvalidTessellation

        if not 0.0 <= self.min_anchor_angle <= 60.0:
            raise InvalidTessellation(f"min_anchor_angle {self.min_anchor_angle!r} is out of range; give 0 to 60 "
                                      f"degrees (20 is the default, 0 turns the constraint off)")
        if not 0.0 <= self.min_hinge_radius <= 0.08:
            raise InvalidTessellation(f"min_hinge_radius {self.min_hinge_radius!r} is out of range; give 0 to "
                                      f"0.08 times the square root of the tile's area (0.04 is the default)")
        if not 0.0 <= self.fit_keep_range <= 1.0:
            raise InvalidTessellation(f"fit_keep_range {self.fit_keep_range!r} is out of range; give a share "
                                      f"from 0 (the fit may cost any range) to 1 (none; 0.9 is the default)")

    @property
    def limits(self) -> CornerLimits:
        """The corner constraint of the optimize stage."""
        return CornerLimits(self.min_anchor_angle, self.min_hinge_radius)


@dataclass(frozen=True)
class CornerLimits:
    """The least corner a tile may have (:func:`auxfab.design.fabricable.open_corners`).

    Attributes
    ----------
    angle : float
        Least interior angle at an anchor, degrees (0: none).
    radius : float
        Least hinge neighbourhood, times ``sqrt(A)`` (0: none).
    """

    angle: float = 20.0
    radius: float = 0.04

    @property
    def active(self) -> bool:
        return self.angle > 0 or self.radius > 0


@dataclass(frozen=True)
class SearchOptions:
    """The options of the anchor search (:func:`auxfab.design.tessellate.from_outlines`).

    Attributes
    ----------
    points : int or None
        Points per output shape (None: :data:`auxfab.design.tessellate.DEFAULT_POINTS`).
    frame : {"auto", "square", "rectangle", "rhombus", "parallelogram"}
        The template family (``auto``: the most regular within tolerance).
    rotation : {"ccw", "cw", "auto"} or None
        The direction T1 turns (``auto``: both tried; None: ``ccw``).
    candidates : int
        Finalists that go through the full optimize
        (:data:`auxfab.design.tessellate.search.CANDIDATES`).
    optimize : bool
        Rank the finalists by the full optimize (else by the cheap estimate).
    partner : {"auto", "none"}
        For one outline: pair it with figures of the partner library, or not.
    merge : {"scalar", "edge"}
        The λ merge of the full optimize.
    """

    points: int | None = None
    frame: str = "auto"
    rotation: str | None = "ccw"
    candidates: int = 24
    optimize: bool = True
    partner: str = "auto"
    merge: str = "scalar"

"""The assembly guide of a panel: which variant goes where, and in which order.

:func:`assembly_guide` is pure: it turns a :class:`~auxfab.parts.Fabrication`
into an :class:`AssemblyGuide`, the deployed panel at the assembly angle with
every tile's variant ID, and the numbered steps.  The joint kind draws it up
(:func:`auxfab.joints.snap_ring.guide.ring_guide`); a one-piece sheet has
none.  The exporters write it as ``assembly.svg`` and ``assembly.png``
(:mod:`auxfab.exporters.guide`).

>>> from auxfab import FabricationSpec, fabricate, optimize, read
>>> g = assembly_guide(fabricate(optimize(read("example:")), joint="snap-ring", grid=(2, 2), spec=FabricationSpec()))
>>> [t.id for t in g.tiles][:2], len(g.steps)
(['T1-A', 'T1-B'], 3)
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["GuideTile", "AssemblyGuide", "assembly_guide"]


@dataclass(frozen=True, eq=False)
class GuideTile:
    """One tile of the guide: its part, variant ID, kind (0 = T1) and deployed footprint (shapely, mm)."""

    part: str
    id: str
    kind: int
    outline: object


@dataclass(frozen=True, eq=False)
class AssemblyGuide:
    """What ``assembly.svg`` and ``assembly.png`` show.

    Attributes
    ----------
    tiles : tuple of GuideTile
        T1 tiles first (step 1 lays them out), then T2.
    angle_deg : float
        The assembly angle per tile.
    angle_range_deg : (2,) float
        The free range the panel moves in once assembled.
    steps : tuple of str
        The numbered steps, in order.
    counts : tuple of (str, int)
        Each variant ID with its count.
    """

    tiles: tuple[GuideTile, ...]
    angle_deg: float
    angle_range_deg: tuple[float, float]
    steps: tuple[str, ...]
    counts: tuple[tuple[str, int], ...]


def assembly_guide(fab) -> AssemblyGuide:
    """The assembly guide of a fabrication: its joint kind's (:meth:`~auxfab.joints.registry.JointKind.guide`).

    Parameters
    ----------
    fab : Fabrication
        From :func:`auxfab.fabricate`; a snap-ring panel's parts carry their
        variant IDs as first mark.

    Raises
    ------
    ExportError
        For a one-piece bridged sheet: it needs no assembly.
    """
    from .errors import ExportError
    from .joints.registry import get

    guide = None if fab.report is None else get(fab.kind).guide(fab)
    if guide is None:
        raise ExportError("a bridged sheet is one piece: it has no assembly guide")
    return guide

"""The assembly guide of a panel: which variant goes where, and in which order.

:func:`assembly_guide` is pure: it turns a :class:`~auxfab.fab.parts.Fabrication`
into an :class:`AssemblyGuide`, the deployed panel at the assembly angle with
every tile's variant ID, and the numbered steps.  The joint kind draws it up
(:func:`auxfab.fab.joints.snap_ring.guide.ring_guide`); a one-piece sheet has
none.  The exporters write it as ``assembly.svg`` and ``assembly.png``
(:mod:`auxfab.fab.exporters.guide`).

>>> from auxfab import FabricationSpec, fabricate, optimize, read
>>> g = assembly_guide(fabricate(optimize(read("example:")), joint="snap-ring", grid=(2, 2), spec=FabricationSpec()))
>>> [t.id for t in g.tiles][:2], len(g.steps)
(['T1-A', 'T1-B'], 3)
"""

from __future__ import annotations

from .parts import AssemblyGuide, GuideTile  # the records live with the parts: the joint kinds build them

__all__ = ["GuideTile", "AssemblyGuide", "assembly_guide"]


def assembly_guide(fab) -> AssemblyGuide:
    """The assembly guide of a fabrication: its joint kind's (:meth:`~auxfab.fab.joints.registry.JointKind.guide`).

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
    from ..core.errors import ExportError
    from .joints.registry import get

    guide = None if fab.report is None else get(fab.kind).guide(fab)
    if guide is None:
        raise ExportError("a bridged sheet is one piece: it has no assembly guide")
    return guide

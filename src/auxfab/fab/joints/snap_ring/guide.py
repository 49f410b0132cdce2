"""The assembly guide of a snap-ring panel: which variant goes where, and in which order.

:func:`ring_guide` is the snap-ring kind's :meth:`~auxfab.fab.joints.registry.JointKind.guide`:
the deployed panel at the assembly angle with every tile's variant ID, and the
numbered steps for the pin style built (:class:`auxfab.fab.guide.AssemblyGuide`).
"""

from __future__ import annotations

from ...parts import AssemblyGuide, GuideTile

__all__ = ["ring_guide"]


def _steps(report, counts: list[tuple[str, int]]) -> tuple[str, ...]:
    t1 = ", ".join(f"{c} x {i}" for i, c in counts if i.startswith("T1"))
    t2 = ", ".join(f"{c} x {i}" for i, c in counts if i.startswith("T2"))
    lo, hi = report.angle_range_deg
    pin = report.joint.get("pin", "printed")
    press = {"printed": "press each T2 part, rings down, onto its pins until every lip clicks into its countersink",
             "loose": "push a loose pin into every T1 socket, then press each T2 part, rings down, onto the pins",
             "dowel": "lay each T2 part, rings down, over its T1 rings and drive a dowel through every hinge "
                      "from below (tight in the T1 ring, free in the T2 ring)",
             "screw": "lay each T2 part, rings down, over its T1 rings; put a nut in every trap and an M3 screw "
                      "through every hinge"}[pin]
    return (
        f"Lay out the T1 parts ({t1}) flat, rings on the table, where the guide shows them, IDs facing down.",
        f"Take the T2 parts ({t2}) and {press}.",
        f"Contract: turn the tiles to close the panel. It moves freely from {lo:g} to {hi:g} degrees per tile.",
    )


def ring_guide(fab) -> AssemblyGuide:
    """The guide of a snap-ring fabrication.

    Parameters
    ----------
    fab : Fabrication
        From :func:`auxfab.fabricate` with a snap-ring joint (with its
        report); its parts carry their variant IDs as first mark.
    """
    from shapely import affinity

    report = fab.report
    variants = report.details["variants"]
    vid = {n: v["id"] for v in variants for n in v["parts"]}
    tiles = []
    tiles_only = [p for p in fab.parts if p.name in vid]  # loose pins are listed in the steps, not drawn
    for part in sorted(tiles_only, key=lambda p: (p.kind, vid[p.name], p.name)):
        m = part.placement
        placed = affinity.affine_transform(part.outline, [m[0, 0], m[0, 1], m[1, 0], m[1, 1], m[0, 3], m[1, 3]])
        tiles.append(GuideTile(part.name, vid[part.name], part.kind, placed))
    counts = [(v["id"], v["count"]) for v in variants]
    return AssemblyGuide(tuple(tiles), float(report.angle_deg), tuple(report.angle_range_deg),
                         _steps(report, counts), tuple(counts))

"""Variant IDs debossed into the bed face of printed parts.

16-144 look-alike parts come off the plate; the builder sorts them by their
variant ID (:mod:`.variants`).  The ID is cut ``depth`` deep into the face
that lies on the bed (``z = 0`` in part coordinates), where it costs no
support and does not show once assembled.  It is mirrored, so it reads
correctly when the part is turned over, and kept clear of the hinges (the
rings, bores and pin reliefs within ``keepout`` of a hinge axis) and of the
part's edges by ``margin``.

Every part of a variant gets the same letters at the same place, so parts
with one ID stay the same solid.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["IdMark", "deboss_ids"]


@dataclass(frozen=True)
class IdMark:
    """One variant's debossed ID.

    Attributes
    ----------
    id : str
    cap_height_mm : float
        Height of the capitals as placed.
    area_mm2 : float
        Area of the letters (what the bed-face section loses).
    depth_mm : float
    centre : (2,) float
        Where the letters are centred, part coordinates (mm).
    """

    id: str
    cap_height_mm: float
    area_mm2: float
    depth_mm: float
    centre: tuple[float, float]

    def as_dict(self) -> dict:
        return {"id": self.id, "cap_height_mm": round(self.cap_height_mm, 3), "area_mm2": round(self.area_mm2, 3),
                "depth_mm": self.depth_mm, "centre_mm": [round(c, 3) for c in self.centre]}


def _room(part, keepout: float, margin: float):
    """Where letters may go on the bed face: the outline less the hinge keep-outs, eroded by ``margin``."""
    import shapely

    axes = [shapely.Point(x, y).buffer(keepout + margin, quad_segs=16) for x, y, text in part.marks
            if str(text).startswith("h")]
    room = part.outline.difference(shapely.union_all(axes)) if axes else part.outline
    return room.buffer(-margin, quad_segs=8)


def deboss_ids(parts, variants, *, keepout: float, depth: float, margin: float = 1.0,
               largest: float = 5.0, smallest: float = 2.5):
    """Deboss each part's variant ID into its bed face.

    Parameters
    ----------
    parts : sequence of Part
        In part (print) coordinates; hinge marks are the ``marks`` whose text
        starts with ``"h"``.
    variants : sequence of Variant
    keepout : float
        Radius around each hinge axis kept free (mm).
    depth : float
        Deboss depth (mm); 0 leaves the parts as they are.
    margin, largest, smallest : float
        Distance from edges and keep-outs; cap-height bounds (mm).

    Returns
    -------
    parts : tuple of Part
        The parts with their IDs cut, and the ID as their first mark.
    marks : tuple of IdMark
        One per variant that got its ID.
    warnings : tuple of str
        Variants without room for an ID at ``smallest``.
    """
    from dataclasses import replace

    from ..lettering import fit_text
    from ..solids import extrude, simplify, subtract_all

    by_name = {p.name: p for p in parts}
    cut: dict[str, object] = {}
    marks, warnings = [], []
    for v in variants:
        rep = by_name[v.parts[0]]
        fitted = fit_text(v.id, _room(rep, keepout, margin), largest=largest, smallest=smallest, mirror=True) \
            if depth > 0 else None
        if fitted is None:
            if depth > 0:
                warnings.append(f"{v.id}: no room for its {smallest:g} mm ID on the bed face; parts "
                                f"{', '.join(v.parts)} are not marked")
            continue
        text, cap = fitted
        c = text.centroid
        marks.append(IdMark(v.id, float(cap), float(text.area), float(depth), (float(c.x), float(c.y))))
        for n in v.parts:
            cut[n] = text
    out = []
    id_of = {n: v.id for v in variants for n in v.parts}
    done: dict[int, object] = {}  # a mesh shared by several parts is cut once, and stays shared
    for p in parts:
        vid = id_of[p.name]
        labelled = ((p.marks[0][0], p.marks[0][1], vid),) + tuple(p.marks[1:]) if p.marks else ()
        if p.name not in cut:
            out.append(replace(p, marks=labelled, variant=vid))
            continue
        if id(p.mesh) not in done:
            # from below the bed to ``depth``: no face of the cutter is coplanar with the bed face
            done[id(p.mesh)] = simplify(subtract_all(p.mesh, [extrude(cut[p.name], depth + 1.0, -1.0)]), 1e-4)
        out.append(replace(p, mesh=done[id(p.mesh)], marks=labelled, variant=vid))
    return tuple(out), tuple(marks), tuple(warnings)

"""Test coupons: one hinge pair per value of a joint key, on one plate, each pair labelled.

A maker prints a coupon before a panel to find the clearance (or lip, or
slot) that suits the printer, as snappy-reprap's slop calibrator and BOSL2's
test sockets do.  Each pair is a T1 and a T2 part of straight-edged square
tiles joined at one hinge, built by the panel's own joint builder
(:func:`auxfab.fab.fabrication.fabricate`, with every check it makes), and each
part has its value debossed into its bed face.

>>> from auxfab.fab.joints import load_preset
>>> c = build_coupon(load_preset("snap-ring"), [("clearance_mm", [0.3, 0.4])])
>>> [p.name for p in c.fabrication.parts], [x.label for x in c.pairs]
(['c1-T1', 'c1-T2', 'c2-T1', 'c2-T2'], ['0.3', '0.4'])
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..core.records import FabricationSpec

__all__ = ["CouponPair", "Coupon", "build_coupon", "square_pair"]

#: Cell size (mm) of a coupon tile, at least; larger rings get larger tiles.
CELL_MM = 24.0


@dataclass(frozen=True)
class CouponPair:
    """One hinge pair: its values, the label debossed on it and the joint's insertion figures."""

    params: dict[str, Any]
    label: str
    parts: tuple[str, str]
    insertion: dict[str, float]
    angle_range_deg: tuple[float, float]

    def as_dict(self) -> dict[str, Any]:
        return {"params": dict(self.params), "label": self.label, "parts": list(self.parts),
                "insertion": dict(self.insertion), "angle_range_deg": list(self.angle_range_deg)}


@dataclass(frozen=True, eq=False)
class Coupon:
    """The coupon: one plate holding every pair (:attr:`fabrication` has exactly one plate)."""

    joint: str
    pairs: tuple[CouponPair, ...]
    fabrication: Any


def square_pair(per_edge: int = 8):
    """A square dual tessellation with straight edges (no edge obstructs its hinge)."""
    from ..core.model import Shape
    from ..core.tiling import dual_tessellation

    corners = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    t = np.linspace(0.0, 1.0, per_edge, endpoint=False)[:, None]
    pts = np.concatenate([a + t * (b - a) for a, b in zip(corners, np.roll(corners, -1, axis=0))])
    return dual_tessellation(Shape(pts, (0, per_edge, 2 * per_edge, 3 * per_edge), "coupon"))


def _label(params: dict[str, Any]) -> str:
    return "/".join(f"{v:g}" if isinstance(v, float) else str(v) for v in params.values())


def _pair(preset, params: dict, index: int, spec: FabricationSpec):
    """The two labelled parts of one pair, and its record."""
    from ..core.errors import AuxfabError
    from .fabrication import fabricate
    from .joints.part_ids import deboss_ids
    from .joints.registry import kind_of
    from .joints.variants import Variant

    joint = kind_of(preset)
    p = joint.coupon_preset(preset, params)  # the value is debossed instead of a variant ID
    keepout = joint.keepout_mm(p, spec)
    cell = max(CELL_MM, 4 * keepout + 4.0)  # small tiles: a coupon should cost little filament
    label = _label(params or {"clearance_mm": p["clearance_mm"]})  # the preset as is: its clearance
    try:
        fab = fabricate(square_pair(), joint=p, grid=(1, 2), spec=replace(spec, cell_mm=cell, angle_deg=None))
    except AuxfabError as exc:  # say which pair failed
        raise type(exc)(f"coupon value {label}: {exc}", fields=exc.fields) from None
    names = (f"c{index}-T1", f"c{index}-T2")
    parts = [replace(q, name=n) for q, n in zip(sorted(fab.parts, key=lambda q: q.kind), names)]
    variants = [Variant(label, q.kind, (q.name,)) for q in parts]
    depth = preset["id_depth_mm"] or 0.5
    parts, marks, missing = deboss_ids(parts, variants, keepout=keepout, depth=depth, smallest=2.0)
    if missing:
        from ..core.errors import FabricationError

        raise FabricationError(f"coupon value {label}: no room for its label; use fewer varied keys")
    info = fab.info
    pair = CouponPair(dict(params), label, names, dict(info["checks"]["insertion"]),
                      tuple(info["angle_range_deg"]))
    return list(parts), pair


def build_coupon(preset, varies: Sequence[tuple[str, list]], spec: FabricationSpec | None = None) -> Coupon:
    """One plate with a hinge pair per combination of the ``varies`` values.

    Parameters
    ----------
    preset : JointPreset
        A snap-ring preset.
    varies : sequence of (key, values)
        As :func:`auxfab.sweep.grid.parse_vary` gives them; several keys make
        their cartesian grid.  No ``varies``: one pair of the preset as is.
    spec : FabricationSpec, optional
        ``height_mm`` and ``bed_mm`` are used; the cell is sized for the rings.

    Raises
    ------
    JointError
        Not a snap-ring preset, an unknown key or a value the preset refuses.
    FabricationError
        A pair that fails the joint's checks, or pairs that do not fit one bed.
    """
    from ..core.errors import FabricationError
    from .joints.plates import pack_plates
    from .joints.registry import kind_of
    from .parts import Fabrication

    spec = spec or FabricationSpec()
    kind_of(preset).coupon_preset(preset, {})  # a kind without coupons is refused before its values are checked
    combos = _combos(preset, varies)
    parts, pairs = [], []
    for i, params in enumerate(combos, start=1):
        more, pair = _pair(preset, params, i, spec)
        parts += more
        pairs.append(pair)
    plates = pack_plates([q.outline for q in parts], bed=spec.bed_mm, gap=4.0)
    if len(plates) > 1:
        raise FabricationError(f"{len(pairs)} hinge pairs do not fit one {spec.bed_mm[0]:g}x{spec.bed_mm[1]:g} mm "
                               "bed; vary fewer values or give a larger bed", fields=("bed_mm",))
    fab = Fabrication(preset.kind, tuple(parts), tuple(plates), 0.0, None)
    return Coupon(preset.name, tuple(pairs), fab)


def _combos(preset, varies: Sequence[tuple[str, list]]) -> list[dict]:
    """The value combinations, each checked against the preset's schema."""
    import itertools

    from ..core.errors import JointError

    for key, _ in varies:
        if key not in preset.params:
            raise JointError(f"--vary {key}: not a key of joint preset {preset.name!r}; use one of "
                             f"{', '.join(sorted(preset.params))}")
    keys = [k for k, _ in varies]
    combos = [dict(zip(keys, c)) for c in itertools.product(*(v for _, v in varies))] or [{}]
    if len(combos) > 12:
        raise JointError(f"a coupon holds at most 12 hinge pairs; {len(combos)} were asked for")
    for params in combos:
        preset.replace(**params)  # refuses a value out of range, naming the key
    return combos

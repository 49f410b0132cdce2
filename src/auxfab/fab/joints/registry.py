"""Joint kinds behind one registry: a preset's ``kind`` string -> the object that builds it.

A joint kind is one :class:`JointKind` object: its preset schema and the
checks across keys, the 2D free range, the parts, their plates, its own
manifest sections, its assembly guide and its coupon.  The fabricate stage,
the pipeline, the guide and the coupon ask the kind of a preset
(:func:`kind_of`) or of a fabrication (:func:`get` on ``fab.kind``) and call
it; none of them compares a kind's name.  This is how ezdxf keeps its entity
types apart: a table from a name to the class that knows the type, and
callers that only talk to the class.

The kinds auxfab ships (:data:`BUILTIN`) are imported on first use, so that
reading a preset does not load every joint's geometry up front and the
registry depends on no kind; another kind is one module that subclasses
:class:`JointKind` and calls :func:`register`, and a preset TOML that names
it (``kind = "<name>"``).

>>> sorted(names())
['bridge', 'snap-ring']
>>> get("snap-ring").name, get("bridge").one_piece
('snap-ring', True)
"""

from __future__ import annotations

import importlib
from abc import ABC, abstractmethod
from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, TypeVar

from ...core.errors import JointError

if TYPE_CHECKING:
    from ...core.records import FabricationReport, FabricationSpec
    from ..parts import AssemblyGuide, Fabrication, Part, Plate
    from . import JointPreset, Key
    from .patch import PatchGeometry

__all__ = ["JointKind", "BUILTIN", "register", "unregister", "get", "kind_of", "names"]


class JointKind(ABC):
    """One kind of joint: what every caller of a preset of this kind asks of it.

    A subclass sets :attr:`name` and :attr:`schema` and implements
    :meth:`free_range` and :meth:`build`; the other methods have the
    defaults of separate printed parts with nothing more to say (packed on
    print plates, no manifest section, no guide, no coupon).

    Attributes
    ----------
    name : str
        The ``kind`` of its presets (``"snap-ring"``).
    schema : mapping of str to Key
        Every preset key with its default, type and range
        (:class:`auxfab.fab.joints.Key`); :func:`auxfab.fab.joints.validate` checks
        each key against it, then calls :meth:`check`.
    one_piece : bool
        Whether the whole patch is one sheet: a sheet too large for its bed
        fits with fewer tiles, a part per tile does not (the cell search's
        refusal says so).
    labels : str
        ``"engrave"`` or ``"off"``: whether the layout drawings engrave the
        tile labels when ``--labels`` is not given (a one-piece sheet's
        show face stays clean).
    """

    name: str = ""
    schema: Mapping[str, Key] = MappingProxyType({})
    one_piece: bool = False
    labels: str = "engrave"

    def check(self, p: dict[str, Any], where: str) -> None:  # noqa: B027 - most kinds have no such checks
        """Refuse values that are each in range but do not go together (:class:`~auxfab.core.errors.JointError`).

        ``p`` holds every key of :attr:`schema`, checked and with the
        defaults filled in; ``where`` names the preset for the message.
        """

    def fixes_size(self, preset: JointPreset) -> bool:
        """Whether the preset fixes a size that a larger cell would not change (the cell search then stops)."""
        return False

    @abstractmethod
    def free_range(self, geom: PatchGeometry, preset: JointPreset, spec: FabricationSpec) -> tuple[float, float]:
        """``(lo, hi)`` degrees: the per-tile angles the joint allows before its 3D checks (2D free range)."""

    @abstractmethod
    def build(self, geom: PatchGeometry, preset: JointPreset, spec: FabricationSpec, *,
              free: tuple[float, float] | None = None, jobs: int = 1) -> tuple[tuple[Part, ...], FabricationReport]:
        """The parts of the patch laid out deployed, and the report of what was built.

        Parameters
        ----------
        geom : PatchGeometry
            The patch in millimetres.
        preset : JointPreset
            A preset of this kind.
        spec : FabricationSpec
            Cell, height, angle, kerf and bed.
        free : (lo, hi), optional
            :meth:`free_range` of this patch and preset, when the caller has it.
        jobs : int
            Processes the kind may build in; the parts are the same for any number.

        Returns
        -------
        parts : tuple of Part
            Each with its ``(4, 4)`` placement in the deployed state.
        report : FabricationReport
            Its ``kind`` is :attr:`name`.
        """

    def plates(self, parts: tuple[Part, ...], preset: JointPreset, spec: FabricationSpec, gap_mm: float,
               grid: tuple[int, int]) -> list[Plate]:
        """The print plates of ``parts``: their outlines packed on beds of ``spec.bed_mm``, ``gap_mm`` apart."""
        from .plates import pack_plates

        return pack_plates([q.outline for q in parts], bed=spec.bed_mm, gap=gap_mm)

    def manifest(self, report: FabricationReport) -> dict[str, Any]:
        """Top-level sections this kind adds to ``manifest.json`` (after ``kerf_mm``), raw values."""
        return {}

    def guide(self, fab: Fabrication) -> AssemblyGuide | None:
        """The assembly guide (``assembly.svg``, ``assembly.png``), or None when there is nothing to assemble."""
        return None

    def coupon_preset(self, preset: JointPreset, params: Mapping[str, Any]) -> JointPreset:
        """The preset that one coupon pair with the values ``params`` is built from (:mod:`auxfab.fab.coupon`).

        Raises
        ------
        JointError
            The kind has no coupon.
        """
        raise JointError(f"joint preset {preset.name!r} is a {preset.kind} joint, which has no test coupon; "
                         f"coupons test the hinges of {_with_coupons()}")

    def keepout_mm(self, preset: JointPreset, spec: FabricationSpec) -> float:
        """The radius about each hinge (mm) that a coupon's label keeps clear of, and that sizes its tiles."""
        raise JointError(f"joint preset {preset.name!r} is a {preset.kind} joint, which has no test coupon; "
                         f"coupons test the hinges of {_with_coupons()}")


#: The kinds auxfab ships: name -> the module whose ``KIND`` is that kind (imported on first use).
BUILTIN: Mapping[str, str] = MappingProxyType({
    "snap-ring": "auxfab.fab.joints.snap_ring.kind",
    "bridge": "auxfab.fab.joints.bridge.kind",
})

_KINDS: dict[str, JointKind] = {}

K = TypeVar("K", bound=JointKind)


def register(kind: K) -> K:
    """Make ``kind`` the joint kind of the presets whose ``kind`` is ``kind.name``; returns it.

    Raises
    ------
    ValueError
        The name is empty or taken (by a shipped kind too: :func:`unregister` it first).
    """
    if not isinstance(kind, JointKind):
        raise TypeError(f"a joint kind is a JointKind instance, not {type(kind).__name__}")
    if not kind.name:
        raise ValueError("a joint kind needs a name, the kind its presets give")
    if kind.name in _KINDS or kind.name in BUILTIN:
        raise ValueError(f"joint kind {kind.name!r} is registered already")
    _KINDS[kind.name] = kind
    return kind


def unregister(name: str) -> None:
    """Forget the kind ``name`` (a test's throwaway kind); a shipped kind is loaded again on its next use."""
    _KINDS.pop(name, None)


def _with_coupons() -> str:
    """The kinds that build a test coupon (they override :meth:`JointKind.coupon_preset`), for messages."""
    return ", ".join(n for n in names() if type(get(n)).coupon_preset is not JointKind.coupon_preset)


def names() -> tuple[str, ...]:
    """The kind names a preset may give: the shipped ones first, then the registered ones."""
    return tuple(BUILTIN) + tuple(n for n in _KINDS if n not in BUILTIN)


def get(name: str) -> JointKind:
    """The joint kind called ``name``.

    Raises
    ------
    JointError
        No kind of that name.
    """
    kind = _KINDS.get(name)
    if kind is not None:
        return kind
    module = BUILTIN.get(name)
    if module is None:
        raise JointError(f"joint kind {name!r} is unknown; use one of {', '.join(names())}")
    # the module name comes from the table: the registry points to its entries, they do not import it back
    kind = importlib.import_module(module).KIND
    _KINDS[name] = kind
    return kind


def kind_of(preset: JointPreset) -> JointKind:
    """The joint kind of ``preset`` (its ``kind``)."""
    return get(preset.kind)

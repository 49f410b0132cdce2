"""The files ``auxfab run`` writes, declared once: :data:`RUN_FILES`.

Each :class:`RunFile` names its files (a name, or a pattern for the ones
numbered per part variant or plate), the manifest's ``files`` key it is
listed under, when it is written, and its writer.  :func:`write_run_files`
writes them in table order (which is the order the manifest lists them in),
and :data:`RUN_NAMES` (every name the table can produce) is what the
output-folder check refuses to overwrite when a foreign file holds it
(:class:`auxfab.io.outfolder.OutputFolder`): the list is not kept twice.

A run's folder holds::

    .auxfab.json             the marker: every file auxfab wrote, with size and SHA-256

    manifest.json            what was run, the stage reports, the checks, the files
    parts/<variant>_x<n>.stl one file per part variant, printed n times (the whole sheet for bridges)
    plate<i>.stl, .3mf, .png the print plates, parts laid flat on the bed
    assembly.3mf             the assembly in the deployed state, one object per part (variants share a mesh)
    layout.dxf, layout.svg   the cut drawing, deployed (kerf-compensated with --kerf)
    deployed.png             preview of the deployed panel
    strain.png               bridged sheets: the finite-element strain of the worst neck
    assembly.svg, .png       snap rings: the assembly guide
    assembly.step            with --step: one B-rep solid per part
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .fab.joints.registry import get as joint_kind
from .fab.parts import part_files, plate_files

if TYPE_CHECKING:
    from .fab.parts import Fabrication

__all__ = ["RunFile", "RUN_FILES", "RUN_NAMES", "COUPON_FILES", "Staging", "write_run_files"]


@dataclass(frozen=True, eq=False)
class Staging:
    """What the writers share: the fabrication, its layouts (each computed once) and the run's choices.

    Attributes
    ----------
    fab : Fabrication
    deployed : Layout
        The whole panel in the deployed state (assembly, cut drawing, preview).
    plates : tuple of PlateFile
        The distinct print plates (identical plates are written once, ``_x<n>`` in the name).
    on_bed : mapping
        Each plate file's stem to its parts laid flat on the bed.
    kerf_mm : float
        Kerf compensation of the drawings (0: none).
    labels : bool
        Tile labels engraved on the LABEL layer.
    step : bool
        ``assembly.step`` asked for (``--step``).
    """

    fab: Any
    deployed: Any
    plates: tuple
    on_bed: Mapping[str, Any]
    kerf_mm: float
    labels: bool
    step: bool


def _export(obj: Any, folder: Path, name: str, **options: Any) -> str:
    from .fab.exporters import export

    export(obj, folder / name, **options)
    return name


def _parts(s: Staging, folder: Path) -> list[str]:  # one solid per variant; the manifest lists its parts
    return [_export(s.fab.parts[pf.index], folder, f"parts/{pf.name}") for pf in part_files(s.fab.parts)]


def _per_plate(suffix: str) -> Callable[[Staging, Path], list[str]]:
    return lambda s, folder: [_export(s.on_bed[pl.stem], folder, f"{pl.stem}.{suffix}") for pl in s.plates]


def _deployed(name: str, drawing: bool = False) -> Callable[[Staging, Path], list[str]]:
    def write(s: Staging, folder: Path) -> list[str]:
        options = {"kerf_mm": s.kerf_mm, "labels": s.labels} if drawing else {}
        return [_export(s.deployed, folder, name, **options)]
    return write


def _guide(suffix: str) -> Callable[[Staging, Path], list[str]]:
    def write(s: Staging, folder: Path) -> list[str]:
        from .fab.guide import assembly_guide

        return [_export(assembly_guide(s.fab), folder, f"assembly.{suffix}")]
    return write


def _strain(s: Staging, folder: Path) -> list[str]:
    from .fab.exporters.strain import write_strain

    write_strain(s.fab.report.strain_field, folder / "strain.png")
    return ["strain.png"]


def _always(s: Staging) -> bool:
    return True


def _has_guide(s: Staging) -> bool:
    """Whether the joint kind has an assembly guide for the fabrication (a one-piece sheet has none)."""
    return joint_kind(s.fab.kind).guide(s.fab) is not None


@dataclass(frozen=True)
class RunFile:
    """One entry of :data:`RUN_FILES`.

    Attributes
    ----------
    pattern : str
        Regular expression of the names written (relative to the folder).
    key : str
        The manifest's ``files`` key (``"stl"``, ``"3mf"``, ``"dxf"``, ``"svg"``, ``"png"``, ``"step"``).
    write : callable
        ``write(staging, folder) -> names written``.
    when : callable
        ``when(staging) -> bool``: whether this run writes it.
    """

    pattern: str
    key: str
    write: Callable[[Staging, Path], list[str]]
    when: Callable[[Staging], bool] = _always


#: Every file of a run, in the order the manifest lists them (``assembly.step`` is written in its own stage).
RUN_FILES: tuple[RunFile, ...] = (
    RunFile(r"parts/[^/]+\.stl", "stl", _parts),
    RunFile(r"plate\d+(_x\d+)?\.stl", "stl", _per_plate("stl")),
    RunFile(r"assembly\.3mf", "3mf", _deployed("assembly.3mf")),
    RunFile(r"plate\d+(_x\d+)?\.3mf", "3mf", _per_plate("3mf")),
    RunFile(r"layout\.dxf", "dxf", _deployed("layout.dxf", drawing=True)),
    RunFile(r"layout\.svg", "svg", _deployed("layout.svg", drawing=True)),
    RunFile(r"deployed\.png", "png", _deployed("deployed.png")),
    RunFile(r"assembly\.svg", "svg", _guide("svg"), _has_guide),
    RunFile(r"assembly\.png", "png", _guide("png"), _has_guide),
    RunFile(r"strain\.png", "png", _strain, lambda s: s.fab.report.strain_field is not None),
    RunFile(r"plate\d+(_x\d+)?\.png", "png", _per_plate("png")),
    RunFile(r"assembly\.step", "step", _deployed("assembly.step"), lambda s: s.step),
)

#: The files of ``auxfab coupon`` (with ``manifest.json``), which shares the run's marker and folder rules.
COUPON_FILES = ("coupon.stl", "coupon.3mf", "coupon.png")

#: Every name a run (or a coupon) writes in its folder, and the ``parts`` folder itself.
RUN_NAMES = re.compile("|".join([r"manifest\.json", r"parts", *(re.escape(n) for n in COUPON_FILES),
                                 *(f.pattern for f in RUN_FILES)]))


def staging(fab: Fabrication, *, labels: str | None, step: bool) -> Staging:
    """The layouts of ``fab`` (each once for all its files) and the run's choices for its writers."""
    from .fab.exporters import layout

    plates = plate_files(fab)
    # each layout once for all its files: the deployed one looks for overlapping footprints (0.08 s at 12 x 12)
    deployed, on_bed = layout(fab), {pl.stem: layout(fab, plate=pl.plates[0]) for pl in plates}
    # tile labels are engraved on the show face of a one-piece sheet only when asked for
    engrave = (labels or joint_kind(fab.kind).labels) == "engrave"
    kerf = fab.report.kerf_mm if fab.report is not None else 0.0  # a joint builder always reports
    return Staging(fab, deployed, plates, on_bed, kerf, engrave, step)


def write_run_files(s: Staging, folder: Path, entries: tuple[RunFile, ...] = RUN_FILES) -> dict[str, list[str]]:
    """Write the ``entries`` this run writes into ``folder``; the manifest's ``files`` (key -> names)."""
    files: dict[str, list[str]] = {"stl": [], "3mf": [], "dxf": [], "svg": [], "png": []}
    for entry in entries:
        if entry.when(s):
            files.setdefault(entry.key, []).extend(entry.write(s, folder))
    return files

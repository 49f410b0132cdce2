"""``auxfab run``: prepare (read, optimize, deploy check with repair) -> fabricate -> export.

:func:`run` chains the stages; :class:`~auxfab.io.outfolder.OutputFolder`
is the folder's transaction: everything is written into a temporary sibling
folder first and moved into place at the end, so a failure (bad parameter,
a stage that cannot succeed, a full disk) leaves the output folder as it
was: absent, or holding the previous run.  The files are declared once, in
:data:`auxfab.run_files.RUN_FILES` (its module lists them).

The folder is auxfab's only as far as its marker ``.auxfab.json`` says
(:mod:`auxfab.io.ownership`): a rerun replaces the files the earlier run wrote
and keeps every other file (notes, sliced 3MFs, the input itself); a
non-empty folder without the marker is refused.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .core.errors import FabricationError
from .core.provenance import library_versions
from .core.records import DeploySummary, FabricationReport, OptimizeReport
from .fab.joints.registry import get as joint_kind
from .fab.parts import part_files, plate_files
from .io.jsonfmt import json_safe as _json_safe
from .io.outfolder import OutputFolder
from .run_config import DEFAULT_JOINT, PREPARE_FIELDS, RunConfig, default_output, joint_label
from .run_files import RUN_NAMES

if TYPE_CHECKING:
    from .fab.parts import Fabrication

__all__ = ["RunConfig", "RunResult", "Prepared", "PREPARE_FIELDS", "DEFAULT_JOINT", "prepare", "run",
           "default_output", "joint_label", "write_coupon"]


@dataclass(frozen=True, eq=False)
class RunResult:
    """What :func:`run` produced: the stage records, from which ``manifest.json`` is built.

    Attributes
    ----------
    output : Path
        The output folder (as given).
    config : RunConfig
    optimize : OptimizeReport
        The optimize stage's report.
    deploy : DeploySummary
        The deploy check (and the repair, if one ran).
    tessellation : Tessellation
        The optimized (and repaired) tessellation that was fabricated.
    fabrication : Fabrication
        The parts and plates; ``fabrication.report`` is the
        :class:`~auxfab.core.records.FabricationReport`.
    written : mapping
        Written files by kind (``"stl"``, ``"3mf"`` ...), relative to ``output``.
    timings : mapping
        Seconds per stage.
    total_s : float
        Seconds of the whole run.
    cache : mapping or None
        ``{"status": "hit" | "miss", "key": ...}`` when the stages before
        fabricate came through a sweep's cache (:attr:`Prepared.cache`).
    """

    output: Path
    config: RunConfig
    optimize: OptimizeReport
    deploy: DeploySummary
    tessellation: Any
    fabrication: Fabrication
    written: Mapping[str, list[str]] = field(default_factory=dict)
    timings: Mapping[str, float] = field(default_factory=dict)
    total_s: float = 0.0
    cache: Mapping[str, str] | None = None

    @property
    def report(self) -> FabricationReport:
        """The fabricate stage's report."""
        return _report(self.fabrication)

    @property
    def manifest(self) -> dict[str, Any]:
        """The content of ``manifest.json`` (:meth:`to_dict`)."""
        return self.to_dict()

    def to_dict(self) -> dict[str, Any]:
        """The content of ``manifest.json``: the one place it is built."""
        fab = self.report
        manifest: dict[str, Any] = {
            "input": " ".join(self.config.input.inputs),
            "joint": _json_safe(fab.joint),
            "units": "mm",
            "grid": list(fab.grid),
            "cell_mm": fab.cell_mm,
            "height_mm": fab.height_mm,  # the thickness built (a cut sheet's, not --height)
            "assembly_angle_deg": _json_safe(fab.angle_deg),
            "angle_range_deg": _json_safe(list(fab.angle_range_deg)),
            "report": _json_safe(self.optimize.to_dict()),
            "deploy": _json_safe(self.deploy.to_dict()),
            "files": {k: list(v) for k, v in self.written.items()},
            # parts/ holds one STL per variant: which parts each file is, and how many to print
            "part_files": [{"file": f"parts/{pf.name}", "variant": pf.variant, "count": pf.count,
                            "parts": list(pf.parts)} for pf in part_files(self.fabrication.parts)],
            "plate_files": [{"stem": pl.stem, "count": pl.count, "plates": [k + 1 for k in pl.plates]}
                            for pl in plate_files(self.fabrication)],
            "checks": _json_safe(fab.checks.to_dict()),
            # the joint builder's details: dimensions as built, walls per part, variants with counts and IDs
            "fabrication": _json_safe(dict(fab.details)),
            "versions": library_versions(),
        }
        if fab.kerf_mm:
            manifest["kerf_mm"] = fab.kerf_mm
        for key, value in joint_kind(fab.kind).manifest(fab).items():  # the joint's own sections: a sheet's necks
            manifest[key] = _json_safe(value)
        if fab.warnings:
            manifest["warnings"] = list(fab.warnings)
        if fab.range_choice is not None:  # a bridged sheet built for another range than its preset's, and why
            manifest["range_choice"] = _json_safe(fab.range_choice.to_dict())
        if fab.cell_choice is not None:  # a bridged sheet built at another cell than the requested one, and why
            manifest["cell_choice"] = _json_safe(fab.cell_choice.to_dict())
        if self.cache is not None:  # a sweep point: whether optimize, repair and the deploy check were reused
            manifest["cache"] = dict(self.cache)
        manifest["seconds"] = {**self.timings, "total": self.total_s}
        return manifest

    def metrics(self) -> dict[str, Any]:
        """The metric columns of a sweep row (:data:`auxfab.sweep.METRIC_COLUMNS` but ``wall_s``)."""
        from .fab.parts import geometry_hash
        from .fab.solids import volume

        fab = self.report
        parts = self.fabrication.parts
        return {
            "theta_min_deg": fab.angle_range_deg[0],
            "theta_max_deg": fab.angle_range_deg[1],
            "max_interference_mm3": fab.checks.max_interference_mm3,
            "min_wall_mm": fab.checks.min_wall_mm,
            "peak_bridge_strain": fab.checks.peak_bridge_strain,
            "total_volume_mm3": round(float(sum(volume(p.mesh) for p in parts)), 6),
            "part_count": len(parts),
            "geometry_sha1": geometry_hash(parts),
        }

    @property
    def files(self) -> list[Path]:
        """Every written file, manifest first."""
        rel = [name for names in self.written.values() for name in names]
        return [self.output / "manifest.json", *(self.output / n for n in rel)]


def _report(fab: Fabrication) -> FabricationReport:
    if fab.report is None:  # pragma: no cover - fabricate always reports
        raise FabricationError("internal error: the fabrication has no report")
    return fab.report


class _Progress:
    """Plain progress lines on stderr: ``auxfab: optimize ... 0.52 s``."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.timings: dict[str, float] = {}

    @contextlib.contextmanager
    def stage(self, name: str, what: str) -> Any:
        if self.enabled:
            print(f"auxfab: {what} ...", file=sys.stderr, flush=True)
        t = time.perf_counter()
        yield
        self.timings[name] = round(time.perf_counter() - t, 3)
        if self.enabled:
            print(f"auxfab: {what} done in {self.timings[name]:.2f} s", file=sys.stderr, flush=True)


@dataclass(frozen=True, eq=False)
class Prepared:
    """The stages before fabricate: the optimized (and repaired) tessellation and their reports.

    :func:`prepare` computes it; :func:`run` fabricates from it, and takes
    one computed earlier so that a sweep computes it once for all its points.

    Attributes
    ----------
    tessellation : Tessellation
        Optimized, and repaired when the patch collided before the target angle.
    optimize : OptimizeReport
    deploy : DeploySummary
    timings : mapping
        Seconds per stage run to get it; empty when it was read from a cache.
    total_s : float
        Seconds of those stages (0 when read from a cache).
    cache : str or None
        ``"hit"`` (read from a sweep's cache) or ``"miss"`` (computed and
        stored there); None outside a sweep.
    key : str or None
        The cache entry's key.
    """

    tessellation: Any
    optimize: OptimizeReport
    deploy: DeploySummary
    timings: Mapping[str, float] = field(default_factory=dict)
    total_s: float = 0.0
    cache: str | None = None
    key: str | None = None


def prepare(config: RunConfig) -> Prepared:
    """Read the input, optimize it and check that it deploys, repairing it if needed.

    Only the :data:`PREPARE_FIELDS` of ``config`` (and ``progress``) are
    seen: the stages run on a config that has the defaults elsewhere, so two
    configs that agree on those fields prepare the same tessellation.
    Writes nothing.

    Raises
    ------
    AuxfabError
        A bad parameter, an unreadable input, bad optimize options, or a
        patch that cannot be made deployable.
    """
    config.validate()
    return _prepare(config, _Progress(config.output.progress))


def _prepare(config: RunConfig, progress: _Progress) -> Prepared:
    from . import inputs

    flat = config.flat()
    config = RunConfig.of(**{f: flat[f] for f in PREPARE_FIELDS}, progress=config.output.progress)
    started = time.perf_counter()
    with progress.stage("load", "reading " + " ".join(config.input.inputs)):
        source = inputs.resolve(list(config.input.inputs), pick=config.input.pick)
    with progress.stage("optimize", "optimize"):
        tess = inputs.optimize(source, config.optimize)
    report = OptimizeReport.from_dict(tess.metadata["report"])
    tess, deploy = _deploy_check(tess, config, progress)
    report = _minima(tess, report, config.optimize.limits)
    return Prepared(tess, report, deploy, dict(progress.timings), round(time.perf_counter() - started, 3))


def _minima(tess: Any, report: OptimizeReport, limits: Any) -> OptimizeReport:
    """``report`` with the minima of the tiles that go on (the repair moves edges too); shortfalls warned."""
    from .design.fabricable import limit_warnings, tile_minima

    minima = tile_minima(tess.shapes)
    for warning in limit_warnings(minima, limits):
        print(f"auxfab: warning: {warning}", file=sys.stderr, flush=True)
    return dataclasses.replace(report, minima=minima)


def _deploy_check(tess, config: RunConfig, progress: _Progress) -> tuple[Any, DeploySummary]:
    """Repair the optimized patch when it collides before the target angle; the deploy summary."""
    from .design.repair import RepairOptions, repair
    from .mechanism import kinematics

    rows, cols = config.fabrication.grid
    # the patch is periodic: a 4 x 4 window holds every kind of tile pair, so it collides when the patch does
    wr, wc = min(rows, 4), min(cols, 4)
    max_angle = config.deploy.max_angle_deg
    target = min(config.deploy.repair_target_deg, max_angle)
    with progress.stage("deploy", "deploy check"):
        free = kinematics.max_free_angle(tess, wr, wc, max_angle)
    repair_report = None
    if free.angle_deg < target:
        with progress.stage("repair", f"repair (free up to {free.angle_deg:.2f} deg, target {target:g} deg)"):
            tess, repair_report = repair(tess, target, RepairOptions(rows=wr, cols=wc))
        free = kinematics.max_free_angle(tess, wr, wc, max_angle)
    summary = kinematics.deploy_summary(tess, rows, cols, max_angle, free=free)
    return tess, DeploySummary.from_dict(summary, repair_report)


def run(config: RunConfig, prepared: Prepared | None = None) -> RunResult:
    """Run the whole pipeline and write the output folder.

    Parameters
    ----------
    config : RunConfig
        Progress goes to stderr when ``config.output.progress``.
    prepared : Prepared, optional
        The stages before fabricate, from :func:`prepare` of a config with
        the same :data:`PREPARE_FIELDS` and input (a sweep's cache); None:
        compute them here.

    Returns
    -------
    RunResult

    Raises
    ------
    AuxfabError
        A bad parameter, an unreadable input, a joint preset error, a patch
        that cannot be made deployable or solids that cannot be built; the
        output folder is left untouched.
    """
    config.validate()
    given = config.output.folder
    folder = OutputFolder(Path(given) if given else default_output(config), RUN_NAMES,
                          tuple(_protected(config)))
    folder.check()  # before the long stages
    preset = _preset(config)  # a bad preset fails before any long stage too
    if config.output.clean_stale:
        folder.clean_stale()
    progress = _Progress(config.output.progress)
    started = time.perf_counter()
    earlier = 0.0 if prepared is None else prepared.total_s  # stages run for this point before the call
    if prepared is None:
        prepared = _prepare(config, progress)
    fab = _fabricate(prepared.tessellation, preset, config, progress)
    with folder.staged() as tmp:
        files = _export(fab, tmp, config, progress)
        cache = None if prepared.cache is None else {"status": prepared.cache, "key": str(prepared.key)}
        result = RunResult(folder.given, config, prepared.optimize, prepared.deploy, prepared.tessellation, fab,
                           files, {**prepared.timings, **progress.timings},
                           round(time.perf_counter() - started + earlier, 3), cache)
        text = json.dumps(result.to_dict(), indent=1, allow_nan=False) + "\n"
        (tmp / "manifest.json").write_text(text, encoding="utf-8")
    return result


def _protected(config: RunConfig) -> list[str]:
    """The run's input files (and preset file): never auxfab's to replace, even inside its folder."""
    return [p for p in (*config.input.inputs, config.joint.preset) if os.path.isfile(p)]


def _preset(config: RunConfig) -> Any:
    """The run's joint preset with its overrides (a bad preset or key is refused here)."""
    from .fab.joints import load_preset

    joint = config.joint
    preset = load_preset(joint.preset)
    return preset.replace(**dict(joint.overrides)) if joint.overrides else preset


def _fabricate(tess: Any, preset: Any, config: RunConfig, progress: _Progress) -> Fabrication:
    """The fabricate stage; its warnings go to stderr, one line each."""
    from .fab.fabrication import fabricate

    o = config.fabrication
    with progress.stage("fabricate", f"fabricate ({config.joint.preset}, {o.grid[0]}x{o.grid[1]})"):
        fab = fabricate(tess, joint=preset, grid=o.grid, spec=o.spec, auxetic=True, jobs=config.output.jobs,
                        cell_search=o.cell_search)
    for warning in _report(fab).warnings:
        print(f"auxfab: warning: {warning}", file=sys.stderr, flush=True)
    return fab


def _export(fab: Fabrication, folder: Path, config: RunConfig, progress: _Progress) -> dict[str, list[str]]:
    """Write every file of :data:`~auxfab.run_files.RUN_FILES` this run has into ``folder``; the manifest's
    ``files``."""
    from .run_files import RUN_FILES, staging, write_run_files

    step = tuple(f for f in RUN_FILES if f.key == "step")
    with progress.stage("export", f"writing {len(fab.parts)} part(s) and {len(fab.plates)} plate(s)"):
        s = staging(fab, labels=config.fabrication.labels, step=config.fabrication.step)
        files = write_run_files(s, folder, tuple(f for f in RUN_FILES if f not in step))
    if config.fabrication.step:
        with progress.stage("step", "writing assembly.step (build123d)"):
            files.update(write_run_files(s, folder, step))
    return files


def write_coupon(coupon, output: str | os.PathLike | None = None) -> tuple[Path, list[str]]:
    """Write a test coupon (:mod:`auxfab.fab.coupon`): ``coupon.stl``, ``.3mf``, ``.png`` and ``manifest.json``.

    The folder (default ``outputs/coupon-<joint>/``) follows the rules of
    :func:`run`: nothing is written unless every file is, and only auxfab's
    own files of an earlier run are replaced.

    Returns
    -------
    folder : Path
    files : list of str
        The written files, relative to the folder.
    """
    from .fab.exporters import export
    from .run_files import COUPON_FILES

    folder = OutputFolder(Path(output) if output else Path("outputs") / f"coupon-{joint_label(coupon.joint)}",
                          RUN_NAMES)
    folder.check()
    with folder.staged() as tmp:
        title = f"coupon: {len(coupon.pairs)} hinge pair(s), " + ", ".join(q.label for q in coupon.pairs)
        for name in COUPON_FILES:
            export(coupon.fabrication, tmp / name, plate=0, **({"title": title} if name.endswith(".png") else {}))
        manifest = {"coupon": coupon.joint, "units": "mm", "pairs": [q.as_dict() for q in coupon.pairs],
                    "files": list(COUPON_FILES), "versions": library_versions()}
        text = json.dumps(_json_safe(manifest), indent=1, allow_nan=False) + "\n"
        (tmp / "manifest.json").write_text(text, encoding="utf-8")
    return folder.given, ["manifest.json", *COUPON_FILES]

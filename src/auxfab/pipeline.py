"""``auxfab run``: optimize -> deploy check (with repair) -> fabricate -> export.

:func:`run` only chains the stages and writes the output folder.  Everything
is written into a temporary sibling folder first and moved into place at the
end, so a failure (bad parameter, a stage that cannot succeed, a full disk)
leaves the output folder as it was: absent, or holding the previous run.

The folder is auxfab's only as far as its marker ``.auxfab.json`` says
(:mod:`auxfab.io.ownership`): a rerun replaces the files the earlier run wrote
and keeps every other file (notes, sliced 3MFs, the input itself); a
non-empty folder without the marker is refused.

The folder holds::

    .auxfab.json             the marker: every file auxfab wrote, with size and SHA-256

    manifest.json            what was run, the stage reports, the checks, the files
    parts/<variant>_x<n>.stl one file per part variant, printed n times (the whole sheet for bridges)
    plate<i>.stl, .3mf, .png the print plates, parts laid flat on the bed
    assembly.3mf             the assembly in the deployed state, one object per part (variants share a mesh)
    layout.dxf, layout.svg   the cut drawing, deployed (kerf-compensated with --kerf)
    deployed.png             preview of the deployed panel
    strain.png               bridged sheets: the finite-element strain of the worst neck
    assembly.step            with --step: one B-rep solid per part
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import sys
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import ExportError, FabricationError
from .io.jsonfmt import json_safe as _json_safe
from .parallel import resolve_jobs
from .parts import part_files, plate_files
from .provenance import library_versions
from .records import DeploySummary, FabricationReport, FabricationSpec, OptimizeReport

if TYPE_CHECKING:
    from .parts import Fabrication

__all__ = ["RunConfig", "RunResult", "Prepared", "PREPARE_FIELDS", "prepare", "run", "default_output", "joint_label"]

#: Default joint preset of ``auxfab run``.
DEFAULT_JOINT = "snap-ring"


@dataclass(frozen=True)
class RunConfig:
    """Parameters of one ``auxfab run``.

    Attributes
    ----------
    inputs : tuple of str
        One tessellation (or ``example:``), or one or two shapes/silhouettes.
    pick : tuple of int or None
        The figures of one SVG input to use (numbered from 1 in document
        order; ``--pick``), for a drawing of more than two.
    joint : str
        Preset name (``snap-ring``, ``bridge-pla``, ``bridge-leather``) or a
        path to a preset TOML file.
    grid : (int, int)
        Patch rows and columns.
    cell_mm, height_mm, angle_deg, kerf_mm, bed_mm
        The fields of the run's :class:`~auxfab.records.FabricationSpec`
        (:attr:`spec`), validated there: cell size and unit thickness (mm),
        the assembly / fabrication angle per tile (None: the middle of the
        joint's range), the laser kerf (None: the preset's; 0: none) and the
        print bed.
    cell_search : bool
        Whether the run may build at another cell when ``cell_mm`` does not
        hold (:func:`auxfab.fabrication.fabricate`); ``auxfab run`` passes
        False when ``--cell`` is given, so the cell asked for is built or
        refused with the cell that holds.
    step : bool
        Also write ``assembly.step``.
    output : str or None
        Output folder; None: ``outputs/<input>-<joint>/``.
    frame, rotation, points, prefer, merge, fit
        Passed to :func:`auxfab.optimization.optimize_stages`
        (``prefer="auxetic"``: the frame family whose lattice stays auxetic
        longest; ``fit="none"``: the paper's pipeline, no fit of a pair of
        figures to its inputs).
    repair_target_deg : float
        Free angle the deploy check asks :func:`auxfab.kinematics.repair`
        for when the optimized patch collides earlier.
    max_angle_deg : float
        End of the range the deploy summary examines.
    progress : bool
        Report the stages on stderr.
    joint_overrides : mapping
        Preset keys to change (validated like the preset's own values), as a
        sweep does.
    clean_stale : bool
        Remove auxfab's own temporaries older than a day beside and inside
        the output folder first (a sweep does it once for all its points).
    jobs : int or "auto"
        Processes that build the distinct snap-ring parts
        (:mod:`auxfab.parallel`); the files are the same for any number.
        ``auxfab run`` passes ``"auto"``; a sweep's points build with one.
    """

    inputs: tuple[str, ...] = ("example:",)
    pick: tuple[int, ...] | None = None
    joint: str = DEFAULT_JOINT
    grid: tuple[int, int] = (4, 4)
    cell_mm: float = FabricationSpec.cell_mm
    cell_search: bool = True
    height_mm: float = FabricationSpec.height_mm
    angle_deg: float | None = None
    kerf_mm: float | None = None
    bed_mm: tuple[float, float] = FabricationSpec.bed_mm
    sheet_mm: tuple[float, float] | None = None
    labels: str | None = None
    step: bool = False
    output: str | None = None
    frame: str = "auto"
    rotation: str | None = None
    points: int | None = 100
    prefer: str = "regular"
    merge: str = "scalar"
    fit: str = "auto"
    repair_target_deg: float = 30.0
    max_angle_deg: float = 45.0
    progress: bool = True
    joint_overrides: Mapping[str, Any] = field(default_factory=dict)
    clean_stale: bool = True
    jobs: int | str = 1

    @property
    def spec(self) -> FabricationSpec:
        """The sizes as a :class:`~auxfab.records.FabricationSpec` (validated when built)."""
        w, h = self.bed_mm
        return FabricationSpec(self.cell_mm, self.height_mm, self.angle_deg, self.kerf_mm, (w, h), self.sheet_mm)

    def validate(self) -> None:
        """Raise an :class:`~auxfab.errors.AuxfabError` for a parameter out of range."""
        from .errors import InvalidTessellation

        if not 1 <= len(self.inputs) <= 2:
            raise InvalidTessellation(f"give one tessellation or one or two shapes, not {len(self.inputs)} inputs")
        r, c = self.grid
        if not (1 <= int(r) <= 200 and 1 <= int(c) <= 200):
            raise InvalidTessellation(f"grid {r}x{c} is out of range; rows and columns run from 1 to 200")
        if self.labels not in (None, "engrave", "off"):
            raise InvalidTessellation(f"labels {self.labels!r} is invalid; use engrave or off")
        from .fit import check_fit
        from .merge import check_merge

        check_merge(self.merge)  # refused here, before the input is read
        check_fit(self.fit)
        self.spec  # noqa: B018 - FabricationSpec validates its fields
        resolve_jobs(self.jobs)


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
        :class:`~auxfab.records.FabricationReport`.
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
            "input": " ".join(self.config.inputs),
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
        necks = fab.details.get("bridge", {}).get("necks")
        if necks is not None:  # a bridged sheet: every neck's FE figures
            manifest["necks"] = _json_safe(list(necks))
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
        from .parts import geometry_hash
        from .solids import volume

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


def joint_label(joint: str) -> str:
    """A preset's name for output folders: the name, or the file stem of a ``.toml`` path."""
    return Path(joint).stem if joint.endswith(".toml") else joint


def default_output(config: RunConfig) -> Path:
    """``outputs/<input-label>-<joint>/`` (the joint's file stem for a path)."""
    from .io import input_label

    label = input_label(list(config.inputs)) if config.inputs else "input"
    return Path("outputs") / f"{label}-{joint_label(config.joint)}"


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


#: Every name ``run`` writes in its folder: a foreign file of such a name stops a rerun up front.
_OUTPUT_NAME = re.compile(r"manifest\.json|coupon\.(stl|3mf|png)|assembly\.(3mf|step|svg|png)|layout\.(dxf|svg)|"
                          r"deployed\.png|strain\.png|plate\d+\.(stl|3mf|png)|parts(/[^/]+\.stl)?")


def _protected(config: RunConfig) -> list[str]:
    """The run's input files (and preset file): never auxfab's to replace, even inside its folder."""
    return [p for p in (*config.inputs, config.joint) if os.path.isfile(p)]


def _check_output(out: Path, protected: Sequence[str] = (), shown: str | None = None) -> None:
    """Refuse, before the long stages, an output folder that auxfab may not fill.

    A folder is auxfab's to update only when it is empty or holds auxfab's
    marker (:mod:`auxfab.io.ownership`); its foreign files are kept, but none
    may sit where the run writes.
    """
    from .io.ownership import MARKER, check_marker, name_list, read_marker, survey

    shown = str(out) if shown is None else shown
    if out.is_symlink() and not out.exists():
        raise ExportError(f"output {shown!r} is a broken symbolic link; give a folder with -o")
    if out.exists():
        if not out.is_dir():
            raise ExportError(f"output {shown!r} is a file; give a folder with -o")
        check_marker(out, shown)
        marker = read_marker(out)
        if marker is None:
            entries = sorted(os.listdir(out))
            if entries:
                raise ExportError(f"output folder {shown!r} is not empty and was not written by auxfab (it has no "
                                  f"{MARKER} marker): it holds {name_list(entries)}; auxfab deletes nothing it did "
                                  f"not write, so choose another folder with -o")
        elif marker.get("kind") != "run":
            raise ExportError(f"output folder {shown!r} holds an auxfab {marker.get('kind')}, not a run output; "
                              f"choose another folder with -o")
        else:
            _, foreign = survey(out, marker, protected)
            clash = [f for f in foreign if _OUTPUT_NAME.fullmatch(f.rstrip("/"))]
            if clash:
                raise ExportError(f"output folder {shown!r} holds {name_list(clash)}, which auxfab would overwrite "
                                  f"but did not write (or which changed since); move it away or choose another "
                                  f"folder with -o")
        if not _can_write(out):
            raise ExportError(f"output folder {shown!r} is not writable; choose another with -o or fix its permissions")
    # fail before the long stages, not when the finished folder is moved into place
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ExportError(f"cannot create output folder {shown!r}: {str(parent)!r} is a file; "
                          f"give another path with -o")
    if not _can_write(parent):
        raise ExportError(f"cannot create output folder {shown!r}: {str(parent)!r} is not writable; "
                          f"choose another folder with -o")


def _can_write(folder: Path) -> bool:
    """Try it: permission bits say nothing for root, read-only mounts or ACLs."""
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".auxfab-probe-", dir=folder))
    except OSError:
        return False
    return True


#: The :class:`RunConfig` fields that :func:`prepare` reads, and so all that its result depends on (with
#: the input's content): a sweep's cache key (:mod:`auxfab.sweep.cache`).  Joint keys and sizes are not
#: among them: optimize, repair and the deploy check do not see the joint.
PREPARE_FIELDS = ("inputs", "pick", "grid", "frame", "rotation", "points", "prefer", "merge", "fit",
                  "repair_target_deg", "max_angle_deg")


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
    return _prepare(config, _Progress(config.progress))


def _prepare(config: RunConfig, progress: _Progress) -> Prepared:
    from . import inputs

    config = RunConfig(**{f: getattr(config, f) for f in PREPARE_FIELDS}, progress=config.progress)
    started = time.perf_counter()
    with progress.stage("load", "reading " + " ".join(config.inputs)):
        source = inputs.resolve(list(config.inputs), pick=config.pick)
    with progress.stage("optimize", "optimize"):
        tess = inputs.optimize(source, frame=config.frame, rotation=config.rotation, points=config.points,
                               prefer=config.prefer, merge=config.merge, fit=config.fit)
    report = OptimizeReport.from_dict(tess.metadata["report"])
    tess, deploy = _deploy_check(tess, config, progress)
    return Prepared(tess, report, deploy, dict(progress.timings), round(time.perf_counter() - started, 3))


def _deploy_check(tess, config: RunConfig, progress: _Progress) -> tuple[Any, DeploySummary]:
    """Repair the optimized patch when it collides before the target angle; the deploy summary."""
    from . import kinematics
    from .repair import repair

    rows, cols = config.grid
    # the patch is periodic: a 4 x 4 window holds every kind of tile pair, so it collides when the patch does
    wr, wc = min(rows, 4), min(cols, 4)
    target = min(config.repair_target_deg, config.max_angle_deg)
    with progress.stage("deploy", "deploy check"):
        free = kinematics.max_free_angle(tess, wr, wc, config.max_angle_deg)
    repair_report = None
    if free.angle_deg < target:
        with progress.stage("repair", f"repair (free up to {free.angle_deg:.2f} deg, target {target:g} deg)"):
            tess, repair_report = repair(tess, target, rows=wr, cols=wc)
        free = kinematics.max_free_angle(tess, wr, wc, config.max_angle_deg)
    summary = kinematics.deploy_summary(tess, rows, cols, config.max_angle_deg, free=free)
    return tess, DeploySummary.from_dict(summary, repair_report)


def _write_outputs(fab, folder: Path, config: RunConfig, progress: _Progress) -> dict[str, list[str]]:
    """Write every file of ``fab`` into ``folder``; the manifest's ``files``."""
    from .exporters import export, layout

    files: dict[str, list[str]] = {"stl": [], "3mf": [], "dxf": [], "svg": [], "png": []}

    def put(obj, rel: str, key: str, **kw) -> None:
        export(obj, folder / rel, **kw)
        files[key].append(rel)

    with progress.stage("export", f"writing {len(fab.parts)} part(s) and {len(fab.plates)} plate(s)"):
        for pf in part_files(fab.parts):  # one solid per variant; the manifest lists its parts
            put(fab.parts[pf.index], f"parts/{pf.name}", "stl")
        plates = plate_files(fab)  # identical plates are written once, "_x<n>" in the name
        # each layout once for all its files: the deployed one looks for overlapping footprints (0.08 s at 12 x 12)
        deployed, on_bed = layout(fab), {pl.stem: layout(fab, plate=pl.plates[0]) for pl in plates}
        for pl in plates:
            put(on_bed[pl.stem], f"{pl.stem}.stl", "stl")
        put(deployed, "assembly.3mf", "3mf")
        for pl in plates:
            put(on_bed[pl.stem], f"{pl.stem}.3mf", "3mf")
        kerf = _report(fab).kerf_mm
        # tile labels are engraved on the show face of a one-piece sheet only when asked for
        labels = (config.labels or ("off" if fab.kind == "bridge" else "engrave")) == "engrave"
        put(deployed, "layout.dxf", "dxf", kerf_mm=kerf, labels=labels)
        put(deployed, "layout.svg", "svg", kerf_mm=kerf, labels=labels)
        put(deployed, "deployed.png", "png")
        if fab.kind == "snap-ring":
            from .guide import assembly_guide

            guide = assembly_guide(fab)
            put(guide, "assembly.svg", "svg")
            put(guide, "assembly.png", "png")
        field = _report(fab).strain_field
        if field is not None:
            from .exporters.strain import write_strain

            write_strain(field, folder / "strain.png")
            files["png"].append("strain.png")
        for pl in plates:
            put(on_bed[pl.stem], f"{pl.stem}.png", "png")
    if config.step:
        files["step"] = []
        with progress.stage("step", "writing assembly.step (build123d)"):
            put(deployed, "assembly.step", "step")
    return files


def _install(tmp: Path, out: Path, protected: Sequence[str] = ()) -> None:
    """Move the finished folder ``tmp`` to ``out``; only auxfab's own files of an earlier run are replaced.

    A new ``out`` is ``tmp`` renamed (atomic).  Into an existing ``out`` (empty
    or marked as auxfab's) the files move one by one, under a lock on the
    parent folder and with the marker accepting old and new versions
    meanwhile; the old run's files that the new run did not write are
    removed; foreign files stay where they are.  ``-o .`` thus works from
    inside an earlier output folder.
    """
    from .io.ownership import MARKER, file_record, locked, signals_deferred, write_marker

    names = sorted(p.relative_to(tmp).as_posix() for p in tmp.rglob("*") if p.is_file())
    names = [n for n in names if n != MARKER]
    names.sort(key=lambda n: n == "manifest.json")  # the manifest last: it describes a complete folder
    records = {n: [file_record(tmp / n)] for n in names}
    with locked(out.parent), signals_deferred():
        if not out.exists():
            write_marker(tmp, "run", records)
            os.replace(tmp, out)
            return
        old, owned = _owned_files(out, protected)
        _replace_in_place(tmp, out, names, records, old, owned)
    shutil.rmtree(tmp, ignore_errors=True)


def _owned_files(out: Path, protected: Sequence[str]) -> tuple[dict[str, list], list[str]]:
    """The marker's records and auxfab's files of ``out``; an error when ``out`` is not auxfab's."""
    from .io.ownership import name_list, read_marker, survey

    if not out.is_dir():
        raise ExportError(f"output {str(out)!r} is a file; give a folder with -o")
    marker = read_marker(out)
    if marker is None or marker.get("kind") != "run":
        if os.listdir(out):  # it changed since the check before the pipeline
            raise ExportError(f"output folder {str(out)!r} is not empty and was not written by auxfab: it holds "
                              f"{name_list(sorted(os.listdir(out)))}; choose another folder with -o")
        marker = {"files": {}}
    owned, _ = survey(out, marker, protected)
    return {k: list(v) for k, v in marker["files"].items()}, owned


def _replace_in_place(tmp: Path, out: Path, names: list[str], records: dict[str, list], old: dict[str, list],
                      owned: list[str]) -> None:
    from .io.ownership import conflicts, file_record, name_list, write_marker

    bad = conflicts(out, names, owned)
    if bad:
        raise ExportError(f"output folder {str(out)!r} holds {name_list(bad)}, which auxfab would overwrite but did "
                          f"not write (or which changed since); move it away or choose another folder with -o")
    mine = {n: old[n] for n in owned}
    write_marker(out, "run", {**mine, **{n: [*mine.get(n, []), *r] for n, r in records.items()}})
    for n in names:
        (out / n).parent.mkdir(parents=True, exist_ok=True)
        os.replace(tmp / n, out / n)
    for n in sorted(set(owned) - set(names)):
        path = out / n
        with contextlib.suppress(OSError):
            if file_record(path) in mine[n]:  # still as auxfab wrote it
                path.unlink()
            with contextlib.suppress(OSError):
                for parent in path.relative_to(out).parents:
                    if str(parent) != ".":
                        (out / parent).rmdir()  # only when empty
    write_marker(out, "run", records)


def run(config: RunConfig, prepared: Prepared | None = None) -> RunResult:
    """Run the whole pipeline and write the output folder.

    Parameters
    ----------
    config : RunConfig
        Progress goes to stderr when ``config.progress``.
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
    given = Path(config.output) if config.output else default_output(config)
    out = Path(os.path.abspath(given))  # "-o ." has no name: its folder is named in its parent
    protected = _protected(config)
    _check_output(out, protected, shown=str(given))
    from .fabrication import fabricate
    from .joints import load_preset

    preset = load_preset(config.joint)  # a bad preset fails before any long stage
    if config.joint_overrides:
        preset = preset.replace(**dict(config.joint_overrides))
    if config.clean_stale:
        _clean_stale(out)
    progress = _Progress(config.progress)
    started = time.perf_counter()
    earlier = 0.0 if prepared is None else prepared.total_s  # stages run for this point before the call
    if prepared is None:
        prepared = _prepare(config, progress)
    tess, report, deploy = prepared.tessellation, prepared.optimize, prepared.deploy
    with progress.stage("fabricate", f"fabricate ({config.joint}, {config.grid[0]}x{config.grid[1]})"):
        fab = fabricate(tess, joint=preset, grid=config.grid, spec=config.spec, auxetic=True, jobs=config.jobs,
                        cell_search=config.cell_search)
    for warning in _report(fab).warnings:
        print(f"auxfab: warning: {warning}", file=sys.stderr, flush=True)

    tmp = _staging_folder(out)
    try:
        files = _write_outputs(fab, tmp, config, progress)
        cache = None if prepared.cache is None else {"status": prepared.cache, "key": str(prepared.key)}
        result = RunResult(given, config, report, deploy, tess, fab, files, {**prepared.timings, **progress.timings},
                           round(time.perf_counter() - started + earlier, 3), cache)
        text = json.dumps(result.to_dict(), indent=1, allow_nan=False) + "\n"
        (tmp / "manifest.json").write_text(text, encoding="utf-8")
        _install(tmp, out, protected)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return result


def _staging_folder(out: Path) -> Path:
    """A new marked temporary folder ``.<name>.tmp-XXXXXXXX`` beside ``out``."""
    from .io import ensure_dir
    from .io.atomic import default_mode
    from .io.ownership import mark_temporary

    ensure_dir(out.parent)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        os.chmod(tmp, default_mode(directory=True))  # mkdtemp's 0700 would make the output folder private
        mark_temporary(tmp)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return tmp


def _clean_stale(out: Path) -> None:
    """Remove auxfab's own temporaries older than a day beside ``out`` and inside it."""
    from .io.ownership import clean_stale

    for folder in (out.parent, out):
        if folder.is_dir():
            clean_stale(folder)


def write_coupon(coupon, output: str | os.PathLike | None = None) -> tuple[Path, list[str]]:
    """Write a test coupon (:mod:`auxfab.coupon`): ``coupon.stl``, ``.3mf``, ``.png`` and ``manifest.json``.

    The folder (default ``outputs/coupon-<joint>/``) follows the rules of
    :func:`run`: nothing is written unless every file is, and only auxfab's
    own files of an earlier run are replaced.

    Returns
    -------
    folder : Path
    files : list of str
        The written files, relative to the folder.
    """
    from .exporters import export

    given = Path(output) if output else Path("outputs") / f"coupon-{joint_label(coupon.joint)}"
    out = Path(os.path.abspath(given))
    _check_output(out, shown=str(given))
    tmp = _staging_folder(out)
    names = ["coupon.stl", "coupon.3mf", "coupon.png"]
    try:
        title = f"coupon: {len(coupon.pairs)} hinge pair(s), " + ", ".join(q.label for q in coupon.pairs)
        for name in names:
            export(coupon.fabrication, tmp / name, plate=0, **({"title": title} if name.endswith(".png") else {}))
        manifest = {"coupon": coupon.joint, "units": "mm", "pairs": [q.as_dict() for q in coupon.pairs],
                    "files": names, "versions": library_versions()}
        text = json.dumps(_json_safe(manifest), indent=1, allow_nan=False) + "\n"
        (tmp / "manifest.json").write_text(text, encoding="utf-8")
        _install(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return given, ["manifest.json", *names]


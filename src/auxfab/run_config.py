"""The options of one ``auxfab run``: :class:`RunConfig`, and where its files go by default."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .core.parallel import resolve_jobs
from .core.records import FabricationSpec, OptimizeOptions

__all__ = ["RunConfig", "DEFAULT_JOINT", "PREPARE_FIELDS", "default_output", "joint_label"]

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
        The fields of the run's :class:`~auxfab.core.records.FabricationSpec`
        (:attr:`spec`), validated there: cell size and unit thickness (mm),
        the assembly / fabrication angle per tile (None: the middle of the
        joint's range), the laser kerf (None: the preset's; 0: none) and the
        print bed.
    cell_search : bool
        Whether the run may build at another cell when ``cell_mm`` does not
        hold (:func:`auxfab.fab.fabrication.fabricate`); ``auxfab run`` passes
        False when ``--cell`` is given, so the cell asked for is built or
        refused with the cell that holds.
    step : bool
        Also write ``assembly.step``.
    output : str or None
        Output folder; None: ``outputs/<input>-<joint>/``.
    frame, rotation, points, prefer, merge, fit
        Passed to :func:`auxfab.design.optimization.optimize_stages`
        (``prefer="auxetic"``: the frame family whose lattice stays auxetic
        longest; ``fit="none"``: the paper's pipeline, no fit of a pair of
        figures to its inputs).
    repair_target_deg : float
        Free angle the deploy check asks :func:`auxfab.design.repair.repair`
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
        (:mod:`auxfab.core.parallel`); the files are the same for any number.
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
    def optimize_options(self) -> OptimizeOptions:
        """The optimize stage's options as an :class:`~auxfab.core.records.OptimizeOptions`."""
        return OptimizeOptions(self.frame, self.rotation, self.points, self.prefer, self.merge, self.fit)

    @property
    def spec(self) -> FabricationSpec:
        """The sizes as a :class:`~auxfab.core.records.FabricationSpec` (validated when built)."""
        w, h = self.bed_mm
        return FabricationSpec(self.cell_mm, self.height_mm, self.angle_deg, self.kerf_mm, (w, h), self.sheet_mm)

    def validate(self) -> None:
        """Raise an :class:`~auxfab.core.errors.AuxfabError` for a parameter out of range."""
        from .core.errors import InvalidTessellation

        if not 1 <= len(self.inputs) <= 2:
            raise InvalidTessellation(f"give one tessellation or one or two shapes, not {len(self.inputs)} inputs")
        r, c = self.grid
        if not (1 <= int(r) <= 200 and 1 <= int(c) <= 200):
            raise InvalidTessellation(f"grid {r}x{c} is out of range; rows and columns run from 1 to 200")
        if self.labels not in (None, "engrave", "off"):
            raise InvalidTessellation(f"labels {self.labels!r} is invalid; use engrave or off")
        from .design.fit import check_fit
        from .design.merge import check_merge

        check_merge(self.merge)  # refused here, before the input is read
        check_fit(self.fit)
        self.spec  # noqa: B018 - FabricationSpec validates its fields
        resolve_jobs(self.jobs)


#: The :class:`RunConfig` fields that :func:`auxfab.pipeline.prepare` reads, and so all that its result depends on (with
#: the input's content): a sweep's cache key (:mod:`auxfab.sweep.cache`).  Joint keys and sizes are not
#: among them: optimize, repair and the deploy check do not see the joint.
PREPARE_FIELDS = ("inputs", "pick", "grid", "frame", "rotation", "points", "prefer", "merge", "fit",
                  "repair_target_deg", "max_angle_deg")


def joint_label(joint: str) -> str:
    """A preset's name for output folders: the name, or the file stem of a ``.toml`` path."""
    return Path(joint).stem if joint.endswith(".toml") else joint


def default_output(config: RunConfig) -> Path:
    """``outputs/<input-label>-<joint>/`` (the joint's file stem for a path)."""
    from .io import input_label

    label = input_label(list(config.inputs)) if config.inputs else "input"
    return Path("outputs") / f"{label}-{joint_label(config.joint)}"

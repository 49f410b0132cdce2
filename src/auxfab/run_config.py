"""The options of one ``auxfab run``: :class:`RunConfig` (one record per concern), and where its files go by default."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .core.parallel import resolve_jobs
from .core.records import FabricationSpec, OptimizeOptions

__all__ = ["RunConfig", "InputOptions", "JointOptions", "FabricationOptions", "OutputOptions", "DeployOptions",
           "GROUPS", "FLAT", "FLAT_FIELDS", "DEFAULT_JOINT", "PREPARE_FIELDS", "default_output", "joint_label"]

#: Default joint preset of ``auxfab run``.
DEFAULT_JOINT = "snap-ring"


@dataclass(frozen=True)
class InputOptions:
    """What a run reads.

    Attributes
    ----------
    inputs : tuple of str
        One tessellation (or ``example:``), or one or two shapes/silhouettes.
    pick : tuple of int or None
        The figures of one SVG input to use (numbered from 1 in document
        order; ``--pick``), for a drawing of more than two.
    """

    inputs: tuple[str, ...] = ("example:",)
    pick: tuple[int, ...] | None = None


@dataclass(frozen=True)
class JointOptions:
    """The joint a run builds.

    Attributes
    ----------
    preset : str
        Preset name (``snap-ring``, ``bridge-pla``, ``bridge-leather``) or a
        path to a preset TOML file (flat name ``joint``).
    overrides : mapping
        Preset keys to change (validated like the preset's own values), as a
        sweep does (flat name ``joint_overrides``).
    """

    preset: str = DEFAULT_JOINT
    overrides: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class FabricationOptions:
    """The patch, its sizes and the files besides the parts.

    Attributes
    ----------
    grid : (int, int)
        Patch rows and columns.
    cell_mm, height_mm, angle_deg, kerf_mm, bed_mm, sheet_mm
        The fields of the run's :class:`~auxfab.core.records.FabricationSpec`
        (:attr:`spec`), validated there: cell size and unit thickness (mm),
        the assembly / fabrication angle per tile (None: the middle of the
        joint's range), the laser kerf (None: the preset's; 0: none), the
        print bed and the laser bed.
    cell_search : bool
        Whether the run may build at another cell when ``cell_mm`` does not
        hold (:func:`auxfab.fab.fabrication.fabricate`); ``auxfab run`` passes
        False when ``--cell`` is given, so the cell asked for is built or
        refused with the cell that holds.
    labels : {"engrave", "off"} or None
        The part labels of the drawings (None: the joint's default).
    step : bool
        Also write ``assembly.step``.
    """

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

    @property
    def spec(self) -> FabricationSpec:
        """The sizes as a :class:`~auxfab.core.records.FabricationSpec` (validated when built)."""
        w, h = self.bed_mm
        return FabricationSpec(self.cell_mm, self.height_mm, self.angle_deg, self.kerf_mm, (w, h), self.sheet_mm)


@dataclass(frozen=True)
class OutputOptions:
    """Where a run writes and how it reports.

    Attributes
    ----------
    folder : str or None
        Output folder; None: ``outputs/<input>-<joint>/`` (flat name ``output``).
    progress : bool
        Report the stages on stderr.
    clean_stale : bool
        Remove auxfab's own temporaries older than a day beside and inside
        the output folder first (a sweep does it once for all its points).
    jobs : int or "auto"
        Processes that build the distinct snap-ring parts
        (:mod:`auxfab.core.parallel`); the files are the same for any number.
        ``auxfab run`` passes ``"auto"``; a sweep's points build with one.
    """

    folder: str | None = None
    progress: bool = True
    clean_stale: bool = True
    jobs: int | str = 1


@dataclass(frozen=True)
class DeployOptions:
    """The deploy check of a run.

    Attributes
    ----------
    repair_target_deg : float
        Free angle the deploy check asks :func:`auxfab.design.repair.repair`
        for when the optimized patch collides earlier.
    max_angle_deg : float
        End of the range the deploy summary examines.
    """

    repair_target_deg: float = 30.0
    max_angle_deg: float = 45.0


#: The groups of :class:`RunConfig`, and the record of each.
GROUPS: dict[str, type] = {"input": InputOptions, "optimize": OptimizeOptions, "joint": JointOptions,
                           "fabrication": FabricationOptions, "output": OutputOptions, "deploy": DeployOptions}

#: The flat options of a run (``auxfab run``'s, a sweep's ``options``, the server's run form), in order,
#: each with its group and its field there (:meth:`RunConfig.of`, :meth:`RunConfig.flat`).
FLAT: dict[str, tuple[str, str]] = {
    "inputs": ("input", "inputs"), "pick": ("input", "pick"),
    "joint": ("joint", "preset"),
    **{name: ("fabrication", name) for name in ("grid", "cell_mm", "cell_search", "height_mm", "angle_deg",
                                                "kerf_mm", "bed_mm", "sheet_mm", "labels", "step")},
    "output": ("output", "folder"),
    # the optimize options a run takes (s2_anchor_shift and target_angle are the optimizer's own)
    **{name: ("optimize", name) for name in ("frame", "rotation", "points", "prefer", "merge", "fit",
                                              "min_anchor_angle", "min_hinge_radius", "fit_keep_range")},
    "repair_target_deg": ("deploy", "repair_target_deg"), "max_angle_deg": ("deploy", "max_angle_deg"),
    "progress": ("output", "progress"),
    "joint_overrides": ("joint", "overrides"),
    "clean_stale": ("output", "clean_stale"), "jobs": ("output", "jobs"),
}

#: The names of :data:`FLAT`.
FLAT_FIELDS = tuple(FLAT)


@dataclass(frozen=True)
class RunConfig:
    """Parameters of one ``auxfab run``, as one record per concern.

    Build it from the flat options with :meth:`of` (``RunConfig.of(inputs=..., joint=..., grid=...,
    progress=False)``, what the CLI, a sweep's points and the server do), or from the records.

    >>> config = RunConfig.of(joint="bridge-pla", grid=(2, 3), points=80, progress=False)
    >>> config.joint.preset, config.fabrication.grid, config.optimize.points, config.output.progress
    ('bridge-pla', (2, 3), 80, False)
    >>> config.flat()["grid"], RunConfig.of(**config.flat()) == config
    ((2, 3), True)

    Attributes
    ----------
    input : InputOptions
        The inputs and ``pick``.
    optimize : OptimizeOptions
        Passed to :func:`auxfab.design.optimization.optimize_stages`: frame,
        rotation, points, prefer (``"auxetic"``: the frame family whose lattice
        stays auxetic longest), merge, fit (``"none"``: the paper's pipeline,
        no fit of a pair of figures to its inputs).
    joint : JointOptions
        The preset and the keys changed.
    fabrication : FabricationOptions
        The grid, the sizes (:attr:`spec`), the cell search, labels and STEP.
    output : OutputOptions
        The folder, progress, the stale-file cleanup, the processes.
    deploy : DeployOptions
        The repair target and the range the deploy summary examines.
    """

    input: InputOptions = field(default_factory=InputOptions)
    optimize: OptimizeOptions = field(default_factory=OptimizeOptions)
    joint: JointOptions = field(default_factory=JointOptions)
    fabrication: FabricationOptions = field(default_factory=FabricationOptions)
    output: OutputOptions = field(default_factory=OutputOptions)
    deploy: DeployOptions = field(default_factory=DeployOptions)

    @classmethod
    def of(cls, **flat: Any) -> RunConfig:
        """The config of the flat options (the names of :data:`FLAT_FIELDS`; the others at their defaults).

        Raises
        ------
        TypeError
            A name that is not a run option, as a class would for an unknown keyword.
        """
        unknown = sorted(set(flat) - set(FLAT))
        if unknown:
            raise TypeError(f"RunConfig.of() got unexpected keyword argument(s) {', '.join(map(repr, unknown))}")
        groups: dict[str, dict[str, Any]] = {name: {} for name in GROUPS}
        for name, value in flat.items():
            group, key = FLAT[name]
            groups[group][key] = value
        return cls(**{name: GROUPS[name](**values) for name, values in groups.items()})

    def flat(self) -> dict[str, Any]:
        """The flat options (:data:`FLAT_FIELDS`, in order): ``RunConfig.of(**config.flat()) == config``."""
        return {name: getattr(getattr(self, group), key) for name, (group, key) in FLAT.items()}

    @property
    def spec(self) -> FabricationSpec:
        """The sizes as a :class:`~auxfab.core.records.FabricationSpec` (validated when built)."""
        return self.fabrication.spec

    def validate(self) -> None:
        """Raise an :class:`~auxfab.core.errors.AuxfabError` for a parameter out of range."""
        from .core.errors import InvalidTessellation

        inputs = self.input.inputs
        if not 1 <= len(inputs) <= 2:
            raise InvalidTessellation(f"give one tessellation or one or two shapes, not {len(inputs)} inputs")
        r, c = self.fabrication.grid
        if not (1 <= int(r) <= 200 and 1 <= int(c) <= 200):
            raise InvalidTessellation(f"grid {r}x{c} is out of range; rows and columns run from 1 to 200")
        if self.fabrication.labels not in (None, "engrave", "off"):
            raise InvalidTessellation(f"labels {self.fabrication.labels!r} is invalid; use engrave or off")
        from .design.fit import check_fit
        from .design.merge import check_merge

        check_merge(self.optimize.merge)  # refused here, before the input is read
        check_fit(self.optimize.fit)
        self.spec  # noqa: B018 - FabricationSpec validates its fields
        resolve_jobs(self.output.jobs)


#: The flat :class:`RunConfig` options that :func:`auxfab.pipeline.prepare` reads, and so all that its result depends
#: on (with the input's content): a sweep's cache key (:mod:`auxfab.sweep.cache`).  Joint keys and sizes are not
#: among them: optimize, repair and the deploy check do not see the joint.
PREPARE_FIELDS = ("inputs", "pick", "grid", "frame", "rotation", "points", "prefer", "merge", "fit",
                  "min_anchor_angle", "min_hinge_radius", "fit_keep_range", "repair_target_deg", "max_angle_deg")


def joint_label(joint: str) -> str:
    """A preset's name for output folders: the name, or the file stem of a ``.toml`` path."""
    return Path(joint).stem if joint.endswith(".toml") else joint


def default_output(config: RunConfig) -> Path:
    """``outputs/<input-label>-<joint>/`` (the joint's file stem for a path)."""
    from .io import input_label

    inputs = config.input.inputs
    label = input_label(list(inputs)) if inputs else "input"
    return Path("outputs") / f"{label}-{joint_label(config.joint.preset)}"

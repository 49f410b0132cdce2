"""What the editor's endpoints compute: JSON documents in, JSON documents out.

Every function here is pure: it takes a parsed request document (plain
JSON values) or a :class:`~auxfab.core.model.Tessellation` and returns plain JSON
values, so the endpoints in :mod:`.app` stay thin and the tests can call
these directly.  A tessellation travels as the ``auxfab.tessellation/1``
document of :mod:`auxfab.io.jsonfmt`, read back with its validation (and
the caps of :mod:`.limits`) on every request: the server keeps no state
between edits.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..core.errors import AuxfabError, InputFormatError
from ..core.model import Tessellation
from . import limits

__all__ = ["RequestError", "read_tessellation", "read_grid", "view", "metric_view", "auxetic_range",
           "deploy_view", "pose_view", "stages_view", "run_options", "preset_forms"]


class RequestError(AuxfabError, ValueError):
    """A request the editor cannot take: malformed, too large, or a value out of range."""


def read_tessellation(doc: Any, source: str = "request") -> Tessellation:
    """The tessellation of a request document, validated, with at most :data:`limits.MAX_POINTS` per shape.

    Raises
    ------
    InputFormatError, InvalidShape, InvalidTessellation, RequestError
        Not an ``auxfab.tessellation/1`` document of two shapes, or too many points.
    """
    from ..io import jsonfmt

    _check_types(doc, source)
    if isinstance(doc, dict) and isinstance(doc.get("shapes"), list):
        for s in doc["shapes"]:
            n = len(s.get("points", ())) if isinstance(s, dict) and isinstance(s.get("points"), list) else 0
            if n > limits.MAX_POINTS:
                raise RequestError(f"{source}: a shape has {n} points; the editor takes at most "
                                   f"{limits.MAX_POINTS} per shape")
    obj = jsonfmt.from_document(doc, source)
    if not isinstance(obj, Tessellation):
        raise InputFormatError(f"{source}: one shape; the editor needs a tessellation (S1 and S2)")
    return obj


#: The optional fields of a tessellation document, and the JSON types each may have.
_FIELD_TYPES: dict[str, tuple[type, ...]] = {"report": (dict,), "units": (str,), "rotation": (str,),
                                             "frame": (dict,), "name": (str,)}


def _check_types(doc: Any, source: str) -> None:
    """Refuse a document whose optional fields have the wrong JSON type (the reader assumes them)."""
    if not isinstance(doc, dict):
        raise RequestError(f"{source}: the tessellation must be a JSON object (an auxfab.tessellation/1 document)")
    for key, types in _FIELD_TYPES.items():
        value = doc.get(key)
        if value is not None and not isinstance(value, types):
            raise RequestError(f"{source}: {key!r} must be {' or '.join(_JSON_NAMES[t] for t in types)}, "
                               f"not {_JSON_NAMES.get(type(value), type(value).__name__)}")
    shapes = doc.get("shapes")
    for k, s in enumerate(shapes if isinstance(shapes, list) else []):
        if not isinstance(s, dict):
            raise RequestError(f"{source}: shape {k + 1} must be an object with points and anchors")
        for key in ("metadata", "report"):
            if s.get(key) is not None and not isinstance(s[key], dict):
                raise RequestError(f"{source}: shape {k + 1}'s {key!r} must be an object")


_JSON_NAMES = {dict: "an object", list: "an array", str: "a string", int: "a number", float: "a number",
               bool: "true or false"}


def read_grid(value: Any, default: tuple[int, int] = (4, 4)) -> tuple[int, int]:
    """A patch size ``[rows, cols]`` of at most :data:`limits.MAX_GRID` each."""
    if value is None:
        return default
    if not (isinstance(value, list) and len(value) == 2 and all(type(v) is int for v in value)):
        raise RequestError(f"grid {value!r} must be [rows, cols], two integers")
    r, c = value
    if not (1 <= r <= limits.MAX_GRID and 1 <= c <= limits.MAX_GRID):
        raise RequestError(f"grid {r}x{c} is out of range; the editor shows 1 to {limits.MAX_GRID} rows and columns")
    return r, c


def metric_view(tess: Tessellation) -> dict[str, Any]:
    """FDD, CDD per edge and DepDis of both shapes, and the frame templates to draw.

    Returns
    -------
    dict
        ``depdis``, ``rotation`` and ``shapes``: per shape ``name``,
        ``frame`` (the family), ``fdd`` (of that family), ``cdd``,
        ``cdd_edges`` (4 values), ``depdis``, ``anchor_points`` (4 x 2) and
        ``template`` (4 x 2: the family's nearest frame).
    """
    from ..design.metric import evaluate, nearest_frame

    m = evaluate(tess)
    shapes = []
    for shape, sm in zip((tess.t1, tess.t2), m.shapes):
        corners = shape.anchor_points
        shapes.append({"name": sm.name, "frame": sm.frame, "fdd": sm.fdd_frame, "cdd": sm.cdd,
                       "cdd_edges": list(sm.cdd_edges), "depdis": sm.depdis, "anchor_points": corners.tolist(),
                       "template": nearest_frame(corners, sm.frame).tolist()})
    return {"depdis": m.depdis, "rotation": m.rotation, "shapes": shapes}


def view(tess: Tessellation) -> dict[str, Any]:
    """The editor's document of a tessellation: ``tessellation`` (the JSON document) and ``metric``."""
    from ..io import jsonfmt

    return {"tessellation": jsonfmt.to_document(tess), "metric": metric_view(tess)}


def auxetic_range(tess: Tessellation, free_angle_deg: float) -> list[float] | None:
    """The per-tile angles ``[lo, hi]`` (degrees) within the free range where the patch is auxetic.

    Auxetic as :func:`auxfab.mechanism.kinematics.auxetic_range` defines it (the
    lattice widens in every direction), clipped to ``[0, free_angle_deg]``;
    None when no angle of the free range is.

    >>> from auxfab.core.examples import example
    >>> from auxfab.design.optimization import optimize
    >>> auxetic_range(optimize(example()), 10.0)
    [0.0, 10.0]
    """
    from ..mechanism.kinematics import auxetic_range as lattice_range

    rng = lattice_range(tess, max(float(free_angle_deg), 1e-6))
    hi = min(rng.end_deg, float(free_angle_deg))
    if rng.empty or hi <= rng.start_deg:
        return None
    return [round(float(rng.start_deg), 4), round(float(hi), 4)]


def deploy_view(tess: Tessellation, grid: tuple[int, int] = (4, 4), max_angle_deg: float = 45.0) -> dict[str, Any]:
    """The deployment panel: the free range, the limiting collision, the auxetic range, Poisson's ratio.

    Returns
    -------
    dict
        :func:`auxfab.mechanism.kinematics.deploy_summary`'s document plus
        ``free_range_deg`` ``[0, max free angle]``, ``auxetic_range_deg``
        (:func:`auxetic_range`) and, when a collision limits the motion,
        ``limit["tiles"]``: the two tiles' indices in the patch (row-major).

    Raises
    ------
    NotDeployable
        T1/T2 are not an exact dual pair (optimize first).
    """
    from ..mechanism.kinematics import deploy_summary, max_free_angle, require_exact_dual

    require_exact_dual(tess)
    rows, cols = grid
    free = max_free_angle(tess, rows, cols, max_angle_deg)
    doc = deploy_summary(tess, rows, cols, max_angle_deg, free=free)
    doc["free_range_deg"] = [0.0, doc["max_free_angle_deg"]]
    doc["auxetic_range_deg"] = auxetic_range(tess, doc["max_free_angle_deg"])
    doc["max_angle_deg"] = max_angle_deg
    if doc["limit"] is not None:
        doc["limit"]["tiles"] = [r * cols + c for r, c in doc["limit"]["cells"]]
    return doc


def pose_view(tess: Tessellation, grid: tuple[int, int], angle_deg: float) -> dict[str, Any]:
    """The patch deployed at ``angle_deg`` per tile: ``polygons`` (one ``(K, 2)`` list per tile) and ``kinds``."""
    from ..mechanism.kinematics import deployed_patch, require_exact_dual

    number = isinstance(angle_deg, (int, float)) and not isinstance(angle_deg, bool)
    if not (number and math.isfinite(angle_deg) and 0.0 <= angle_deg <= 180.0):
        raise RequestError(f"angle {angle_deg!r} is out of range; give a per-tile angle from 0 to 180 degrees")
    require_exact_dual(tess)
    patch = deployed_patch(tess, grid[0], grid[1], math.radians(angle_deg))
    return {"angle_deg": float(angle_deg), "grid": list(grid),
            "polygons": [np.round(p, 4).tolist() for p in patch.polygons],
            "kinds": [int(p.kind) for p in patch.placements]}


def stages_view(result: Any) -> list[dict[str, Any]]:
    """The stages of an :class:`~auxfab.design.optimization.OptimizationResult`, as ``auxfab optimize --plot``
    draws them.

    Returns
    -------
    list of dict
        ``title``, ``shapes`` (lists of ``(N, 2)`` points) and ``frames``
        (lists of 4 corners) per panel: the input, after ARAP and boundary
        recovery, the merge, the final T1/T2.
    """
    from ..core.tiling import t2_contour

    corners = np.asarray(result.corners)
    tess = result.tessellation
    merged_t2 = t2_contour(result.merged, result.merged_anchors, corners)
    panels = [
        ("input (S2 aligned)", [result.s1.points, result.s2.points], [result.s1.anchor_points,
                                                                       result.s2.anchor_points]),
        ("after ARAP + recovery", list(result.deformed), [corners, corners]),
        (f"merged (lambda = {result.report.lam:.2f})", [result.merged, merged_t2], [corners]),
        ("final T1 / T2", [tess.t1.points, tess.t2.points], [corners]),
    ]
    return [{"title": t, "shapes": [np.round(np.asarray(s), 4).tolist() for s in shapes],
             "frames": [np.asarray(f).tolist() for f in frames]} for t, shapes, frames in panels]


#: The run options the page's form has, with the flag of ``auxfab run`` each is parsed as.
RUN_FLAGS = {"grid": "--grid", "cell": "--cell", "height": "--height", "angle": "--angle", "kerf": "--kerf"}


def run_options(form: Mapping[str, Any]) -> dict[str, Any]:
    """Validate the page's run form exactly as the CLI does, with the CLI's error text.

    The options go through ``auxfab run``'s own argument parser (``--joint``,
    ``--grid``, ``--cell``, ``--height``, ``--angle``, ``--kerf``), the preset
    through :func:`auxfab.fab.joints.load_preset`, each preset key through
    ``auxfab sweep``'s ``--vary KEY=VALUE`` parser and
    :meth:`JointPreset.replace`, and the sizes through
    :meth:`auxfab.pipeline.RunConfig.validate`.  Only the shipped presets
    may be named: the server never takes a file path from the client.

    Parameters
    ----------
    form : mapping
        ``joint`` (a preset name), the keys of :data:`RUN_FLAGS` (strings;
        empty or missing for the default) and ``keys`` (preset key -> string).

    Returns
    -------
    dict
        The keyword arguments of :meth:`~auxfab.pipeline.RunConfig.of` (without
        ``inputs`` and ``output``).

    Raises
    ------
    AuxfabError
        The first invalid value; its text is what the CLI prints after ``auxfab: error:``.
    """
    from ..cli import build_parser
    from ..fab.joints import load_preset, preset_names
    from ..pipeline import RunConfig
    from ..sweep.grid import parse_vary

    if not isinstance(form, Mapping):
        raise RequestError("the run form must be an object of its fields")
    joint = str(form.get("joint") or "snap-ring")
    if joint not in preset_names():
        raise RequestError(f"joint {joint!r} is not a preset; use one of {', '.join(preset_names())}")
    argv = ["run", "--joint", joint]
    for key, flag in RUN_FLAGS.items():
        text = form.get(key)
        if text is not None and str(text).strip() != "":
            argv += [flag, str(text).strip()]
    args = build_parser().parse_args(argv)
    keys = form.get("keys") or {}
    if not isinstance(keys, Mapping):
        raise RequestError("keys must map preset keys to values")
    overrides: dict[str, Any] = {}
    for key, text in keys.items():
        if str(text).strip() == "":
            continue
        name, values = parse_vary(f"{key}={text}")
        if len(values) != 1:
            raise RequestError(f"{key}={text}: give one value")
        overrides[name] = values[0]
    preset = load_preset(joint)
    if overrides:
        preset.replace(**overrides)  # the preset's own validation and message
    given = {"cell_mm": args.cell, "height_mm": args.height}
    options = {"joint": joint, "grid": tuple(args.grid), "angle_deg": args.angle, "kerf_mm": args.kerf,
               "joint_overrides": overrides, **{k: v for k, v in given.items() if v is not None},
               "cell_search": args.cell is None}  # a cell the designer set is built as set, as auxfab run does
    rows, cols = options["grid"]
    if not (rows <= limits.MAX_GRID and cols <= limits.MAX_GRID):
        raise RequestError(f"grid {rows}x{cols} is too large for a run from the editor; it runs at most "
                           f"{limits.MAX_GRID}x{limits.MAX_GRID} (use auxfab run for more)")
    RunConfig.of(**options).validate()
    return options


def preset_forms(names: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """The shipped presets with their keys (value, description, kind) for the page's joint form."""
    from ..fab.joints import SCHEMAS, load_preset, preset_names

    out = []
    for name in names or preset_names():
        p = load_preset(name)
        schema = SCHEMAS[p.kind]
        out.append({"name": name, "kind": p.kind,
                    "keys": [{"key": k, "value": _plain(p[k]), "doc": schema[k].doc, "kind": schema[k].kind}
                             for k in p.params if k in schema]})
    return out


def _plain(value: Any) -> Any:
    return value if isinstance(value, (str, int, float, bool)) or value is None else str(value)

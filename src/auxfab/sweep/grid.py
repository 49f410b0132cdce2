"""The sweep's grid: ``--vary`` parsing, the cartesian grid and its caps, the points, value checks.

>>> grid([("clearance_mm", [0.3, 0.4]), ("ring_height_mm", [2.5])])
[{'clearance_mm': 0.3, 'ring_height_mm': 2.5}, {'clearance_mm': 0.4, 'ring_height_mm': 2.5}]
"""

from __future__ import annotations

import hashlib
import itertools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..core.errors import AuxfabError, SweepError

__all__ = ["RUN_KEYS", "MAX_POINTS", "MAX_VALUES", "MAX_TOTAL", "SweepPoint", "parse_vary", "grid", "point_id",
           "check_keys", "check_values"]

#: Keys that are options of ``auxfab run`` rather than joint preset keys.
RUN_KEYS = ("cell_mm", "height_mm", "angle_deg", "kerf_mm")


#: Above this many points a sweep needs ``yes=True`` (``--yes``).
MAX_POINTS = 10_000


#: Hard cap on the values of one ``--vary`` range (``--yes`` does not lift it).
MAX_VALUES = 10 * MAX_POINTS


#: Hard cap on the points of a whole sweep, counted before the grid is built (``--yes`` does not lift it).
MAX_TOTAL = 10 * MAX_POINTS


def _number(text: str, vary: str) -> int | float | str:
    t = text.strip()
    if re.fullmatch(r"[+-]?\d+", t):
        return int(t)
    try:
        f = float(t)
    except ValueError:
        return t
    if not math.isfinite(f):
        raise SweepError(f"--vary {vary!r}: value {text!r} is not finite")
    return f


def parse_vary(text: str) -> tuple[str, list]:
    """Parse ``KEY=V1,V2,...`` or ``KEY=START:STOP:STEP`` (STOP included when on the grid).

    >>> parse_vary("clearance_mm=0.2:0.4:0.1")
    ('clearance_mm', [0.2, 0.3, 0.4])
    >>> parse_vary("ring_height_mm=2.5,3")
    ('ring_height_mm', [2.5, 3])
    """
    if "=" not in text:
        raise SweepError(f"--vary {text!r}: expected KEY=V1,V2,... or KEY=START:STOP:STEP")
    key, _, spec = text.partition("=")
    key = key.strip()
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", key):
        raise SweepError(f"--vary {text!r}: {key!r} is not a parameter name")
    spec = spec.strip()
    if not spec:
        raise SweepError(f"--vary {text!r}: no values given")
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise SweepError(f"--vary {text!r}: a range is START:STOP:STEP")
        try:
            start, stop, step = (float(p) for p in parts)
        except ValueError:
            raise SweepError(f"--vary {text!r}: START, STOP and STEP must be numbers") from None
        if not all(math.isfinite(x) for x in (start, stop, step)):
            raise SweepError(f"--vary {text!r}: START, STOP and STEP must be finite")
        if step == 0 or (stop - start) / step < -1e-9:
            raise SweepError(f"--vary {text!r}: the range is empty; STEP must go from START toward STOP")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        if count > MAX_VALUES:
            raise SweepError(f"--vary {text!r}: {count} values is too many; one key takes at most {MAX_VALUES} "
                             f"values, even with --yes: use a larger STEP or a narrower START:STOP")
        decimals = max(_decimals(p) for p in parts)
        steps = [round(start + i * step, decimals + 2) for i in range(count)]
        if all(float(v).is_integer() for v in steps) and all(_decimals(p) == 0 for p in parts):
            return key, [int(v) for v in steps]
        return key, steps
    values = [_number(v, text) for v in spec.split(",")]
    if any(v == "" for v in values):
        raise SweepError(f"--vary {text!r}: an empty value in the list")
    return key, values


def _decimals(text: str) -> int:
    t = text.strip().lower()
    if "e" in t:
        return 12
    return len(t.split(".", 1)[1]) if "." in t else 0


def grid(varies: Sequence[tuple[str, list]], yes: bool = False) -> list[dict[str, Any]]:
    """The cartesian grid of parameter values, in order (the last key varies fastest)."""
    if not varies:
        raise SweepError("nothing to sweep; give at least one --vary KEY=VALUES")
    keys = [k for k, _ in varies]
    dup = {k for k in keys if keys.count(k) > 1}
    if dup:
        raise SweepError(f"--vary names {', '.join(sorted(dup))} more than once")
    total = math.prod(len(v) for _, v in varies)
    if total == 0:
        raise SweepError("the sweep grid is empty")
    if total > MAX_TOTAL:
        raise SweepError(f"the sweep has {total} points; a sweep takes at most {MAX_TOTAL} points in all, even "
                         f"with --yes: narrow the ranges or split the sweep over several folders")
    if total > MAX_POINTS and not yes:
        raise SweepError(f"the sweep has {total} points (over {MAX_POINTS}); narrow the ranges or pass --yes")
    return [dict(zip(keys, combo)) for combo in itertools.product(*(v for _, v in varies))]


def point_id(params: Mapping[str, Any]) -> str:
    """A stable, readable folder name for a point, e.g. ``clearance_mm=0.3,ring_height_mm=2.5``."""
    text = ",".join(f"{k}={params[k]!r}" if isinstance(params[k], str) else f"{k}={params[k]}" for k in params)
    safe = re.sub(r"[^A-Za-z0-9_.=,+-]", "_", text)
    if len(safe) > 120:
        safe = safe[:100] + "-" + hashlib.sha1(text.encode()).hexdigest()[:10]
    return safe


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep: everything a worker needs (picklable).

    ``config`` is the sweep's identity (:func:`auxfab.sweep.sweep_identity`): a point is
    done only when its ``row.json`` has the same ``point`` and ``config``.
    ``input_sha`` is the input's geometry hash (:func:`~auxfab.sweep.cache.input_hash`,
    empty: the point reads the input to get it) and ``cache`` whether the
    point goes through the sweep's stage cache (:mod:`auxfab.sweep.cache`).
    """

    index: int
    params: Mapping[str, Any]
    inputs: tuple[str, ...]
    joint: str
    grid: tuple[int, int]
    options: Mapping[str, Any] = field(default_factory=dict)
    out_dir: str = ""
    config: str = ""
    input_sha: str = ""
    cache: bool = True

    @property
    def id(self) -> str:
        return point_id(self.params)


def check_keys(preset: Any, joint: str, keys: Sequence[str]) -> None:
    """Reject a varied key that is neither a run option nor a key of ``preset`` (loaded from ``joint``)."""
    known = set(preset.params) | set(RUN_KEYS)
    bad = [k for k in keys if k not in known]
    if bad:
        raise SweepError(f"unknown sweep key(s) {', '.join(bad)} for joint {joint!r}; "
                         f"use a preset key ({', '.join(sorted(preset.params))}) or one of {', '.join(RUN_KEYS)}")


def check_values(joint: str, varies: Sequence[tuple[str, list]], inputs: tuple[str, ...],
                  grid_size: tuple[int, int], options: Mapping[str, Any], preset: Any = None) -> None:
    """Refuse a varied value that no point could run with, before any point runs.

    A value of a preset key is refused when no combination of the varied
    preset keys that contains it makes a valid preset
    (:meth:`JointPreset.replace`): a typo or an out-of-range number.  A
    combination that is invalid only together (``clearance_mm`` above a
    varied ``lip_mm``) fails as its own point and the sweep goes on.  Every
    value of a run key must pass :meth:`RunConfig.validate`.  What needs both
    (a ring taller than half of a varied ``height_mm``) is only known when
    fabricating: such a point fails on its own too.  ``preset`` is ``joint``
    already loaded (default: load it).
    """
    from ..fab.joints import load_preset
    from ..pipeline import RunConfig

    if preset is None:
        preset = load_preset(joint)
    joint_varies = [(k, v) for k, v in varies if k not in RUN_KEYS]
    names = [k for k, _ in joint_varies]
    usable: set[tuple[str, int]] = set()
    first_error: dict[tuple[str, int], str] = {}
    for idx in itertools.product(*(range(len(v)) for _, v in joint_varies)):
        combo = {k: joint_varies[j][1][i] for j, (k, i) in enumerate(zip(names, idx))}
        try:
            preset.replace(**combo)
        except AuxfabError as exc:
            for k, i in zip(names, idx):
                first_error.setdefault((k, i), str(exc))
            continue
        usable.update(zip(names, idx))
    for key, values in joint_varies:
        for i, v in enumerate(values):
            if (key, i) not in usable:
                raise SweepError(f"--vary {key}={v}: {first_error[(key, i)]}; no point can run with it, "
                                 f"change the --vary values")
    for key, values in varies:
        if key not in RUN_KEYS:
            continue
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise SweepError(f"--vary {key}: {v!r} is not a number")
            try:
                RunConfig.of(inputs=inputs, joint=joint, grid=grid_size, **{**dict(options), key: v}).validate()
            except AuxfabError as exc:
                raise SweepError(f"--vary {exc}") from None

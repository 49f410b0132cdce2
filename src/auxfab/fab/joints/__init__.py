"""Joint presets: TOML files in the top-level ``joints/`` folder, validated.

A preset names a joint ``kind`` (a :mod:`.registry` entry, which holds the
kind's schema; ``"snap-ring"`` and ``"bridge"`` ship) and its parameters.
:func:`load_preset` takes a preset name (``"snap-ring"``, ``"bridge-pla"``,
``"bridge-leather"``) or a path to a ``.toml`` file and returns a frozen
:class:`JointPreset`; an unknown key, a wrong type or a value out of range
raises :class:`~auxfab.core.errors.JointError` with the key, the value and the
allowed range.

Where presets are found
-----------------------
1. An existing file path (or a name ending in ``.toml``) is read directly.
2. Otherwise ``<name>.toml`` is looked up in the repository's top-level
   ``joints/`` folder, found relative to this package in a source checkout or
   an editable install (``src/auxfab/fab/joints/presets`` -> ``../../../../joints``).
3. Failing that, in ``auxfab/fab/joints/presets/``: a symlink to the top-level
   folder that setuptools copies into wheels as package data, so a
   non-editable install ships the same files.

Keys whose value may be ``"auto"`` (bridge width, length, thickness) or
``"mid"`` (fabrication angle) are resolved by the fabrication stage.

>>> p = load_preset("snap-ring")
>>> p.kind, p["clearance_mm"]
('snap-ring', 0.3)
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from ...core.errors import JointError
from . import registry as _kinds

__all__ = ["JointPreset", "Key", "SCHEMAS", "load_preset", "preset_names", "preset_dirs"]

_HERE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Key:
    """One preset key: default, type and allowed range (``lo``/``hi`` inclusive unless open)."""

    default: Any
    doc: str
    kind: str = "float"  # float | int | str | choice | auto-float | angle
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple[str, ...] = ()


class _Schemas(Mapping[str, Mapping[str, Key]]):
    """The schema of every joint kind, by kind name: a view of :mod:`.registry` (each kind holds its own)."""

    def __getitem__(self, kind: str) -> Mapping[str, Key]:
        if kind not in _kinds.names():
            raise KeyError(kind)
        return _kinds.get(kind).schema

    def __iter__(self) -> Iterator[str]:
        return iter(_kinds.names())

    def __len__(self) -> int:
        return len(_kinds.names())


#: Schema of every joint kind.
SCHEMAS: Mapping[str, Mapping[str, Key]] = _Schemas()


@dataclass(frozen=True, eq=False)
class JointPreset:
    """A validated joint preset.

    Attributes
    ----------
    name : str
        Preset name (file stem).
    kind : str
        The joint kind's name (:func:`.registry.names`; ``"snap-ring"`` and ``"bridge"`` ship).
    params : mapping
        Every key of the kind's schema, defaults filled in.
    source : str
        Where it was read from (path), or ``"<defaults>"``.
    """

    name: str
    kind: str
    params: Mapping[str, Any]
    source: str = "<defaults>"

    def __post_init__(self) -> None:
        object.__setattr__(self, "params", MappingProxyType(validate(self.kind, dict(self.params), self.name)))

    def __getitem__(self, key: str) -> Any:
        return self.params[key]

    def get(self, key: str, default: Any = None) -> Any:
        return self.params.get(key, default)

    def replace(self, **changes: Any) -> JointPreset:
        """A copy with some parameters changed (validated again)."""
        p = dict(self.params)
        p.update(changes)
        return JointPreset(self.name, self.kind, p, self.source)

    def as_dict(self) -> dict[str, Any]:
        """``{"kind": ..., "name": ..., **params}`` for the manifest."""
        return {"kind": self.kind, "name": self.name, **dict(self.params)}


def _show(value: Any) -> str:
    """``repr(value)``, cut to 40 characters (a preset may hold a 4000-digit number)."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _check_value(kind: str, key: str, spec: Key, value: Any, where: str) -> Any:
    def rng() -> str:
        lo = "-inf" if spec.lo is None else f"{spec.lo:g}"
        hi = "inf" if spec.hi is None else f"{spec.hi:g}"
        return f"{'(' if spec.lo_open else '['}{lo}, {hi}]"

    if spec.kind == "materials":
        return _check_materials(key, value, where)
    if spec.kind == "choice":
        if value not in spec.choices:
            raise JointError(f"{where}: {key} = {_show(value)} is not one of {', '.join(map(repr, spec.choices))}")
        return value
    if spec.kind == "str":
        if not isinstance(value, str):
            raise JointError(f"{where}: {key} must be a string, got {_show(value)}")
        return value
    if spec.kind == "auto-float" and value == "auto":
        return value
    if spec.kind == "angle" and value == "mid":
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        word = {"auto-float": ' or "auto"', "angle": ' or "mid"'}.get(spec.kind, "")
        raise JointError(f"{where}: {key} = {_show(value)} must be a number{word}")
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the float range
        raise JointError(f"{where}: {key} = {_show(value)} is out of range; allowed {rng()} ({spec.doc})") from None
    if not math.isfinite(number):
        raise JointError(f"{where}: {key} = {value!r} must be finite")
    if spec.kind == "int":
        if not number.is_integer():
            raise JointError(f"{where}: {key} = {value!r} must be a whole number")
        value = int(number)
    else:
        value = number
    too_low = spec.lo is not None and (value <= spec.lo if spec.lo_open else value < spec.lo)
    too_high = spec.hi is not None and value > spec.hi
    if too_low or too_high:
        raise JointError(f"{where}: {key} = {value:g} is out of range; allowed {rng()} ({spec.doc})")
    return value


_MATERIAL_KEYS = {"cyclic_strain": "float", "few_cycles_strain": "float", "source": "str", "note": "str"}


def _check_materials(key: str, value: Any, where: str) -> dict[str, dict[str, Any]]:
    """A materials table: ``{name: {cyclic_strain, few_cycles_strain, source[, note]}}``, strains in (0, 0.5]."""
    if not isinstance(value, Mapping):
        raise JointError(f"{where}: {key} must be a table of materials ([materials.PLA] ...), got {_show(value)}")
    out: dict[str, dict[str, Any]] = {}
    for name, row in value.items():
        if not isinstance(row, Mapping):
            raise JointError(f"{where}: {key}.{name} must be a table, got {_show(row)}")
        unknown = sorted(set(row) - set(_MATERIAL_KEYS))
        missing = sorted({"cyclic_strain", "few_cycles_strain", "source"} - set(row))
        if unknown or missing:
            raise JointError(f"{where}: {key}.{name}: " + (f"unknown key {unknown[0]!r}" if unknown else
                             f"missing {', '.join(missing)}") + f"; give {', '.join(_MATERIAL_KEYS)}")
        for k, kind in _MATERIAL_KEYS.items():
            if k not in row:
                continue
            v = row[k]
            if kind == "str" and not isinstance(v, str):
                raise JointError(f"{where}: {key}.{name}.{k} must be a string, got {_show(v)}")
            if kind == "float" and (isinstance(v, bool) or not isinstance(v, (int, float))
                                    or not (0.0 < float(v) <= 0.5)):
                raise JointError(f"{where}: {key}.{name}.{k} = {_show(v)} must be a strain in (0, 0.5]")
        out[str(name)] = {k: (float(v) if _MATERIAL_KEYS[k] == "float" else v) for k, v in row.items()}
    return out


def validate(kind: str, params: dict[str, Any], name: str = "preset") -> dict[str, Any]:
    """Fill defaults and check every key of a ``kind`` preset; returns a new dict.

    Checks that need the unit height (ring height <= h/2) are done by the
    fabrication stage, which knows ``h``.
    """
    where = f"joint preset {name!r}"
    if not isinstance(kind, str) or kind not in _kinds.names():
        raise JointError(f"{where}: kind {_show(kind)} is unknown; use one of {', '.join(_kinds.names())}")
    joint = _kinds.get(kind)
    schema = joint.schema
    unknown = sorted(set(params) - set(schema) - {"kind"})
    if unknown:
        raise JointError(f"{where}: unknown key {_show(unknown[0])} for kind {kind!r}; known keys: {', '.join(schema)}")
    out = {}
    for key, spec in schema.items():
        out[key] = _check_value(kind, key, spec, params.get(key, spec.default), where)
    joint.check(out, where)  # the kind's checks across keys
    return out


def preset_dirs() -> list[Path]:
    """Folders searched for ``<name>.toml``, in order."""
    dirs = [_HERE.parents[2] / "joints", _HERE / "presets"]
    return [d for d in dirs if d.is_dir()]


def preset_names() -> list[str]:
    """Names of the presets found in :func:`preset_dirs`."""
    names: list[str] = []
    for d in preset_dirs():
        names.extend(p.stem for p in sorted(d.glob("*.toml")) if p.stem not in names)
    return names


def _toml_float(text: str) -> float:
    """``parse_float`` of tomllib: refuse absurdly long numbers (``inf`` and ``nan`` are checked per key)."""
    from ...io import limits

    if len(text) > limits.MAX_NUMBER_CHARS:
        raise ValueError(f"a number of {len(text)} characters is absurdly long; write at most "
                         f"{limits.MAX_NUMBER_CHARS}")
    value = float(text)
    if math.isinf(value) and "inf" not in text:
        raise ValueError(f"the number {text[:40]} is outside the floating-point range (about 1.8e308)")
    return value


def load_preset(name_or_path: str | Path) -> JointPreset:
    """Read and validate a joint preset by name or path.

    Parameters
    ----------
    name_or_path : str or path
        ``"snap-ring"``, ``"bridge-pla"``, ``"bridge-leather"``, or a path to
        a TOML file with a ``kind`` key.

    Raises
    ------
    JointError
        Unknown preset, unreadable TOML, unknown key or value out of range.
    """
    text = str(name_or_path)
    path = Path(text)
    if not (path.suffix == ".toml" or path.is_file()):
        for d in preset_dirs():
            if (d / f"{text}.toml").is_file():
                path = d / f"{text}.toml"
                break
        else:
            known = ", ".join(preset_names()) or "none found"
            raise JointError(f"joint preset {text!r} is unknown; use one of {known}, or a path to a .toml file")
    if not path.exists():
        raise JointError(f"joint preset file {text!r} does not exist")
    from ...core.errors import InputFormatError
    from ...io import limits

    try:
        raw = limits.read_bytes(path, f"joint preset {text!r}")  # a FIFO or /dev/zero is refused, not read
    except InputFormatError as exc:
        raise JointError(str(exc)) from None
    try:
        data = tomllib.loads(raw.decode("utf-8"), parse_float=_toml_float)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise JointError(f"joint preset {str(path)!r} is not valid TOML: {exc}") from None
    except ValueError as exc:  # Python's 4300-digit limit on integers, or _toml_float
        msg = str(exc)
        if msg.startswith("Exceeds the limit"):
            msg = f"an integer of over 4300 digits is absurdly long; write at most {limits.MAX_NUMBER_CHARS} characters"
        raise JointError(f"joint preset {str(path)!r}: {msg}") from None
    kind = data.get("kind")
    if kind is None:
        from .registry import names

        kinds = " or ".join(f'"{n}"' for n in names())  # the registry's, a kind registered at run time included
        raise JointError(f"joint preset {str(path)!r} has no 'kind' key; set kind = {kinds}")
    return JointPreset(path.stem, kind, {k: v for k, v in data.items() if k != "kind"}, str(path))

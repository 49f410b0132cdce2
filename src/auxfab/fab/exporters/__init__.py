"""Fabrication files, one writer module per format, picked by file suffix.

>>> import tempfile
>>> from pathlib import Path
>>> from auxfab import FabricationSpec, fabricate, optimize, read
>>> fab = fabricate(optimize(read("example:")), joint="bridge-pla", grid=(2, 2), spec=FabricationSpec())
>>> out = Path(tempfile.mkdtemp())
>>> [export(fab, out / "assembly.3mf").name, export(fab, out / "plate1.stl", plate=0).name]
['assembly.3mf', 'plate1.stl']
>>> export(fab.parts[0], out / "sheet.stl").stat().st_size > 0
True
>>> export(fab, out / "layout.dxf", kerf_mm=0.15).suffix
'.dxf'

What is written (see :func:`auxfab.fab.exporters.layout.layout`):

- a :class:`~auxfab.fab.parts.Fabrication` is laid out in the deployed state,
  every part at its ``placement``;
- ``plate=i`` writes print plate ``i`` (from 0) instead, parts laid flat on
  the bed;
- a :class:`~auxfab.fab.parts.Part` is written in its own coordinates.

Every file is in millimetres and written atomically: a temporary file next to
the target is renamed into place only when the writer succeeds.
"""

from __future__ import annotations

import importlib
import os
from pathlib import Path
from typing import Any

from ...core.errors import AuxfabError, ExportError
from ...io.atomic import atomic_path
from .layout import Layout, layout

__all__ = ["export", "EXPORTERS", "Layout", "layout", "suffixes"]

#: suffix -> writer module in this package; each has ``write(layout, path, **options)``.
EXPORTERS: dict[str, str] = {
    ".stl": "stl",
    ".3mf": "threemf",
    ".dxf": "dxf",
    ".svg": "svg",
    ".png": "png",
    ".step": "step",
    ".stp": "step",
}


def suffixes() -> tuple[str, ...]:
    """The file suffixes :func:`export` writes."""
    return tuple(EXPORTERS)


def export(obj: Any, path: str | os.PathLike, *, plate: int | None = None, **options: Any) -> Path:
    """Write ``obj`` to ``path`` in the format given by its suffix.

    Parameters
    ----------
    obj : Fabrication, Part, Layout or AssemblyGuide
        What to write; see the module docstring.  An assembly guide
        (:mod:`auxfab.fab.guide`) is written as ``.svg`` or ``.png``.
    path : str or path
        Target file; ``.stl``, ``.3mf``, ``.dxf``, ``.svg``, ``.png``,
        ``.step``/``.stp``.
    plate : int, optional
        Write print plate ``plate`` (from 0) of a fabrication.
    **options
        Passed to the writer: ``kerf_mm`` and ``labels`` (DXF, SVG), ``dpi``
        and ``title`` (PNG), ``title`` (3MF).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ExportError
        Unknown suffix, unknown option, nothing to write, or the file cannot
        be written.
    """
    target = Path(path)
    suffix = target.suffix.lower()
    name = EXPORTERS.get(suffix)
    if name is None:
        known = ", ".join(EXPORTERS)
        raise ExportError(f"{target}: unknown suffix {suffix or '(none)'!r}; auxfab writes {known}")
    if type(obj).__name__ == "AssemblyGuide":
        return _export_guide(obj, target, suffix, options)
    lay = layout(obj, plate=plate)
    module = importlib.import_module(f"{__name__}.{name}")
    _check_options(module, target, options)
    try:
        with atomic_path(target) as tmp:
            module.write(lay, tmp, **options)
    except AuxfabError:
        raise
    except OSError as exc:
        raise ExportError(f"{target}: cannot write the file: {exc.strerror or exc}") from None
    return target


def _export_guide(guide: Any, target: Path, suffix: str, options: dict) -> Path:
    """Write an :class:`~auxfab.fab.guide.AssemblyGuide` as SVG or PNG."""
    from . import guide as writers

    write = {".svg": writers.write_svg, ".png": writers.write_png}.get(suffix)
    if write is None:
        raise ExportError(f"{target}: an assembly guide is written as .svg or .png, not {suffix}")
    if options:
        raise ExportError(f"{target}: unknown option(s) {', '.join(sorted(options))} for an assembly guide")
    try:
        with atomic_path(target) as tmp:
            write(guide, tmp)
    except OSError as exc:
        raise ExportError(f"{target}: cannot write the file: {exc.strerror or exc}") from None
    return target


def _check_options(module: Any, target: Path, options: dict) -> None:
    import inspect

    params = inspect.signature(module.write).parameters
    allowed = [n for n, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        hint = f"it takes {', '.join(allowed)}" if allowed else "it takes no options"
        raise ExportError(f"{target}: unknown option(s) {', '.join(unknown)} for {target.suffix} files; {hint}")

"""auxfab: auxetic dihedral Escher tessellations, from drawing to fabrication files.

The stages, exported lazily (importing :mod:`auxfab` loads none of them, so
``auxfab --help`` stays fast):

- :func:`read` a tessellation, shape or silhouette (:func:`auxfab.io.read`);
- :func:`optimize` it into an exact, deployable pair (:func:`auxfab.design.optimization.optimize`);
- :func:`deploy`: the free angle, Poisson's ratio (:func:`auxfab.mechanism.kinematics.deploy`);
- :func:`fabricate` the parts in mm for a joint and a :class:`FabricationSpec`
  (:func:`auxfab.fab.fabrication.fabricate`);
- :func:`export` them to STL, 3MF, DXF, SVG, PNG or STEP by suffix (:func:`auxfab.fab.exporters.export`).

>>> import auxfab
>>> tess = auxfab.optimize(auxfab.read("example:"))
>>> summary = auxfab.deploy(tess, grid=(3, 3))
>>> fab = auxfab.fabricate(tess, joint="bridge-pla", grid=(2, 2), spec=auxfab.FabricationSpec(cell_mm=40.0))
>>> fab.report.checks.watertight and summary.max_free_angle_deg > 0
True
"""

from .core.errors import (
    AuxfabError,
    ExportError,
    FabricationError,
    InputFormatError,
    InvalidShape,
    InvalidTessellation,
    JointError,
    NotDeployable,
    OptimizationError,
    SweepError,
)
from .core.model import FAMILIES, Frame, Shape, Tessellation

__version__ = "0.1.0"

#: public name -> (module, attribute), imported on first use
_LAZY = {
    "read": ("auxfab.io", "read"),
    "optimize": ("auxfab.design.optimization", "optimize"),
    "deploy": ("auxfab.mechanism.kinematics", "deploy"),
    "fabricate": ("auxfab.fab.fabrication", "fabricate"),
    "export": ("auxfab.fab.exporters", "export"),
    "FabricationSpec": ("auxfab.core.records", "FabricationSpec"),
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value  # later lookups skip this hook
        return value
    raise AttributeError(f"module 'auxfab' has no attribute {name!r}")

__all__ = [
    "AuxfabError",
    "ExportError",
    "FabricationError",
    "InputFormatError",
    "InvalidShape",
    "InvalidTessellation",
    "JointError",
    "NotDeployable",
    "OptimizationError",
    "SweepError",
    "FAMILIES",
    "Frame",
    "Shape",
    "Tessellation",
    "__version__",
    "read",
    "optimize",
    "deploy",
    "fabricate",
    "export",
    "FabricationSpec",
]

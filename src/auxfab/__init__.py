"""auxfab: auxetic dihedral Escher tessellations, from drawing to fabrication files.

Light imports only: heavy libraries (manifold3d, build123d, matplotlib, ...)
are imported where they are used.
"""

from .errors import (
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
from .model import FAMILIES, Frame, Shape, Tessellation

__version__ = "0.1.0"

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
]

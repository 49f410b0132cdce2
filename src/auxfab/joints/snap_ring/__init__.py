"""Snap-ring hinges: one printed part per tile, assembled in the deployed state (see :mod:`.core`)."""

from __future__ import annotations

from .core import (
    FLIP_T2,
    RingDims,
    _HingePieces,
    _opened,
    _placed,
    _Where,
    assembly_matrices,
    build_snap_ring,
    free_range,
    interference,
    interference_by_class,
    resolve_pin,
    snap_check,
)

__all__ = ["RingDims", "build_snap_ring", "interference", "interference_by_class", "assembly_matrices", "FLIP_T2",
           "free_range", "resolve_pin", "snap_check", "_HingePieces", "_placed", "_opened", "_Where"]

"""Thin bridges: the tiles of a sheet joined directly at each hinge by a neck (see :mod:`.core`)."""

from __future__ import annotations

from .core import (
    MIN_USEFUL_RANGE_DEG,
    _neck_layout,
    _sheet_polygon,
    allowable_strain,
    build_bridge,
    choose_neck,
    deploy_range,
    label_box,
    label_spots,
    neck_strain,
)

__all__ = ["build_bridge", "neck_strain", "choose_neck", "allowable_strain", "deploy_range", "label_box",
           "label_spots", "MIN_USEFUL_RANGE_DEG", "_neck_layout", "_sheet_polygon"]

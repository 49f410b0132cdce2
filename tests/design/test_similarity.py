"""Similarity measures: TAR, IoU, Insec (auxfab.design.similarity)."""

from __future__ import annotations

import numpy as np
import pytest

from auxfab.core.geometry import rotation_matrix
from auxfab.design.similarity import anchored_iou, closed_resample, insec, iou, tar_descriptor, tar_similarity
from conftest import exact


def _moved(shape, angle=0.8, scale=1.7, offset=(40.0, -3.0)):
    return shape.transformed(rotation_matrix(angle) * scale, offset)


def test_tar_is_similarity_invariant_and_discriminates(example_tessellation):
    a = example_tessellation.t1
    b = _moved(a)
    d = tar_descriptor(a.points[:96])
    assert d.shape == (96, 47) and np.abs(d).max() <= 1.0 + 1e-12  # Alajlan's N/2 - 1 scales
    assert tar_similarity(a.points, b.points, a.anchors[0], b.anchors[0]) > 0.999
    square = exact((1.0, 0.0), (0.0, 1.0), amplitude=0.0).t1
    phi = tar_similarity(a.points, square.points, a.anchors[0], square.anchors[0])
    assert 0.0 <= phi < 0.9


def test_anchored_iou_after_alignment(example_tessellation):
    a = example_tessellation.t1
    b = _moved(a)
    assert anchored_iou(a.points, b.points, a.anchors[0], b.anchors[0]) > 0.999
    fat = exact((1.0, 0.0), (0.0, 1.0), amplitude=0.0).t1
    omega = anchored_iou(a.points, fat.points, a.anchors[0], fat.anchors[0])
    assert 0.5 < omega < 0.99


def test_insec_penalizes_self_intersection():
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    assert insec(sq) == 1.0
    bow = np.array([[0, 0], [1, 1], [1, 0], [0, 1]], float)
    assert 0.0 <= insec(bow) <= 0.5
    # a small fold costs less than a large one
    small = np.array([[0, 0], [2, 0], [2, 2], [1.05, 2], [0.95, 2.2], [0.95, 1.9], [1.0, 2], [0, 2]], float)
    assert insec(bow) < insec(small) <= 0.5


def test_iou_as_placed_and_the_empty_convention():
    sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    assert iou(sq, sq) == 1.0
    # half of each square overlaps the other: 2 / (4 + 4 - 2)
    assert abs(iou(sq, sq + [1.0, 0.0]) - 2.0 / 6.0) < 1e-12
    assert iou(sq, sq + [5.0, 0.0]) == 0.0
    flat = np.zeros((3, 2))
    assert iou(flat, flat) == 0.0 and iou(flat, flat, empty=1.0) == 1.0
    # a bow tie is repaired before measuring: its two lobes, area 0.5, lie inside the square
    bow = np.array([[0, 0], [2, 2], [2, 0], [0, 2]], float)
    assert abs(iou(bow, sq) - 0.5) < 1e-12


def test_tar_matches_elastically_from_every_starting_point(example_tessellation):
    from auxfab.design.similarity import Reference, _tar_distance, elastic_path

    a = example_tessellation.t1
    # the same outline from another start and with its points bunched at one end: still the same shape
    rolled = np.roll(a.points, 37, axis=0)
    t = np.linspace(0.0, 1.0, len(a.points), endpoint=False) ** 1.6 * len(a.points)
    k = np.arange(len(a.points) + 1)
    closed = np.vstack([a.points, a.points[:1]])
    bunched = np.column_stack([np.interp(t, k, closed[:, 0]), np.interp(t, k, closed[:, 1])])
    assert tar_similarity(a.points, rolled) > 0.97
    assert tar_similarity(a.points, bunched) > 0.95
    # the rigid match over the best cyclic shift (the old phi) is the diagonal path: never better
    ta, tb = (tar_descriptor(closed_resample(p, 0, 64)) for p in (a.points, bunched))
    den = np.abs(ta).sum() + np.abs(tb).sum()
    rigid = min(np.abs(ta - np.roll(tb, k, axis=0)).sum() for k in range(64))
    assert _tar_distance(ta, tb) >= 1 - rigid / den
    # the λ search's shortcut (elastic from the best rigid starts) agrees here
    assert Reference.of(a.points).compare(bunched).tar == pytest.approx(_tar_distance(ta, tb), abs=1e-9)
    path = elastic_path(np.abs(np.subtract.outer(np.arange(5.0), np.arange(3.0))))
    assert path[0].tolist() == [0, 0] and path[-1].tolist() == [4, 2] and (np.diff(path, axis=0) >= 0).all()

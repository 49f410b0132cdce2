"""Polygon helpers (auxfab.core.geometry): the one similarity fit."""

from __future__ import annotations

import numpy as np

from auxfab.core.geometry import rotation_matrix, similarity_transform


def test_similarity_transform_recovers_a_similarity():
    rng = np.random.default_rng(1)
    src = rng.normal(size=(7, 2))
    m0 = rotation_matrix(-2.1) * 0.6
    dst = src @ m0.T + [3.0, 4.0]
    m, o = similarity_transform(src, dst)
    assert np.allclose(m, m0) and np.allclose(o, [3.0, 4.0])


def test_similarity_transform_fits_a_stack_like_one_at_a_time():
    rng = np.random.default_rng(4)
    src = rng.normal(size=(5, 4, 2))
    dst = rng.normal(size=(5, 4, 2))
    m, o = similarity_transform(src, dst)
    assert m.shape == (5, 2, 2) and o.shape == (5, 2)
    for k in range(5):
        mk, ok = similarity_transform(src[k], dst[k])
        assert np.allclose(m[k], mk, atol=1e-14) and np.allclose(o[k], ok, atol=1e-14)
        # least squares: no nearby similarity fits better
        best = ((src[k] @ mk.T + ok - dst[k]) ** 2).sum()
        worse = ((src[k] @ (mk * 1.01).T + ok - dst[k]) ** 2).sum()
        assert best < worse
    # one point repeated has no rotation or scale to fit: the identity, moved onto dst's centre
    m1, o1 = similarity_transform(np.ones((3, 2)), dst[0, :3])
    assert np.array_equal(m1, np.eye(2)) and np.allclose(np.ones(2) + o1, dst[0, :3].mean(axis=0))

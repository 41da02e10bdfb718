"""The measured symmetry of a closed cell looks points up in a lattice hash: it must decide exactly as
comparing every pair of points does (the definition), on skewed lattices, near cell borders and with several
points in one cell."""

from __future__ import annotations

import numpy as np
import pytest

from smocknb import close_tangram, load_pattern
from smocknb.closed_tiling import _LatticeHash, _symmetric_centres, closed_tiling, measure_symmetry
from smocknb.symmetry import rotation


def _pairwise(A: np.ndarray, B: np.ndarray, T: np.ndarray, tol: float) -> np.ndarray:
    D = (A[:, None, :] - B[None, :, :]) @ np.linalg.inv(T)
    E = (D - np.rint(D)) @ T
    return np.min(np.linalg.norm(E, axis=2), axis=1) < tol


@pytest.mark.parametrize("seed", range(4))
def test_lattice_hash_decides_like_every_pair(seed):
    rng = np.random.default_rng(seed)
    T = np.array([[3.0, 0.4], [0.9, 2.2]]) * rng.uniform(0.5, 2.0)
    tol = 1e-6 * float(np.abs(T).max())
    B = rng.uniform(-2, 5, size=(60, 2))
    B = np.concatenate([B, B[:5] + 0.3 * tol, B[5:8] + T[0] * 3 - T[1]])  # near-duplicates, lattice copies
    # points of A: copies of B moved by lattice vectors and by less / more than the tolerance, and others
    shift = rng.integers(-3, 4, size=(len(B), 2)) @ T
    jitter = rng.normal(size=B.shape)
    jitter *= (rng.choice([0.3, 0.9, 1.5, 40.0], size=len(B)) * tol / np.linalg.norm(jitter, axis=1))[:, None]
    A = np.concatenate([B + shift + jitter, rng.uniform(-2, 5, size=(20, 2))])
    H = _LatticeHash(B, T, tol)
    want = _pairwise(A, B, T, tol)
    assert np.array_equal(H.exact(A), want)
    got = H.hashed(A)
    assert not np.any(got & ~want)  # the hash never matches what is not within the tolerance
    assert want.sum() > 20 and (~want).sum() > 20


def test_symmetric_centres_agree_with_every_pair_on_a_library_cell():
    res = close_tangram(load_pattern("resch_4"))
    ct = closed_tiling(res)
    from smocknb.closed_tiling import _features

    feats = _features(ct, True)
    C = np.concatenate([ct.points, ct.face_centroids, ct.points + np.array([0.123, 0.0])])
    scale = 1e-6 * max(1.0, float(np.abs(ct.periods).max()))
    for N in (2, 4):
        R = rotation(2 * np.pi / N)
        want = np.array([all(_pairwise((X - c) @ R.T + c, X, ct.periods, scale).all() for _, X in feats)
                         for c in C])
        got = _symmetric_centres(ct, C, N, feats)
        assert np.array_equal(got, want)
        assert want.any() and not want.all()
    assert measure_symmetry(res).order == 4

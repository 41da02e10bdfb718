"""A surface rough at the scale of its triangles: its N-field has more cones than the lattice has points."""

from __future__ import annotations

import numpy as np
import pytest

from smocknb.errors import MeshError
from smocknb.geometry.nrosy import nfield
from smocknb.seamless.design import build_yc


def _noisy_icosphere(subdivisions: int, noise: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    t = (1 + 5 ** 0.5) / 2
    V = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t], [0, 1, -t],
                  [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], dtype=np.float64)
    F = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
                  [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
                  [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]], dtype=np.int64)
    for _ in range(subdivisions):  # 1-to-4 split, one midpoint per edge
        E = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
        uE, inv = np.unique(E, axis=0, return_inverse=True)
        m = len(V) + inv.reshape(3, -1).T  # midpoints of (a, b), (b, c), (c, a)
        V = np.concatenate([V, 0.5 * (V[uE[:, 0]] + V[uE[:, 1]])])
        a, b, c = F.T
        ab, bc, ca = m.T
        F = np.concatenate([np.stack(x, axis=1) for x in ([a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca])])
    V /= np.linalg.norm(V, axis=1)[:, None]
    rng = np.random.default_rng(seed)
    return V * (1 + noise * rng.standard_normal(len(V)))[:, None], F


@pytest.mark.parametrize("N", [3, 6])
def test_a_field_with_more_cones_than_lattice_points_is_refused_at_once(N):
    V, F = _noisy_icosphere(3, 0.06)
    cones = int(np.count_nonzero(nfield(V, F, N, weight=10.0).index))
    lines = cones // 2  # fewer lattice points than cones (N = 6: lines / 2 points)
    assert cones > 20
    points = lines // 2 if N == 6 else lines
    with pytest.raises(MeshError, match=rf"^the {N}-direction field has {cones} singularities .* more than the about "
                                        rf"{points} lattice points .* raise --lines .* smooth it"):
        build_yc(V, F, N, lines)


def test_a_smooth_sphere_with_too_few_lines_is_told_to_raise_them_not_to_smooth():
    """The cones a sphere's 4-field needs (at least 8, indices 1/4 summing to χ = 2) are no roughness: with fewer
    lattice points than that the line asks for more lines and says nothing of smoothing."""
    V, F = _noisy_icosphere(3, 0.0)
    cones = int(np.count_nonzero(nfield(V, F, 4, weight=10.0).index))
    assert 8 <= cones <= 16
    with pytest.raises(MeshError, match=r"raise --lines") as info:
        build_yc(V, F, 4, cones - 2)
    assert "smooth" not in str(info.value)


def test_a_smooth_sphere_is_not_refused():
    V, F = _noisy_icosphere(3, 0.0)
    assert len(build_yc(V, F, 4, 150).yc.V) > 100

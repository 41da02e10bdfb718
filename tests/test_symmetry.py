import numpy as np
import pytest

from smocknb import PatternError
from smocknb.symmetry import EdgeKeyer, Lattice, SymmetryGroup, canonical_edges, rotation

GROUPS = [(1, Lattice.rectangular(3.0, 2.0)), (2, Lattice.rectangular(3.0, 2.0)), (4, Lattice.square(2.0)),
          (3, Lattice.triangular(2.0)), (6, Lattice.triangular(1.5)),
          (4, Lattice(rotation(0.3) @ np.diag([2.0, 2.0]), "square"))]


def _random_elements(rng, G, m):
    return rng.integers(0, G.N, m), rng.integers(-50, 51, (m, 2))


@pytest.mark.parametrize("N, lattice", GROUPS)
def test_compose_inverse_apply_agree(N, lattice):
    G = SymmetryGroup(N, lattice)
    rng = np.random.default_rng(N)
    k1, s1 = _random_elements(rng, G, 40)
    k2, s2 = _random_elements(rng, G, 40)
    x = rng.normal(size=(40, 2))
    k, s = G.compose(k1, s1, k2, s2)
    np.testing.assert_allclose(G.apply(k, s, x), G.apply(k1, s1, G.apply(k2, s2, x)), atol=1e-9)
    ki, si = G.inverse(k1, s1)
    np.testing.assert_allclose(G.apply(ki, si, G.apply(k1, s1, x)), x, atol=1e-9)
    ke, se = G.compose(k1, s1, ki, si)
    assert np.all(ke == 0) and np.all(se == 0)


def test_rotation_must_keep_the_lattice():
    with pytest.raises(PatternError, match="not invariant under rotation by 360/4"):
        SymmetryGroup(4, Lattice.triangular())
    with pytest.raises(PatternError, match="not invariant under rotation by 360/3"):
        SymmetryGroup(3, Lattice.square())
    with pytest.raises(PatternError, match="symmetry order"):
        SymmetryGroup(5, Lattice.square())
    with pytest.raises(PatternError, match="independent"):
        Lattice(np.array([[1.0, 0.0], [2.0, 0.0]]))
    assert Lattice.triangular().max_order == 6 and Lattice.square().max_order == 4
    assert Lattice.rectangular(2.0, 1.0).max_order == 2


@pytest.mark.parametrize("N, lattice", GROUPS)
def test_edge_keys_identify_an_edge_with_its_reverse(N, lattice):
    G = SymmetryGroup(N, lattice)
    rng = np.random.default_rng(7)
    m = 60
    i, j = rng.integers(0, 5, m), rng.integers(0, 5, m)
    k, s = _random_elements(rng, G, m)
    if N <= 2:
        k = np.zeros(m, dtype=np.int64)
    ki, si = G.inverse(k, s)
    a, fa = canonical_edges(i, j, k, s, G)
    b, fb = canonical_edges(j, i, ki, si, G)
    np.testing.assert_array_equal(a, b)
    assert np.all(fa[i != j] != fb[i != j])  # seen from the other end, the other one is stored
    keyer = EdgeKeyer(5, 100, G)
    np.testing.assert_array_equal(keyer(i, j, s, k)[0], keyer(j, i, si, ki)[0])


def test_edge_keys_have_no_cap_on_periods():
    keyer = EdgeKeyer(10, 5000)
    s = np.array([[4999, -4999], [5, 0], [-5, 0], [0, 1000]])
    key, _ = keyer(np.array([0, 1, 2, 3]), np.array([1, 1, 2, 3]), s)
    assert len(set(key.tolist())) == 4
    # a loop and its reverse are one edge
    k5, _ = keyer(np.array([2, 2]), np.array([2, 2]), np.array([[5, 0], [-5, 0]]))
    assert k5[0] == k5[1]
    with pytest.raises(PatternError, match="spans 6000 periods"):
        keyer(np.array([0]), np.array([1]), np.array([[6000, 0]]))


def test_point_location_on_a_tilted_lattice():
    T = rotation(0.7) @ np.array([[2.0, 0.0], [0.5, 1.5]]).T
    L = Lattice(T.T)
    rng = np.random.default_rng(0)
    P = rng.normal(scale=20, size=(100, 2))
    q, s = L.reduce(P)
    np.testing.assert_allclose(q + s @ L.periods, P, atol=1e-9)
    f = L.fractional(q)
    assert np.all(f >= -1e-9) and np.all(f < 1 + 1e-9)


def test_compose_grid_carries_references_to_every_cell_and_apply_takes_moved_periods():
    G = SymmetryGroup(6, Lattice.triangular())
    rng = np.random.default_rng(1)
    k1 = rng.integers(0, 6, 5)
    s1 = rng.integers(-4, 5, (5, 2))
    k2 = rng.integers(0, 6, (5, 3))
    s2 = rng.integers(-4, 5, (3, 2))
    k, s = G.compose_grid(k1, s1, k2, s2)
    x = rng.normal(size=(1, 2))
    for a in range(5):
        for b in range(3):
            kk, ss = G.compose(k1[a:a + 1], s1[a:a + 1], k2[a, b:b + 1], s2[b:b + 1])
            assert k[a, b] == kk[0] and np.array_equal(s[a, b], ss[0])
            # the composed element acts as the two in turn
            inner = G.apply(k2[a, b:b + 1], s2[b:b + 1], x)
            np.testing.assert_allclose(G.apply(k[a, b:b + 1], s[a, b:b + 1], x),
                                       G.apply(k1[a:a + 1], s1[a:a + 1], inner), atol=1e-12)
    # a translational group: exactly the integer sums and x + s @ T, with any configuration's periods
    T = SymmetryGroup.translational(np.array([[2.0, 0.0], [0.0, 3.0]]))
    _, s = T.compose_grid(None, s1, None, s2)
    assert np.array_equal(s, s1[:, None] + s2[None])
    X = rng.normal(size=(5, 2))
    moved = np.array([[2.5, 0.1], [0.3, 1.0]])
    assert np.array_equal(T.apply(None, s1, X, periods=moved), X + s1 @ moved)


def test_whole_pattern_labels_every_pleat_copy_wherever_the_lattice_starts():
    from smocknb import load_pattern
    from smocknb.tangram import build_tangram
    from smocknb.whole import fabric_grid, replicate

    for name in ("braid", "arrow"):
        tg = build_tangram(load_pattern(name))
        keep = np.ones((3, 3, tg.n_lines), dtype=bool)
        counts = []
        for lo in ((-4, -4), (0, 0), (5, 2)):
            pt = replicate(tg, keep, np.array(lo))
            assert np.array_equal(pt.vertex_rot, np.zeros(len(pt.X_open), dtype=np.int64))
            np.testing.assert_array_equal(pt.place(tg.positions[pt.vertex_unit], tg.periods), pt.X_open)
            fg = fabric_grid(tg, pt)
            counts.append((len(np.unique(fg.tri_pleat[fg.tri_pleat >= 0])), int((fg.tri_pleat >= 0).sum())))
        assert counts[0] == counts[1] == counts[2] and counts[0][0] > 0

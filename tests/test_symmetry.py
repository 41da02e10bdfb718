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

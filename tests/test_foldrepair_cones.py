"""Cones at the lattice's scale (geometry/cones.py) and the fold recovery that uses them (foldrepair)."""

from __future__ import annotations

import numpy as np
import pytest
from closed_surfaces import sphere, torus

from smocknb.errors import ParameterError
from smocknb.geometry.cones import _edge_lookup, resmooth, simplify_cones, transfer
from smocknb.geometry.cutgraph import cut_graph
from smocknb.geometry.foldrepair import fold_free_map
from smocknb.geometry.nrosy import _connection, nfield, vertex_indices
from smocknb.geometry.seamless import lattice_unit, seamless_map

_cache: dict = {}
NOISE = {3: 0.04, 4: 0.04, 6: 0.03}  # radial noise: 20, 42 and over 20 cones


def noisy(N: int):
    """A scan-like closed sphere: radial noise on the jittered cube sphere gives many close cones."""
    if N not in _cache:
        V, F = sphere(10, seed=2)
        rng = np.random.default_rng(2)
        d = V / np.linalg.norm(V, axis=1, keepdims=True)
        V = d * (1.0 + NOISE[N] * rng.standard_normal(len(V)))[:, None]
        _cache[N] = (V, F, nfield(V, F, N))
    return _cache[N]


def smoothness(nf) -> float:
    """The fixed-matching smoothness energy ``Σ |X_f ρ ω^{-k} − X_g|²`` of a field."""
    rho = _connection(nf.frames, nf.edge_f, nf.edge_g, nf.edge_v, nf.V)
    tw = rho * np.exp(-2j * np.pi * nf.matching / nf.N)
    return float(np.sum(np.abs(nf.X[nf.edge_f] * tw - nf.X[nf.edge_g]) ** 2))


def consistent(nf) -> bool:
    rho = _connection(nf.frames, nf.edge_f, nf.edge_g, nf.edge_v, nf.V)
    idx = vertex_indices(nf.V, nf.F, nf.X, nf.edge_f, nf.edge_g, nf.edge_v, rho, nf.matching, nf.N)
    return bool(np.array_equal(idx, nf.index)) and np.allclose(np.abs(nf.X), 1.0)


def test_transfer_moves_an_index_along_a_path_and_refuses_a_non_edge():
    V, _, nf = noisy(3)
    lookup = _edge_lookup(nf)
    v = int(np.flatnonzero(nf.index)[0])
    nbr = [int(b) if a == v else int(a) for a, b in nf.edge_v if v in (a, b)]
    w = next(x for x in nbr if nf.index[x] == 0)
    out = transfer(nf, [v, w], lookup)
    assert out is not None
    assert out.index[v] == 0 and out.index[w] == nf.index[v]
    assert out.index.sum() == nf.index.sum() == 2 * 3  # χ = 2, N = 3
    assert int((out.matching != nf.matching).sum()) == 1
    far = int(np.argmax(np.linalg.norm(V - V[v], axis=1)))
    assert transfer(nf, [v, far], lookup) is None  # not an edge
    assert transfer(nf, [w, v], lookup) is None  # a regular vertex has no index to carry


@pytest.mark.parametrize("N", [3, 4, 6])
def test_simplify_cancels_pairs_and_spreads_cones_keeping_the_total_index(N):
    V, F, nf = noisy(N)
    h = lattice_unit(V, F, N, 150)
    out, e = simplify_cones(nf, h, cancel=1.0, spread=1.0)
    assert e.before == int(np.count_nonzero(nf.index)) > abs(int(nf.index.sum()))  # more than χ asks for
    assert e.cancelled >= 1
    assert e.after == int(np.count_nonzero(out.index)) == e.before - 2 * e.cancelled
    assert int(out.index.sum()) == int(nf.index.sum()) == 2 * N  # Poincaré–Hopf on a sphere
    assert e.closest_after > e.closest_before
    assert consistent(out)
    sm = seamless_map(out, cut_graph(out), h)  # the edited field still integrates exactly
    assert sm.seam_residual < 1e-8 and sm.integer_residual < 1e-8


def test_resmooth_solves_for_the_matching_it_is_given():
    nf = noisy(3)[2]
    lookup = _edge_lookup(nf)
    v = int(np.flatnonzero(nf.index)[0])
    w = next(int(b) if a == v else int(a) for a, b in nf.edge_v if v in (a, b) and nf.index[b if a == v else a] == 0)
    moved = transfer(nf, [v, w], lookup)
    assert moved is not None
    sm = resmooth(moved)
    assert sm is not None and consistent(sm)
    assert np.array_equal(sm.matching, moved.matching) and np.array_equal(sm.index, moved.index)
    assert smoothness(sm) < smoothness(moved)  # the roots now turn round the cone where it is


def test_simplify_with_nothing_close_changes_nothing():
    V, F = sphere(8, seed=1)
    nf = nfield(V, F, 4)
    out, e = simplify_cones(nf, lattice_unit(V, F, 4, 100), cancel=0.0, spread=0.0)
    assert out is nf and e.cancelled == e.spread == 0 and e.before == e.after


@pytest.mark.parametrize("kw", [dict(h=0.0), dict(h=float("nan")), dict(cancel=-1.0), dict(spread=float("inf")),
                                dict(max_moves=-2)])
def test_simplify_refuses_bad_parameters(kw):
    nf = noisy(3)[2]
    args = dict(h=0.2, cancel=1.0, spread=1.0, max_moves=None) | kw
    with pytest.raises(ParameterError, match=r"lattice unit|lattice units|max_moves"):
        simplify_cones(nf, **args)


def test_fold_free_map_repairs_a_folding_torus_by_spreading_its_cones():
    """A torus whose 3-field's rounded map folds at 170 lines (two cones of one sign 0.77 lattice units
    apart): the recovery leaves no flipped triangle, keeps the total index 0 and reports its edit."""
    V, F = torus(40, 16, seed=1)
    nf = nfield(V, F, 3)
    h = lattice_unit(V, F, 3, 170)
    assert seamless_map(nf, cut_graph(nf), h).flipped > 0
    r = fold_free_map(nf, h)
    assert r.flipped_first > 0 and r.repair.sm.flipped == 0
    assert r.edit is not None and r.edit.cancelled + r.edit.spread >= 1 and r.scales is not None
    assert int(r.repair.nf.index.sum()) == 0
    assert r.repair.sm.seam_residual < 1e-8 and r.repair.sm.integer_residual < 1e-8


def test_fold_free_map_leaves_an_unfolded_map_alone():
    V, F = torus(36, 14, seed=1)
    nf = nfield(V, F, 4)
    h = 0.6 * float(np.linalg.norm(V[F[:, 0]] - V[F[:, 1]], axis=1).mean())  # fine: no fold
    r = fold_free_map(nf, h)
    assert r.flipped_first == 0 and r.edit is None and r.maps == 1 and r.repair.nf is nf

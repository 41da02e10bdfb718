"""Points walking along a triangle mesh (smocknb.geometry.walk): on the surface after every step, straight on a
plane, length-preserving across folds, clamped to the rim, continuous in the step."""

import numpy as np
import pytest

from smocknb.geometry.walk import SurfaceWalker, face_neighbours
from smocknb.mesh import builtin_mesh
from smocknb.surfaces import irregular_disk, realistic_surface


def _random_points(w, rng, p):
    f = rng.integers(0, len(w.F), p)
    b = rng.dirichlet([2.0, 2.0, 2.0], p)
    return f, b


def test_face_neighbours_are_mutual_and_count_the_rim():
    m = realistic_surface("mixed", n_vertices=400)
    nb = face_neighbours(m.F)
    f, k = np.nonzero(nb >= 0)
    g = nb[f, k]
    # g has f as a neighbour, across the same two vertices
    assert np.all(np.any(nb[g] == f[:, None], axis=1))
    ea = np.sort(np.stack([m.F[f, (k + 1) % 3], m.F[f, (k + 2) % 3]], 1), 1)
    shared = [set(m.F[a]) & set(m.F[b]) for a, b in zip(f[:50], g[:50], strict=True)]
    assert all(s == set(e) for s, e in zip(shared, ea[:50], strict=True))
    assert int(np.sum(nb < 0)) == len(m.boundary_edges)


def test_walk_on_a_plane_is_a_straight_move():
    P, F = irregular_disk(600, seed=3)
    w = SurfaceWalker(np.column_stack([P, np.zeros(len(P))]), F)
    rng = np.random.default_rng(1)
    f, b = _random_points(w, rng, 500)
    X = w.position(f, b)
    X = X[np.linalg.norm(X[:, :2], axis=1) < 0.5]
    f, b = w.locate(X)
    D = np.column_stack([rng.normal(0, 0.15, (len(X), 2)), np.zeros(len(X))])
    f2, b2 = w.walk(f, b, D)
    inside = np.linalg.norm((X + D)[:, :2], axis=1) < 0.9  # the disk is convex: straight paths stay on it
    assert inside.sum() > 0.9 * len(X)
    assert np.abs(w.position(f2, b2) - (X + D))[inside].max() < 1e-9
    assert b2.min() >= 0 and np.allclose(b2.sum(axis=1), 1)


def test_walk_across_a_fold_keeps_the_path_length():
    # two triangles folded by 90° along the edge x = 1
    V = np.array([[0, 0, 0], [1, -1, 0], [1, 1, 0], [1, 0, -1.0], [1, 2, -1.0]])
    F = np.array([[0, 1, 2], [1, 3, 2], [2, 3, 4]])
    w = SurfaceWalker(V, F)
    f, b = w.locate(np.array([[0.5, 0.0, 0.0]]))
    f2, b2 = w.walk(f, b, np.array([[1.0, 0.0, 0.0]]))
    # half a unit to the fold, then half a unit down the second face
    np.testing.assert_allclose(w.position(f2, b2)[0], [1.0, 0.0, -0.5], atol=1e-12)
    assert int(f2[0]) == 1


def test_walk_stops_on_the_rim_and_slides_along_it():
    m = builtin_mesh("hemisphere", 12)
    w = SurfaceWalker(m.V, m.F)
    rng = np.random.default_rng(2)
    f, b = _random_points(w, rng, 200)
    B = w.tangent_basis(f)
    f2, b2 = w.walk(f, b, np.einsum("lkq,lq->lk", B, rng.normal(0, 3.0, (200, 2))))  # far beyond the mesh
    Z = w.position(f2, b2)
    P, _ = w.proj.project(Z)
    assert np.abs(P - Z).max() < 1e-9  # still on the surface
    assert b2.min() >= 0 and np.allclose(b2.sum(axis=1), 1)


@pytest.mark.parametrize("surface", ["monkey_saddle", "bumpy_cap"])
def test_walk_on_a_rough_mesh_is_on_it_and_continuous(surface):
    m = realistic_surface(surface, n_vertices=800)
    w = SurfaceWalker(m.V, m.F)
    rng = np.random.default_rng(4)
    f, b = _random_points(w, rng, 300)
    Z = w.position(f, b)
    B = w.tangent_basis(f)
    h = float(np.median(np.linalg.norm(m.V[m.F[:, 1]] - m.V[m.F[:, 0]], axis=1)))
    dt = rng.normal(0, 2 * h, (300, 2))
    f2, b2 = w.walk(f, b, np.einsum("lkq,lq->lk", B, dt))
    Z2 = w.position(f2, b2)
    # a convex combination of one face's corners: on the mesh by construction
    assert b2.min() >= 0 and np.allclose(b2.sum(axis=1), 1)
    # the straight-line distance never exceeds the walked length (unfolding preserves length)
    assert np.all(np.linalg.norm(Z2 - Z, axis=1) <= np.linalg.norm(dt, axis=1) * (1 + 1e-9))
    # continuous in the step: a step 1e-6 longer moves the end by about 1e-6 of the step
    f3, b3 = w.walk(f, b, np.einsum("lkq,lq->lk", B, dt * (1 + 1e-6)))
    moved = np.linalg.norm(w.position(f3, b3) - Z2, axis=1)
    assert np.median(moved / np.linalg.norm(dt, axis=1)) < 1e-5
    # first order: a tiny step is the tangent step itself
    eps = 1e-7 * h
    f4, b4 = w.walk(f, b, np.einsum("lkq,lq->lk", B, dt / np.linalg.norm(dt, axis=1)[:, None] * eps))
    lin = Z + np.einsum("lkq,lq->lk", B, dt / np.linalg.norm(dt, axis=1)[:, None] * eps)
    assert np.median(np.linalg.norm(w.position(f4, b4) - lin, axis=1)) < 1e-6 * eps

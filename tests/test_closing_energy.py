"""The closing energy (Eq. 1) as residual blocks: finite-difference Jacobian and rigid-motion invariance."""

import numpy as np
import pytest

from smocknb import build_tangram, load_pattern
from smocknb.stages.closing import _System
from smocknb.symmetry import rotation

CASES = ["arrow", "braid", "resch_3", "resch_4", "resch_6"]


def _z(system, tg, seed):
    rng = np.random.default_rng(seed)
    X = tg.X_open + 0.05 * rng.normal(size=tg.X_open.shape)
    T = tg.periods + 0.05 * rng.normal(size=(2, 2))
    return system.pack(X, T)


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("eta", [0.0, 0.4])
def test_jacobian_matches_finite_differences(name, eta):
    tg = build_tangram(load_pattern(name))
    system = _System(tg, alpha_rigid=2.0, alpha_stitch=0.5)
    z = _z(system, tg, 1)
    _, J = system.residuals(z, eta)
    J = J.toarray()
    h = 1e-6
    Jfd = np.zeros_like(J)
    for k in range(len(z)):
        e = np.zeros_like(z)
        e[k] = h
        Jfd[:, k] = (system.residuals(z + e, eta, jac=False)[0] - system.residuals(z - e, eta, jac=False)[0]) / (2 * h)
    np.testing.assert_allclose(J, Jfd, atol=1e-6)


@pytest.mark.parametrize("name", CASES)
def test_residuals_are_invariant_under_rigid_motions(name):
    tg = build_tangram(load_pattern(name))
    system = _System(tg)
    z = _z(system, tg, 2)
    X, T = system.unpack(z)
    R = rotation(0.83)
    z2 = system.pack(X @ R.T + np.array([3.0, -1.5]), T @ R.T)
    for eta in (0.3, 1.0):
        np.testing.assert_allclose(system.residuals(z2, eta, jac=False)[0], system.residuals(z, eta, jac=False)[0],
                                   atol=1e-12)
    # at η = 0 the stitching block is the segment vectors themselves: they turn with the motion, their norms stay
    r0 = system.residuals(z, 0.0, jac=False)[0]
    r2 = system.residuals(z2, 0.0, jac=False)[0]
    nr = len(system.rl)
    np.testing.assert_allclose(r2[:nr], r0[:nr], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(r2[nr:].reshape(-1, 2), axis=1),
                               np.linalg.norm(r0[nr:].reshape(-1, 2), axis=1), atol=1e-12)


@pytest.mark.parametrize("name", [*CASES, "leaf", "box"])
@pytest.mark.parametrize("eta", [0.0, 0.4])
@pytest.mark.parametrize("finite", [False, True])
def test_fast_values_equal_the_residuals_and_jacobian(name, eta, finite):
    """The solver's one-pass residuals and Jacobian values (rigid and stitching edges together, in the fixed
    structure's order) are those of ``residuals`` and its sparse Jacobian, with weights other than 1, on a
    periodic cell and on a finite tiling of it."""
    pattern = load_pattern(name)
    tg = build_tangram(pattern.tile(2, 2) if finite else pattern)
    system = _System(tg, alpha_rigid=2.0, alpha_stitch=0.5)
    rng = np.random.default_rng(3)
    z = system.pack(tg.X_open + 0.05 * rng.normal(size=tg.X_open.shape), tg.periods)
    rows, cols, const = system._structure(eta)
    gvals = np.array([1.0, 1.0, -0.6, 0.8, 0.6, -0.8])
    fun = system._evaluator(eta, const, (0, 1, 0.25, -0.5, 0.8, 0.6), gvals)
    r_all, jac = fun(z)
    v_all = jac()
    r, vals = r_all[:-3], v_all[: -len(gvals)]
    r_ref, J = system.residuals(z, eta)
    np.testing.assert_array_equal(r, r_ref)
    J_fast = np.zeros(J.shape)
    np.add.at(J_fast, (rows, cols), vals)
    np.testing.assert_allclose(J_fast, J.toarray(), rtol=0, atol=1e-15)
    # the gauge rows: vertex 0 held at p, vertex 1 on the ray from it along q
    np.testing.assert_array_equal(v_all[-len(gvals):], gvals)
    x0, x1 = z[0:2], z[2:4]
    np.testing.assert_allclose(r_all[-3:], [x0[0] - 0.25, x0[1] + 0.5,
                                            0.8 * (x1[1] - x0[1]) - 0.6 * (x1[0] - x0[0])], rtol=0, atol=1e-15)
    assert fun(z)[0] is not fun(z)[0]  # fresh arrays per call: the solver keeps the accepted ones

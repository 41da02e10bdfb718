import numpy as np
import pytest
from conftest import PAPER_PATTERNS

from smocknb import ParameterError, close_tangram, load_pattern
from smocknb.geometry.lsq import edge_vectors


@pytest.mark.parametrize("name", PAPER_PATTERNS)
def test_paper_patterns_close(closed, name):
    r = closed(name)
    assert r.stitch_residual < 1e-9
    assert r.rigid_residual < 1e-9
    assert r.well_constrained
    assert r.symmetry == 2
    assert 0 < r.area_ratio < 1


# the verdict on the rest of the library, pinned as it honestly is
PINNED = {"zigzag": True, "double_heart": True, "rotated_box": True, "star": True, "flower": False,
          "leaf_reverse": True}


@pytest.mark.parametrize("name", sorted(PINNED))
def test_other_verdicts_pinned(closed, name):
    assert closed(name).well_constrained is PINNED[name]


def test_ill_constrained_reports_reason(closed):
    r = closed("flower")
    assert not r.well_constrained
    assert "no closed configuration" in r.reason
    assert max(r.stitch_residual, r.rigid_residual) > 1e-3


def _check_closed(r):
    tg = r.tangram
    X, T = r.fully_closed.X, r.fully_closed.periods
    uid = tg.uid
    (SE, SS), (RE, RS) = tg.stitch_edges, tg.rigid_edges
    d = edge_vectors(X, T, uid[SE[:, 0]], uid[SE[:, 1]], SS.astype(float))
    assert np.abs(d).max() < 1e-9  # every stitching line collapsed
    l0 = np.linalg.norm(edge_vectors(tg.X_open, tg.periods, uid[RE[:, 0]], uid[RE[:, 1]], RS.astype(float)), axis=1)
    l1 = np.linalg.norm(edge_vectors(X, T, uid[RE[:, 0]], uid[RE[:, 1]], RS.astype(float)), axis=1)
    np.testing.assert_allclose(l1, l0, atol=1e-9)  # rigid edges keep their length


@pytest.mark.parametrize("name", ["arrow", "braid", "diamond", "box"])
def test_closed_invariants_measured_independently(closed, name):
    _check_closed(closed(name))


def test_eta_one_returns_open(closed):
    r = closed("arrow")
    c = r.configuration(1.0)
    np.testing.assert_allclose(c.X, r.tangram.X_open)
    r2 = close_tangram(load_pattern("arrow"), {"eta": 1.0})
    np.testing.assert_allclose(r2.closed.X, r2.tangram.X_open, atol=1e-12)


@pytest.mark.parametrize("name, vanish", [("arrow", True), ("brick", True), ("diamond", True), ("braid", False)])
def test_pleat_faces_vanish_when_closed(closed, name, vanish):
    A = np.abs(closed(name).face_areas())
    assert len(A) > 0
    if vanish:
        assert A.max() < 1e-9
    else:
        assert A.min() > 0.1


def test_widened_middle_column_is_ill_constrained():
    """Fig. 28 (after Ren et al. 2024, Fig. 14): doubling the middle column's width breaks closing."""
    braid = load_pattern("braid")
    wide = braid.with_lines(braid.lines, column_widths=(1.0, 2.0, 1.0), name="braid_wide")
    r = close_tangram(wide)
    assert not r.well_constrained
    assert max(r.stitch_residual, r.rigid_residual) > 1e-2


@pytest.mark.parametrize("name", ["arrow", "braid", "brick", "box", "twisted_square"])
def test_every_intermediate_eta_is_reachable(closed, name):
    r = closed(name)
    for eta in np.linspace(0.05, 0.95, 7):
        c = r.configuration(float(eta))
        assert c.stitch_residual < 1e-8 and c.rigid_residual < 1e-8, eta


def test_stitch_length_decreases_monotonically_along_path(closed):
    r = closed("arrow")
    tg = r.tangram
    uid = tg.uid
    (SE, SS) = tg.stitch_edges
    lengths = [np.linalg.norm(edge_vectors(c.X, c.periods, uid[SE[:, 0]], uid[SE[:, 1]], SS.astype(float)),
                              axis=1).sum() for c in r.path]
    assert all(a >= b - 1e-12 for a, b in zip(lengths, lengths[1:], strict=False))


def test_energy_invariant_under_rigid_motion(closed):
    from smocknb.stages.closing import _System

    r = closed("leaf")
    s = _System(r.tangram)
    c = r.configuration(0.5)
    z = s.pack(c.X, c.periods)
    th = 0.7
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    z2 = s.pack(c.X @ R.T + [3.0, -2.0], c.periods @ R.T)
    e1 = np.sum(s.residuals(z, 0.5, jac=False)[0] ** 2)
    e2 = np.sum(s.residuals(z2, 0.5, jac=False)[0] ** 2)
    assert e1 == pytest.approx(e2, abs=1e-12)


def test_jacobian_matches_finite_differences():
    from smocknb.stages.closing import _System

    s = _System(close_tangram(load_pattern("braid"), {"steps": 1}).tangram)
    rng = np.random.default_rng(1)
    z = s.pack(s.tg.X_open, s.tg.periods) + 0.05 * rng.standard_normal(s.n_z)
    for eta in (0.0, 0.4):
        _r, J = s.residuals(z, eta)
        num = np.zeros_like(J.toarray())
        h = 1e-7
        for k in range(len(z)):
            dz = np.zeros_like(z)
            dz[k] = h
            num[:, k] = (s.residuals(z + dz, eta, jac=False)[0] - s.residuals(z - dz, eta, jac=False)[0]) / (2 * h)
        np.testing.assert_allclose(J.toarray(), num, atol=1e-6)


def test_periods_tile_the_plane(closed):
    r = closed("arrow")
    T = r.periods_closed
    assert abs(np.linalg.det(T)) == pytest.approx(0.25 * 8)
    lp = r.line_points_closed
    assert lp.shape == (2, 2)


def test_flexes_reported(closed):
    assert closed("arrow").flexes == 0
    assert closed("diamond").flexes == 0
    assert closed("leaf_reverse").flexes > 0


def test_finite_tiled_pattern_closes():
    r = close_tangram(load_pattern("arrow").tile(3, 3))
    assert r.well_constrained and r.periods_closed is None
    _check_closed(r)


def test_bad_closing_params():
    with pytest.raises(ParameterError, match=r"closing__eta' must lie in \[0.0, 1.0\]"):
        close_tangram(load_pattern("arrow"), {"eta": 1.5})
    with pytest.raises(ParameterError, match="Did you mean 'closing__steps'"):
        close_tangram(load_pattern("arrow"), {"step": 3})
    with pytest.raises(ParameterError, match="must lie in"):
        closed_res = close_tangram(load_pattern("arrow"), {"steps": 2})
        closed_res.configuration(-0.1)


def test_dense_and_sparse_normal_equations_close_alike(monkeypatch):
    """The closing's Levenberg–Marquardt solves small systems dense and large ones sparse: both paths give the
    same closed configuration (the switch is a cost choice, never a change of result)."""
    import smocknb.geometry.lsq as lsq

    p = load_pattern("arrow")  # rigid once closed (no flexes): one closed configuration up to rigid motion
    dense = close_tangram(p, cache=False)
    monkeypatch.setattr(lsq, "DENSE_MAX", 0)
    sparse = close_tangram(p, cache=False)  # solved again, not the cached cell
    assert dense.well_constrained and sparse.well_constrained and dense.flexes == 0
    assert dense.area_ratio == pytest.approx(sparse.area_ratio, abs=1e-9)
    assert np.abs(dense.X_closed - sparse.X_closed).max() < 1e-7

"""The Tangram energy with sliding closed points: analytic Jacobian, rigid-motion invariance, the guard."""

import numpy as np
import pytest
from resumed_run import resumed_weights

from smocknb.geometry.project import SurfaceProjector, closest_on_triangles
from smocknb.stages.optimize import FloatingPlacer, TangleGuard, TangramEnergy, _reweighted, _still_falling
from smocknb.validity import flat_lines


def problem(seed=0):
    rng = np.random.default_rng(seed)
    n, L = 12, 6
    Y = rng.normal(size=(n, 2))
    edges = np.array([[i, j] for i in range(n) for j in range(i + 1, n) if (i + j) % 3 == 0])[:20]
    vline = np.arange(n) % L
    edges = edges[vline[edges[:, 0]] != vline[edges[:, 1]]]
    corners = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8]])
    rest = np.array([1.0, 2.0, 0.5])
    Z = rng.normal(size=(L, 3))
    B = np.linalg.qr(rng.normal(size=(L, 3, 3)))[0][..., :2]
    targets = np.linalg.norm(Z[vline[edges[:, 1]]] - Z[vline[edges[:, 0]]], axis=1)
    en = TangramEnergy(n, edges, targets, corners, rest, Y, closed_edges=vline[edges], n_closed=L)
    return en, Y, Z, B, rng.normal(size=(L, 3))


def test_sliding_jacobian_matches_finite_differences():
    en, Y, Z, B, Za = problem()
    r, J = en.residuals(Y, 1.0, 3.0, Z, B, 0.7, Za)
    x = np.concatenate([Y.ravel(), np.zeros(2 * len(Z))])
    assert J.shape == (len(r), len(x)) == (en.m, en.n_unknowns)

    def f(x):
        Yx = x[: 2 * en.n].reshape(-1, 2)
        Zx = Z + np.einsum("lkq,lq->lk", B, x[2 * en.n:].reshape(-1, 2))
        return en.residuals(Yx, 1.0, 3.0, Zx, B, 0.7, Za)[0]

    h = 1e-6
    Jfd = np.stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))], axis=1)
    assert np.allclose(J.toarray(), Jfd, atol=1e-6)


def test_fixed_target_jacobian_matches_finite_differences():
    en, Y, _Z, _B, _Za = problem(1)
    en0 = TangramEnergy(en.n, np.stack([en.i, en.j], 1), en.t, en.c, en.rest, Y)
    _r, J = en0.residuals(Y, 1.0, 2.0)
    h = 1e-6
    x = Y.ravel()
    Jfd = np.stack([(en0.residuals((x + h * e).reshape(-1, 2), 1.0, 2.0)[0]
                     - en0.residuals((x - h * e).reshape(-1, 2), 1.0, 2.0)[0]) / (2 * h) for e in np.eye(len(x))], 1)
    assert np.allclose(J.toarray(), Jfd, atol=1e-6)


def test_energies_are_invariant_under_rigid_motions():
    en, Y, Z, B, Za = problem(2)
    c, s = np.cos(0.7), np.sin(0.7)
    R2 = np.array([[c, -s], [s, c]])
    Q = np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))[0]
    e0 = en.energies(Y, Z)
    e1 = en.energies(Y @ R2.T + [3.0, -1.0], Z @ Q.T + [1.0, 2.0, 3.0])
    assert np.allclose(e0, e1, rtol=1e-12)
    # the shape and pleat residuals too (the anchor, a pull towards fixed points, is deliberately not)
    r0 = en.residuals(Y, 1.0, 1.0, Z, B, 0.0, Za)[0][: en.ne + en.na]
    r1 = en.residuals(Y @ R2.T, 1.0, 1.0, Z @ Q.T, np.einsum("ij,ljq->liq", Q, B), 0.0, Za @ Q.T)[0][: en.ne + en.na]
    assert np.allclose(r0, r1, atol=1e-12)


def test_projection_finds_the_closest_point_on_a_mesh():
    from smocknb.surfaces import realistic_surface

    m = realistic_surface("shell", n_vertices=400)
    pr = SurfaceProjector(m.V, m.F)
    rng = np.random.default_rng(0)
    P = m.V[rng.choice(len(m.V), 40)] + 0.01 * rng.normal(size=(40, 3))
    X, f = pr.project(P)
    T = m.V[m.F]
    # brute force over all faces
    Xa = np.stack([closest_on_triangles(np.repeat(p[None], len(T), 0), T[:, 0], T[:, 1], T[:, 2]) for p in P])
    best = np.min(np.linalg.norm(Xa - P[:, None], axis=2), axis=1)
    assert np.allclose(np.linalg.norm(X - P, axis=1), best, atol=1e-12)
    B = pr.tangent_basis(f)
    assert np.allclose(np.einsum("lkq,lk->lq", B, pr.normals[f]), 0, atol=1e-12)


def test_guard_rejects_a_layout_that_flips_a_face():
    Y = np.array([[0, 0], [1, 0], [0, 1.0]])
    g = TangleGuard(Y, np.array([[0, 1, 2]]))
    assert not g.tangles(Y + 0.1)
    assert g.tangles(Y * [1, -1])


@pytest.mark.parametrize("slide", ["never", "always"])
def test_optimize_reproduces_a_flat_target(slide):
    from smocknb.pipeline import Pipeline

    pipe = Pipeline(mesh="builtin:flat", pattern="arrow", field__lines=60, optimize__slide=slide)
    pipe.run(until="optimize")
    o = pipe.optimize
    assert o.converged and o.validity.valid and o.iterations <= 3
    assert np.abs(np.asarray(o.Y_closed)[:, 2]).max() < 1e-9  # closed points stay on the plane


def _fd_jacobian(f, x, h=1e-7):
    return np.stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))], axis=1)


def barrier_problem():
    from smocknb.geometry.barrier import InjectivityBarrier

    # two segments and a free vertex near both, one segment being a stitching line of two points
    Y = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.3], [0.2, 1.0], [0.9, 0.25], [2.0, 2.0]])
    S = np.array([[0, 1], [3, 4]])
    owner = np.array([-1, 0])
    vline = np.array([-1, -1, -1, 0, 0, -1])
    bar = InjectivityBarrier(Y + [[0, 0], [0, 0], [0, 5.0], [0, 0], [0, 0], [0, 0]], S, owner, vline,
                             np.zeros((0, 3), dtype=np.int64), delta=0.5, weight=2.0)
    return bar, Y


def test_injectivity_barrier_jacobian_matches_finite_differences():
    bar, Y = barrier_problem()
    r, J = bar.residuals(Y, 2 * len(Y))
    assert len(r) >= 2 and np.all(r > 0)  # vertex 2 is near both segments, vertex 4 near segment 0

    def f(x):
        rr, _ = bar.residuals(x.reshape(-1, 2), 2 * len(Y))
        assert len(rr) == len(r)  # the active set does not change within the differences
        return rr

    assert np.allclose(J.toarray(), _fd_jacobian(f, Y.ravel()), atol=1e-6)


def test_barriers_are_invariant_under_rigid_motions():
    from smocknb.geometry.barrier import CollapseBarrier

    bar, Y = barrier_problem()
    c, s = np.cos(1.1), np.sin(1.1)
    R = np.array([[c, -s], [s, c]])
    r0 = bar.residuals(Y, 12)[0]
    r1 = bar.residuals(Y @ R.T + [4.0, -2.0], 12)[0]
    assert np.allclose(np.sort(r0), np.sort(r1), atol=1e-12)
    T = np.array([[0, 1, 2], [1, 4, 2]])
    col = CollapseBarrier(Y + [[0, 0], [0, 0], [0, 0.4], [0, 0], [0, 0], [0, 0]], T, tau=0.5)
    q0, q1 = col.residuals(Y, 12)[0], col.residuals(Y @ R.T + [4.0, -2.0], 12)[0]
    assert len(q0) >= 1 and np.allclose(q0, q1, atol=1e-12)


def test_collapse_barrier_jacobian_and_activity():
    from smocknb.geometry.barrier import CollapseBarrier

    rng = np.random.default_rng(3)
    Y0 = rng.normal(size=(8, 2))
    T = np.array([[0, 1, 2], [2, 3, 4], [4, 5, 6], [5, 7, 6]])
    col = CollapseBarrier(Y0, T, tau=0.5)
    assert len(col.residuals(Y0, 16)[0]) == 0  # idle at the start layout
    Y = Y0.copy()
    Y[2] = 0.5 * (Y[0] + Y[1]) + 0.05 * (Y[2] - 0.5 * (Y[0] + Y[1]))  # squeeze triangle 0 to 5 % of its area
    r, J = col.residuals(Y, 16)
    assert len(r) == 1 and r[0] == pytest.approx(1 - 0.05 / 0.5)
    Jfd = _fd_jacobian(lambda x: col.residuals(x.reshape(-1, 2), 16)[0], Y.ravel())
    assert np.allclose(J.toarray(), Jfd, atol=1e-6)


def test_crossing_guard_counts_new_crossings():
    from smocknb.validity import CrossingGuard, stitch_crossings

    Y = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.5], [0.5, 1.5]])
    g = CrossingGuard(Y, [np.array([2, 3])], np.array([[0, 1]]))
    assert g.base == 0 and not g.grows(Y + 0.01)
    Y2 = Y.copy()
    Y2[2] = [0.5, -0.5]  # the stitching line now crosses the underlay edge
    assert g.grows(Y2) and g.count(Y2) == 1 == sum(stitch_crossings(Y2, [np.array([2, 3])], np.array([[0, 1]])))


def _rows(en, block):
    """Row slice of one residual block of TangramEnergy: E_shape (Eq. 2), E_pleat, the sliding anchor."""
    return {"shape": slice(0, en.ne), "pleat": slice(en.ne, en.ne + en.na), "anchor": slice(en.ne + en.na, en.m)}[block]


@pytest.mark.parametrize("block", ["shape", "pleat", "anchor"])
def test_each_energy_block_matches_finite_differences(block):
    en, Y, Z, B, Za = problem(3)
    x = np.concatenate([Y.ravel(), np.zeros(2 * len(Z))])
    rows = _rows(en, block)

    def f(x):
        Yx = x[: 2 * en.n].reshape(-1, 2)
        Zx = Z + np.einsum("lkq,lq->lk", B, x[2 * en.n:].reshape(-1, 2))
        return en.residuals(Yx, 1.3, 2.1, Zx, B, 0.4, Za)[0][rows]

    J = en.residuals(Y, 1.3, 2.1, Z, B, 0.4, Za)[1].tocsr()[rows].toarray()
    assert np.abs(J).max() > 0  # the block is present and depends on the unknowns
    h = 1e-6
    Jfd = np.stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))], axis=1)
    np.testing.assert_allclose(J, Jfd, atol=1e-6)


@pytest.mark.parametrize("block", ["shape", "pleat"])
def test_each_energy_block_is_invariant_under_rigid_motions(block):
    en, Y, Z, B, Za = problem(4)
    rows = _rows(en, block)
    c, s = np.cos(-1.1), np.sin(-1.1)
    R2 = np.array([[c, -s], [s, c]])
    Q = np.linalg.qr(np.random.default_rng(9).normal(size=(3, 3)))[0]
    r0 = en.residuals(Y, 1.0, 1.0, Z, B, 0.0, Za)[0][rows]
    r1 = en.residuals(Y @ R2.T + [-2.0, 0.5], 1.0, 1.0, Z @ Q.T + [0.3, 0.1, -4.0], np.einsum("ij,ljq->liq", Q, B),
                      0.0, Za @ Q.T)[0][rows]
    assert np.abs(r0).max() > 1e-6
    np.testing.assert_allclose(r0, r1, atol=1e-12)


def test_seam_energy_is_invariant_under_rigid_motions_of_the_fabric():
    from smocknb.stages.seam_energy import SeamEnergy

    rng = np.random.default_rng(1)
    n = 12
    Y = rng.normal(size=(n, 2))
    pairs = np.array([[[0, 1], [6, 7]], [[1, 2], [7, 8]], [[2, 3], [8, 9]], [[4, 5], [10, 11]]])
    se = SeamEnergy(pairs, [np.array([0, 1, 2]), np.array([3])], 2 * n, weight=0.3)
    c, s = np.cos(0.4), np.sin(0.4)
    R = np.array([[c, -s], [s, c]])
    r0, r1 = se.residuals(Y)[0], se.residuals(Y @ R.T + [5.0, -3.0])[0]
    assert np.abs(r0).max() > 1e-6
    np.testing.assert_allclose(r0, r1, atol=1e-12)


def test_extra_rounds_survive_a_one_round_jump():
    """A sliding run whose E_shape still falls goes on past the schedule even when its last round jumped up
    (re-projection onto a rough mesh); a flat or rising one, or one not sliding, stops; at most 2× max_outer."""
    falling = list(np.geomspace(1e-2, 1e-4, 30))
    jumped = falling[:-1] + [1e-2]
    flat = [1e-3] * 30
    assert _still_falling(jumped, True, 100, 100)
    assert _still_falling(falling, True, 100, 100)
    assert not _still_falling(flat, True, 100, 100)
    assert not _still_falling(jumped, False, 100, 100)
    assert not _still_falling(jumped, True, 200, 100)


def test_a_round_starts_from_the_last_evaluation_reweighted():
    """The next round's residuals and Jacobian entries, rescaled from the last evaluation at the same layout,
    equal a fresh evaluation with the new pleat and barrier weights."""
    from smocknb.stages.optimize import _Evaluation

    en, Y, _Z, _B, _Za = problem(3)
    en0 = TangramEnergy(en.n, np.stack([en.i, en.j], 1), en.t, en.c, en.rest, Y)
    rng = np.random.default_rng(4)
    rb_raw, rc = rng.normal(size=5), rng.normal(size=2)
    bv_raw, cv = rng.normal(size=30), rng.normal(size=12)
    bi = np.concatenate([np.repeat(np.arange(5), 6), 5 + np.repeat(np.arange(2), 6)])
    bj = rng.integers(0, 2 * en.n, size=len(bi))

    def fresh(wp, wb):
        r, v = en0.values(Y, 1.0, wp)
        rb = np.concatenate([np.sqrt(wb) * rb_raw, rc])
        return _Evaluation(Y, r, v, rb, bi, bj, np.concatenate([np.sqrt(wb) * bv_raw, cv]), wp, wb, 5, 30)

    last = fresh(3.0, 0.8)
    entries = slice(4 * en0.ne, 4 * en0.ne + 6 * en0.na)
    got = _reweighted(last, en0.ne, en0.na, entries, 3.0 * 0.8, 0.8 * 0.8)
    want = fresh(3.0 * 0.8, 0.8 * 0.8)
    for name in ("r", "v", "rb", "bv"):
        assert np.allclose(getattr(got, name), getattr(want, name), rtol=1e-14, atol=0), name
    assert got.wp == want.wp and got.wb == want.wb
    # the pleat entries did change: the test sees the rescaling
    assert np.abs(got.v - last.v).max() > 1e-3
    # values() is residuals() without the sparse matrix
    r, J = en0.residuals(Y, 1.0, 2.0)
    r2, v2 = en0.values(Y, 1.0, 2.0)
    assert np.array_equal(r, r2) and np.array_equal(J.data, v2)
    assert np.array_equal(J.row, en0.rows) and np.array_equal(J.col, en0.cols)


def test_fast_schedule_decays_fast_only_far_above_and_below_the_shape_weight():
    """×0.5 while the pleat weight exceeds 10 w_s, the paper's ×0.8 down to w_s (where the folds are chosen),
    ×0.5 after; the other named schedules decay by their one factor down to w_s."""
    from smocknb.stages.optimize import EARLY_ABOVE, EARLY_DECAY, SCHEDULES, round_decay

    decay, _, late = SCHEDULES["fast"]
    early = EARLY_DECAY["fast"]
    w, seen = 100.0, []
    while w > 1e-3:
        d = round_decay(w, 1.0, decay, late, early)
        seen.append((w, d))
        w *= d
    assert all(d == 0.5 for w, d in seen if w > EARLY_ABOVE)
    assert all(d == 0.8 for w, d in seen if 1.0 < w <= EARLY_ABOVE) and all(d == 0.5 for w, d in seen if w <= 1.0)
    assert len(seen) < 0.45 * np.ceil(np.log(1e5) / np.log(1.25))  # far fewer rounds than ×0.8 throughout
    assert round_decay(50.0, 1.0, decay, late) == decay  # without an early decay: the schedule's decay
    assert SCHEDULES["paper"][0] == SCHEDULES["paper"][2] == 0.8  # the paper's schedule is the paper's
    assert "paper" not in EARLY_DECAY and "authors" not in EARLY_DECAY


def test_fast_schedule_decays_quickly_late_only_after_a_round_that_halved_e_shape(monkeypatch):
    """Below the shape weight the 'fast' schedule decays by QUICK_DECAY after a round in which E_shape fell by
    at least half (closed points not sliding), by its late decay after the others; 'paper' never quickly, nor
    an over-braced Tangram (BOX: more rigid edges than free motions). (Without the aimed last decay, which
    replaces the quick decay of a free Tangram's last round where it is predicted to end the run a round sooner:
    tests/test_schedule_aimed.py.)"""
    import smocknb.stages.optimize as opt
    from smocknb.pipeline import Pipeline

    monkeypatch.setattr(opt, "AIMED_DECAY", {})
    from smocknb.stages.optimize import QUICK_DECAY, QUICK_FALL, SCHEDULES, round_decay

    decay, _, late = SCHEDULES["fast"]
    assert round_decay(0.5, 1.0, decay, late, 0.5, QUICK_DECAY["fast"]) == QUICK_DECAY["fast"]
    assert round_decay(2.0, 1.0, decay, late, 0.5, QUICK_DECAY["fast"]) == decay  # folds still being chosen
    assert "paper" not in QUICK_DECAY and "authors" not in QUICK_DECAY
    for schedule, pattern, lines in (("fast", "arrow", 40), ("paper", "arrow", 40), ("fast", "box", 150)):
        pipe = Pipeline(mesh="builtin:saddle", pattern=pattern, field__lines=lines, optimize__schedule=schedule,
                        optimize__slide="never")
        pipe.run(until="optimize")
        h = pipe.optimize.history
        assert pipe.optimize.converged
        factors = {}
        for k in range(1, len(h) - 1):
            if h[k].w_pleat <= 1.0:
                quick = h[k].E_shape <= QUICK_FALL * h[k - 1].E_shape
                factors[quick] = factors.get(quick, set()) | {round(h[k + 1].w_pleat / h[k].w_pleat, 12)}
        if pattern == "box":
            assert len(pipe.open.rigid_edges) > 2 * len(pipe.open.X_open) - 3 and True in factors
            assert set().union(*factors.values()) == {late}
        elif schedule == "fast":
            assert factors[True] == {QUICK_DECAY["fast"]} and factors.get(False, {late}) == {late}
        else:
            assert set().union(*factors.values()) == {0.8}


def test_schedule_of_reads_a_named_schedule_or_the_custom_parameters():
    """One lookup for the optimize loop, the smooth-start continuation and the notebook's progress bar."""
    from smocknb.stages.base import Params
    from smocknb.stages.optimize import PARAMS, SCHEDULES, schedule_of

    for name, sched in SCHEDULES.items():
        # a named schedule keeps its decays (not the custom ones) and takes a cap that is set, else its own
        assert schedule_of(Params("optimize", PARAMS, {"schedule": name, "decay": 0.3})) == sched
        got = schedule_of(Params("optimize", PARAMS, {"schedule": name, "decay": 0.3, "max_outer": 7}))
        assert got == (sched[0], 7, sched[2])
    assert schedule_of(Params("optimize", PARAMS, {"schedule": "custom", "decay": 0.7}))[1] == 100
    custom = Params("optimize", PARAMS, {"schedule": "custom", "decay": 0.7, "max_outer": 12, "late_decay": 0.4})
    assert schedule_of(custom) == (0.7, 12, 0.4)
    # late_decay 0 means: the same as decay
    same = Params("optimize", PARAMS, {"schedule": "custom", "decay": 0.7, "max_outer": 12})
    assert schedule_of(same) == (0.7, 12, 0.7)
    # the early decay: the named schedule's, or the custom parameter (0: decay)
    from smocknb.stages.optimize import EARLY_DECAY, early_decay_of

    for name, sched in SCHEDULES.items():
        assert early_decay_of(Params("optimize", PARAMS, {"schedule": name, "early_decay": 0.1})) == \
            EARLY_DECAY.get(name, sched[0])
    assert early_decay_of(same) == 0.7
    assert early_decay_of(Params("optimize", PARAMS, {"schedule": "custom", "decay": 0.7, "early_decay": 0.4})) == 0.4


def test_a_resumed_fast_run_goes_on_with_the_weights_it_stopped_at():
    """Stopped late (pleat weight below the shape weight), the resumed run's rounds carry the same pleat
    weights as one that was never stopped."""
    from smocknb.pipeline import Pipeline

    full = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=40)
    full.run(until="optimize")
    weights = [h.w_pleat for h in full.optimize.history]
    k = next(i for i, w in enumerate(weights) if w < 1.0) + 2
    assert k < len(weights)
    np.testing.assert_allclose(resumed_weights(k)[: len(weights)], weights, rtol=1e-12)


def test_a_run_resumed_after_a_quick_round_decays_as_the_uninterrupted_one():
    """Stopped right after a late round that halved E_shape (where the fast schedule decays ×0.25), and right
    after the round that follows it, the resumed run's pleat weights are those of the run never stopped: the
    resumed rounds see the stopped run's E_shape history."""
    from smocknb.pipeline import Pipeline
    from smocknb.stages.optimize import QUICK_FALL

    full = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=40)
    full.run(until="optimize")
    hist = full.optimize.history
    weights = [h.w_pleat for h in hist]
    quick = [i for i in range(1, len(hist) - 2)
             if hist[i].w_pleat <= 1.0 and hist[i].E_shape <= QUICK_FALL * hist[i - 1].E_shape]
    assert quick, "the run has no quick late round to stop at"
    for stop in (quick[0] + 1, quick[0] + 2):  # snapshots taken before stopping: the quick round is the last
        np.testing.assert_allclose(resumed_weights(stop)[: len(weights)], weights, rtol=1e-12)  # or before it


def test_a_run_checks_its_last_layout_once(monkeypatch):
    """The fallback's verdict on the direct run and the stage's result check the same layout: one check, the same
    Validity; another layout (or another design) is checked afresh."""
    import smocknb.stages.optimize as opt
    from smocknb.pipeline import Pipeline

    calls = []
    real = opt.fabric_validity

    def counting(*a, **k):
        calls.append(a[0])
        return real(*a, **k)

    monkeypatch.setattr(opt, "fabric_validity", counting)
    pipe = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=40)
    pipe.run(until="optimize")
    o = pipe.optimize
    assert o.params.fallback == "auto" and len(calls) == 1 and calls[0] is o.Y_open
    assert o.validity == real(o.Y_open, pipe.cut.tangram.underlay_triangles, opt.stitch_lines(pipe.cut),
                              pipe.cut.tangram.rigid_edges, reference=pipe.open.X_open)
    assert opt._checked(o.Y_open, pipe.cut, pipe.open) is o.validity and len(calls) == 1
    moved = np.array(o.Y_open)  # a writable copy: checked every time, since it may change in place
    assert opt._checked(moved, pipe.cut, pipe.open) == o.validity and len(calls) == 2
    moved[:, 0] *= -1.0  # mirrored: every underlay triangle flips
    assert opt._checked(moved, pipe.cut, pipe.open).flipped > 0 and len(calls) == 3
    assert opt._checked(o.Y_open, pipe.cut, pipe.open) is o.validity and len(calls) == 3  # still remembered


def test_the_final_check_takes_crossings_and_flips_from_the_guards_only_for_a_layout_they_accepted(monkeypatch):
    """The last layout of a run whose guards accepted its steps is checked for overlap alone, and its Validity
    is the full check's; a copy of it, a layout the guards never saw (mirrored: every face flips) and the
    same layout under another design's results are counted in full."""
    import smocknb.stages.optimize as opt
    from smocknb.pipeline import Pipeline

    seen = []
    real = opt.fabric_validity

    def recording(*a, **k):
        seen.append(k.get("untangled", False))
        return real(*a, **k)

    monkeypatch.setattr(opt, "fabric_validity", recording)
    pipe = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=40, optimize__fallback="off")
    pipe.run(until="optimize")
    o = pipe.optimize
    assert seen == [True] and o.converged
    full = real(o.Y_open, pipe.cut.tangram.underlay_triangles, opt.stitch_lines(pipe.cut),
                pipe.cut.tangram.rigid_edges, reference=pipe.open.X_open)
    assert o.validity == full
    mirrored = np.array(o.Y_open)
    mirrored[:, 0] *= -1.0
    mirrored.flags.writeable = False
    assert opt._checked(mirrored, pipe.cut, pipe.open).flipped > 0 and seen[-1] is False
    assert not opt._is_guarded(np.array(o.Y_open), pipe.cut, pipe.open)
    assert not opt._is_guarded(o.Y_open, object(), pipe.open)
    assert opt._is_guarded(o.Y_open, pipe.cut, pipe.open)


def test_a_floating_placer_given_the_flattened_lines_places_as_one_that_flattens_them():
    rng = np.random.default_rng(4)
    X0 = rng.random((24, 2))
    lines = [np.arange(i, i + 4) for i in range(0, 24, 4)]
    floating = rng.random(24) < 0.4
    Y = X0 @ np.array([[0.8, -0.6], [0.6, 0.8]]) + 0.02 * rng.random((24, 2))
    a = FloatingPlacer(X0, lines, floating)(Y)
    b = FloatingPlacer(X0, lines, floating, flat_lines(lines))(Y)
    assert np.array_equal(a, b) and not np.array_equal(a, Y)


def test_a_sliding_run_that_misses_polishes_the_fabric_for_the_closed_points_where_they_ended():
    """BRICK on a small monkey saddle with a short schedule ends its sliding rounds above the tolerance; then
    the fabric alone is solved further for the closed points where they ended (fixed, on the mesh): the rounds
    before it are those of a run without the polish, the polish rounds keep those closed points, their E_shape
    is the chords' E_shape of Eq. 2 and ends lower."""
    import warnings

    from smocknb.pipeline import Pipeline
    from smocknb.stages.optimize import iterate_optimize
    from smocknb.surfaces import realistic_surface

    pipe = Pipeline(mesh=realistic_surface("monkey_saddle", n_vertices=400), pattern="brick", field__lines=60,
                    field__align="none", optimize__fallback="off", optimize__schedule="custom",
                    optimize__max_outer=30, optimize__slide="always")
    pipe.run(until="open")
    inputs = {n: pipe.result(n) for n in ("open", "cut", "field", "closing")}
    params = pipe.params("optimize")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        polished = list(iterate_optimize(dict(inputs), params))
        plain = list(iterate_optimize({**inputs, "polish": False}, params))
    assert plain[-1].E_shape > params.tolerance
    assert len(plain) < len(polished)
    assert [s.E_shape for s in polished[: len(plain)]] == [s.E_shape for s in plain]
    tail = polished[len(plain):]
    for s in tail:
        assert np.array_equal(s.Y_closed, plain[-1].Y_closed)
    assert tail[-1].E_shape < 0.5 * plain[-1].E_shape
    Y, Z = tail[-1].Y, tail[-1].Y_closed
    E = inputs["open"].rigid_edges
    ends = inputs["cut"].tangram.vertex_line[E]
    r = np.linalg.norm(Y[E[:, 1]] - Y[E[:, 0]], axis=1) / np.linalg.norm(Z[ends[:, 1]] - Z[ends[:, 0]], axis=1) - 1
    assert np.isclose(r @ r, tail[-1].E_shape, rtol=1e-9)


def test_a_run_stopped_past_its_schedule_polishes_when_resumed():
    """Stopped in its extra sliding rounds (past max_outer) and run on, a run has no schedule left: it polishes
    the fabric for the closed points where the stopped run left them, instead of ending where it was stopped."""
    import warnings

    from smocknb.pipeline import Pipeline
    from smocknb.surfaces import realistic_surface

    kw = dict(pattern="brick", field__lines=60, field__align="none", optimize__fallback="off",
              optimize__schedule="custom", optimize__max_outer=30, optimize__slide="always")
    pipe = Pipeline(mesh=realistic_surface("monkey_saddle", n_vertices=400), **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        it = pipe.iterate_optimize()
        for _ in range(36):
            snap = next(it)
        it.close()
        assert pipe.optimize.stopped and snap.iteration >= 30
        pipe.run(until="optimize")
    o = pipe.optimize
    assert not o.stopped and len(o.history) > 36
    assert np.array_equal(o.Y_closed, snap.Y_closed)
    assert o.E_shape < 0.5 * snap.E_shape


def test_the_smooth_starts_first_phase_does_not_polish_and_its_second_may():
    """The smooth start runs its first phase with ``inputs["polish"] = False`` (its closed points go on sliding
    on the mesh) and its second, the one that ends on the mesh, without that."""
    from smocknb.pipeline import Pipeline
    from smocknb.stages.optimize import PARAMS, OptimizeSnapshot
    from smocknb.stages.smooth_start import iterate_smooth_start
    from smocknb.surfaces import realistic_surface

    pipe = Pipeline(mesh=realistic_surface("bumpy_cap", n_vertices=300), pattern="arrow", field__lines=40,
                    optimize__smooth_start=5)
    pipe.run(until="open")
    inputs = {n: pipe.result(n) for n in ("open", "cut", "field", "closing")}
    polish = []

    def iterate(inp, params):
        polish.append(inp.get("polish", True))
        yield OptimizeSnapshot(0, 1.0, 0.0, 1.0, inp["open"].X_open, 0.0, inp["cut"].Y_closed)

    list(iterate_smooth_start(inputs, pipe.params("optimize"), PARAMS, iterate, lambda *a, **k: None))
    assert polish == [False, True]

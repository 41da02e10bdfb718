"""The 'fast' schedule's faster start (``FREE_DECAY``) on Tangrams that are neither over-braced nor stressed."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from smocknb.errors import SmockError
from smocknb.pipeline import Pipeline
from smocknb.stages.optimize import (
    EARLY_ABOVE,
    EARLY_DECAY,
    FREE_DECAY,
    SCHEDULES,
    STRESSED_ABOVE,
    free_decay_of,
    stress_density,
)


def test_stress_density_counts_the_self_stresses_per_edge():
    """A braced square (both diagonals) has one self-stress in six edges, a triangle and a triangulated square
    none; a patch smaller than the layout counts only the edges inside it."""
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    braced = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]])
    assert stress_density(square, braced) == pytest.approx(1 / 6)
    assert stress_density(square, braced[:5]) == 0.0
    assert stress_density(square[:3], np.array([[0, 1], [1, 2], [2, 0]])) == 0.0
    assert stress_density(square, np.zeros((0, 2), dtype=int)) == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an empty layout: no mean of an empty slice
        assert stress_density(np.zeros((0, 2)), np.zeros((0, 2), dtype=int)) == 0.0
    # a row of braced squares far from the centroid of a large layout is outside a small central patch
    far = np.vstack([square, square + [100.0, 0.0], [[50.0, 0.0], [51.0, 0.0], [50.5, 1.0]]])
    edges = np.vstack([braced, braced + 4, [[8, 9], [9, 10], [10, 8]]])
    assert stress_density(far, edges, m=3) == 0.0
    assert stress_density(far, edges) == pytest.approx(2 / 15)
    # generic: the count does not depend on where the layout sits or on its scale
    assert stress_density(3.0 * square + [5.0, -2.0], braced) == pytest.approx(1 / 6)


@pytest.fixture(scope="module")
def opened() -> dict[str, Pipeline]:
    out = {}
    for pattern in ("arrow", "box", "double_heart", "twisted_square"):
        p = Pipeline(mesh="builtin:saddle", pattern=pattern, field__lines=60, optimize__slide="never")
        p.run(until="open")
        out[pattern] = p
    return out


def test_the_stressed_and_over_braced_tangrams_are_told_apart(opened):
    """BOX and DOUBLE_HEART carry self-stresses in every cell (DOUBLE_HEART is not over-braced by the count),
    ARROW none, TWISTED_SQUARE a few: only the first two keep the schedule's decays."""
    dens = {k: stress_density(p.open.X_open, p.open.rigid_edges) for k, p in opened.items()}
    assert dens["box"] > STRESSED_ABOVE and dens["double_heart"] > STRESSED_ABOVE
    assert dens["arrow"] == 0.0 and 0.0 < dens["twisted_square"] <= STRESSED_ABOVE
    op = opened["double_heart"].open
    assert len(op.rigid_edges) <= 2 * len(op.X_open) - 3  # not over-braced by the count


def _factors(p: Pipeline, schedule: str) -> list[tuple[float, float]]:
    p.set_params(optimize__schedule=schedule)
    p.run(until="optimize")
    h = p.optimize.history
    assert p.optimize.converged
    return [(h[k].w_pleat, round(h[k + 1].w_pleat / h[k].w_pleat, 12)) for k in range(len(h) - 1)]


def test_fast_starts_faster_only_on_free_tangrams(opened):
    """'fast' decays ×FREE_DECAY early and in the middle on ARROW and TWISTED_SQUARE, ×EARLY_DECAY then ×0.8
    on BOX and DOUBLE_HEART; 'paper' keeps ×0.8 throughout on a free Tangram."""
    early, middle = FREE_DECAY["fast"]
    decay = SCHEDULES["fast"][0]
    for pattern, (e, d) in (("arrow", (early, middle)), ("twisted_square", (early, middle)),
                            ("box", (EARLY_DECAY["fast"], decay)), ("double_heart", (EARLY_DECAY["fast"], decay))):
        seen = _factors(opened[pattern], "fast")
        if e == early:  # a free Tangram starts after the early cut (FREE_START): no round at the initial weight
            assert opened[pattern].optimize.history[0].w_pleat == pytest.approx(100.0 * early), pattern
            assert not [f for w, f in seen if w > EARLY_ABOVE], pattern
        else:
            assert opened[pattern].optimize.history[0].w_pleat == 100.0, pattern
            assert {f for w, f in seen if w > EARLY_ABOVE} == {e}, pattern
        assert {f for w, f in seen if 1.0 < w <= EARLY_ABOVE} == {d}, pattern
    assert {f for w, f in _factors(opened["arrow"], "paper") if w > 1.0} == {0.8}
    assert free_decay_of(opened["arrow"].params("optimize")) is None  # 'paper' now
    assert "paper" not in FREE_DECAY and "authors" not in FREE_DECAY


def test_the_faster_start_takes_fewer_rounds_to_the_same_folds(opened):
    """ARROW under 'fast' against the same schedule without the faster start (custom, as bench/schedules.py
    compares them): fewer rounds, both converged, E_pleat within 5 %."""
    p = opened["arrow"]
    p.set_params(optimize__schedule="fast")
    p.run(until="optimize")
    fast = p.optimize
    p.set_params(optimize__schedule="custom", optimize__decay=0.8, optimize__max_outer=100,
                 optimize__late_decay=0.5, optimize__early_decay=0.5, optimize__quick_decay=0.25)
    p.run(until="optimize")
    before = p.optimize
    assert fast.converged and before.converged
    assert fast.iterations < before.iterations
    assert fast.E_pleat == pytest.approx(before.E_pleat, rel=0.05)


def test_skipping_the_first_round_keeps_the_folds(opened, monkeypatch):
    """FREE_START: ARROW and TWISTED_SQUARE under 'fast' without the round at the initial pleat weight end with
    the same E_pleat (to 0.5 %) and E_shape's tolerance in one round fewer than with it."""
    import smocknb.stages.optimize as opt
    from smocknb.stages.seamless_optimize import optimize_design

    for pattern in ("arrow", "twisted_square"):
        p = opened[pattern]
        p.set_params(optimize__schedule="fast")
        p.run(until="optimize")
        inputs = {k: getattr(p, k) for k in ("closing", "field", "cut", "open")}
        skipped = optimize_design(inputs, p.params("optimize"))
        monkeypatch.setitem(opt.FREE_START, "fast", False)
        kept = optimize_design(inputs, p.params("optimize"))
        monkeypatch.undo()
        assert skipped.converged and kept.converged, pattern
        assert kept.history[0].w_pleat == 100.0 and skipped.history[0].w_pleat == kept.history[1].w_pleat
        assert skipped.iterations == kept.iterations - 1, pattern
        assert skipped.E_pleat == pytest.approx(kept.E_pleat, rel=5e-3), pattern


def test_no_round_is_skipped_where_the_cut_lands_below_the_shape_weight(opened):
    """FREE_START only where w_pleat / 64 still exceeds w_shape: at w_pleat 50 the first round is at 50 (the
    first late round's quick decay compares it with that round), at the default 100 at 1.5625."""
    p = opened["arrow"]
    p.set_params(optimize__schedule="fast", optimize__w_pleat=50.0)
    p.run(until="optimize")
    assert p.optimize.history[0].w_pleat == 50.0 and p.optimize.converged
    p.set_params(optimize__w_pleat=100.0)
    p.run(until="optimize")
    assert p.optimize.history[0].w_pleat == pytest.approx(100.0 / 64.0)


def test_designs_with_seams_keep_todays_decays(monkeypatch):
    """A design tiled across a seam (BRAID on a skirt) decays ×0.8 down to w_s as before: the faster start is
    measured on disks only, and its stress test is not even made."""
    import warnings

    from closed_surfaces import annulus

    import smocknb.stages.optimize as opt
    from smocknb.mesh import clean_mesh

    def refused(*a, **k):
        raise AssertionError("stress_density called on a design with seams")

    monkeypatch.setattr(opt, "stress_density", refused)
    V, F = annulus(nr=9, nt=56, r0=0.55, r1=0.9, seed=3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p = Pipeline(mesh=clean_mesh(V, F, name="skirt"), pattern="braid", field__lines=80)
        p.run(until="optimize")
    assert len(p.cut.seams)
    h = p.optimize.history
    assert len(h) >= 3
    assert {round(h[k + 1].w_pleat / h[k].w_pleat, 12) for k in range(len(h) - 1) if h[k].w_pleat > 1.0} == {0.8}


def _rigidity_matrix(X: np.ndarray, edges: np.ndarray) -> np.ndarray:
    d = X[edges[:, 0]] - X[edges[:, 1]]
    d /= np.linalg.norm(d, axis=1)[:, None]
    R = np.zeros((len(edges), 2 * len(X)))
    rows = np.arange(len(edges))
    for k in range(2):
        R[rows, 2 * edges[:, 0] + k], R[rows, 2 * edges[:, 1] + k] = d[:, k], -d[:, k]
    return R


def test_gram_rank_is_the_svd_rank_on_every_library_pattern():
    """stress_density's rank (pivoted Cholesky of the Gram matrix) equals the SVD's on the central patches of
    every library pattern that opens, at three patch sizes, so the stressed/free decision is the SVD's."""
    from smocknb.pattern import list_patterns
    from smocknb.stages.optimize import gram_rank

    seen = 0
    for up in list_patterns():
        p = Pipeline(mesh="builtin:saddle", pattern=up.name, field__lines=60, optimize__slide="never")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                p.run(until="open")
        except SmockError:  # patterns that do not open on this disk (ill-constrained, wrapping pleat faces)
            continue
        X, E = p.open.X_open, p.open.rigid_edges
        for m in (20, 60, 100):
            near = np.argsort(((X - X.mean(axis=0)) ** 2).sum(axis=1), kind="stable")[:m]
            idx = np.full(len(X), -1)
            idx[near] = np.arange(len(near))
            local = idx[E]
            local = local[(local >= 0).all(axis=1)]
            R = _rigidity_matrix(X[near], local)
            assert gram_rank(R) == np.linalg.matrix_rank(R), (up.name, m)
            dens = float(len(local) - np.linalg.matrix_rank(R)) / len(local)
            assert stress_density(X, E, m) == dens, (up.name, m)
        seen += 1
    assert seen >= 10


def test_gram_rank_of_small_and_degenerate_matrices():
    from smocknb.stages.optimize import gram_rank

    rng = np.random.default_rng(3)
    A = rng.standard_normal((7, 3)) @ rng.standard_normal((3, 9))  # rank 3, wide
    assert gram_rank(A) == 3 and gram_rank(A.T) == 3
    assert gram_rank(np.zeros((4, 6))) == 0
    assert gram_rank(np.zeros((0, 6))) == 0
    assert gram_rank(np.eye(5)) == 5

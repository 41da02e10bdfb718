"""The closing's predictor–corrector continuation: used only where the fully closed configuration does not
depend on the path, and there it ends where the plain continuation ends."""

import numpy as np
import pytest

from smocknb import load_pattern
from smocknb.stages import closing
from smocknb.stages.base import Params
from smocknb.tangram import build_tangram

RIGID = ["arrow", "box", "twisted_square", "resch_6"]
FLEXED = ["leaf", "heart", "double_heart", "rotated_box"]


def _params(**kw):  # type: ignore[no-untyped-def]
    return Params("closing", closing.PARAMS, kw or None)


@pytest.mark.parametrize("name", RIGID)
def test_fast_continuation_closes_where_the_plain_one_does(name):
    fast = closing._close(load_pattern(name), _params())
    plain = closing._close(load_pattern(name), _params(), fast=False)
    assert fast.well_constrained and plain.well_constrained and fast.flexes == plain.flexes == 0
    size = float(np.ptp(plain.X_closed, axis=0).max())
    np.testing.assert_allclose(fast.X_closed, plain.X_closed, rtol=0, atol=1e-12 * size)
    np.testing.assert_allclose(fast.periods_closed, plain.periods_closed, rtol=0, atol=1e-12 * size)
    # every intermediate step a solution too, reached in fewer Levenberg–Marquardt iterations in all
    assert all(max(c.stitch_residual, c.rigid_residual) < 1e-9 for c in fast.path)
    assert sum(c.iterations for c in fast.path) < sum(c.iterations for c in plain.path)


@pytest.mark.parametrize("name", FLEXED)
def test_a_closed_cell_that_flexes_follows_the_plain_path_bit_for_bit(name):
    fast = closing._close(load_pattern(name), _params())
    plain = closing._close(load_pattern(name), _params(), fast=False)
    assert fast.flexes == plain.flexes > 0
    for a, b in zip(fast.path, plain.path, strict=True):
        assert np.array_equal(a.X, b.X) and np.array_equal(a.periods, b.periods) and a.iterations == b.iterations


def test_open_centroid_flexes_foresee_the_flexes_of_the_closed_cell():
    # special positions included: DOUBLE_HEART and ROTATED_BOX flex closed, not at generic positions
    for name in ("arrow", "box", "leaf", "zigzag", "double_heart", "rotated_box"):
        res = closing.close_tangram(load_pattern(name), cache=False)
        assert closing._open_flexes(res.tangram) == res.flexes, name


def test_a_step_that_does_not_converge_hands_the_closing_to_the_plain_path():
    fast = closing._close(load_pattern("flower"), _params())  # ill-constrained: no closed configuration
    plain = closing._close(load_pattern("flower"), _params(), fast=False)
    assert not fast.well_constrained and fast.reason == plain.reason
    for a, b in zip(fast.path, plain.path, strict=True):
        assert np.array_equal(a.X, b.X) and a.iterations == b.iterations


def test_the_path_is_not_shortcut_at_an_intermediate_eta_or_for_a_large_system():
    tg = build_tangram(load_pattern("arrow"))
    system = closing._System(tg)
    assert closing._path_free(tg, system, _params())
    assert not closing._path_free(tg, system, _params(eta=0.5))
    system.n_z = closing.DENSE_MAX + 1
    assert not closing._path_free(tg, system, _params())


def test_tangent_predicts_the_next_step_to_second_order():
    tg = build_tangram(load_pattern("arrow"))
    system = closing._System(tg)
    z1 = system.pack(tg.X_open, tg.periods)
    t = system.tangent(z1, 1.0)
    assert t is not None
    errors = []
    for h in (0.1, 0.05):
        exact, _ = system.solve(z1 - h * t, 1.0 - h, 200)
        errors.append(float(np.abs(system.align(exact) - system.align(z1 - h * t)).max()))
    assert errors[1] < 0.35 * errors[0]  # O(h²): halving h quarters the error

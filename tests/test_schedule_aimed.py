"""The 'fast' schedule's aimed last decay (``AIMED_DECAY``) on Tangrams that are neither over-braced nor stressed."""

from __future__ import annotations

import numpy as np
import pytest
from resumed_run import resumed_weights

import smocknb.stages.optimize as opt
from smocknb.pipeline import Pipeline
from smocknb.stages.optimize import AIM_ALPHA, AIMED_DECAY, QUICK_DECAY, aimed_decay, aimed_decay_of

TOL = 1e-4
D = 0.25  # the quick decay the aim replaces
AIM = (0.5, 1.0 / 16.0)


def _power_law(c: float, alpha: float, W: list[float]) -> list[float]:
    return [c * w ** alpha for w in W]


def test_the_aim_lands_a_power_law_at_its_fraction_of_the_tolerance():
    """On E_shape = c · w_p^alpha (two rounds seen), a run that ×0.25 would leave just above the tolerance takes
    the factor that puts the predicted E_shape at fraction × tolerance, whatever alpha."""
    for alpha in (1.05 * AIM_ALPHA, 1.8, 2.0, 2.4):
        W = [0.1, 0.025]
        c = 1.3 * TOL / (W[-1] * D) ** alpha  # ×0.25 would end at 1.3 × the tolerance
        E = _power_law(c, alpha, W)
        f = aimed_decay(E, W, TOL, D, AIM)
        assert AIM[1] <= f < D
        assert c * (W[-1] * f) ** alpha == pytest.approx(AIM[0] * TOL, rel=1e-9)


def test_the_aim_keeps_the_schedules_decay_where_it_cannot_help():
    """×0.25 predicted to reach the tolerance already, or the largest cut predicted not to: the schedule's factor;
    a factor below the largest cut is never taken, the largest cut is when it reaches the tolerance."""
    W = [0.1, 0.025]
    c_reach = 0.8 * TOL / (W[-1] * D) ** 2  # ×0.25 ends below the tolerance
    assert aimed_decay(_power_law(c_reach, 2.0, W), W, TOL, D, AIM) == D
    c_far = 2.0 * TOL / (W[-1] * AIM[1]) ** 2  # even ×1/16 ends above it
    assert aimed_decay(_power_law(c_far, 2.0, W), W, TOL, D, AIM) == D
    c_cut = 0.9 * TOL / (W[-1] * AIM[1]) ** 2  # ×1/16 reaches it, the aim's own factor would be smaller
    assert aimed_decay(_power_law(c_cut, 2.0, W), W, TOL, D, AIM) == AIM[1]


def test_the_aim_trusts_no_fit_that_says_nothing():
    """Fewer than two rounds, a weight or an E_shape that did not fall, an exponent below AIM_ALPHA: the schedule's
    factor."""
    assert aimed_decay([2e-4], [0.025], TOL, D, AIM) == D
    assert aimed_decay([3e-3, 2e-4], [0.025, 0.025], TOL, D, AIM) == D  # the weight did not fall
    assert aimed_decay([2e-4, 3e-4], [0.1, 0.025], TOL, D, AIM) == D  # E_shape rose
    W = [0.1, 0.025]
    low = 0.9 * AIM_ALPHA
    c = 1.3 * TOL / (W[-1] * D) ** low
    assert aimed_decay(_power_law(c, low, W), W, TOL, D, AIM) == D
    # the same fall with the exponent just above the threshold is aimed (the test above is not vacuous)
    high = 1.1 * AIM_ALPHA
    c = 1.3 * TOL / (W[-1] * D) ** high
    assert aimed_decay(_power_law(c, high, W), W, TOL, D, AIM) < D


def test_an_aimed_round_that_missed_falls_back_to_the_schedule():
    """The last round was aimed (a factor below the quick decay) and E_shape is still above the tolerance: the
    prediction failed, the next factor is the schedule's, even where the fit would aim again; the same fall after
    a ×0.25 round is aimed."""
    c = 1.3 * TOL / (0.01 * D) ** 2  # E_shape = c w_p^2: ×0.25 after w_p = 0.01 would end at 1.3 × the tolerance
    W = [0.4, 0.1, 0.01]  # the last decay ×0.1: aimed
    E = _power_law(c, 2.0, W)
    assert E[-1] > TOL
    assert aimed_decay(E, W, TOL, D, AIM) == D
    W = [0.16, 0.04, 0.01]  # the same last round after ×0.25 decays
    assert aimed_decay(_power_law(c, 2.0, W), W, TOL, D, AIM) < D


def test_only_the_fast_schedule_aims():
    from smocknb.stages.base import Params
    from smocknb.stages.optimize import PARAMS

    assert aimed_decay_of(Params("optimize", PARAMS, {"schedule": "fast"})) == AIMED_DECAY["fast"]
    for name in ("paper", "authors", "custom"):
        assert aimed_decay_of(Params("optimize", PARAMS, {"schedule": name})) is None
    fraction, cut = AIMED_DECAY["fast"]
    assert 0.0 < fraction < 1.0 and 0.0 < cut < QUICK_DECAY["fast"]


def _run(pattern: str, lines: int) -> tuple[list[float], list[float], float, bool]:
    p = Pipeline(mesh="builtin:saddle", pattern=pattern, field__lines=lines, optimize__slide="never")
    p.run(until="optimize")
    h = p.optimize.history
    return [s.w_pleat for s in h], [s.E_shape for s in h], p.optimize.E_pleat, p.optimize.converged


def test_a_free_tangram_aims_its_last_decay_only(monkeypatch):
    """ARROW on the saddle (40 lines): with the aim, a late decay (pleat weight at most the shape weight) below the
    quick decay only as the run's last (it reached the tolerance there), fewer rounds than without it, E_pleat
    within 5 %; and without the aim no such decay. (Its last rounds fall as w_p^1.1: the exponent the aim
    trusts is lowered to 1 here, so that the test follows the aim's path, not the threshold's, which the tests
    above pin.)"""
    monkeypatch.setattr(opt, "AIM_ALPHA", 1.0)
    W, E, Ep, conv = _run("arrow", 40)
    factors = [W[k + 1] / W[k] for k in range(len(W) - 1)]
    aimed = [k for k, f in enumerate(factors) if W[k] <= 1.0 and f < (1 - 1e-9) * QUICK_DECAY["fast"]]
    assert conv and E[-1] < TOL
    assert aimed == [len(factors) - 1], factors  # the last decay, and that one reached the tolerance
    assert factors[-1] >= AIMED_DECAY["fast"][1] * (1 - 1e-12)
    monkeypatch.setattr(opt, "AIMED_DECAY", {})
    W0, _, Ep0, conv0 = _run("arrow", 40)
    assert conv0 and len(W) < len(W0)
    assert all(W0[k + 1] / W0[k] >= (1 - 1e-9) * QUICK_DECAY["fast"] for k in range(len(W0) - 1) if W0[k] <= 1.0)
    assert Ep == pytest.approx(Ep0, rel=0.05)


@pytest.mark.parametrize("pattern, lines", [("box", 150), ("double_heart", 60)])
def test_over_braced_and_stressed_tangrams_never_aim(monkeypatch, pattern, lines):
    """BOX (over-braced) and DOUBLE_HEART (stressed) never ask for an aimed decay, and run the same rounds bit for
    bit with the aim and without."""
    calls: list[int] = []
    real = opt.aimed_decay

    def recorded(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(opt, "aimed_decay", recorded)
    W, E, Ep, _ = _run(pattern, lines)
    assert not calls
    monkeypatch.setattr(opt, "AIMED_DECAY", {})
    W0, E0, Ep0, _ = _run(pattern, lines)
    np.testing.assert_array_equal(W, W0)
    np.testing.assert_array_equal(E, E0)
    assert Ep == Ep0


def test_a_run_resumed_before_its_aimed_decay_aims_as_the_uninterrupted_one(monkeypatch):
    """Stopped right after the round whose decay is aimed, the resumed run takes the same aimed pleat weight as
    the run never stopped (the resume reads the stopped run's last rounds); stopped a round earlier, it aims
    too (its first round, started afresh from the stopped layout, ends at a slightly other E_shape)."""
    monkeypatch.setattr(opt, "AIM_ALPHA", 1.0)  # as in the test above: ARROW's last rounds fall as w_p^1.1
    full = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=40)
    full.run(until="optimize")
    weights = [h.w_pleat for h in full.optimize.history]
    assert weights[-1] / weights[-2] < (1 - 1e-9) * QUICK_DECAY["fast"]  # the last decay was aimed
    for stop, rtol in ((len(weights) - 1, 1e-12), (len(weights) - 2, 1e-2)):
        seen = resumed_weights(stop)
        np.testing.assert_allclose(seen[: len(weights) - 1], weights[:-1], rtol=1e-12)
        np.testing.assert_allclose(seen[len(weights) - 1], weights[-1], rtol=rtol)

"""The early restart of the closing (``EARLY_RESTART``, on by default): a unit cell that flexes and whose first
continuation step stalls is restarted from the open configuration at once, on the built-in patterns to the closed
cell of the whole continuation."""

import copy
import pickle

import numpy as np
import pytest

from smocknb import close_tangram, load_pattern
from smocknb.stages import closing
from smocknb.stages.closing import _close, _Continuation

DEFAULT = closing.EARLY_RESTART  # read at import, before any test sets it


@pytest.fixture
def early(monkeypatch):
    monkeypatch.setattr(closing, "EARLY_RESTART", True)


def test_on_by_default_and_off_gives_the_whole_continuation(monkeypatch):
    """On by default: LEAF's closing is restarted early (its path not solved yet); off, it solves its whole path,
    as the plain continuation does, to the same closed cell."""
    assert DEFAULT is True
    res = close_tangram(load_pattern("leaf"), cache=False)
    assert isinstance(res.path_source, _Continuation)
    monkeypatch.setattr(closing, "EARLY_RESTART", False)
    off = close_tangram(load_pattern("leaf"), cache=False)
    assert isinstance(off.path_source, tuple) and len(off.path) == 11
    _same(off, _close(load_pattern("leaf"), off.params, fast=False))
    _same(res, off)


def _same(a, b):
    """Equal bit for bit: the fully closed cell, the verdict and every configuration of the path."""
    assert np.array_equal(a.fully_closed.X, b.fully_closed.X)
    assert np.array_equal(a.fully_closed.periods, b.fully_closed.periods)
    assert (a.well_constrained, a.flexes, a.reason) == (b.well_constrained, b.flexes, b.reason)
    assert len(a.path) == len(b.path)
    for c, d in zip(a.path, b.path, strict=True):
        assert c.eta == d.eta and c.iterations == d.iterations
        assert np.array_equal(c.X, d.X) and np.array_equal(c.periods, d.periods)
        assert (c.stitch_residual, c.rigid_residual) == (d.stitch_residual, d.rigid_residual)


@pytest.mark.parametrize("name", ["leaf", "zigzag"])
def test_early_restart_gives_the_closed_cell_of_the_whole_continuation(name, early):
    res = close_tangram(load_pattern(name), cache=False)
    assert isinstance(res.path_source, _Continuation)  # the rule fired: the path was not solved yet
    assert res.well_constrained and res.flexes == 2
    whole = _close(load_pattern(name), res.params, fast=False)  # the plain continuation whole, then restarts
    assert isinstance(whole.path_source, tuple)
    assert whole.path[-2].stitch_residual > 1e-6  # its steps stalled: the closed cell came from a restart
    _same(res, whole)
    assert all(not c.X.flags.writeable for c in res.path)


def test_early_restart_that_does_not_close_continues_as_before(early):
    """HEART: the restart from the open configuration does not close it; the continuation and the restart from
    its middle do, as without the rule (the open start's solve is not repeated)."""
    pat = load_pattern("heart")
    res = close_tangram(pat, cache=False)
    assert isinstance(res.path_source, tuple)
    _same(res, _close(pat, res.params, fast=False))


@pytest.mark.parametrize("name", ["leaf_reverse", "diamond", "twisted_square"])
def test_rule_does_not_fire_where_the_continuation_closes(name, monkeypatch, early):
    """A flexing cell whose steps converge (LEAF_REVERSE), a path-free one whose predicted steps stall and whose
    plain continuation closes in its last step (DIAMOND) and a rigid one: the whole path, as without the rule."""
    pat = load_pattern(name)
    calls = []
    restart = closing._restart
    monkeypatch.setattr(closing, "_restart", lambda *a: calls.append(1) or restart(*a))
    res = close_tangram(pat, cache=False)
    assert isinstance(res.path_source, tuple) and not calls
    monkeypatch.setattr(closing, "EARLY_RESTART", False)
    _same(res, close_tangram(pat, cache=False))


def test_unsolved_path_survives_pickle_and_deepcopy(early):
    res = close_tangram(load_pattern("leaf"), cache=False)
    for other in (pickle.loads(pickle.dumps(res)), copy.deepcopy(res)):
        assert isinstance(other.path_source, _Continuation)
        _same(other, res)


def test_half_closed_leaf_solves_the_whole_path(early):
    """η > 0 asked for: the closed configuration starts from the nearest step, so the rule does not apply."""
    res = close_tangram(load_pattern("leaf"), {"eta": 0.25}, cache=False)
    assert isinstance(res.path_source, tuple) and len(res.path) == 11
    assert res.closed.eta == 0.25

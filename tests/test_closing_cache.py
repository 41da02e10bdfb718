"""The in-process cache of closed cells: the same result as solving afresh, keyed by content and parameters."""

import dataclasses

import numpy as np
import pytest

from smocknb import Pipeline, close_tangram, load_pattern
from smocknb.stages import closing


def _path_arrays(res):
    return [a for c in res.path for a in (c.X, c.periods)]


def test_cached_equals_fresh_bit_for_bit():
    closing.clear_cache()
    first = close_tangram(load_pattern("leaf"))
    again = close_tangram(load_pattern("leaf"))  # another object of the same content
    fresh = close_tangram(load_pattern("leaf"), cache=False)
    assert again is first
    assert fresh is not first
    for a, b in zip(_path_arrays(first), _path_arrays(fresh), strict=True):
        assert np.array_equal(a, b)
    assert [c.iterations for c in first.path] == [c.iterations for c in fresh.path]
    assert first.well_constrained == fresh.well_constrained and first.flexes == fresh.flexes


def test_key_holds_parameters_and_name():
    closing.clear_cache()
    base = close_tangram(load_pattern("arrow"))
    other = close_tangram(load_pattern("arrow"), {"steps": 5})
    assert other is not base and len(other.path) == 6 and len(base.path) == 11
    renamed = dataclasses.replace(load_pattern("arrow"), name="my_arrow")
    r = close_tangram(renamed)
    assert r is not base and r.pattern.name == "my_arrow"
    assert np.array_equal(r.X_closed, base.X_closed)  # the same cell, solved again under its own name
    assert close_tangram(load_pattern("arrow"), {"steps": 5}) is other


def test_results_are_read_only():
    res = close_tangram(load_pattern("box"))
    with pytest.raises(ValueError):
        res.X_closed[0, 0] = 1.0
    with pytest.raises(ValueError):
        res.path[3].periods[0, 0] = 1.0


def test_clear_and_bound(monkeypatch):
    closing.clear_cache()
    monkeypatch.setattr(closing, "CACHE_SIZE", 2)
    a = close_tangram(load_pattern("arrow"))
    close_tangram(load_pattern("box"))
    assert close_tangram(load_pattern("arrow")) is a  # now the most recently used
    close_tangram(load_pattern("leaf"))  # drops box, the least recently used
    assert len(closing._CACHE) == 2
    assert close_tangram(load_pattern("arrow")) is a
    closing.clear_cache()
    assert close_tangram(load_pattern("arrow")) is not a


def test_fresh_pipelines_share_the_closed_cell():
    closing.clear_cache()
    p1 = Pipeline(pattern="twisted_square").run(until="closing")
    p2 = Pipeline(pattern="twisted_square").run(until="closing")
    assert p2.closing is p1.closing
    p3 = Pipeline(pattern="twisted_square", closing__steps=4).run(until="closing")
    assert p3.closing is not p1.closing


def test_a_cached_cell_and_its_tangram_are_read_only():
    """A shared closed cell cannot be changed in place by one design under the next: its configurations, its
    Tangram's arrays (faces included) and the lines' closed points refuse writes."""
    closing.clear_cache()
    res = close_tangram(load_pattern("box"))
    tg = res.tangram
    for a in (res.X_closed, tg.positions, tg.line_of, tg.rigid_edges[0], tg.lines[0][0], tg.faces[0].triangles,
              tg.faces[0].loops[0][0], res.line_points_closed):
        with pytest.raises(ValueError, match="read-only"):
            a[...] = 0
    assert np.array_equal(close_tangram(load_pattern("box"), cache=False).X_closed, res.X_closed)

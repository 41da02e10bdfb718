"""The closed Tangram's planar area (the cut's coverage), computed over all pleat loops at once."""

import warnings

import numpy as np
import pytest

from smocknb import Pipeline
from smocknb.mesh import builtin_mesh
from smocknb.stages.cut import closed_area


def loop_by_loop(pt, X):
    T = pt.closed_triangles
    a, b, c = X[T[:, 0]], X[T[:, 1]], X[T[:, 2]]
    area = 0.5 * np.sum((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1]))
    for s, e in zip(pt.area_ptr[:-1], pt.area_ptr[1:], strict=True):
        P = X[pt.vertex_line[pt.area_idx[s:e]]]
        area += 0.5 * np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])
    return area


@pytest.mark.parametrize("pattern", ["arrow", "box", "diamond"])
def test_closed_area_equals_the_sum_over_its_loops(pattern):
    p = Pipeline(mesh=builtin_mesh("hemisphere"), pattern=pattern, field__lines=120)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until="cut")
    pt, X = p.cut.tangram, p.cut.X_closed
    assert len(pt.area_ptr) > 2
    # a distorted layout, so that the pleat loops do not cancel out by symmetry
    Xd = X + 0.1 * np.sin(3 * X[:, ::-1])
    assert closed_area(pt, Xd) == pytest.approx(loop_by_loop(pt, Xd), rel=1e-12)
    assert closed_area(pt, X) == pytest.approx(loop_by_loop(pt, X), rel=1e-12)

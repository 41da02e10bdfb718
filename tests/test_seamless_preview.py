"""The seamless preview along its seams (issue: seamless smocking, Deliver 6): the half pleat faces cut by a
seam keep a rest shape (no slivers, the angles around a sewn centre add up to a full turn) and pop out to the
side asked like the whole pleats, so the preview is no rougher along the seams than away from them."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from closed_surfaces import sphere

from smocknb.geometry.arap import merge_map
from smocknb.mesh import Mesh
from smocknb.pipeline import Pipeline
from smocknb.seamless.preview import _distortion, fabric_mesh

_runs: dict = {}


def _design(pattern: str) -> Pipeline:
    if pattern not in _runs:
        V, F = sphere(8, seed=3)
        p = Pipeline(mesh=Mesh(V, F, name="bumpy sphere"), pattern=pattern, field__lines=100)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            p.run("preview")
        _runs[pattern] = p
    return _runs[pattern]


def _angle_sums(rest: np.ndarray, T: np.ndarray, rep: np.ndarray) -> np.ndarray:
    """Sum of the rest angles of the triangles ``T`` at every merged vertex ``rep`` (n,) -> (m,)."""
    ang = np.zeros(len(rest))
    for k in range(3):
        a, b, c = T[:, k], T[:, (k + 1) % 3], T[:, (k + 2) % 3]
        u, v = rest[b] - rest[a], rest[c] - rest[a]
        np.add.at(ang, a, np.arctan2(np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]), np.einsum("ij,ij->i", u, v)))
    return np.bincount(rep, ang, minlength=int(rep.max()) + 1)


@pytest.mark.parametrize("pattern", ["resch_3", "resch_4"])
def test_half_pleats_keep_a_rest_shape_across_the_seam(pattern):
    p = _design(pattern)
    xo = p.cut.design.open
    assert xo.halves, "the design should have seams through pleats"
    fm = fabric_mesh(p.cut, np.asarray(p.optimize.Y_open), np.asarray(p.optimize.Y_closed))
    u, v = fm.rest[fm.T[:, 1]] - fm.rest[fm.T[:, 0]], fm.rest[fm.T[:, 2]] - fm.rest[fm.T[:, 0]]
    area = 0.5 * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    rep = merge_map(len(fm.rest), np.concatenate([fm.pairs[:, :, 0], fm.pairs[:, :, 1]]))
    cen = np.array([h.centre for h in xo.halves])
    size = np.bincount(rep[cen], minlength=int(rep.max()) + 1)[rep[cen]]
    shared = size == 2  # sewn to one other half: a pleat the seam crosses
    assert shared.any()
    half = np.isin(fm.label - len(xo.pleats), np.flatnonzero(shared))
    med = float(np.median(np.abs(area)))
    # no sliver in the fan of a half pleat sewn to another (the optimizer may slide the centre onto a seam end)
    assert np.all(area[half] > 0.02 * med)
    # the centres a seam sews together: their rest angles add up to what the halves span in the regular
    # layout (the pleat's full turn, or the cone angle at a cone cut more than once)
    sums = _angle_sums(fm.rest, fm.T, rep)
    span = np.bincount(rep[cen], [xo.centre_angle(h) for h in xo.halves], minlength=len(sums))
    assert np.allclose(sums[rep[cen[shared]]], span[rep[cen[shared]]], atol=1e-6)
    many = size > 2  # where cuts meet the optimizer's centres stay, held by their twin edges
    assert np.allclose(sums[rep[cen[many]]], span[rep[cen[many]]], atol=0.25)
    assert np.isclose(span[rep[cen[shared]]], 2 * np.pi).mean() > 0.5


@pytest.mark.parametrize("pattern", ["resch_3", "resch_4"])
def test_preview_is_as_smooth_along_the_seams_as_away(pattern):
    p = _design(pattern)
    m = p.preview.metrics
    assert np.all(np.isfinite(p.preview.V))
    # every pleat pops to the side asked (front), those cut by a seam like the whole ones
    assert m["pleats_on_side"] >= 0.95
    assert m["pleat_height_seam"] == pytest.approx(m["pleat_height_away"], rel=0.35)
    assert m["distortion_seam"] < 2.0 * m["distortion_away"]


def test_distortion_is_zero_for_a_rigid_motion_and_grows_with_stretch():
    rest = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    T = np.array([[0, 1, 2], [1, 3, 2]])
    c, s = np.cos(0.3), np.sin(0.3)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    V = np.c_[rest, np.zeros(4)] @ R.T + [1.0, 2.0, 3.0]
    assert np.allclose(_distortion(rest, V, T), 0.0, atol=1e-12)
    V2 = np.c_[rest * [2.0, 1.0], np.zeros(4)]
    assert np.allclose(_distortion(rest, V2, T), np.log(2.0))
    assert np.isnan(_distortion(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), V[:3], T[:1]))[0]


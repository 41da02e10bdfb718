"""The smoothest N-field on symmetric spheres has simple cones (the lowest eigenspace is repeated there)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from closed_surfaces import torus

from smocknb.geometry.nrosy import nfield


def _cones(V: np.ndarray, F: np.ndarray, N: int) -> dict[int, int]:
    f = nfield(V, F, N)
    idx = f.index[f.index != 0]
    return {int(k): int(c) for k, c in zip(*np.unique(idx, return_counts=True), strict=True)}


@pytest.mark.parametrize("N", [3, 4, 6])
def test_icosphere_field_has_2N_simple_cones(N: int) -> None:
    # the constant start alone gave 12 cones (10 of +1/4, 2 of -1/4) for N = 4 on an icosphere
    ball = trimesh.creation.icosphere(subdivisions=3)
    R = trimesh.transformations.random_rotation_matrix(np.random.default_rng(3).random(3))
    ball.apply_transform(R)
    assert _cones(np.asarray(ball.vertices), np.asarray(ball.faces), N) == {1: 2 * N}


def test_uv_sphere_field_has_no_index_one_poles() -> None:
    # the constant start alone gave two cones of index 1 (4 quarter turns) at the poles of a UV sphere
    ball = trimesh.creation.uv_sphere(count=[24, 24])
    assert _cones(np.asarray(ball.vertices), np.asarray(ball.faces), 4) == {1: 8}


def test_unique_smoothest_field_is_kept(monkeypatch: pytest.MonkeyPatch) -> None:
    # a bumpy, irregular sphere has one smoothest field: the constant start's, phase included
    import smocknb.geometry.nrosy as nrosy

    rng = np.random.default_rng(0)
    ball = trimesh.creation.icosphere(subdivisions=3)
    V = np.asarray(ball.vertices) * (1.0 + 0.25 * np.asarray(ball.vertices)[:, [0]] ** 2)
    V = V + 0.01 * rng.standard_normal(V.shape)
    F = np.asarray(ball.faces)
    several = nfield(V, F, 4)
    one = nrosy._generic_smoothest
    monkeypatch.setattr(nrosy, "_generic_smoothest", lambda *a, **k: one(*a, **{**k, "starts": 1}))
    alone = nfield(V, F, 4)
    assert np.allclose(several.coeff, alone.coeff)
    assert sorted(np.unique(several.index[several.index != 0]).tolist()) == [1]


def test_lattice_closes_round_a_fan_of_thin_triangles() -> None:
    # the walk to a cell's corners round a UV sphere's pole crosses its 40 fan triangles: with a budget of
    # lattice units over mean edges alone the cells next to the cone there were left out (a hole in Y^c)
    from smocknb.seamless.design import build_yc

    ball = trimesh.creation.uv_sphere(count=[40, 40])
    yc = build_yc(np.asarray(ball.vertices), np.asarray(ball.faces), 4, 200).yc
    assert not yc.boundary_vertices().any()
    assert len(yc.V) - len(yc.edges()) + len(yc.F) == 2


def test_lattice_closes_next_to_a_cone_on_a_small_torus() -> None:
    # this torus at 100 lines left one cell next to a cone out of Y^c (dropped as turned over against the face
    # under its first corner); refusals of holes are tested in tests/test_lattice_holes.py
    from smocknb.seamless.design import build_yc

    V, F = torus(24, 10, seed=2)
    yc = build_yc(V, F, 3, 100).yc
    assert not yc.boundary_vertices().any()
    assert len(yc.V) - len(yc.edges()) + len(yc.F) == 0

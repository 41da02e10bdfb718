"""Deterministic, unit-free results: the field's canonical orientation and scale invariance."""

import warnings

import numpy as np
import pytest

import smocknb
from smocknb.geometry.arap import ARAP
from smocknb.geometry.field import face_frames, smoothest_field, smoothness_operator
from smocknb.mesh import Mesh, builtin_mesh
from smocknb.stages.field import canonical_axis, canonical_phase


def _run(mesh, until="optimize", pattern="arrow", **params):
    p = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=80, **params)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        p.run(until=until)
    return p


def test_canonical_axis_is_the_longest_bounding_box_side():
    V = np.array([[0, 0, 0], [1, 3, 0], [2, 1, 0.5]], dtype=float)
    assert np.array_equal(canonical_axis(V), [0, 1, 0])
    assert np.array_equal(canonical_axis(V * 1e-3), [0, 1, 0])
    # equal sides: the first of x, y, z
    assert np.array_equal(canonical_axis(np.array([[0, 0, 0], [2, 2, 1.0]])), [1, 0, 0])


def test_canonical_phase_removes_the_eigen_solver_phase():
    m = builtin_mesh("saddle", resolution=12)
    fr = face_frames(m.V, m.F)
    U = smoothest_field(fr, smoothness_operator(fr))
    ref = U * np.exp(1j * canonical_phase(m, fr, U))
    for phi in (0.3, -2.0, 3.0):
        Ur = U * np.exp(1j * phi)  # any phase the solver might have returned
        assert np.allclose(Ur * np.exp(1j * canonical_phase(m, fr, Ur)), ref, atol=1e-12)


def test_field_reports_the_rotation_it_applied():
    m = builtin_mesh("saddle", resolution=12)
    assert _run(m, until="field", field__rotation=30.0).field.rotation == pytest.approx(np.deg2rad(30.0))
    f = _run(m, until="field", field__align="direction", field__direction=45.0).field
    assert f.rotation != 0.0 and abs(f.rotation) <= np.pi


@pytest.mark.parametrize("pattern", ["arrow", "brick"])  # brick: the curvature-aligned field (field__align='auto')
def test_the_same_mesh_in_any_unit_gives_the_same_pattern_up_to_scale(pattern):
    m = builtin_mesh("saddle", resolution=16)
    runs = {}
    for s in (1e-3, 1.0, 1e3):
        p = _run(Mesh(m.V * s, m.F, name=m.name), pattern=pattern)
        Y = np.asarray(p.optimize.Y_open) * p.target().unit / s  # in the mesh's own units, then unscaled
        runs[s] = (p.cut.n_lines, p.optimize.iterations, p.optimize.E_shape, Y)
    n, its, E, Y = runs[1.0]
    size = float(np.ptp(Y, axis=0).max())
    for s in (1e-3, 1e3):
        n_s, its_s, E_s, Y_s = runs[s]
        assert (n_s, its_s) == (n, its)
        assert E_s == pytest.approx(E, rel=1e-3)
        assert np.abs(Y_s - Y).max() < 1e-3 * size  # fabric coordinates: same pattern, scaled


def test_arap_energy_is_normalised():
    rng = np.random.default_rng(0)
    x, y = np.meshgrid(np.arange(6.0), np.arange(5.0))
    P = np.stack([x.ravel(), y.ravel()], 1)
    T = np.array([[i, i + 1, i + 7] for i in range(24) if i % 6 != 5]
                 + [[i, i + 7, i + 6] for i in range(24) if i % 6 != 5])
    X = np.pad(P, ((0, 0), (0, 1))) + 0.2 * rng.normal(size=(len(P), 3))
    vals = []
    for s in (1e-3, 1.0, 1e3):
        a = ARAP(P * s, T, fixed=[0, 5, 29])
        _V, rep = a.solve(X * s, iterations=5, tol=0)
        vals.append(rep.energies[-1] / a.energy_scale())
    assert np.allclose(vals, vals[1], rtol=1e-8)
    # a uniform 2x stretch has normalised energy 1
    a = ARAP(P, T, fixed=np.arange(len(P)))
    assert a.energy(np.pad(2 * P, ((0, 0), (0, 1)))[a.rep], np.tile(np.eye(3), (len(T), 1, 1))) / a.energy_scale() \
        == pytest.approx(1.0)

"""The planar chart of a disk mesh (smocknb.geometry.chart): one-to-one, exact on the mesh, analytic ∂f/∂u."""

import numpy as np

from smocknb.geometry.chart import DiskChart
from smocknb.mesh import builtin_mesh
from smocknb.surfaces import realistic_surface


def test_chart_is_one_to_one_and_reproduces_the_vertices():
    m = realistic_surface("monkey_saddle", n_vertices=500)
    ch = DiskChart.build(m.V, m.F)
    assert ch is not None
    P = ch.uv[m.F]
    area = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    assert np.all(area > 0) or np.all(area < 0)  # Tutte: no triangle folds over
    tri, bary = ch.locate(ch.uv)
    assert np.allclose(ch.position(tri, bary), m.V, atol=1e-9)


def test_chart_gradient_matches_finite_differences():
    m = realistic_surface("mixed", n_vertices=500)
    ch = DiskChart.build(m.V, m.F)
    assert ch is not None
    rng = np.random.default_rng(2)
    f = rng.integers(0, len(m.F), 200)
    b = rng.dirichlet([5.0, 5.0, 5.0], 200)
    u = ch.chart_point(f, b)
    h = 1e-7 * np.ptp(ch.uv)
    for k in range(2):
        du = np.zeros(2)
        du[k] = h
        fd = (ch.position(*ch.locate(u + du)) - ch.position(*ch.locate(u - du))) / (2 * h)
        # inside the triangle the map is linear: central differences equal the per-triangle gradient
        inside = np.min(b, axis=1) > 1e-3
        assert np.allclose(fd[inside], ch.grad[f[inside]][:, :, k], rtol=1e-5, atol=1e-6)


def test_points_outside_the_chart_land_on_the_rim():
    m = realistic_surface("wavy_lily", n_vertices=400)
    ch = DiskChart.build(m.V, m.F)
    assert ch is not None
    u = np.array([[2.0, 0.0], [0.0, -3.0], [0.1, 0.1]])
    tri, bary = ch.locate(u)
    assert np.all(tri >= 0)
    q = ch.chart_point(tri, bary)
    assert np.allclose(np.linalg.norm(q[:2], axis=1), 1.0, atol=2e-2)  # the rim polygon is inscribed in r = 1
    assert np.allclose(q[2], u[2])


def test_no_chart_for_a_surface_that_is_not_a_disk():
    m = builtin_mesh("hemisphere")
    c = m.V[m.F].mean(axis=1)
    r = np.linalg.norm(c[:, :2], axis=1)
    F = m.F[r > np.quantile(r, 0.2)]  # a hole at the top: two boundary loops
    assert DiskChart.build(m.V, F) is None
    assert DiskChart.build(m.V, m.F) is not None

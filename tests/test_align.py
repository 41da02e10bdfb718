"""The curvature alignment of translational fields (field__align='curvature', the default for BRICK)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import Delaunay

import smocknb
from smocknb import Pipeline
from smocknb.errors import ParameterError
from smocknb.geometry.field import face_frames, quarter_angle
from smocknb.geometry.resolution import principal_directions
from smocknb.mesh import builtin_mesh, clean_mesh
from smocknb.stages import field as field_stage


def disk(n=40, seed=1):
    """An irregular Delaunay disk of radius 1 (jittered rings)."""
    rng = np.random.default_rng(seed)
    pts = [np.zeros((1, 2))]
    for r in np.linspace(1 / n, 1, n)[1:] if n > 1 else []:
        k = max(6, int(2 * np.pi * r * n))
        a = np.linspace(0, 2 * np.pi, k, endpoint=False) + rng.uniform(0, 2 * np.pi / k)
        rr = r if r == 1 else r + rng.uniform(-0.2, 0.2) / n
        pts.append(np.stack([rr * np.cos(a), rr * np.sin(a)], axis=1))
    P = np.concatenate(pts)
    return P, Delaunay(P).simplices


def surface(height, name):
    P, T = disk()
    return clean_mesh(np.column_stack([P, height(P[:, 0], P[:, 1])]), T, name=name)


def trough(angle_deg, c=0.6):
    """A parabolic trough z = c (x cos γ + y sin γ)²: principal directions along γ and γ + 90° everywhere."""
    g = np.deg2rad(angle_deg)
    return surface(lambda x, y: c * (x * np.cos(g) + y * np.sin(g)) ** 2, f"trough{angle_deg:g}")


def field(mesh, pattern="brick", **params):
    p = Pipeline(mesh=mesh, pattern=pattern, field__lines=120, **params)
    p.run(until="field")
    return p.field


def test_planar_quads_marks_brick_only():
    """BRICK closes to a mesh of quads braced across both diagonals and no pleat area; BOX and TWISTED_SQUARE
    brace their quads as well but keep pleat faces between them; ARROW's faces are triangles."""
    got = {}
    for name in ("brick", "box", "twisted_square", "arrow", "diamond"):
        c = smocknb.close_tangram(smocknb.load_pattern(name))
        got[name] = (c.planarity_constraints, c.planar_quads)
    assert got == {"brick": (4, True), "box": (6, False), "twisted_square": (1, False), "arrow": (0, False),
                   "diamond": (0, False)}


def test_auto_resolves_by_pattern():
    brick = smocknb.close_tangram(smocknb.load_pattern("brick"))
    arrow = smocknb.close_tangram(smocknb.load_pattern("arrow"))
    assert field_stage.resolve_align("auto", brick) == "curvature"
    assert field_stage.resolve_align("auto", arrow) == "none"
    assert field_stage.resolve_align("boundary", brick) == "boundary"
    assert field_stage.resolve_align("none", brick) == "none"


def test_principal_directions_of_a_quadric():
    """z = (k1 x'² + k2 y'²) / 2 in axes turned by 25°: the fitted direction follows x' or y' and the anisotropy
    is (k1 − k2)² h² near the apex."""
    g = np.deg2rad(25.0)
    k1, k2 = 0.8, -0.3
    mesh = surface(lambda x, y: 0.5 * (k1 * (x * np.cos(g) + y * np.sin(g)) ** 2
                                       + k2 * (-x * np.sin(g) + y * np.cos(g)) ** 2), "quadric")
    h = 0.15
    Z = np.array([[0.0, 0.0, 0.0], [0.1, -0.05, 0.0]])
    Z[:, 2] = 0.5 * (k1 * (Z[:, 0] * np.cos(g) + Z[:, 1] * np.sin(g)) ** 2
                     + k2 * (-Z[:, 0] * np.sin(g) + Z[:, 1] * np.cos(g)) ** 2)
    d1, a, noise = principal_directions(mesh.V, mesh.F, Z, h)
    assert np.all(noise < 1e-6 * a)  # a smooth surface: the fits' residuals are tiny
    along = np.abs(d1[:, :2] @ np.array([np.cos(g), np.sin(g)]))
    assert np.all(np.minimum(along, np.sqrt(1 - along ** 2)) < 0.05), d1  # along x' or y' (the fit's normal sign)
    assert np.allclose(a, (k1 - k2) ** 2 * h * h, rtol=0.15), a


def test_principal_directions_vanish_on_a_sphere_cap():
    P, T = disk()
    R = 2.0
    mesh = clean_mesh(np.column_stack([P, np.sqrt(R * R - (P ** 2).sum(axis=1))]), T, name="cap")
    _, a, _ = principal_directions(mesh.V, mesh.F, mesh.V[:50], 0.15)
    assert a.max() < field_stage.CURVATURE_FLOOR / 10, a.max()


@pytest.mark.parametrize("angle", [30.0, -20.0])
def test_curvature_alignment_follows_a_trough(angle):
    """On a trough turned by γ the canonical field runs along x, γ off the principal directions; the curvature
    alignment turns it onto them (4-fold: γ mod 90°), and FieldResult reports the rotation and the angle left."""
    mesh = trough(angle)
    none = field(mesh, field__align="none")
    fr = face_frames(mesh.V, mesh.F)
    t, _beta, a, _group = field_stage.curvature_pull(mesh, fr, 120)
    before = field_stage.misalignment_deg(fr, none.U, t, a)
    aligned = field(mesh)  # 'auto': brick takes the curvature alignment
    assert aligned.align == "curvature" and none.align == "none"
    assert before > 15.0, before
    assert aligned.misalignment < 3.0, aligned.misalignment
    turn = np.rad2deg(aligned.rotation)
    assert abs((turn - angle + 45) % 90 - 45) < 8.0, turn  # the canonical field is only about along x here
    assert "curvature (RMS" in dict(aligned.rows())["alignment"]


def test_curvature_alignment_leaves_an_isotropic_surface_alone():
    """On a sphere cap every direction is principal: the field is the unaligned one, rotation 0."""
    P, T = disk()
    mesh = clean_mesh(np.column_stack([P, np.sqrt(4.0 - (P ** 2).sum(axis=1))]), T, name="cap")
    a = field(mesh, field__align="curvature")
    b = field(mesh, field__align="none")
    assert a.rotation == 0.0
    assert np.allclose(a.uv, b.uv)


def test_rotation_is_measured_from_the_alignment():
    mesh = trough(30.0)
    base = field(mesh)
    turned = field(mesh, field__rotation=10.0)
    assert np.isclose(np.rad2deg(turned.rotation - base.rotation), 10.0)


def test_the_cache_keeps_alignments_and_line_counts_apart():
    mesh = trough(30.0)
    field_stage.clear_cache()
    a = field(mesh)
    b = field(mesh, pattern="arrow")  # the same mesh and field parameters, resolved to 'none'
    c = Pipeline(mesh=mesh, pattern="brick", field__lines=400)
    c.run(until="field")
    assert a.align == "curvature" and b.align == "none"
    assert not np.allclose(a.uv, b.uv)
    assert c.field.align == "curvature" and len(field_stage._CACHE) == 3


def test_quarter_angle_is_the_nearest_of_four():
    t = np.exp(1j * np.deg2rad(np.array([10.0, 100.0, 190.0, 280.0, 50.0])))
    assert np.allclose(np.rad2deg(quarter_angle(t, np.ones(5))), [10, 10, 10, 10, -40])


def test_seamless_patterns_refuse_curvature_alignment():
    mesh = builtin_mesh("hemisphere")
    with pytest.raises(ParameterError, match="field__align='curvature' applies to translational"):
        Pipeline(mesh=mesh, pattern="resch_3", field__align="curvature").run(until="field")


@pytest.mark.parametrize("unit", [1e-3, 1e3])
def test_curvature_alignment_does_not_depend_on_units(unit):
    """The fits' scale is the cell's (√(area / lines)) and the anisotropy (k1 − k2)² h² is unit-free, so the same
    trough in other units turns the tiling by the same angle and leaves the same angle to the principal
    directions (the whole design up to scale: tests/test_units.py)."""
    mesh = trough(30.0)
    scaled = clean_mesh(mesh.V * unit, mesh.F, name="scaled")
    a, b = field(mesh), field(scaled)
    assert np.isclose(a.rotation, b.rotation, atol=1e-6)
    assert np.isclose(a.misalignment, b.misalignment, atol=1e-4)
    assert a.n_lines == b.n_lines


def test_a_noisy_plane_is_neither_turned_nor_pulled():
    """Facet noise on a plane shows as anisotropy in single fits, but no more of them pass the noise test than
    noise alone would pass: the field is the unaligned one and says why."""
    from smocknb.surfaces import realistic_surface

    mesh = realistic_surface("wavy_lily", n_vertices=1500, height_scale=0.0, noise=0.15)
    fr = face_frames(mesh.V, mesh.F)
    _t, beta, a, _group = field_stage.curvature_pull(mesh, fr, 300)
    assert not a.any() and not beta.any()
    p = Pipeline(mesh=mesh, pattern="brick", field__lines=300)
    p.run(until="field")
    q = Pipeline(mesh=mesh, pattern="brick", field__lines=300, field__align="none")
    q.run(until="field")
    assert p.field.align_state == "isotropic" and p.field.rotation == 0.0
    assert np.allclose(p.field.uv, q.field.uv)
    assert "none to follow" in dict(p.field.rows())["alignment"]


def test_noise_estimate_of_a_noisy_plane():
    """On a noisy plane the fits' anisotropy is about their own noise estimate (a chi-square of mean 1)."""
    rng = np.random.default_rng(3)
    P, T = disk(n=40)
    mesh = clean_mesh(np.column_stack([P, 0.004 * rng.normal(size=len(P))]), T, name="noisy plane")
    _, a, noise = principal_directions(mesh.V, mesh.F, mesh.V[::7], 0.15)
    ratio = float(np.mean(a) / np.mean(noise))
    assert 0.4 < ratio < 2.5, ratio


def test_a_torus_is_turned_but_not_pulled():
    """Not a disk: the periodic field takes the curvature alignment's rotation only, and says so."""
    from closed_surfaces import torus

    V, F = torus(36, 16, seed=4)
    p = Pipeline(mesh=clean_mesh(V, F, name="torus"), pattern="brick", field__lines=120)
    p.run(until="field")
    assert p.field.align == "curvature" and p.field.align_state == "rotation only" and not p.field.pulled
    assert "rotation only" in dict(p.field.rows())["alignment"]


def test_the_field_does_not_depend_on_the_blas_thread_count():
    """The field stage runs with one BLAS thread whatever the machine: its parameterization with two threads is
    the one with one, to the bit (before, BRICK's 1,000-line field on `mixed` differed in its last bits, enough to
    flip the design across the tolerance)."""
    from threadpoolctl import threadpool_limits

    from smocknb.surfaces import realistic_surface

    mesh = realistic_surface("mixed", n_vertices=6000)
    uv = {}
    for n in (2, 1):
        field_stage.clear_cache()
        with threadpool_limits(limits=n, user_api="blas"):
            p = Pipeline(mesh=mesh, pattern="brick", field__lines=1000)
            p.run(until="field")
        uv[n] = np.asarray(p.field.uv).copy()
    assert np.array_equal(uv[1], uv[2])


def test_report_names_the_alignment(tmp_path):
    """report.json says which alignment the design used, its rotation and the angle left (None when unaligned)."""
    import json
    import warnings

    from smocknb.export import write_design

    mesh = trough(30.0)
    got = {}
    for pattern in ("brick", "arrow"):
        p = Pipeline(mesh=mesh, pattern=pattern, field__lines=80)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            p.run(until="optimize")
        write_design(p, tmp_path / pattern, 200.0)
        r = json.loads((tmp_path / pattern / "report.json").read_text())
        got[pattern] = (r["field_alignment"], r["field_rotation_deg"], r["curvature_misalignment_deg"])
    assert got["brick"][0] == "curvature" and abs(got["brick"][1]) > 10 and got["brick"][2] < 5
    assert got["arrow"] == ("none", 0.0, None)


@pytest.mark.parametrize("state, words", [("pulled", ("fewer --lines", "within 17°")),
                                          ("dropped", ("folded its parameterization",)),
                                          ("isotropic", ("no anisotropy",))])
def test_the_advice_of_an_over_braced_miss_says_what_the_alignment_did(state, words):
    """The remedy line of a BRICK run that misses names the alignment's outcome; an aligned tiling's line also
    names the measured remedy (fewer lines) besides the patterns that are not over-braced."""
    from types import SimpleNamespace

    from smocknb.stages.optimize import _over_braced_advice

    inputs = {"cut": SimpleNamespace(mesh=None), "closing": SimpleNamespace(planar_quads=True),
              "field": SimpleNamespace(align="curvature", align_state=state, misalignment=17.2)}
    op = SimpleNamespace(rigid_edges=np.zeros((0, 2), dtype=np.int64))
    text = _over_braced_advice(inputs, op, None, 120, 100)
    assert "rigid planar quads" in text and "twisted_square" in text
    for w in words:
        assert w in text, text
    assert ("fewer --lines" in text) == (state == "pulled")

"""Seamless designs as pattern.json writes them: the straight segments of the stitching lines, and the line count.

A RESCH thread between two consecutive points of its line is checked along its pleat face by the optimizer's
guard (``validity.routed_line_segments``), but the file, the drawings and the tightened thread follow the
straight chord: a design whose written chords cross must not be reported converged
(``smocknb.seamless.crossings``, ``stages.seamless_optimize.seamless_result``), and the guard keeps the chords
of RESCH-3/6 lines clear. RESCH-3/4 correct their lattice unit towards ``--lines`` as RESCH-6 does
(``seamless.design._towards_lines``). Procedural meshes only (tests/closed_surfaces.py).
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
from closed_surfaces import blob, sphere, torus

from smocknb.mesh import Mesh
from smocknb.pipeline import Pipeline
from smocknb.seamless import design as D
from smocknb.seamless.crossings import straight_crossings, written_segments
from smocknb.stages.seamless_optimize import seamless_result
from smocknb.validity import routed_line_segments


def test_straight_crossing_counted_and_touch_not():
    # two lines crossing in their middles: one crossing; a corner 1 % across the other's segment: a touch
    Y = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, -0.5], [0.5, 0.5], [0.5, -0.01], [0.6, 1.0]])
    assert straight_crossings(Y, [np.array([0, 1]), np.array([2, 3])], np.zeros((0, 2), np.int64)) == (1, 0)
    assert straight_crossings(Y, [np.array([0, 1]), np.array([4, 5])], np.zeros((0, 2), np.int64)) == (0, 0)
    # an underlay edge crossing the segment counts on the second count
    assert straight_crossings(Y, [np.array([0, 1])], np.array([[2, 3]])) == (0, 1)


def _hexagon(r: float = 1.0) -> np.ndarray:
    t = np.arange(6) * np.pi / 3
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


def test_written_segments_read_a_straight_side_along_it_and_a_hexagon_chord_straight():
    # RESCH-3: a line on alternate corners of a hexagon; the arc between two of them bends through a corner
    # 0.29 of the chord off it: the segment is the chord
    X = _hexagon()
    lines = [np.array([0, 2, 4]), np.array([1]), np.array([3]), np.array([5])]
    S, _ = written_segments(lines, [np.arange(6)], X)
    assert {tuple(sorted(s)) for s in S.tolist()} == {(0, 2), (2, 4)}
    # the guard (rest layout given) checks the chords beside the arcs
    R, _ = routed_line_segments(lines, [np.arange(6)], 6, rest=X)
    assert {(0, 2), (2, 4)} <= {tuple(sorted(s)) for s in R.tolist()}
    R0, _ = routed_line_segments(lines, [np.arange(6)], 6)
    assert not {(0, 2), (2, 4)} & {tuple(sorted(s)) for s in R0.tolist()}
    # RESCH-4 at 90 degrees: a square's side through a neighbour's corner at its midpoint is read along the side
    Q = np.array([[0, 0], [1, 0], [2, 0], [2, 1], [2, 2], [1, 2], [0, 2], [0, 1]], dtype=float)
    lines4 = [np.array([0, 2, 4, 6]), np.array([1]), np.array([3]), np.array([5]), np.array([7])]
    S4, _ = written_segments(lines4, [np.arange(8)], Q)
    assert {tuple(sorted(s)) for s in S4.tolist()} == {(0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6)}
    R4, _ = routed_line_segments(lines4, [np.arange(8)], 8, rest=Q)
    assert not {(0, 2), (2, 4), (4, 6)} & {tuple(sorted(s)) for s in R4.tolist()}


@pytest.fixture(scope="module")
def torus_design():
    V, F = torus(48, 20, seed=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        p = Pipeline(mesh=Mesh(V, F, name="torus"), pattern="resch_3", field__lines=300)
        p.run("optimize")
    return p


def test_design_converges_with_its_written_lines_clear(torus_design):
    p = torus_design
    assert p.optimize.converged
    assert p.optimize.written_crossings == (0, 0)
    assert abs(p.cut.n_lines - 300) <= 0.05 * 300  # 284 at the area estimate's unit


def test_written_crossing_is_not_converged(torus_design):
    p = torus_design
    res, cut = p.optimize, p.cut
    pt = cut.tangram
    Y = np.array(res.Y_open, dtype=np.float64)
    lines = list(pt.lines)
    line_of = pt.vertex_line
    # a whole hexagon of one 3-point line: push a neighbour's corner across the chord of its two neighbours
    for f in pt.pleat_faces:
        f = np.asarray(f)
        if len(f) != 6:
            continue
        own = line_of[f]
        k = int(own[0])
        if len(lines[k]) == 3 and own[2] == k and own[4] == k and own[1] != k:
            break
    ln = [int(v) for v in lines[k]]
    # two corners the written line joins (consecutive in it) and the neighbour's corner between them
    a, b = ln[0], ln[1]
    i, j = int(np.flatnonzero(f == a)[0]), int(np.flatnonzero(f == b)[0])
    x = f[(i + 1) % 6] if (i + 2) % 6 == j else f[(j + 1) % 6]
    centre = Y[f].mean(axis=0)
    Y[x] = 0.5 * (Y[a] + Y[b]) + 0.3 * (centre - 0.5 * (Y[a] + Y[b]))
    bad = seamless_result(dataclasses.replace(res, Y_open=Y), cut)
    assert sum(bad.written_crossings) > 0
    assert not bad.converged
    assert bad.validity.stitch_crossings + bad.validity.stitch_edge_crossings >= sum(bad.written_crossings)
    # the layout as optimized stays converged through the same view
    assert seamless_result(res, cut).converged


@pytest.mark.parametrize("name, build, N, lines", [
    ("torus", lambda: torus(48, 20, seed=2), 3, 300),  # 284 at the area estimate's unit
    ("sphere", lambda: sphere(18, seed=1), 3, 300),  # 272
    ("sphere", lambda: sphere(18, seed=1), 4, 300),  # 286
    ("blob", lambda: blob(16, seed=4), 4, 250),  # 234
])
def test_resch_3_4_line_count_near_lines(name, build, N, lines, monkeypatch):
    V, F = build()
    b = D.build_yc(V, F, N, lines)
    got = D.line_count(b.yc, N)
    assert abs(got - lines) <= 0.05 * lines, (name, N, got)
    assert b.count["kept"] == got and b.count["asked"] == lines
    monkeypatch.setattr(D, "CORRECT_LINES", False)  # the rule before: farther off
    first = D.line_count(D.build_yc(V, F, N, lines).yc, N)
    assert first == b.count["first"]
    assert abs(got - lines) < abs(first - lines)

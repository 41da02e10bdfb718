"""RESCH-4's crossing verdict: a stitching line that runs along its pleat square's side through its neighbours'
points touches them (no crossing); a segment that cuts through another line's thread crosses it. And RESCH-4
designs that converge honestly and pass the independent check from ``pattern.json`` alone."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from closed_surfaces import holed_shell

from smocknb.mesh import Mesh, builtin_mesh
from smocknb.pipeline import Pipeline
from smocknb.validity import CrossingGuard, check_pattern, routed_line_segments, stitch_crossings

NO_EDGES = np.zeros((0, 2), dtype=np.int64)


def pythagorean_pair(wobble: float = 1e-3) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Two RESCH-4 pleat squares at the 90° opening, as in the Pythagorean tiling: square A = [0, 2]² (line
    0: its corners), square B = [−1, 1] × [−2, 0] below it (line 1: its corners). B's corner (1, 0) is the
    midpoint of A's bottom side and A's corner (0, 0) the midpoint of B's top side; both touches are moved off
    the straight sides by ``wobble`` (as an optimized fabric leaves them). The other side midpoints belong to
    single-point lines 2.."""
    P = {  # name: position
        "a0": (0.0, 0.0), "a1": (2.0, 0.0), "a2": (2.0, 2.0), "a3": (0.0, 2.0),
        "b0": (-1.0, -2.0), "b1": (1.0, -2.0), "b2": (1.0 + wobble, wobble), "b3": (-1.0, 0.0),
        "ma1": (2.0, 1.0), "ma2": (1.0, 2.0), "ma3": (0.0, 1.0),
        "mb0": (0.0, -2.0), "mb1": (1.0, -1.0), "mb3": (-1.0, -1.0),
    }
    names = list(P)
    Y = np.array([P[k] for k in names])
    Y[names.index("a0")] += (wobble, -wobble)
    ix = {k: i for i, k in enumerate(names)}
    lines = [np.array([ix[k] for k in ("a0", "a1", "a2", "a3")]), np.array([ix[k] for k in ("b0", "b1", "b2", "b3")])]
    lines += [np.array([ix[k]]) for k in ("ma1", "ma2", "ma3", "mb0", "mb1", "mb3")]
    pleats = [np.array([ix[k] for k in ("a0", "b2", "a1", "ma1", "a2", "ma2", "a3", "ma3")]),
              np.array([ix[k] for k in ("b0", "mb0", "b1", "mb1", "b2", "a0", "b3", "mb3")])]
    return Y, lines, pleats


def test_a_line_along_its_pleat_side_through_a_neighbours_point_only_touches_it():
    Y, lines, pleats = pythagorean_pair()
    # straight segments: the wobbled touches are counted as crossings
    assert stitch_crossings(Y, lines, NO_EDGES)[0] >= 1
    # routed along the pleat faces, the two lines meet only at the points they share
    assert stitch_crossings(Y, lines, NO_EDGES, pleats) == (0, 0)
    S, sid = routed_line_segments(lines, pleats, len(Y))
    # A's bottom side is a0 → b2 → a1 (through B's corner), B's top side b2 → a0 → b3 (through A's corner)
    a0, a1, b2, b3 = lines[0][0], lines[0][1], lines[1][2], lines[1][3]
    edges = {tuple(sorted(e)) for e in S.tolist()}
    assert {tuple(sorted((a0, b2))), tuple(sorted((b2, a1))), tuple(sorted((a0, b3)))} <= edges
    assert tuple(sorted((a0, a1))) not in edges
    assert np.array_equal(np.unique(sid), [0, 1])


def test_a_line_that_cuts_through_another_lines_side_still_crosses_it():
    Y, lines, pleats = pythagorean_pair()
    # a third line from inside square A to below its bottom side cuts through A's thread a0 → b2
    Y = np.vstack([Y, [[0.5, 0.5], [0.5, -0.5]]])
    n = len(Y)
    crossing = [*lines, np.array([n - 2, n - 1])]
    assert stitch_crossings(Y, crossing, NO_EDGES, pleats)[0] == 2  # A's side a0 → b2 and B's side b2 → a0
    # and an underlay edge through A's side is crossed too
    assert stitch_crossings(Y, lines, np.array([[n - 2, n - 1]]), pleats) == (0, 2)


def test_the_crossing_guard_routes_the_same_way():
    Y, lines, pleats = pythagorean_pair()
    g = CrossingGuard(Y, lines, NO_EDGES, pleats)
    assert g.base == 0
    moved = Y.copy()
    moved[lines[1][2]] += (0.0, 0.02)  # B's corner wobbles further along A's side: still a touch
    assert not g.grows(moved)
    assert CrossingGuard(Y, lines, NO_EDGES).base >= 1  # straight segments count the touch
    # the midpoint of B's right side pulled into square A: B's thread b1 → mb1 now cuts A's side b2 → a1
    moved[lines[6][0]] = (1.5, 1.0)
    assert g.grows(moved)


def test_only_seamless_pattern_files_are_routed():
    Y, lines, pleats = pythagorean_pair()
    closed = np.column_stack([Y, np.zeros(len(Y))])
    fab = {"vertices": Y.tolist(), "stitching_lines": [ln.tolist() for ln in lines], "underlay_edges": [],
           "underlay_faces": [], "pleat_faces": [p.tolist() for p in pleats]}
    data = {"fabric": fab, "closed": {"vertices": closed.tolist(), "faces": []}}
    assert check_pattern(data)["stitch_crossings"] >= 1  # a translational file: straight segments, as before
    seamless = {**data, "fabric": {**fab, "pieces": [0] * len(Y)}}
    assert check_pattern(seamless)["stitch_crossings"] == 0


def _surface(name: str) -> tuple[Mesh, dict]:
    if name == "pringle":
        return builtin_mesh("saddle", 16), {"field__singularity": -1}
    if name == "shell":
        V, F = holed_shell(16, seed=5)
        return Mesh(V, F, name="shell with a hole"), {}
    return builtin_mesh("hemisphere", 16), {}


@pytest.mark.parametrize("name", ["hemisphere", "pringle", "shell"])
def test_resch_4_converges_honestly_and_passes_the_check(name, tmp_path):
    from smocknb.export import write_design
    from smocknb.validity import check_seamless_pattern

    mesh, kw = _surface(name)
    p = Pipeline(mesh=mesh, pattern="resch_4", field__lines=80, **kw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        p.run("optimize")
    opt = p.optimize
    assert opt.E_shape < 1e-4
    v = opt.validity
    assert v.stitch_crossings == 0 and v.stitch_edge_crossings == 0 and v.flipped == 0
    assert opt.converged, opt
    write_design(p, tmp_path / name, size_mm=200.0)
    data = json.loads((tmp_path / name / "pattern.json").read_text())
    r = check_seamless_pattern(data, p.target().V, p.target().F)
    assert r["ok"], r
    assert r["stitch_crossings"] == 0 and r["stitch_edge_crossings"] == 0


def _shell_cut(n: int, lines: int) -> Pipeline:
    """RESCH-4 on ``holed_shell(n)`` run up to the cut."""
    V, F = holed_shell(n, seed=5)
    p = Pipeline(mesh=Mesh(V, F, name="shell with a hole"), pattern="resch_4", field__lines=lines)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        p.run("cut")
    return p


def test_loose_rim_cells_are_left_out_so_the_holed_shell_is_one_piece():
    # the shell with a hole is an annulus: no cone, no seam to split it. Closed points on the rim keep no
    # pleat, so a cell whose every corner is on the rim would be held by no pleat and come out as a piece alone
    p = _shell_cut(24, 200)
    cut, yc = p.cut, p.field.yc
    assert cut.n_pieces == 1
    assert cut.loose_cells >= 1
    kept = {tuple(sorted(f)) for f in cut.design.cut.F.tolist()}
    gone = np.array([f for f in yc.F.tolist() if tuple(sorted(f)) not in kept])
    assert len(gone) == cut.loose_cells
    assert yc.boundary_vertices()[gone].all()  # every left-out cell lies on the rim entirely
    assert ("loose rim cells left out", str(cut.loose_cells)) in cut.rows()


def test_a_cell_hanging_on_by_one_corner_is_left_out_not_a_traceback():
    # at 80 lines the small shell's Y^c has one cell that touches the rest at a single corner only
    p = _shell_cut(16, 80)
    assert p.cut.loose_cells >= 1 and p.cut.n_pieces == 1

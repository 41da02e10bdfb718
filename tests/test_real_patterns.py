"""The kinds of full-pattern files the forward-design tool of Ren et al. writes, built here from our own
patterns: n-gon faces at the rim, graphs given by ``e`` records only, fabric cut off through an underlay
face. (bench/forward_design_files.py runs that tool's own files from a local mirror.)"""

import numpy as np
import pytest

from smocknb import build_tangram, close_tangram, load_pattern
from smocknb.cli import main
from smocknb.errors import PatternError
from smocknb.interop import faces_from_edges, full_obj_text, read_full_obj
from smocknb.pattern import FinitePattern


def _obj(P, faces, lines, edges=()):
    out = [f"v {float(x)!r} {float(y)!r} 0" for x, y in P]
    out += ["f " + " ".join(str(i + 1) for i in f) for f in faces]
    out += [f"e {a + 1} {b + 1}" for a, b in edges]
    for ln in lines:
        out += [f"l {a + 1} {b + 1}" for a, b in zip(ln[:-1], ln[1:], strict=True)]
    return "\n".join(out) + "\n"


def test_pentagon_and_hexagon_faces_at_the_rim():
    p = load_pattern("arrow").tile(3, 2)
    ref = close_tangram(p)
    P = np.asarray(p.vertices)
    faces = [list(f) for f in p.faces]
    extra = []
    # split the outer side of two border cells: a pentagon and (with two points) a hexagon
    for k, npts in ((0, 1), (2, 2)):
        a, b = faces[k][0], faces[k][1]
        ids = []
        for t in np.linspace(0, 1, npts + 2)[1:-1]:
            ids.append(len(P) + len(extra))
            extra.append(P[a] + t * (P[b] - P[a]) + [0.0, 0.0])
        faces[k] = [a, *ids, *faces[k][1:]]
    P2 = np.concatenate([P, np.asarray(extra)])
    q = read_full_obj(_obj(P2, faces, p.lines), source="letters.obj")
    assert q.n_lines == p.n_lines
    res = close_tangram(q)
    assert res.well_constrained == ref.well_constrained
    assert res.area_ratio == pytest.approx(ref.area_ratio, rel=0.05)


@pytest.mark.parametrize("name", ["arrow", "box", "braid"])
def test_edges_only_files_get_their_faces_from_the_planar_graph(name):
    p = load_pattern(name).tile(3, 3)
    text = full_obj_text(p)  # v, f, e (with both diagonals of every cell) and l records
    edges_only = "\n".join(r for r in text.splitlines() if not r.startswith("f ")) + "\n"
    q = read_full_obj(edges_only, source="honeycomb.obj")
    assert len(q.faces) == len(p.faces) and all(len(f) == 4 for f in q.faces)
    a, b = close_tangram(p), close_tangram(q)
    assert a.well_constrained == b.well_constrained
    assert a.tangram.summary() == b.tangram.summary()


def test_planar_graph_of_a_triangle_lattice():
    i, j = np.meshgrid(np.arange(5), np.arange(4))
    P = np.stack([i + 0.5 * (j % 2), j * np.sqrt(3) / 2], axis=-1).reshape(-1, 2).astype(float)
    from scipy.spatial import Delaunay

    T = Delaunay(P).simplices
    E = np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])
    faces = faces_from_edges(P, np.concatenate([E, E[:, ::-1]]))  # each edge twice, both directions
    assert len(faces) == len(T) and all(len(f) == 3 for f in faces)


def test_edges_bounding_nothing_are_refused():
    with pytest.raises(PatternError, match="bound no faces"):
        read_full_obj("v 0 0 0\nv 1 0 0\nv 2 0 0\ne 1 2\ne 2 3\nl 1 3\n")


def test_fabric_cut_through_an_underlay_face_closes():
    """A fabric edge that runs through an underlay face puts pleat vertices on that face's outer loop; the
    face's rigid triangulation must use only its line vertices (this crashed with 'negative axis 1 index')."""
    p = load_pattern("diamond").tile(2, 2)
    V = np.asarray(p.vertices)
    keep = V[:, 0] > V[:, 0].min() + 1e-9  # cut the first column of the fabric away
    idx = np.full(len(V), -1)
    idx[keep] = np.arange(keep.sum())
    faces = [idx[f] for f in p.faces if keep[f].all()]
    lines = [idx[ln] for ln in p.lines if keep[ln].all()]
    q = read_full_obj(_obj(V[keep], faces, lines), source="cut.obj")
    tg = build_tangram(q)
    assert any((tg.line_of[f.outer[0]] < 0).any() for f in tg.underlay_faces)  # the case is present
    assert (tg.uid[tg.rigid_edges[0]] >= 0).all()
    res = close_tangram(q)
    assert isinstance(res.well_constrained, bool) and res.reason


def test_cli_gives_a_verdict_for_a_cut_fabric(tmp_path, capsys):
    p = load_pattern("diamond").tile(2, 2)
    V = np.asarray(p.vertices)
    keep = V[:, 0] > V[:, 0].min() + 1e-9
    idx = np.full(len(V), -1)
    idx[keep] = np.arange(keep.sum())
    q = FinitePattern(name="cut", vertices=V[keep], faces=[idx[f] for f in p.faces if keep[f].all()],
                      lines=tuple(idx[ln] for ln in p.lines if keep[ln].all()))
    f = tmp_path / "cut.obj"
    f.write_text(full_obj_text(q), encoding="utf-8")
    assert main(["pattern", str(f), "--json"]) == 0
    assert '"well_constrained"' in capsys.readouterr().out


def _pinwheel(w):
    """Four diagonal stitches turning around the middle cell of a 3×3 grid whose middle column is ``w`` wide
    (the widened pattern of the paper's Fig. 28, after Ren et al. 2024, Fig. 14, has ``w`` about 2)."""
    xs = np.array([0.0, 1.0, 1.0 + w, 2.0 + w])
    V = np.array([(x, y) for y in range(4) for x in xs], dtype=float)

    def vid(i, j):
        return 4 * j + i

    faces = [(vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1)) for j in range(3) for i in range(3)]
    lines = ((vid(1, 0), vid(2, 1)), (vid(3, 1), vid(2, 2)), (vid(2, 3), vid(1, 2)), (vid(0, 2), vid(1, 1)))
    return FinitePattern(name=f"pinwheel_{w:g}", vertices=V, faces=faces, lines=tuple(np.array(ln) for ln in lines))


def test_widened_pinwheel_is_ill_constrained_not_refused(tmp_path, capsys):
    """Fig. 28 / Remark B.1: widening the middle column makes both diagonals of the middle cell underlay edges
    that cross inside a pleat face. The Tangram is not planar there, but Eq. (1) is still posed: the verdict is
    computed (ill-constrained, with the residuals), while the same pattern of unit width closes."""
    unit = close_tangram(_pinwheel(1.0))
    assert unit.well_constrained and not unit.tangram.warnings
    wide = close_tangram(_pinwheel(2.0))
    assert not wide.well_constrained
    assert "no closed configuration" in wide.reason
    assert max(wide.stitch_residual, wide.rigid_residual) > 1e-2
    assert any("not planar" in w for w in wide.tangram.warnings)
    f = tmp_path / "wide.obj"
    f.write_text(full_obj_text(_pinwheel(2.0)))
    assert main(["pattern", str(f), "--json"]) == 0
    import json

    d = json.loads(capsys.readouterr().out)
    assert d["well_constrained"] is False and "no closed configuration" in d["reason"]


def test_stitch_across_a_notch_of_the_outline(tmp_path, capsys):
    """Letter-shaped fabrics may be stitched across an inner corner of their outline: the segment runs
    through no face (this was refused with 'a stitching segment leaves the fabric grid')."""
    p = load_pattern("box").tile(3, 3)
    V = np.asarray(p.vertices)
    faces = [np.asarray(f) for f in p.faces]
    on_line = np.zeros(len(V), dtype=bool)
    for ln in p.lines:
        on_line[ln] = True
    lo = V.min(axis=0)
    # a cell on the bottom rim (not at a corner) none of whose corners is stitched: cut it out of the fabric
    # (a notch in the outline) and stitch across it, corner to opposite corner
    corner = next(k for k, f in enumerate(faces) if not on_line[f].any() and np.isclose(V[f, 1], lo[1]).any()
                  and not np.isclose(V[f, 0], lo[0]).any() and not np.isclose(V[f, 0], V[:, 0].max()).any())
    a, b = (int(i) for i in faces[corner][[0, 2]])
    q = FinitePattern(name="notch", vertices=V, faces=[g for k, g in enumerate(faces) if k != corner],
                      lines=(*p.lines, np.array([a, b])))
    tg = build_tangram(q)
    assert any("cross outside the fabric" in w for w in tg.warnings)
    res = close_tangram(q)
    assert isinstance(res.well_constrained, bool) and res.reason
    path = tmp_path / "notch.obj"
    path.write_text(full_obj_text(q))
    assert main(["pattern", str(path), "--json"]) == 0


def _line_in_a_ring(w):
    """A 5×4 grid with a horizontal line ℓ in its middle cell ringed by eight short stitches, middle column
    ``w`` wide: under smocknb's rule ℓ lies in one pleat face surrounded by four underlay faces (the structure
    the paper draws for Fig. 28)."""
    xs = np.array([0.0, 1.0, 2.0, 2.0 + w, 3.0 + w, 4.0 + w])
    V = np.array([(x, y) for y in range(5) for x in xs], dtype=float)
    faces = [(6 * j + i, 6 * j + i + 1, 6 * j + i + 7, 6 * j + i + 6) for j in range(4) for i in range(5)]

    def v(i, j):
        return 6 * j + i

    lines = ((v(1, 1), v(1, 0)), (v(4, 0), v(4, 1)), (v(4, 2), v(5, 2)), (v(2, 2), v(3, 2)), (v(0, 2), v(1, 2)),
             (v(1, 3), v(1, 4)), (v(4, 3), v(4, 4)), (v(2, 3), v(3, 4)), (v(2, 0), v(3, 1)))
    return FinitePattern(name="ring", vertices=V, faces=faces, lines=tuple(np.array(ln) for ln in lines))


def test_fig28_file_is_ill_constrained_under_both_underlay_rules_with_the_reason(tmp_path, capsys):
    """The widened pattern (the tool's file of the paper's Fig. 28 is the widened pinwheel): ill-constrained
    whichever underlay-edge rule builds its Tangram, and the command line's reason names the crossing."""
    for rule in ("nearest", "all"):
        res = close_tangram(build_tangram(_pinwheel(2.1541), underlay_rule=rule))
        assert not res.well_constrained and "no closed configuration" in res.reason
        assert close_tangram(build_tangram(_pinwheel(1.0), underlay_rule=rule)).well_constrained
    f = tmp_path / "fsp_bad.obj"
    f.write_text(full_obj_text(_pinwheel(2.1541)))
    assert main(["pattern", str(f), "--json"]) == 0
    import json

    d = json.loads(capsys.readouterr().out)
    assert d["well_constrained"] is False
    assert "no closed configuration" in d["reason"] and "crossing inside a pleat face" in d["reason"]


def test_underlay_rules_on_the_ring_and_twisted_square():
    """Why smocknb keeps only the edges at each line pair's minimum distance: the literal rule (every edge
    joining two lines) makes the ring's ℓ unclosable even at unit width (the tool's own 'good' example) and
    TWISTED_SQUARE ill-constrained, while the nearest rule gives the ring the four underlay faces around ℓ."""
    ring = build_tangram(_line_in_a_ring(1.0))
    assert (len(ring.underlay_faces), len(ring.pleat_faces)) == (4, 1)
    assert close_tangram(ring).well_constrained
    assert not close_tangram(build_tangram(_line_in_a_ring(1.0), underlay_rule="all")).well_constrained
    ts = load_pattern("twisted_square")
    assert close_tangram(build_tangram(ts)).well_constrained
    assert not close_tangram(build_tangram(ts, underlay_rule="all")).well_constrained


def test_unknown_underlay_rule_is_refused():
    with pytest.raises(PatternError, match="underlay_rule must be one of nearest, all"):
        build_tangram(load_pattern("arrow"), underlay_rule="shortest")

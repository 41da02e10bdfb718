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

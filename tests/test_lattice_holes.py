"""Holes in the lattice mesh ``Y^c``: found on closed surfaces and inside surfaces with a boundary, refused in
one line, and the cells next to the bunny's cones that used to be left out kept."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from closed_surfaces import sphere

from smocknb.errors import MeshError
from smocknb.geometry import latticemesh
from smocknb.geometry.latticeholes import hole_causes, holes
from smocknb.geometry.latticemesh import KEPT, LENGTH, ORIENTATION, LatticeCells, _closing, _face_normals
from smocknb.mesh import builtin_mesh, load_mesh
from smocknb.seamless import design
from smocknb.seamless.design import build_yc

BUNNY = Path(__file__).parent / "data" / "bunny_1k.obj"
_cache: dict = {}


def bunny():
    if "bunny" not in _cache:
        _cache["bunny"] = load_mesh(str(BUNNY))
    return _cache["bunny"]


def bunny_yc(lines: int):
    if lines not in _cache:
        m = bunny()
        _cache[lines] = build_yc(m.V, m.F, 3, lines).yc
    return _cache[lines]


def hemisphere_cells() -> tuple[np.ndarray, np.ndarray, LatticeCells]:
    if "hemi" not in _cache:
        from smocknb.geometry.cutgraph import cut_graph
        from smocknb.geometry.foldrepair import repaired_map
        from smocknb.geometry.nrosy import nfield

        d = builtin_mesh("hemisphere", 16)
        nf = nfield(d.V, d.F, 4, weight=10.0)
        rep = repaired_map(nf, cut_graph(nf), design.lattice_spacing(d.V, d.F, 4, 200))
        _cache["hemi"] = (d.V, d.F, latticemesh.lattice_cells(rep.nf, rep.cg, rep.sm))
    return _cache["hemi"]


def interior_cell(lm: latticemesh.LatticeMesh, V: np.ndarray, F: np.ndarray) -> int:
    """The cell of ``lm`` farthest from the surface's boundary (any cell on a closed surface)."""
    from smocknb.geometry.latticeholes import boundary_distance

    c = lm.V[lm.F].mean(axis=1)
    d = boundary_distance(c, V, F, 0.1 * lm.h)
    return int(np.argmax(np.where(np.isfinite(d), d, 0.0)))


@pytest.mark.parametrize("lines", [650, 1000])
def test_bunny_resch_3_lattice_closes_round_its_cones(lines):
    # both line counts were refused for holes next to cones: cells spanning a crease of the coarse bunny were
    # checked against the one mesh face under their first corner and dropped as inverted
    m = bunny()
    yc = bunny_yc(lines)
    assert not yc.boundary_vertices().any()
    assert len(yc.V) - len(yc.edges()) + len(yc.F) == 2  # a closed genus-0 Y^c
    assert np.count_nonzero(yc.singular) >= 20  # the bunny's cones are all in it, not on a hole's rim
    # every cell but at most one faces the surface's way: at 1,000 lines one cell next to a cone stays all but
    # flat after the relaxation (orientation 0.003 with one BLAS thread, -0.36 with several: round-off decides)
    assert np.count_nonzero(yc.orientation(m.V, m.F) <= 0) <= 1


def test_orientation_is_against_the_smooth_normal_and_catches_turned_cells():
    m = bunny()
    yc = bunny_yc(1000)
    cos = yc.orientation(m.V, m.F)
    assert np.count_nonzero(cos <= 0) <= 1  # one all but flat cell next to a cone: see the test above
    flipped = replace(yc, F=yc.F[:, ::-1]).orientation(m.V, m.F)
    assert np.allclose(flipped, -cos)  # turned over: every cell's sign turns with it
    assert np.count_nonzero(flipped < 0) >= len(cos) - 1
    # the criterion it replaces: the normal of the face under the first corner; some good cells fail it
    P = yc.V[yc.F]
    n = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    old = np.einsum("ij,ij->i", n, _face_normals(m.V, m.F)[yc.face[yc.F[:, 0]]])
    assert (old <= 0).sum() > 0


def test_cropped_rim_of_a_disk_is_not_a_hole():
    V, F, lc = hemisphere_cells()
    lm = lc.mesh()
    assert lm.boundary_vertices().any()
    assert holes(lm, V, F) == []
    assert hole_causes(lc, V, F) == []


def test_a_cell_missing_inside_a_disk_is_a_hole_with_its_cause():
    V, F, lc = hemisphere_cells()
    lm = lc.mesh()
    j = interior_cell(lm, V, F)
    kept = np.flatnonzero(lc.reason == KEPT)
    why = lc.reason.copy()
    why[kept[j]] = LENGTH
    lc2 = replace(lc, reason=why)
    hs = holes(lc2.mesh(), V, F)
    assert len(hs) == 1 and len(hs[0].vertices) == 4 and len(hs[0].edges) == 4
    causes = hole_causes(lc2, V, F)
    assert causes == [{"vertices": 4, "cones": causes[0]["cones"], "edges": 4, "causes": {"length": 4}}]


def _dropping_one_cell(monkeypatch, V, F):
    real = latticemesh.lattice_mesh

    def lossy(nf, cg, sm):
        lm = real(nf, cg, sm)
        j = interior_cell(lm, V, F)
        return replace(lm, F=np.delete(lm.F, j, axis=0))

    monkeypatch.setattr(design, "lattice_mesh", lossy)


def test_lattice_with_a_hole_inside_a_disk_is_refused_in_one_line(monkeypatch):
    d = builtin_mesh("hemisphere", 16)
    build_yc(d.V, d.F, 4, 200)  # closes
    _dropping_one_cell(monkeypatch, d.V, d.F)
    with pytest.raises(MeshError, match="does not close on this surface away from its boundary: 1 hole") as e:
        build_yc(d.V, d.F, 4, 200)
    assert "\n" not in str(e.value)


def test_lattice_with_a_hole_on_a_closed_surface_is_refused_in_one_line(monkeypatch):
    V, F = sphere(8, seed=3)
    build_yc(V, F, 3, 150)  # closes
    _dropping_one_cell(monkeypatch, V, F)
    with pytest.raises(MeshError, match="does not close on this closed surface: 1 hole") as e:
        build_yc(V, F, 3, 150)
    assert "\n" not in str(e.value) and "--lines" in str(e.value)


def test_a_cell_dropped_as_turned_over_that_closes_a_hole_exactly_is_taken_back():
    V, F, lc = hemisphere_cells()
    lm = lc.mesh()
    kept = np.flatnonzero(lc.reason == KEPT)
    j = kept[interior_cell(lm, V, F)]
    why = lc.reason.copy()
    why[j] = ORIENTATION
    assert _closing(lc.corners, why, len(lc.V)).tolist() == [j]
    # the same cell with its corners the other way round overlaps its neighbours: left out
    C = lc.corners.copy()
    C[j] = C[j, ::-1]
    assert _closing(C, why, len(lc.V)).tolist() == []
    # two candidates for one hole: neither is taken back
    C2 = np.concatenate([lc.corners, lc.corners[j:j + 1]])
    why2 = np.concatenate([why, [ORIENTATION]])
    assert _closing(C2, why2, len(lc.V)).tolist() == []

"""Parts of a seamless design left open around given points (Fig. 19): parsing and validating the openings,
the cells they leave out, and the rim drawn on the pattern files."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from closed_surfaces import sphere

from smocknb.errors import ParameterError
from smocknb.mesh import Mesh, builtin_mesh
from smocknb.pipeline import Pipeline
from smocknb.seamless.openings import Opening, locate_openings, normalize_openings, parse_openings

_runs: dict = {}


def _sphere() -> Mesh:
    V, F = sphere(8, seed=3)
    return Mesh(V, F, name="bumpy sphere")


def test_openings_are_read_from_text_and_from_mappings_into_one_canonical_text():
    a = parse_openings("0.1,0.2,1.0:fraction=0.05; top:radius=0.3 ;")
    assert a == (Opening((0.1, 0.2, 1.0), "fraction", 0.05), Opening("top", "radius", 0.3))
    b = normalize_openings([{"at": (0.1, 0.2, 1), "fraction": 0.05}, {"at": "TOP", "radius": 0.3}])
    assert b == normalize_openings("0.1,0.2,1.0:fraction=0.05;top:radius=0.3")
    assert parse_openings(b) == a  # the canonical text reads back to the same openings
    assert normalize_openings("") == "" and parse_openings(None) == ()
    assert normalize_openings({"at": np.array([0.0, 0, 1]), "radius": 2}) == "0.0,0.0,1.0:radius=2.0"


@pytest.mark.parametrize("bad, match", [
    ("0,0,1", "not of that form"),
    ("0,0:fraction=0.1", "needs 3 coordinates"),
    ("0,0,x:fraction=0.1", "coordinate must be a number"),
    ("0,0,nan:fraction=0.1", "must be finite"),
    ("0,0,1:area=0.1", "unknown size"),
    ("0,0,1:fraction=0.9", r"must lie in \(0, 0.5\]"),
    ("0,0,1:fraction=0", r"must lie in \(0, 0.5\]"),
    ("0,0,1:radius=-1", "must be positive"),
    ("0,0,1:radius=big", "radius must be a number"),
    ("middle:radius=1", "needs 3 coordinates"),
    (3.0, "expected text or a list"),
    ([(0, 0, 1)], "must be a mapping"),
    ([{"at": (0, 0, 1), "fraction": 0.1, "radius": 1}], "exactly one of"),
    ([{"at": (0, 0, 1), "fraction": True}], "must be a number"),
])
def test_bad_openings_get_one_line_naming_the_form(bad, match):
    with pytest.raises(ParameterError, match=match) as e:
        Pipeline(mesh=_sphere(), pattern="resch_3", field__open_around=bad)
    msg = str(e.value)
    assert "\n" not in msg and "field__open_around" in msg and "X,Y,Z:fraction=F" in msg


def test_a_point_off_the_surface_and_a_radius_holding_no_cell_are_refused():
    mesh = _sphere()
    with pytest.raises(ParameterError, match=r"lies .* from the surface"):
        locate_openings(parse_openings("0,0,5:radius=0.1"), mesh.V, mesh.F)
    # a point just off the surface is taken to its closest surface point
    top = mesh.V[np.argmax(mesh.V[:, 2])]
    c = locate_openings(parse_openings(f"{top[0]},{top[1]},{top[2] + 0.01}:radius=0.1"), mesh.V, mesh.F)
    assert np.linalg.norm(c[0] - top) < 0.02
    p = Pipeline(mesh=mesh, pattern="resch_3", field__lines=100, field__open_around="top:radius=1e-4")
    with pytest.raises(ParameterError, match="holds no lattice cell"):
        p.run("field")
    with pytest.raises(ParameterError, match="field__open_around"):
        Pipeline(mesh=builtin_mesh("hemisphere", 12), pattern="arrow", field__open_around="top:radius=0.2").run("field")


def _open_design() -> Pipeline:
    if "p" not in _runs:
        mesh = _sphere()
        # a point on the -x flank with a radius, the highest point with a fraction: the cut reaches these rims
        # with no turn, so X^o has coincident seam sides, which the open stage moves apart
        x = mesh.V[np.argmin(mesh.V[:, 0])]
        p = Pipeline(mesh=mesh, pattern="resch_3", field__lines=100,
                     field__open_around=[{"at": tuple(x), "radius": 0.4}, {"at": "top", "fraction": 0.05}])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            p.run("optimize")
        _runs["p"] = p
    return _runs["p"]


def test_cells_around_the_given_points_are_left_open_and_the_design_converges():
    p = _open_design()
    whole = Pipeline(mesh=p.target(), pattern="resch_3", field__lines=100)
    whole.run("field")
    fld = p.field
    assert len(fld.open_centres) == 2
    c_all = whole.field.yc.V[whole.field.yc.F].mean(axis=1)
    c_kept = fld.yc.V[fld.yc.F].mean(axis=1)
    x = p.target().V[np.argmin(p.target().V[:, 0])]
    # the radius opening: every cell of the whole lattice within 0.4 of the point is gone, none kept within it
    assert np.linalg.norm(fld.open_centres[0] - x) < 1e-9
    assert np.linalg.norm(c_kept - x, axis=1).min() > 0.4
    assert fld.open_radii[0] <= 0.4 + 1e-12
    inside = np.linalg.norm(c_all - x, axis=1) <= 0.4
    assert inside.sum() >= 3
    # the fraction opening: about 5 % of the area around the highest point
    assert fld.open_fractions[1] == pytest.approx(0.05, abs=0.02)
    assert fld.open_centres[1, 2] == p.target().V[:, 2].max()
    assert np.linalg.norm(c_kept - fld.open_centres[1], axis=1).min() >= fld.open_radii[1] - 1e-12
    lost = 1 - len(fld.yc.F) / len(whole.field.yc.F)
    assert lost == pytest.approx(fld.open_fractions.sum(), abs=0.03)
    assert p.optimize.E_shape < 1e-4 and p.optimize.converged


def test_open_regions_are_in_pattern_json_and_drawn_on_the_svg_pdf_and_sheet():
    from smocknb.export import mm_per_unit, pattern_dict, pattern_svg
    from smocknb.printing import sewing_sheet_html, tiled_pdf

    p = _open_design()
    data = pattern_dict(p, mm_per_unit(p.target().V, 200.0))
    regions = data["open_regions"]
    assert len(regions) == 2
    fab = data["fabric"]
    faces = [*fab["underlay_faces"], *fab["pleat_faces"]]
    count: dict = {}
    for f in faces:
        for a, b in zip(f, [*f[1:], f[0]], strict=True):
            count[tuple(sorted((a, b)))] = count.get(tuple(sorted((a, b))), 0) + 1
    seams = {tuple(sorted(e)) for pair in fab["seams"] for e in pair}
    V = np.asarray(fab["vertices"])
    for reg in regions:
        assert reg["rim_stitching_lines"] and 0 < reg["area_fraction"] < 0.2
        rim = reg["rim_edges"]
        assert len(rim) >= 6
        for a, b in rim:  # every rim edge is a free side of the fabric, not a seam
            assert count[tuple(sorted((a, b)))] == 1 and tuple(sorted((a, b))) not in seams
        # the rim runs around the opening: the closed points of its edges' stitching lines are near it
        line_of = np.full(len(V), -1)
        for i, line in enumerate(fab["stitching_lines"]):
            line_of[line] = i
        C = np.asarray(data["closed"]["vertices"])[line_of[np.unique(np.asarray(rim))]]
        h = p.field.scale * mm_per_unit(p.target().V, 200.0)
        d = np.linalg.norm(C - np.asarray(reg["centre"]), axis=1)
        assert d.max() < reg["radius"] + 3 * h
        other = regions[1 - regions.index(reg)]
        assert np.median(d - reg["radius"]) < np.median(
            np.linalg.norm(C - np.asarray(other["centre"]), axis=1) - other["radius"])
    # the two rims are different edges
    assert not {tuple(e) for e in regions[0]["rim_edges"]} & {tuple(e) for e in regions[1]["rim_edges"]}
    svg = pattern_svg(data)
    assert "O1 leave open" in svg and "O2 leave open" in svg and svg.count('stroke="#1a7f37"') == 2
    pdf = tiled_pdf(data)
    assert b"O1 leave open" in pdf and b"O2 leave open" in pdf
    sheet = sewing_sheet_html(data, {"E_shape": p.optimize.E_shape})
    assert "O1: leave open" in sheet and "O2: leave open" in sheet
    # a design without openings draws none
    plain = {k: v for k, v in data.items() if k != "open_regions"}
    assert "leave open" not in pattern_svg(plain) and b"leave open" not in tiled_pdf(plain)


def test_coincident_sides_of_a_seam_are_opened_apart_in_the_start_layout():
    from types import SimpleNamespace

    from smocknb.stages.seamless_cut import open_slits
    from smocknb.validity import signed_areas

    # two triangles on either side of a slit along the x-axis: vertices 1/3 and 2/4 are twin copies
    X = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.5, 1.0], [1.5, -1.0]])
    pt = SimpleNamespace(underlay_triangles=np.array([[0, 1, 5], [1, 2, 5], [0, 6, 3], [3, 6, 4]]), pleat_faces=[])
    Y = open_slits(X, pt, 0.05)
    assert Y is not X and np.all(Y[[0, 5, 6]] == X[[0, 5, 6]])
    assert Y[1, 1] > 0 and Y[2, 1] > 0 and Y[3, 1] < 0 and Y[4, 1] < 0  # each copy moved into its own side
    assert np.allclose(np.linalg.norm(Y - X, axis=1)[[1, 2, 3, 4]], 0.05)
    assert np.all(np.sign(signed_areas(Y, pt.underlay_triangles)) == np.sign(signed_areas(X, pt.underlay_triangles)))
    assert open_slits(Y, pt, 0.05) is Y  # nothing coincides any more
    # an opening whose cut reaches the rim with no turn: the start layout has no coincident fabric vertices
    from scipy.spatial import cKDTree

    p = Pipeline(mesh=_sphere(), pattern="resch_3", field__lines=100, field__open_around="-1,0,0:radius=0.4")
    p.run("open")
    X0 = np.asarray(p.cut.tangram.X_open)
    assert len(cKDTree(X0).query_pairs(1e-9))  # the layout of X^o has them ...
    assert not len(cKDTree(np.asarray(p.open.X_open)).query_pairs(1e-3 * np.median(p.open.targets)))  # ... open has not
    T = p.cut.tangram.underlay_triangles
    assert np.all(np.sign(signed_areas(np.asarray(p.open.X_open), T)) == np.sign(signed_areas(X0, T)))

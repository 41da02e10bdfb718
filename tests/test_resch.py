"""RESCH patterns: closing, measured symmetry, lattices, schema, and where the tools refuse them."""

import json

import numpy as np
import pytest

from smocknb import ParameterError, PatternError, UnitPattern, close_tangram, load_pattern
from smocknb.cli import main
from smocknb.closed_tiling import closed_tiling, is_symmetric, measure_symmetry
from smocknb.resch import resch_3, resch_4, resch_6
from smocknb.svg import closing_svg, unit_pattern_svg

AREA = {"resch_3": 0.25, "resch_4": 0.2, "resch_6": 1.0 / 3.0}
CORNERS = {"resch_3": 3, "resch_4": 4, "resch_6": 6}
ORDER = {"resch_3": 3, "resch_4": 4, "resch_6": 6}


@pytest.fixture(scope="module")
def closed():
    return {n: close_tangram(load_pattern(n)) for n in ORDER}


def test_builtin_files_are_what_the_generators_write():
    for make in (resch_3, resch_4, resch_6):
        p = make()
        assert load_pattern(p.name).to_dict() == p.to_dict()


@pytest.mark.parametrize("name", sorted(ORDER))
def test_closing_is_well_constrained_and_regular(closed, name):
    r = closed[name]
    assert r.well_constrained and r.flexes == 0
    assert r.stitch_residual < 1e-9 and r.rigid_residual < 1e-9
    assert r.area_ratio == pytest.approx(AREA[name], rel=1e-9)
    ct = closed_tiling(r)
    # the closed underlay faces are regular polygons of one size: the regular tiling of Fig. 10
    sides = []
    for f in ct.faces:
        assert len(f) == CORNERS[name]
        d = np.linalg.norm(f - np.roll(f, -1, axis=0), axis=1)
        sides.append(d)
        c = f.mean(axis=0)
        assert np.allclose(np.linalg.norm(f - c, axis=1), np.linalg.norm(f[0] - c), atol=1e-9)
    sides = np.concatenate(sides)
    assert np.allclose(sides, sides[0], atol=1e-9)
    # closed points: every one is shared by the regular number of faces (6, 4, 3)
    valence = {"resch_3": 6, "resch_4": 4, "resch_6": 3}[name]
    per_cell = sum(len(f) for f in ct.faces) / len(ct.points)
    assert per_cell == valence


@pytest.mark.parametrize("name", sorted(ORDER))
def test_symmetry_is_measured(closed, name):
    rep = measure_symmetry(closed[name])
    assert rep.order == ORDER[name]
    if name == "resch_6":  # 6-fold about the underlay hexagons only
        assert rep.orders_at["face"] == 6 and rep.orders_at["vertex"] == 3
    else:  # vertex-centred
        assert rep.orders_at["vertex"] == ORDER[name]
    s = closed[name].summary()
    assert s["symmetry_order"] == ORDER[name] and s["lattice"] in ("triangular", "square")


def test_resch_3_closed_tangram_is_three_fold_with_its_pleats_six_fold_without(closed):
    r = closed["resch_3"]
    ct = closed_tiling(r)
    P = ct.points[0]
    assert is_symmetric(ct, P, 3) and not is_symmetric(ct, P, 6)
    # the underlay triangles alone are the 6-fold triangular tiling; the pleats fold onto every other edge
    assert is_symmetric(ct, P, 6, pleats=False)
    assert measure_symmetry(r, pleats=False).order == 6
    assert len(ct.spokes) > 0


def test_translational_patterns_measure_no_rotation_beyond_two():
    for name in ("arrow", "braid", "leaf", "box"):
        rep = measure_symmetry(close_tangram(load_pattern(name)))
        assert rep.order <= 2


@pytest.mark.parametrize("angle", [75.0, 100.0, 140.0, 170.0])
def test_resch_3_opening_angles_close_to_the_same_tiling(angle):
    p = resch_3(angle)
    assert p.positions and p.lattice == "triangular"
    r = close_tangram(p)
    assert r.well_constrained and r.flexes == 0 and max(r.stitch_residual, r.rigid_residual) < 1e-9
    assert measure_symmetry(r).order == 3
    # the opening angle: the pleat hexagon's interior angle at the corners its line joins
    tg = r.tangram
    face = tg.pleat_faces[0]
    ids, sh = face.outer
    X = tg.lift(ids, sh)
    line = tg.line_of[ids]
    k = int(np.flatnonzero(line == line[0])[0])
    a, b, c = X[k - 1], X[k], X[(k + 1) % len(X)]
    u, v = a - b, c - b
    inner = np.degrees(np.arccos(np.dot(u, v) / np.linalg.norm(u) / np.linalg.norm(v)))
    counts = np.bincount(line)
    assert counts.max() == 6  # one line, all six corners (three of them are periodic copies)
    assert inner == pytest.approx(angle, abs=1e-6) or inner == pytest.approx(240.0 - angle, abs=1e-6)


@pytest.mark.parametrize("angle", [60.0, 180.0, float("nan"), 10.0])
def test_resch_3_refuses_impossible_opening_angles(angle):
    with pytest.raises(ParameterError, match="opening angle"):
        resch_3(angle)


def test_lattice_field_round_trips_and_old_files_are_unchanged(tmp_path):
    arrow = load_pattern("arrow")
    assert "lattice" not in arrow.to_dict() and "positions" not in arrow.to_dict()
    p = load_pattern("resch_4")
    q = UnitPattern.from_json(p.to_json())
    assert q.to_dict() == p.to_dict() and q.fingerprint == p.fingerprint
    assert load_pattern(p.save(tmp_path / "r4.json")).positions == p.positions
    assert resch_3(100.0).fingerprint != resch_3().fingerprint


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"lattice": "hexagonal"}, "lattice must be one of"),
        ({"lattice": 3}, "'lattice' must be a string"),
        ({"positions": [[0, 0, 1.0]]}, r"each entry must be \[x, y, px, py\]"),
        ({"positions": [[5, 0, 1.0, 0.0]]}, "must lie in the cell"),
        ({"positions": [[0, 0, 1.0, 0.0], [0, 0, 1.0, 0.0]]}, "placed twice"),
        ({"positions": [[0, 0, "a", 0.0]]}, "finite numbers"),
        ({"positions": {"0": 1}}, "list of"),
        ({"lattice": "triangular", "column_widths": [1, 1]}, "triangular grid has unit cells"),
    ],
)
def test_bad_lattice_fields_are_refused(changes, message):
    d = load_pattern("resch_3").to_dict()
    d.update(changes)
    with pytest.raises(PatternError, match=message):
        UnitPattern.from_dict(d)


def test_usp_refuses_triangular_and_moved_grids(tmp_path):
    with pytest.raises(PatternError, match=r"triangular grid; the \.usp format holds square grids only"):
        load_pattern("resch_3").save(tmp_path / "r3.usp")
    with pytest.raises(PatternError, match="off the lattice"):
        load_pattern("resch_4").save(tmp_path / "r4.usp")


def test_tiled_triangular_pattern_closes_as_a_finite_pattern():
    p = load_pattern("resch_3")
    fp = p.tile(3, 2)
    assert fp.n_lines == 6 and all(len(f) == 3 for f in fp.faces)
    # the tiled fabric is the triangular grid: every grid edge has unit length
    r = close_tangram(fp)
    assert r.stitch_residual < 1e-6 and r.rigid_residual < 1e-6


def test_drawings(closed):
    for r in closed.values():
        s = unit_pattern_svg(r.pattern) + closing_svg(r)
        assert s.count("<svg") == 3 and "<polyline" in s


def test_cli_pattern_json_reports_order_and_lattice(capsys):
    assert main(["pattern", "resch_6", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["symmetry_order"] == 6 and d["lattice"] == "triangular" and d["well_constrained"] is True
    assert d["stitch_residual"] < 1e-9 and d["rigid_residual"] < 1e-9
    assert main(["patterns", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert rows["resch_3"]["lattice"] == "triangular" and rows["resch_4"]["symmetry"] == 4


def test_design_with_a_rotational_pattern_runs_the_seamless_pipeline(capsys, tmp_path):
    import json

    code = main(["design", "--pattern", "resch_3", "--out", str(tmp_path / "out"), "--no-preview", "--lines", "40"])
    err = capsys.readouterr().err.strip()
    assert code in (0, 3) and "Traceback" not in err  # 3: written, but not converged (said on one line)
    data = json.loads((tmp_path / "out" / "pattern.json").read_text())
    assert "pieces" in data["fabric"] and "singularities" in data


@pytest.mark.parametrize("name, N", [("resch_3", 3), ("resch_4", 4)])
@pytest.mark.parametrize("sign", [1, -1, 0])
def test_local_rule_builds_singularities_that_close(closed, name, N, sign):
    """One closed vertex of index +1/N, −1/N (and the regular one): faces stay regular, cone 2π(1 − index)."""
    from smocknb.local_rule import close_patch, local_patch, sector_of

    sector = sector_of(closed[name], N)
    patch = local_patch(sector, N - sign)
    assert patch.index == ((sign, N) if sign else (0, 1))
    cp = close_patch(patch)
    assert cp.rigid_residual < 1e-9 and cp.stitch_residual < 1e-9
    assert cp.fan_closed
    assert cp.cone_angle == pytest.approx(2 * np.pi * (1 - sign / N), abs=1e-7)
    # every underlay face of the closed patch is the regular polygon it was
    for f in patch.faces:
        P = cp.Y[f]
        d = np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1)
        assert np.allclose(d, d[0], atol=1e-8)
    # the centre line has one stitched corner per sector
    assert len(patch.groups[0]) == N - sign


def test_local_rule_refuses_face_centred_and_too_few_sectors(closed):
    from smocknb.local_rule import local_patch, sector_of

    with pytest.raises(PatternError):
        sector_of(closed["resch_3"], 4)
    with pytest.raises(PatternError, match="at least 2 sectors"):
        local_patch(sector_of(closed["resch_3"], 3), 1)


@pytest.mark.parametrize("sign", [1, -1, 0])
def test_face_rule_builds_singular_faces_of_resch_6(closed, sign):
    """One closed face of index +1/6, −1/6 (and the regular one): a flat open patch with every rigid edge at its
    rest length, faces regular, cone angle 2π(1 − index) around the face."""
    from smocknb.face_rule import close_face_patch, face_patch, face_sector_of, glued_angles

    m = 6 - sign
    patch = face_patch(face_sector_of(closed["resch_6"], 6), m)
    assert patch.index == ((sign, 6) if sign else (0, 1))
    # the open patch is a flat open Tangram: every rigid edge (underlay faces, underlay edges, the pleat faces'
    # sides) at its regular length; the pleat faces take up the changed angle
    X = patch.X_open
    L = np.linalg.norm(X[patch.rigid[:, 0]] - X[patch.rigid[:, 1]], axis=1)
    assert patch.layout_residual < 1e-12 and np.allclose(L, patch.rest, atol=1e-12)
    centre, *ring = patch.faces
    assert len(centre) == m and len(ring) == m and all(len(f) == 6 for f in ring)
    assert len(patch.pleats) == m and all(len(f) == 6 for f in patch.pleats)
    for f in patch.pleats:  # each pleat face stays a simple polygon, oriented as in the regular pattern
        P = X[f]
        e = np.roll(P, -1, axis=0) - P
        n = np.roll(e, -1, axis=0)
        turn = np.arctan2(e[:, 0] * n[:, 1] - e[:, 1] * n[:, 0], (e * n).sum(axis=1))
        area = 0.5 * np.sum(P[:, 0] * np.roll(P[:, 1], -1) - np.roll(P[:, 0], -1) * P[:, 1])
        assert turn.sum() == pytest.approx(2 * np.pi * np.sign(area), abs=1e-9) and area > 0.5
    for f in patch.faces:
        P = X[f]
        d = np.linalg.norm(P - np.roll(P, -1, axis=0), axis=1)
        r = np.linalg.norm(P - P.mean(axis=0), axis=1)
        assert np.allclose(d, 1.0, atol=1e-12) and np.allclose(r, r[0], atol=1e-12)
    # every corner of the centre face is sewn to one corner of each of two ring faces
    assert sorted(len(g) for g in patch.groups).count(3) == m
    ga = glued_angles(patch)
    assert ga.fans_closed
    assert np.allclose(ga.corner_sums, np.pi * (m - 2) / m + 4 * np.pi / 3, atol=1e-12)
    assert ga.cone_angle == pytest.approx(2 * np.pi * (1 - sign / 6), abs=1e-12)
    cp = close_face_patch(patch)
    if sign >= 0:  # closes in 3D: the faces stay regular, the cone angle is the same
        assert cp.rigid_residual < 1e-9 and cp.stitch_residual < 1e-9
        assert cp.cone_angle == pytest.approx(2 * np.pi * (1 - sign / 6), abs=1e-7)
        for f in patch.faces:
            D3 = np.linalg.norm(cp.Y[f][:, None] - cp.Y[f][None], axis=2)
            D2 = np.linalg.norm(X[f][:, None] - X[f][None], axis=2)
            assert np.allclose(D3, D2, atol=1e-8)
    else:  # three planar faces around a point of R³ have angles summing to at most 2π; these sum to more
        assert ga.corner_sums.min() > 2 * np.pi
        assert max(cp.rigid_residual, cp.stitch_residual) > 1e-3


def test_face_rule_refuses_vertex_centred_patterns_and_too_few_sides(closed):
    from smocknb.face_rule import face_patch, face_sector_of

    with pytest.raises(PatternError, match="not face-centred"):
        face_sector_of(closed["resch_3"], 6)
    with pytest.raises(PatternError, match="at least 3 sides"):
        face_patch(face_sector_of(closed["resch_6"], 6), 2)


@pytest.mark.parametrize("angle", [90.0, 110.0, 135.0, 160.0])
def test_resch_4_opening_angles_and_square_pleat_faces(angle):
    """At 90° (the default) every pleat face is a square twice the underlay side (Fig. 13: the pleat faces along
    a seam combine into a perfect square); at 135° a regular octagon. All close to the square grid."""
    p = resch_4(angle)
    r = close_tangram(p)
    assert r.well_constrained and r.flexes == 0 and max(r.stitch_residual, r.rigid_residual) < 1e-9
    assert measure_symmetry(r).order == 4
    tg = r.tangram
    (face,) = [f for f in tg.pleat_faces if f.closed]
    X = tg.lift(*face.outer)
    ids, sh = face.outer
    copy = [(int(tg.line_of[i]), *(s - tg.line_shift[i]).tolist()) for i, s in zip(ids, sh, strict=True)]
    own = np.array([c == max(copy, key=copy.count) for c in copy])  # the corners of the face's own line copy
    assert own.sum() == 4
    k = len(X)
    u, v = np.roll(X, 1, axis=0) - X, np.roll(X, -1, axis=0) - X
    inner = np.degrees(np.arccos(np.clip((u * v).sum(1) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1),
                                         -1, 1)))
    assert k == 8 and np.allclose(np.linalg.norm(v, axis=1), np.linalg.norm(v[0]), atol=1e-12)
    # the angle at the corners of one line (the stitched ones of this face) and 270° − angle at the others
    a, b = np.unique(np.round(inner[own], 5)), np.unique(np.round(inner[~own], 5))
    assert len(a) == 1 and len(b) == 1 and sorted([a[0], b[0]]) == pytest.approx(sorted([angle, 270 - angle]))
    if angle == 90.0:  # a square: four right-angle corners, four straight ones at the side midpoints
        assert min(a[0], b[0]) == pytest.approx(90.0) and max(a[0], b[0]) == pytest.approx(180.0)
        assert r.area_ratio == pytest.approx(0.2, rel=1e-12)  # squares of sides 1 and 2: 1 / (1 + 4)


@pytest.mark.parametrize("angle", [89.0, 180.0, float("nan"), 200.0])
def test_resch_4_refuses_impossible_opening_angles(angle):
    with pytest.raises(ParameterError, match="opening angle"):
        resch_4(angle)

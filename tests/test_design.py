import json
import warnings

import numpy as np
import pytest

from smocknb import Pipeline
from smocknb.cli import main
from smocknb.export import e_shape_from_pattern, pattern_dict
from smocknb.stages.optimize import iterate_optimize

PAPER = ["arrow", "leaf", "braid", "heart", "box", "brick", "twisted_square", "diamond"]


@pytest.fixture(scope="module")
def designs():
    out = {}
    for name in PAPER:
        p = Pipeline(mesh="builtin:saddle", pattern=name, field__lines=200)
        p.run(until="optimize")
        out[name] = p
    return out


@pytest.mark.parametrize("name", PAPER)
def test_paper_patterns_converge_on_the_saddle(designs, name):
    o = designs[name].optimize
    assert o.converged and o.E_shape < 1e-4
    assert o.flipped == 0


def test_flat_target_is_reproduced_exactly():
    p = Pipeline(mesh="builtin:flat", pattern="braid", field__lines=80).run(until="optimize")
    assert p.optimize.E_shape < 1e-12
    assert p.optimize.iterations == 1
    # the pattern is the regular tiled braid: rigid edges keep the unit pattern's lengths up to one scale
    op = p.open
    L = np.linalg.norm(p.optimize.Y_open[op.rigid_edges[:, 1]] - p.optimize.Y_open[op.rigid_edges[:, 0]], axis=1)
    L0 = np.linalg.norm(op.X_open[op.rigid_edges[:, 1]] - op.X_open[op.rigid_edges[:, 0]], axis=1)
    np.testing.assert_allclose(L, L0, rtol=1e-6)


def test_half_closed_start_gives_smaller_pleats():
    full = Pipeline(mesh="builtin:flat", pattern="arrow", field__lines=60).run(until="open").open
    half = Pipeline(mesh="builtin:flat", pattern="arrow", field__lines=60, open__eta=0.5).run(until="open").open
    span = lambda X: float(np.prod(np.ptp(X, axis=0)))  # noqa: E731
    assert span(half.X_open) < span(full.X_open)


def test_output_file_checks(tmp_path):
    """Independent checks on pattern.json alone (DESIGN.md §3)."""
    code = main(["design", "builtin:saddle", "--pattern", "arrow", "--lines", "120", "--out", str(tmp_path),
                 "--size", "150"])
    assert code == 0
    for f in ("pattern.json", "pattern.svg", "pattern.pdf", "pattern.dxf", "closed.obj", "report.json"):
        assert (tmp_path / f).is_file()
    data = json.loads((tmp_path / "pattern.json").read_text())
    report = json.loads((tmp_path / "report.json").read_text())
    assert data["format"] == "smocknb-smocking-pattern" and data["version"] == 1 and data["units"] == "mm"
    assert e_shape_from_pattern(data) == pytest.approx(report["E_shape"], rel=1e-4)  # written to 1e-6 mm
    assert report["converged"] and report["E_shape"] < 1e-4
    for k in ("E_shape", "converged", "stitching_lines", "coverage", "mm_per_unit", "timings_s", "preview_vertices"):
        assert k in report
    assert set(report["timings_s"]) >= {"closing", "field", "cut", "open", "optimize"}
    # closed points lie on the target surface (in the mesh frame, scaled by mm_per_unit)
    from smocknb.mesh import builtin_mesh

    m = builtin_mesh("saddle")
    C = np.asarray(data["closed"]["vertices"]) / report["mm_per_unit"]
    assert (_distance_to_mesh(C, m.V, m.F) * report["mm_per_unit"]).max() < 1e-5  # mm; the file rounds to 1e-6 mm
    # largest side of the target after smocking is --size
    assert report["mm_per_unit"] * np.ptp(m.V, axis=0).max() == pytest.approx(150.0)
    # no underlay triangle of the fabric is flipped
    V = np.asarray(data["fabric"]["vertices"])
    T = np.asarray(data["fabric"]["underlay_faces"])
    a, b, c = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    area = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
    assert (area > 0).all() or (area < 0).all()
    # every stitching line and closed vertex corresponds
    assert len(data["closed"]["vertices"]) == len(data["fabric"]["stitching_lines"]) == report["stitching_lines"]
    obj = (tmp_path / "closed.obj").read_text().splitlines()
    assert sum(1 for ln in obj if ln.startswith("v ")) == report["stitching_lines"]


def _distance_to_mesh(P, V, F):
    """Distance of points to a mesh, for points that project inside some triangle (brute force)."""
    A, B, C = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    n = np.cross(B - A, C - A)
    n /= np.linalg.norm(n, axis=1)[:, None]
    out = np.full(len(P), np.inf)
    for k, p in enumerate(P):
        d = np.einsum("ij,ij->i", p - A, n)
        q = p - d[:, None] * n
        v0, v1, v2 = B - A, C - A, q - A
        d00, d01, d11 = (v0 * v0).sum(1), (v0 * v1).sum(1), (v1 * v1).sum(1)
        d20, d21 = (v2 * v0).sum(1), (v2 * v1).sum(1)
        den = d00 * d11 - d01 * d01
        b1 = (d11 * d20 - d01 * d21) / den
        b2 = (d00 * d21 - d01 * d20) / den
        inside = (b1 >= -1e-9) & (b2 >= -1e-9) & (b1 + b2 <= 1 + 1e-9)
        out[k] = np.abs(d[inside]).min() if inside.any() else np.inf
    return out


def test_snapshots_are_immutable_and_blocking_twin_agrees():
    p = Pipeline(mesh="builtin:saddle", pattern="braid", field__lines=60).run(until="open")
    inputs = {"open": p.open, "cut": p.cut}
    snaps = list(iterate_optimize(inputs, p.params("optimize")))
    with pytest.raises(ValueError):
        snaps[0].Y[0, 0] = 1.0
    assert [s.iteration for s in snaps] == list(range(len(snaps)))
    p.run(until="optimize")
    assert p.optimize.E_shape == pytest.approx(snaps[-1].E_shape)
    assert all(a.w_pleat > b.w_pleat for a, b in zip(snaps, snaps[1:], strict=False))


def test_non_convergence_warns_and_flags():
    p = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=60, optimize__schedule="custom",
                 optimize__max_outer=2)
    with pytest.warns(RuntimeWarning, match="did not converge"):
        p.run(until="optimize")
    assert p.optimize.converged is False


def test_authors_schedule_preset():
    p = Pipeline(mesh="builtin:saddle", pattern="arrow", field__lines=60, optimize__schedule="authors")
    p.run(until="optimize")
    assert p.optimize.iterations <= 70
    h = p.optimize.history
    assert h[1].w_pleat == pytest.approx(0.6 * h[0].w_pleat)


def test_pattern_json_is_consistent(designs):
    p = designs["box"]
    data = pattern_dict(p, 1.0)
    n = len(data["fabric"]["vertices"])
    idx = [i for ln in data["fabric"]["stitching_lines"] for i in ln]
    assert sorted(idx) == list(range(n))  # every fabric vertex is on exactly one line
    E = np.asarray(data["fabric"]["underlay_edges"])
    assert E.min() >= 0 and E.max() < n


@pytest.mark.parametrize("argv, message", [
    (["design", "missing.obj"], "does not exist"),
    (["design", "--pattern", "flower", "--lines", "40"], "ill-constrained"),
    (["design", "--pattern", "nope"], "unknown pattern"),
    (["design", "--size", "0"], "--size"),
])
def test_design_errors_are_one_line(capsys, tmp_path, argv, message):
    code = main([*argv, "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and message in err and err.startswith("smocknb: error:") and "Traceback" not in err


def test_design_refuses_closed_surface(capsys, tmp_path):
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=2)
    s.export(tmp_path / "sphere.obj")
    code = main(["design", str(tmp_path / "sphere.obj"), "--out", str(tmp_path / "o")])
    assert code == 2 and "closed surface of genus 0" in capsys.readouterr().err


def test_design_nonconvergence_exit_code(capsys, tmp_path, monkeypatch):
    from smocknb.stages import optimize

    monkeypatch.setitem(optimize.SCHEDULES, "fast", (0.8, 2, 0.5))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        code = main(["design", "--lines", "40", "--out", str(tmp_path)])
    assert code == 3 and "did not converge" in capsys.readouterr().err
    assert json.loads((tmp_path / "report.json").read_text())["converged"] is False


def test_pdf_and_dxf_are_true_scale(tmp_path):
    import ezdxf
    import pypdf

    code = main(["design", "--pattern", "braid", "--lines", "60", "--out", str(tmp_path)])
    assert code == 0
    data = json.loads((tmp_path / "pattern.json").read_text())
    V = np.asarray(data["fabric"]["vertices"])
    page = pypdf.PdfReader(tmp_path / "pattern_single_page.pdf").pages[0]  # one sheet (plotters)
    w_mm = float(page.mediabox.width) * 25.4 / 72
    assert w_mm == pytest.approx(V[:, 0].max() + 30.0, abs=0.01)  # fabric plus two 15 mm margins
    doc = ezdxf.readfile(tmp_path / "pattern.dxf")
    counts = {}
    for e in doc.modelspace():
        counts[(e.dxftype(), e.dxf.layer)] = counts.get((e.dxftype(), e.dxf.layer), 0) + 1
    n_points = sum(len(ln) for ln in data["fabric"]["stitching_lines"])
    assert counts[("POINT", "STITCH_POINTS")] == n_points
    assert counts[("TEXT", "NUMBERS")] == len(data["fabric"]["stitching_lines"])
    assert counts[("LINE", "CUT")] == 4
    pts = np.array([[e.dxf.location.x, e.dxf.location.y] for e in doc.modelspace() if e.dxftype() == "POINT"])
    order = np.concatenate(data["fabric"]["stitching_lines"])
    np.testing.assert_allclose(pts, V[order] + 15.0, atol=1e-3)  # millimetres, same layout

"""bench/independent_check.py, the checker that reads only pattern.json (and the mesh): it passes a real design
and flags the faults it exists to catch when a written pattern is corrupted on purpose."""

from __future__ import annotations

import ast
import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from smocknb.cli import main
from smocknb.mesh import builtin_mesh

CHECKER = Path(__file__).resolve().parents[1] / "bench" / "independent_check.py"


def _load():
    spec = importlib.util.spec_from_file_location("independent_check", CHECKER)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


ic = _load()


def test_checker_never_imports_smocknb():
    tree = ast.parse(CHECKER.read_text())
    names = {a.name.split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    names |= {(n.module or "").split(".")[0] for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert "smocknb" not in names and names <= {"__future__", "argparse", "json", "struct", "subprocess", "sys",
                                                "pathlib", "typing", "numpy", "scipy"}


@pytest.fixture(scope="module")
def design(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("design")
    m = builtin_mesh("hemisphere")
    mesh = tmp / "hemi.obj"
    mesh.write_text("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in m.V)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in m.F))
    out = tmp / "out"
    assert main(["design", str(mesh), "--pattern", "arrow", "--lines", "80", "--out", str(out), "--no-preview"]) == 0
    return out, mesh


def _corrupt(src: Path, dst: Path, change) -> Path:
    shutil.copytree(src, dst)
    data = json.loads((dst / "pattern.json").read_text())
    change(data)
    (dst / "pattern.json").write_text(json.dumps(data))
    (dst / "closed.obj").unlink()  # written from the uncorrupted points
    return dst


def test_a_real_design_passes_and_matches_the_report(design):
    out, mesh = design
    r = ic.check_folder(out, mesh)
    rep = json.loads((out / "report.json").read_text())
    assert r["ok"], r["problems"]
    assert r["E_shape"] == pytest.approx(rep["E_shape"], rel=1e-3)
    assert r["surface_rel"] < 1e-6 and 0.5 < r["coverage"] <= 1.0
    assert r["overlap_frac"] == 0 and r["line_crossings"] == 0 and r["flipped"] == 0


def test_a_moved_closed_point_is_flagged(design, tmp_path):
    out, mesh = design

    def move(d):
        C = np.asarray(d["closed"]["vertices"])
        h = float(np.median(np.linalg.norm(C[1:] - C[:-1], axis=1)))
        d["closed"]["vertices"][len(C) // 2][2] += 0.3 * h
    r = ic.check_folder(_corrupt(out, tmp_path / "c", move), mesh)
    assert not r["ok"] and r["E_shape"] > 1e-3 and r["surface_rel"] > 0.1
    assert any("off the surface" in p for p in r["problems"])


def test_an_overlapping_and_flipped_face_is_flagged(design, tmp_path):
    out, mesh = design

    def fold(d):  # reflect a corner of an interior face across its opposite edge
        Y = np.asarray(d["fabric"]["vertices"])
        T = np.asarray(d["fabric"]["underlay_faces"])
        k = int(np.argmin(np.linalg.norm(Y[T].mean(axis=1) - Y.mean(axis=0), axis=1)))
        a, b, c = Y[T[k]]
        t = b - c
        p = c + t * np.dot(a - c, t) / np.dot(t, t)
        d["fabric"]["vertices"][int(T[k, 0])] = (2 * p - a).tolist()
    r = ic.check_folder(_corrupt(out, tmp_path / "f", fold), mesh)
    assert not r["ok"] and r["overlap_frac"] > 1e-6 and r["flipped"] >= 1


def test_a_crossing_line_is_flagged(design, tmp_path):
    out, mesh = design

    def turn(d):  # turn a stitching line of the middle by 90 degrees about its centre
        Y = np.asarray(d["fabric"]["vertices"])
        lines = [ln for ln in d["fabric"]["stitching_lines"] if len(ln) >= 3]
        ln = min(lines, key=lambda ln: float(np.linalg.norm(Y[ln].mean(axis=0) - Y.mean(axis=0))))
        c = Y[ln].mean(axis=0)
        for i in ln:
            x, y = Y[i] - c
            d["fabric"]["vertices"][i] = [c[0] - 1.5 * y, c[1] + 1.5 * x]
    r = ic.check_folder(_corrupt(out, tmp_path / "x", turn), mesh)
    assert not r["ok"] and r["line_crossings"] + r["line_edge_crossings"] > 0


def test_a_false_converged_claim_and_a_loose_vertex_are_flagged(design, tmp_path):
    out, mesh = design
    dst = _corrupt(out, tmp_path / "l", lambda d: d.update(converged=False))
    (dst / "closed.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nf 1 2 3\n")
    r = ic.check_folder(dst, mesh)
    assert any("converged" in p for p in r["problems"]) and r["closed_obj_loose"] == 1


def test_overlap_crossing_and_distance_primitives():
    Y = np.array([[0, 0], [2, 0], [0, 2], [1, 0], [3, 0], [1, 2], [5, 5], [6, 5], [5, 6]], dtype=float)
    i, j, area = ic.triangle_overlaps(Y, np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8]]))
    assert list(zip(i, j, np.round(area, 12), strict=True)) == [(0, 1, 0.5)]
    P = np.array([[0, 0], [2, 2], [0, 2], [2, 0], [3, 3], [4, 4.0]])
    a, b = ic.segment_crossings(P, np.array([[0, 1], [2, 3], [4, 5]]))
    assert list(zip(a, b, strict=True)) == [(0, 1)]
    a, _ = ic.segment_crossings(P, np.array([[0, 1]]), np.array([[1, 4], [2, 3]]))  # shared endpoint: no crossing
    assert list(a) == [0]
    rng = np.random.default_rng(3)
    V = rng.normal(size=(30, 3))
    F = rng.integers(0, 30, size=(40, 3))
    Q = rng.normal(size=(50, 3))
    d_all = np.stack([np.linalg.norm(Q - ic.closest_on_triangles(Q, np.tile(V[F[k, 0]], (50, 1)),
                                                                  np.tile(V[F[k, 1]], (50, 1)),
                                                                  np.tile(V[F[k, 2]], (50, 1))), axis=1)
                      for k in range(40)])
    assert np.allclose(ic.surface_distance(Q, V, F), d_all.min(axis=0))


def test_coverage_counts_each_part_of_the_surface_once():
    t = np.linspace(0, 1, 11)
    x, y = np.meshgrid(t, t)
    V = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    i, j = np.meshgrid(np.arange(10), np.arange(10))
    a = (j * 11 + i).ravel()
    F = np.concatenate([np.stack([a, a + 1, a + 12], 1), np.stack([a, a + 12, a + 11], 1)])
    assert ic.sampled_coverage(V, F, V, F, samples=2000) == 1.0
    left = F[V[F].mean(axis=1)[:, 0] < 0.5]
    assert ic.sampled_coverage(V, F, V, np.concatenate([left, left]), samples=2000) == pytest.approx(0.5, abs=0.05)
    assert ic.pinched_loops([1, 2, 3, 1, 4, 5]) == [[1, 2, 3], [1, 4, 5]]
    assert ic.pinched_loops([1, 2, 1, 2]) == []


def test_a_seam_of_unequal_edges_is_flagged(design, tmp_path):
    out, mesh = design

    def seam(d):  # sew an underlay edge to one twice as long
        Y = np.asarray(d["fabric"]["vertices"])
        E = np.asarray(d["fabric"]["underlay_edges"])
        L = np.linalg.norm(Y[E[:, 0]] - Y[E[:, 1]], axis=1)
        d["fabric"]["seams"] = [[E[int(np.argmin(L))].tolist(), E[int(np.argmax(L))].tolist()]]
    r = ic.check_folder(_corrupt(out, tmp_path / "s", seam), mesh)
    assert r["seams"] == 1 and r["seam_error"] > 0.01 and any("seam" in p for p in r["problems"])

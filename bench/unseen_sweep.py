"""Sweep `smocknb design` over surfaces and pattern files nobody tuned for, and check every output independently.

The surfaces are built here the way a user would bring them, written as OBJ / STL files first: irregular,
strongly uneven triangulations (random points + Delaunay, one half 10x denser), mixed and strong curvature,
noise, a wavy rim, a disk with holes (several boundary loops), a long thin strip, one mesh in mm (x1000) and
in km (x1e-3), meshes with duplicate vertices, unreferenced vertices and flipped face orientation, a binary STL,
and the real meshes of ``/tmp/shared/meshes`` when present. Patterns: every built-in translational pattern
(``smocknb patterns``) and two hand-written files (a unit-pattern JSON and a ``.usp``).

Every run is the command line (``python -m smocknb design MESH --pattern P --lines N --out DIR --no-preview``,
one at a time, ``OPENBLAS_NUM_THREADS=1``) followed by ``bench/independent_check.py`` on its folder. A run
is *ok* when it exits 0 and passes the check; *unconverged* when it exits 3 with one error line, its files
say converged=false and the check agrees; *refused* when it exits != 0 with a one-line message and no
traceback; anything else (a traceback, a multi-line error, exit 0 with a failing check, a converged claim
the check contradicts, a timeout) is a FAIL.

``--hostile`` runs the hostile inputs instead (unreadable / empty / garbage files, NaN coordinates,
degenerate faces, non-manifold edges, a closed mesh, absurd ``--lines`` and ``--size``, unknown pattern
names, malformed pattern files): each must be refused with a one-line message and no traceback.

Run::

    .venv/bin/python bench/unseen_sweep.py --preset quick            # ~60 runs
    .venv/bin/python bench/unseen_sweep.py --preset closing          # closing patterns, 300 / 1,000 lines
    .venv/bin/python bench/unseen_sweep.py --preset ends             # 100 and 3,000 lines
    .venv/bin/python bench/unseen_sweep.py --preset full             # every pattern x surface, 100/300/1000
    .venv/bin/python bench/unseen_sweep.py --meshes uneven,strip --patterns box,leaf --lines 300,1000
    .venv/bin/python bench/unseen_sweep.py --hostile
    .venv/bin/python bench/unseen_sweep.py --recheck                   # check the last outputs again

It prints one line per run and a table of counts, writes ``runs.jsonl`` in ``--work`` and exits 1 if any
run failed.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import Delaunay

sys.path.insert(0, str(Path(__file__).resolve().parent))
import independent_check as ic

REAL = Path("/tmp/shared/meshes")
REAL_MESHES = ("hemisphere_cap", "hyperboloid_disk", "saddle_pringle", "spherical_cap_large")
TRANSLATIONAL = ("arrow", "box", "braid", "brick", "diamond", "double_heart", "flower", "heart", "leaf",
                 "leaf_reverse", "rotated_box", "star", "twisted_square", "zigzag")


# ---------------------------------------------------------------------------------------------- surfaces
def write_obj(path: Path, V: np.ndarray, F: np.ndarray) -> None:
    with path.open("w") as f:
        f.write("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in V))
        f.write("".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in F))


def write_stl(path: Path, V: np.ndarray, F: np.ndarray) -> None:
    tri = V[F].astype(np.float32)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    rec = np.zeros(len(F), dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    rec["n"], rec["v"] = n, tri
    path.write_bytes(b"binary stl written by unseen_sweep".ljust(80, b" ") + np.uint32(len(F)).tobytes()
                     + rec.tobytes())


def _disk_points(rng: np.random.Generator, n: int, rim: int, radius: Callable[[np.ndarray], np.ndarray],
                 dense_left: float = 1.0) -> np.ndarray:
    """Random points in the star-shaped domain r < radius(theta) (denser by ``dense_left`` where x < 0) plus
    ``rim`` points on its boundary."""
    pts = []
    while sum(len(p) for p in pts) < n:
        P = rng.uniform(-1.3, 1.3, size=(4 * n, 2))
        th = np.arctan2(P[:, 1], P[:, 0])
        keep = np.linalg.norm(P, axis=1) < 0.985 * radius(th)
        keep &= (P[:, 0] < 0) | (rng.uniform(size=len(P)) < 1.0 / dense_left)
        pts.append(P[keep])
    P = np.concatenate(pts)[:n]
    th = np.linspace(0, 2 * np.pi, rim, endpoint=False)
    B = np.stack([np.cos(th), np.sin(th)], axis=1) * radius(th)[:, None]
    return np.concatenate([B, P])


def _triangulate(P: np.ndarray, inside: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    F = Delaunay(P).simplices
    c = P[F].mean(axis=1)
    F = F[inside(c)]
    used = np.unique(F)
    remap = np.full(len(P), -1)
    remap[used] = np.arange(len(used))
    return P[used], remap[F]


def _round(th: np.ndarray) -> np.ndarray:
    return np.ones_like(th)


def uneven(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random points + Delaunay on a disk, the left half 10x denser, lifted to a mixed-curvature bump/saddle."""
    P = _disk_points(rng, 2500, 90, _round, dense_left=10.0)
    P, F = _triangulate(P, lambda c: np.linalg.norm(c, axis=1) < 1.0)
    x, y = P[:, 0], P[:, 1]
    z = 0.35 * (x * x - y * y) + 0.45 * np.exp(-((x - 0.35) ** 2 + (y + 0.2) ** 2) / 0.12)
    return np.column_stack([x, y, z]), F


def noisy_cap(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A spherical cap (60 degrees) of random points, 1 % noise along the normal."""
    P = _disk_points(rng, 1500, 80, _round)
    P, F = _triangulate(P, lambda c: np.linalg.norm(c, axis=1) < 1.0)
    r = np.linalg.norm(P, axis=1) * np.sin(np.radians(60))
    th = np.arctan2(P[:, 1], P[:, 0])
    z = np.sqrt(1 - r * r)
    V = np.column_stack([r * np.cos(th), r * np.sin(th), z])
    return V * (1 + 0.01 * rng.standard_normal(len(V)))[:, None], F


def wavy(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A disk with a wavy rim (r = 1 + 0.15 sin 6t) lifted to egg-crate bumps (strong mixed curvature)."""
    def rad(t: np.ndarray) -> np.ndarray:
        return 1 + 0.15 * np.sin(6 * t)
    P = _disk_points(rng, 2000, 160, rad)
    P, F = _triangulate(P, lambda c: np.linalg.norm(c, axis=1) < rad(np.arctan2(c[:, 1], c[:, 0])))
    x, y = P[:, 0], P[:, 1]
    return np.column_stack([x, y, 0.18 * np.sin(3 * x) * np.cos(3 * y)]), F


def holes(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A gently curved disk with three round holes (four boundary loops)."""
    P = _disk_points(rng, 2000, 100, _round)
    H = np.array([[0.4, 0.1, 0.18], [-0.35, 0.35, 0.15], [-0.1, -0.5, 0.2]])
    for cx, cy, r in H:
        t = np.linspace(0, 2 * np.pi, 30, endpoint=False)
        P = P[np.hypot(P[:, 0] - cx, P[:, 1] - cy) > r * 1.05]
        P = np.concatenate([P, np.column_stack([cx + r * np.cos(t), cy + r * np.sin(t)])])

    def inside(c: np.ndarray) -> np.ndarray:
        ok = np.linalg.norm(c, axis=1) < 1.0
        for cx, cy, r in H:
            ok &= np.hypot(c[:, 0] - cx, c[:, 1] - cy) > r
        return ok
    P, F = _triangulate(P, inside)
    return np.column_stack([P, 0.3 * (P[:, 0] ** 2 + P[:, 1] ** 2)]), F


def strip(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A long thin strip (12 x 0.8), jittered grid, bent around a cylinder and twisted a little."""
    nx, ny = 120, 8
    u, v = np.meshgrid(np.linspace(0, 12, nx + 1), np.linspace(-0.4, 0.4, ny + 1), indexing="ij")
    u = u + rng.uniform(-0.03, 0.03, u.shape) * (0 < u) * (u < 12)
    R = 4.0
    tw = 0.05 * u
    x, y = R * np.sin(u / R), v * np.cos(tw)
    z = R * (1 - np.cos(u / R)) + v * np.sin(tw)
    V = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return V, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def deep_cap(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A deep spherical cap (80 degrees from the pole), uneven points: strong positive curvature."""
    P = _disk_points(rng, 1800, 100, _round, dense_left=4.0)
    P, F = _triangulate(P, lambda c: np.linalg.norm(c, axis=1) < 1.0)
    phi = np.linalg.norm(P, axis=1) * np.radians(80)
    th = np.arctan2(P[:, 1], P[:, 0])
    return np.column_stack([np.sin(phi) * np.cos(th), np.sin(phi) * np.sin(th), np.cos(phi)]), F


def dirty(V: np.ndarray, F: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Duplicate vertices (every face its own corners), 50 unreferenced vertices, every 3rd face flipped."""
    W = V[F].reshape(-1, 3)
    G = np.arange(len(W)).reshape(-1, 3)
    G[::3] = G[::3, ::-1]
    extra = V[rng.integers(0, len(V), 50)] + 5.0
    return np.concatenate([W, extra]), G


def build_surfaces(where: Path, seed: int = 7) -> dict[str, Path]:
    """Write the sweep's surfaces into ``where``; returns name -> file."""
    where.mkdir(parents=True, exist_ok=True)
    out: dict[str, Path] = {}
    made: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for name, fn in (("uneven", uneven), ("noisy_cap", noisy_cap), ("wavy", wavy), ("holes", holes),
                     ("strip", strip), ("deep_cap", deep_cap)):
        V, F = fn(np.random.default_rng(seed))
        made[name] = (V, F)
        out[name] = where / f"{name}.obj"
        write_obj(out[name], V, F)
    V, F = made["uneven"]
    out["uneven_mm"] = where / "uneven_mm.obj"
    write_obj(out["uneven_mm"], V * 1000.0, F)
    out["uneven_km"] = where / "uneven_km.obj"
    write_obj(out["uneven_km"], V * 1e-3, F)
    Vd, Fd = dirty(*made["noisy_cap"], np.random.default_rng(seed))
    out["dirty"] = where / "dirty.obj"
    write_obj(out["dirty"], Vd, Fd)
    out["wavy_stl"] = where / "wavy_stl.stl"
    write_stl(out["wavy_stl"], *made["wavy"])
    for r in REAL_MESHES:
        if (REAL / f"{r}.obj").exists():
            out[r] = REAL / f"{r}.obj"
    for name, lines in (("stacked_arrow", [[[0, 2], [1, 1], [2, 2]], [[2, 1], [3, 0], [4, 1]], [[0, 4], [1, 3], [2, 4]],
                                           [[2, 3], [3, 2], [4, 3]]]),
                        ("herringbone", [[[0, 2], [1, 1], [2, 2]], [[2, 1], [3, 0], [4, 1]], [[0, 3], [1, 4], [2, 3]],
                                         [[2, 4], [3, 3], [4, 4]]])):
        (where / f"{name}.json").write_text(json.dumps({
            "format": "smocknb-unit-pattern", "version": 1, "name": name, "grid": [4, 4], "symmetry": 2,
            "family": "translational", "provenance": "written by hand for bench/unseen_sweep.py",
            "description": "arrows in two rows" + (", the second mirrored" if name == "herringbone" else ""),
            "lines": lines}, indent=1))
    (where / "my_chevron.json").write_text(json.dumps({
        "format": "smocknb-unit-pattern", "version": 1, "name": "my_chevron", "grid": [4, 2], "symmetry": 2,
        "family": "translational", "provenance": "written by hand for bench/unseen_sweep.py",
        "description": "two diagonal stitches per cell, mirrored", "lines": [[[0, 0], [1, 1]], [[2, 1], [3, 0]]]},
        indent=1))
    # ARROW as a .usp file (grid index = y * (gridX + 1) + x)
    (where / "arrow_hand.usp").write_text("# ARROW written by hand\ngridX 4\ngridY 2\nsl 10 6 12\nsl 7 3 9\n")
    return out


# ------------------------------------------------------------------------------------------------- runs
def run_cli(args: list[str], timeout: float) -> tuple[int, str, float]:
    """Exit status, stderr + stdout, seconds of one ``python -m smocknb`` run."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    t0 = time.perf_counter()
    try:
        p = subprocess.run([sys.executable, "-m", "smocknb", *args], capture_output=True, text=True,
                           timeout=timeout, env=env)
    except subprocess.TimeoutExpired:
        return -999, "timeout", time.perf_counter() - t0
    return p.returncode, (p.stderr + p.stdout).strip(), time.perf_counter() - t0


def classify_failure(rc: int, text: str) -> tuple[str, str]:
    """(status, message) of a run that did not exit 0: 'refused' when it printed one error line
    (``smocknb: error: ...``) and no traceback (the one-line summary of a run that wrote its files may come
    with it), else 'FAIL'."""
    if rc == -999:
        return "FAIL", "timeout"
    lines = [ln.strip() for part in text.splitlines() for ln in part.split(" / ") if ln.strip()]
    err = [ln for ln in lines if ln.startswith("smocknb:")]
    other = [ln for ln in lines if not ln.startswith(("smocknb:", "warning", "Warning"))
             and " stitching lines, E_shape " not in ln]
    if "Traceback" in text or len(err) != 1 or other:
        return "FAIL", " / ".join(lines[-3:])[:300]
    return "refused", err[0][:300]


CHECK_KEYS = ("lines", "E_shape", "max_edge_error", "surface_rel", "coverage", "reported_coverage", "overlap_frac",
              "line_crossings", "line_edge_crossings", "flipped", "closed_folds", "lines_on_one_edge",
              "vertices_on_no_edge", "claimed_converged", "verdict_converged")


def judge(rec: dict[str, Any], out: Path, mesh: Path, text: str) -> dict[str, Any]:
    """Status of one design run: exit 0 must pass the check; exit 3 (optimize did not converge, files written
    with converged=false) must say so in one line and the check must agree it did not converge
    ('unconverged'); any other exit must be a one-line refusal."""
    rc = rec["rc"]
    if rc not in (0, 3):
        rec["status"], rec["message"] = classify_failure(rc, text)
        return rec
    try:
        chk = ic.check_folder(out, mesh)
    except Exception as exc:  # the folder itself is broken: that is a finding, keep sweeping
        chk = {"ok": False, "problems": [f"checker could not read the output: {exc!r}"]}
    rec["check"] = {k: chk.get(k) for k in CHECK_KEYS}
    if rc == 0:
        rec["status"] = "ok" if chk["ok"] else "FAIL"
        rec["message"] = "; ".join(chk["problems"])
        return rec
    status, msg = classify_failure(rc, text)
    honest = chk.get("claimed_converged") is False and chk.get("verdict_converged") is False
    rec["status"] = "unconverged" if status == "refused" and honest else "FAIL"
    rec["message"] = msg + ("" if honest else " | check: " + "; ".join(chk["problems"]))
    return rec


def design_run(mesh: Path, pattern: str, lines: int, work: Path, timeout: float) -> dict[str, Any]:
    out = work / "runs" / f"{mesh.stem}__{Path(pattern).stem}__{lines}"
    if out.exists():
        shutil.rmtree(out)  # a refused run must not leave an earlier run's files to be checked
    rc, text, sec = run_cli(["design", str(mesh), "--pattern", pattern, "--lines", str(lines), "--out", str(out),
                             "--no-preview"], timeout)
    rec: dict[str, Any] = {"mesh": mesh.stem, "pattern": Path(pattern).stem, "lines": lines, "rc": rc,
                           "seconds": round(sec, 2), "text": text[-2000:]}
    return judge(rec, out, mesh, text)



def moebius(nu: int = 40, nv: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """A Möbius strip (non-orientable, one boundary loop): ``nu`` quads around, ``nv`` across, two triangles each
    (the last column of quads joins the first one turned over)."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, nu, endpoint=False), np.linspace(-0.3, 0.3, nv + 1), indexing="ij")
    V = np.column_stack([((1 + v * np.cos(u / 2)) * np.cos(u)).ravel(), ((1 + v * np.cos(u / 2)) * np.sin(u)).ravel(),
                         (v * np.sin(u / 2)).ravel()])
    ids = np.arange(nu * (nv + 1)).reshape(nu, nv + 1)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a, b = ids[i, j], ids[i, j + 1]
    last = i + 1 == nu  # the seam: the next column is the first one, upside down
    c = np.where(last, ids[0, nv - j], ids[np.minimum(i + 1, nu - 1), j])
    d = np.where(last, ids[0, nv - j - 1], ids[np.minimum(i + 1, nu - 1), j + 1])
    F = np.stack([np.stack([a, c, d], -1), np.stack([a, d, b], -1)], axis=2).reshape(-1, 3)
    return V, F

def hostile_cases(where: Path) -> list[tuple[str, list[str]]]:
    """(name, CLI arguments) of hostile inputs; each must be refused with one line and no traceback."""
    where.mkdir(parents=True, exist_ok=True)
    good = where / "good.obj"
    P = np.array([[x, y] for x in np.linspace(-1, 1, 9) for y in np.linspace(-1, 1, 9)])
    V, F = np.column_stack([P, 0.2 * (P[:, 0] ** 2 - P[:, 1] ** 2)]), Delaunay(P).simplices
    write_obj(good, V, F)
    (where / "empty.obj").write_text("")
    (where / "garbage.obj").write_bytes(np.random.default_rng(1).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    (where / "garbage.stl").write_bytes(np.random.default_rng(2).integers(0, 256, 3000, dtype=np.uint8).tobytes())
    (where / "text.stl").write_text("solid x\nthis is not an stl\nendsolid\n")
    (where / "only_vertices.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    (where / "bad_index.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    (where / "words.obj").write_text("v a b c\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    Vn = V.copy()
    Vn[10] = np.nan
    write_obj(where / "nan.obj", Vn, F)
    Vi = V.copy()
    Vi[3] = np.inf
    write_obj(where / "inf.obj", Vi, F)
    write_obj(where / "zero_area.obj", np.column_stack([P[:, 0], np.zeros(len(P)), np.zeros(len(P))]), F)
    Fd = np.concatenate([F, [[0, 0, 1], [5, 5, 5]]])
    write_obj(where / "degenerate_faces.obj", V, Fd)
    fan = np.concatenate([V, [[0, 0, 1], [0, 0, -1], [0, 0.5, 1]]])
    e0, e1 = F[0, 0], F[0, 1]
    n = len(V)
    write_obj(where / "nonmanifold.obj", fan, np.concatenate([F, [[e0, e1, n], [e0, e1, n + 1], [e1, e0, n + 2]]]))
    write_obj(where / "flat.obj", np.column_stack([P, np.zeros(len(P))]), F)
    # a closed octahedron-based sphere
    t = np.linspace(0, np.pi, 12)[1:-1]
    p = np.linspace(0, 2 * np.pi, 20, endpoint=False)
    T, Pp = np.meshgrid(t, p, indexing="ij")
    S = np.column_stack([np.sin(T).ravel() * np.cos(Pp).ravel(), np.sin(T).ravel() * np.sin(Pp).ravel(),
                         np.cos(T).ravel()])
    S = np.concatenate([S, [[0, 0, 1], [0, 0, -1]]])
    idx = np.arange(len(t) * len(p)).reshape(len(t), len(p))
    fs = []
    for i in range(len(t) - 1):
        for j in range(len(p)):
            a, b, c, d = idx[i, j], idx[i, (j + 1) % len(p)], idx[i + 1, (j + 1) % len(p)], idx[i + 1, j]
            fs += [[a, d, c], [a, c, b]]
    for j in range(len(p)):
        fs += [[len(S) - 2, idx[0, j], idx[0, (j + 1) % len(p)]],
               [len(S) - 1, idx[-1, (j + 1) % len(p)], idx[-1, j]]]
    write_obj(where / "sphere.obj", S, np.asarray(fs))
    (where / "bad.json").write_text("{\"format\": \"smocknb-unit-pattern\", \"lines\": [[[0, 0], [1, ")
    (where / "wrong_schema.json").write_text(json.dumps({"format": "smocknb-unit-pattern", "version": 1,
                                                         "name": "x", "grid": [2, 2], "lines": "abc"}))
    (where / "out_of_grid.json").write_text(json.dumps({"format": "smocknb-unit-pattern", "version": 1, "name": "y",
                                                        "grid": [2, 2], "symmetry": 2,
                                                        "lines": [[[0, 0], [7, 9]]]}))
    (where / "no_lines.json").write_text(json.dumps({"format": "smocknb-unit-pattern", "version": 1, "name": "z",
                                                     "grid": [2, 2], "symmetry": 2, "lines": []}))
    (where / "bad.usp").write_text("gridX four\ngridY 2\nsl 0 1 2\n")
    (where / "bad_index.usp").write_text("gridX 2\ngridY 2\nsl 0 1 99\n")
    (where / "empty.usp").write_text("")
    (where / "list.json").write_text("[1, 2, 3]")
    write_obj(where / "moebius.obj", *moebius())  # non-orientable, one boundary loop
    write_obj(where / "two_parts.obj", np.concatenate([V, V + [5.0, 0, 0]]), np.concatenate([F, F + len(V)]))
    write_obj(where / "tiny.obj", V * 1e-12, F)
    write_obj(where / "huge.obj", V * 1e12, F)
    write_obj(where / "far_away.obj", V + 1e9, F)
    Vo = V.copy()
    Vo[40, 2] = 1e6  # one spike vertex
    write_obj(where / "spike.obj", Vo, F)
    quads = "".join(f"v {x} {y} {0.1 * x * y}\n" for x in range(6) for y in range(6))
    quads += "".join(f"f {-36 + 6 * i + j} {-36 + 6 * (i + 1) + j} {-36 + 6 * (i + 1) + j + 1} {-36 + 6 * i + j + 1}\n"
                     for i in range(5) for j in range(5))
    (where / "quads_negative.obj").write_text(quads)
    (where / "garbage.ply").write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 99\n"
                                        + bytes(range(256)) * 4)
    (where / "wrong_counts.off").write_text("OFF\n100 50 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    g = str(good)
    cases: list[tuple[str, list[str]]] = [
        ("missing file", [str(where / "nope.obj")]),
        ("directory as mesh", [str(where)]),
        ("unknown extension", [str(where / "bad.json")]),
        ("unknown builtin", ["builtin:nosuch"]),
    ]
    for f in ("empty.obj", "garbage.obj", "garbage.stl", "text.stl", "only_vertices.obj", "bad_index.obj",
              "words.obj", "nan.obj", "inf.obj", "zero_area.obj", "degenerate_faces.obj", "nonmanifold.obj",
              "sphere.obj", "moebius.obj", "two_parts.obj", "tiny.obj", "huge.obj", "far_away.obj", "spike.obj",
              "quads_negative.obj", "garbage.ply", "wrong_counts.off"):
        cases.append((f, [str(where / f)]))
    for lines in ("0", "-5", "1e9", "1000000000", "100000", "abc", "nan", "2.5", "1e3"):
        cases.append((f"--lines {lines}", [g, "--lines", lines]))
    for size in ("0", "-10", "nan", "inf", "abc"):
        cases.append((f"--size {size}", [g, "--size", size]))
    for pat in ("nosuch", "ARROW ", str(where / "bad.json"), str(where / "wrong_schema.json"),
                str(where / "out_of_grid.json"), str(where / "no_lines.json"), str(where / "bad.usp"),
                str(where / "bad_index.usp"), str(where / "empty.usp"), str(where / "list.json"),
                str(where / "nope.json"), str(good)):
        cases.append((f"--pattern {Path(pat).name}", [g, "--pattern", pat]))
    for extra in (["--eta", "2"], ["--eta", "nan"], ["--rotation", "nan"], ["--max-faces", "0"],
                  ["--max-outer", "-1"], ["--subdivisions", "-1"], ["--subdivisions", "99"]):
        cases.append((" ".join(extra), [g, *extra]))
    cases.append(("--out is a file", [g, "--out", str(good)]))
    return cases


def hostile(work: Path, timeout: float, only: str = "") -> list[dict[str, Any]]:
    recs = []
    where = work / "hostile"
    for name, args in hostile_cases(where):
        if only and only not in name:
            continue
        out = work / "runs" / ("hostile_" + "".join(ch if ch.isalnum() else "_" for ch in name))
        if "--out" not in args:
            args = [*args, "--out", str(out), "--force"]
        rc, text, sec = run_cli(["design", *args, "--no-preview"], timeout)
        rec: dict[str, Any] = {"mesh": "hostile", "pattern": name, "lines": 0, "rc": rc, "seconds": round(sec, 2)}
        if rc == 0:
            rec["status"] = "accepted"  # not necessarily wrong (e.g. --lines 2.5): check the output
            try:
                chk = ic.check_folder(out, None)
                rec["message"] = ("check ok" if chk["ok"] else "check: " + "; ".join(chk["problems"]))
                if not chk["ok"]:
                    rec["status"] = "FAIL"
            except Exception as exc:
                rec["status"], rec["message"] = "FAIL", f"exit 0 but no readable pattern.json: {exc!r}"
            rec["message"] += " | " + text.splitlines()[-1][:200] if text else ""
        else:
            rec["status"], rec["message"] = classify_failure(rc, text)
        recs.append(rec)
        print(f"{rec['status']:8s} {name:32s} rc={rc:<4d} {rec['message']}", flush=True)
    return recs


def recheck(work: Path) -> int:
    """Check the output folders of the runs in ``work/runs.jsonl`` that exited 0 again (the last record of
    each mesh, pattern and line count), print them and the counts, rewrite ``recheck.jsonl``."""
    last: dict[tuple[str, str, int], dict[str, Any]] = {}
    jl = work / "runs.jsonl"
    for ln in (jl.read_text().splitlines() if jl.exists() else []):
        r = json.loads(ln)
        last[(r["mesh"], r["pattern"], r["lines"])] = r
    for d in sorted((work / "runs").glob("*__*__*")):  # folders of a sweep that was stopped before its record
        m, p, n = d.name.rsplit("__", 2)
        if (m, p, int(n)) not in last and (d / "report.json").exists():
            conv = json.loads((d / "report.json").read_text()).get("converged")
            last[(m, p, int(n))] = {"mesh": m, "pattern": p, "lines": int(n), "rc": 0 if conv else 3, "seconds": 0.0,
                                    "text": "smocknb: error: exit status inferred from the folder (not converged)"}
    counts: dict[str, int] = {}
    with (work / "recheck.jsonl").open("w") as f:
        for (m, p, n), r in last.items():
            if m != "hostile":
                mesh = next(iter((work / "meshes").glob(f"{m}.*")), REAL / f"{m}.obj")
                r = judge(r, work / "runs" / f"{m}__{p}__{n}", mesh, r.get("text", r.get("message", "")))
            counts[r["status"]] = counts.get(r["status"], 0) + 1
            c = r.get("check", {})
            fig = (f"E {c['E_shape']:.1e} cov {c.get('coverage') or 0:.2f} ovl {c['overlap_frac']:.1e} "
                   f"x {c['line_crossings']}/{c['line_edge_crossings']}" if "E_shape" in c else "")
            print(f"{r['status']:8s} {m:18s} {p:15s} {n:5d} {r['seconds']:6.1f}s {fig} {r['message']}", flush=True)
            f.write(json.dumps(r, default=float) + "\n")
    print("runs:", len(last), " ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 1 if counts.get("FAIL", 0) else 0


CLOSING = ("arrow", "box", "braid", "brick", "diamond", "double_heart", "heart", "leaf", "leaf_reverse",
           "twisted_square")  # the built-in translational patterns that close and have no wrapping pleat
HAND = ("my_chevron.json", "arrow_hand.usp", "stacked_arrow.json", "herringbone.json")
SYNTHETIC = ("uneven", "noisy_cap", "wavy", "strip", "deep_cap", "holes")

PRESETS: dict[str, list[tuple[tuple[str, ...], tuple[str, ...], tuple[int, ...]]]] = {
    # (meshes, patterns, lines)
    "quick": [
        (("uneven", "noisy_cap", "wavy", "holes", "strip", "deep_cap", "uneven_mm", "uneven_km", "dirty",
          "wavy_stl", *REAL_MESHES), ("arrow", "box"), (300,)),
        (("uneven", "hemisphere_cap"), tuple(p for p in TRANSLATIONAL if p not in ("arrow", "box"))
         + HAND, (300,)),
    ],
    "closing": [  # every closing pattern on the synthetic surfaces at 300 and 1,000 lines, a few at 100 / 3,000
        (SYNTHETIC[1:], CLOSING + HAND[1:], (300,)),
        (SYNTHETIC, CLOSING, (1000,)),
    ],
    "ends": [
        (("uneven", "strip", "hyperboloid_disk"), CLOSING, (100,)),
        (("uneven", "hyperboloid_disk"), ("arrow", "box", "twisted_square"), (3000,)),
    ],
    "full": [
        (("uneven", "noisy_cap", "wavy", "strip", "deep_cap", "dirty", *REAL_MESHES),
         TRANSLATIONAL + HAND, (100, 300, 1000)),
        (("holes", "uneven_mm", "uneven_km", "wavy_stl"), ("arrow", "box", "leaf"), (100, 300, 1000)),
        (("uneven", "hyperboloid_disk"), ("arrow", "box", "twisted_square"), (3000,)),
    ],
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", default="/tmp/unseen_sweep", help="folder for the surfaces and the outputs")
    ap.add_argument("--preset", choices=sorted(PRESETS), default=None)
    ap.add_argument("--meshes", default="", help="comma-separated surface names (see build_surfaces)")
    ap.add_argument("--patterns", default="", help="comma-separated pattern names or files in --work/meshes")
    ap.add_argument("--lines", default="300", help="comma-separated line counts")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per run")
    ap.add_argument("--hostile", action="store_true", help="run the hostile inputs instead")
    ap.add_argument("--only", default="", help="--hostile: only the cases whose name contains this")
    ap.add_argument("--recheck", action="store_true",
                    help="check the folders of earlier runs (runs.jsonl in --work) again, without running the tool")
    a = ap.parse_args(argv)
    work = Path(a.work)
    work.mkdir(parents=True, exist_ok=True)
    recs: list[dict[str, Any]] = []
    if a.recheck:
        return recheck(work)
    if a.hostile:
        recs = hostile(work, a.timeout, a.only)
    else:
        surf = build_surfaces(work / "meshes")
        plan = PRESETS[a.preset] if a.preset else [
            (tuple(a.meshes.split(",")) if a.meshes else tuple(surf), tuple(a.patterns.split(",")) if a.patterns
             else TRANSLATIONAL, tuple(int(x) for x in a.lines.split(",")))]
        for meshes, patterns, counts in plan:
            for n in counts:
                for m in meshes:
                    if m not in surf:
                        continue
                    for p in patterns:
                        spec = str(work / "meshes" / p) if p.endswith((".json", ".usp")) else p
                        rec = design_run(surf[m], spec, n, work, a.timeout)
                        recs.append(rec)
                        with (work / "runs.jsonl").open("a") as f:  # as it goes: a stopped sweep keeps its runs
                            f.write(json.dumps(rec, default=float) + "\n")
                        c = rec.get("check", {})
                        fig = (f"E {c['E_shape']:.1e} cov {c['coverage'] or 0:.2f} ovl {c['overlap_frac']:.1e} "
                               f"x {c['line_crossings']}/{c['line_edge_crossings']}" if c else "")
                        print(f"{rec['status']:8s} {m:18s} {rec['pattern']:15s} {n:5d} {rec['seconds']:6.1f}s "
                              f"{fig} {rec['message']}", flush=True)
    if a.hostile:
        with (work / "runs.jsonl").open("a") as f:
            for r in recs:
                f.write(json.dumps(r, default=float) + "\n")
    counts: dict[str, int] = {}
    for r in recs:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    print("runs:", len(recs), " ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    return 1 if counts.get("FAIL", 0) else 0


if __name__ == "__main__":
    sys.exit(main())

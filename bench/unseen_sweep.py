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
say converged=false and the check agrees; *bare* when it converged but exits 3 with one error line because it
covers under half the surface, its report says usable=false and the check measures the coverage under 0.55
(``--follow-remedy`` then runs it again with the ``--lines`` it names, as it does a surface refused because
no complete cell fits on it); *refused* when it exits != 0 with a one-line message and no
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
    .venv/bin/python bench/unseen_sweep.py --preset narrow --follow-remedy   # strips, an ellipse, rims: 100 lines
    .venv/bin/python bench/unseen_sweep.py --meshes uneven,strip --patterns box,leaf --lines 300,1000
    .venv/bin/python bench/unseen_sweep.py --hostile
    .venv/bin/python bench/unseen_sweep.py --review                    # the second outside review's inputs
    .venv/bin/python bench/unseen_sweep.py --recheck                   # check the last outputs again

It prints one line per run and a table of counts, writes ``runs.jsonl`` in ``--work`` and exits 1 if any
run failed.
"""

from __future__ import annotations

import argparse
import json
import os
import re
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


def long_strip(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A 100:1 strip (100 x 1), gently rising along its length: an extreme aspect ratio."""
    nx, ny = 400, 4
    u, v = np.meshgrid(np.linspace(0, 100, nx + 1), np.linspace(-0.5, 0.5, ny + 1), indexing="ij")
    u = u + rng.uniform(-0.05, 0.05, u.shape) * (0 < u) * (u < 100)
    V = np.column_stack([u.ravel(), v.ravel(), 0.002 * u.ravel() ** 1.5])
    idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return V, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def ellipse(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A long narrow ellipse (8:1) of random points, bent into a shallow arch: a narrow shape with a round rim."""
    P = _disk_points(rng, 1500, 160, _round)
    P, F = _triangulate(P, lambda c: np.linalg.norm(c, axis=1) < 1.0)
    x, y = 4.0 * P[:, 0], 0.5 * P[:, 1]
    return np.column_stack([x, y, 0.15 * (16 - x * x) / 4]), F


def tube(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """An open cylinder (radius 1, height 2; two boundary loops), jittered along its axis."""
    nu, nv = 48, 16
    t, h = np.meshgrid(np.linspace(0, 2 * np.pi, nu, endpoint=False), np.linspace(0, 2, nv + 1), indexing="ij")
    h = h + rng.uniform(-0.02, 0.02, h.shape) * (0 < h) * (h < 2)
    V = np.column_stack([np.cos(t).ravel(), np.sin(t).ravel(), h.ravel()])
    idx = np.arange(nu * (nv + 1)).reshape(nu, nv + 1)
    nxt = np.roll(idx, -1, axis=0)
    a, b, c, d = idx[:, :-1].ravel(), nxt[:, :-1].ravel(), nxt[:, 1:].ravel(), idx[:, 1:].ravel()
    return V, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def coarse(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A very coarse cap: 30 faces (a hexagon's rings), lifted to a dome."""
    r = np.concatenate([[0.0], np.full(6, 0.5), np.full(12, 1.0)])
    th = np.concatenate([[0.0], np.linspace(0, 2 * np.pi, 6, endpoint=False),
                         np.linspace(0, 2 * np.pi, 12, endpoint=False) + 0.01])
    P = np.column_stack([r * np.cos(th), r * np.sin(th)])
    F = Delaunay(P).simplices
    return np.column_stack([P, 0.3 * (1 - (P ** 2).sum(axis=1))]), F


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
                     ("strip", strip), ("deep_cap", deep_cap), ("long_strip", long_strip), ("ellipse", ellipse),
                     ("tube", tube), ("coarse", coarse)):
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
    if "Traceback" in text or len(err) != 1 or other or err[0].startswith("smocknb: internal error"):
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
    report = _report(out)
    if report.get("converged") and report.get("unusable_reason") == "low coverage":  # exit 3: most of it bare
        rec["remedy_lines"] = report.get("remedy_lines")
        honest = (chk.get("coverage") or 0.0) < ic.MIN_COVERAGE + 0.05 and report.get("usable") is False
        rec["status"] = "bare" if status == "refused" and honest else "FAIL"
        rec["message"] = msg + ("" if honest else f" | check: coverage {chk.get('coverage')}")
        return rec
    honest = chk.get("claimed_converged") is False and chk.get("verdict_converged") is False
    rec["status"] = "unconverged" if status == "refused" and honest else "FAIL"
    rec["message"] = msg + ("" if honest else " | check: " + "; ".join(chk["problems"]))
    return rec


def _report(out: Path) -> dict[str, Any]:
    try:
        return dict(json.loads((out / "report.json").read_text()))
    except (OSError, ValueError):
        return {}


def design_run(mesh: Path, pattern: str, lines: int, work: Path, timeout: float,
               extra: tuple[str, ...] = ()) -> dict[str, Any]:
    out = work / "runs" / f"{mesh.stem}__{Path(pattern).stem}__{lines}"
    if out.exists():
        shutil.rmtree(out)  # a refused run must not leave an earlier run's files to be checked
    rc, text, sec = run_cli(["design", str(mesh), "--pattern", pattern, "--lines", str(lines), "--out", str(out),
                             "--no-preview", *extra], timeout)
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


def _grid(nx: int, ny: int, w: float = 2.0, h: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """A (nx x ny)-quad grid of w x h, two triangles a quad, lifted to a gentle saddle."""
    x, y = np.meshgrid(np.linspace(-w / 2, w / 2, nx + 1), np.linspace(-h / 2, h / 2, ny + 1), indexing="ij")
    V = np.column_stack([x.ravel(), y.ravel(), 0.15 * (x.ravel() ** 2 - y.ravel() ** 2)])
    idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    return V, np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def handle_disk() -> tuple[np.ndarray, np.ndarray]:
    """A torus with a few faces cut away: genus 1 with one boundary loop (a disk with a handle)."""
    nu, nv = 40, 16
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, nu, endpoint=False), np.linspace(0, 2 * np.pi, nv, endpoint=False),
                       indexing="ij")
    V = np.column_stack([((2 + 0.7 * np.cos(v)) * np.cos(u)).ravel(), ((2 + 0.7 * np.cos(v)) * np.sin(u)).ravel(),
                         (0.7 * np.sin(v)).ravel()])
    idx = np.arange(nu * nv).reshape(nu, nv)
    a, b = idx, np.roll(idx, -1, axis=0)
    c, d = np.roll(b, -1, axis=1), np.roll(a, -1, axis=1)
    F = np.stack([np.stack([a, b, c], -1), np.stack([a, c, d], -1)], axis=2).reshape(-1, 3)
    return V, F[6:]  # three quads gone: one hole


def write_ply_big_endian(path: Path, V: np.ndarray, F: np.ndarray) -> None:
    head = (f"ply\nformat binary_big_endian 1.0\nelement vertex {len(V)}\nproperty double x\nproperty double y\n"
            f"property double z\nelement face {len(F)}\nproperty list uchar int vertex_indices\nend_header\n")
    rec = np.zeros(len(F), dtype=np.dtype([("n", "u1"), ("i", ">i4", 3)]))
    rec["n"], rec["i"] = 3, F
    path.write_bytes(head.encode() + V.astype(">f8").tobytes() + rec.tobytes())


def write_ascii_stl_soup(path: Path, V: np.ndarray, F: np.ndarray) -> None:
    """An ASCII STL: every triangle with its own three corners (nothing welded), as CAD exports do."""
    tri = V[F]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    body = "".join(f"facet normal {a[0]:e} {a[1]:e} {a[2]:e}\nouter loop\n"
                   + "".join(f"vertex {p[0]:.9e} {p[1]:.9e} {p[2]:.9e}\n" for p in t) + "endloop\nendfacet\n"
                   for a, t in zip(n, tri, strict=True))
    path.write_text(f"solid soup\n{body}endsolid soup\n")


def review_cases(where: Path) -> list[tuple[str, list[str], str]]:
    """(name, CLI arguments, expected: 'ok' or 'refused') of the second outside review's inputs: topology
    (a disk with a handle, a tube), dirty files (STL triangle soup, slivers, isolated vertices, several
    components), extreme shapes and sizes (100:1, 30 faces, 200k faces, 1e6 offset, metres), file dialects
    (OBJ quads / n-gons / texture coordinates / negative indices, big-endian PLY), --rotation on a square,
    and user pattern files (malformed, huge, a one-point line, a line repeating a point)."""
    where.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(11)
    V, F = _grid(16, 16)
    write_obj(where / "square.obj", V, F)
    write_obj(where / "handle.obj", *handle_disk())
    write_ascii_stl_soup(where / "soup.stl", V, F)
    Vs = V.copy()
    inner = np.flatnonzero((np.abs(V[:, 0]) < 0.9) & (np.abs(V[:, 1]) < 0.9))[::7]
    Vs[inner, 0] += 0.0625 * 0.999  # nearly onto the next grid line: slivers of 1/1000 of a cell
    write_obj(where / "slivers.obj", Vs, F)
    Fz = np.concatenate([F, [[0, 1, 2], [5, 5, 6]]])  # a collinear face and one repeating a corner
    Vi = np.concatenate([V, rng.uniform(-3, 3, (25, 3))])  # 25 isolated vertices
    write_obj(where / "zero_area_isolated.obj", Vi, Fz)
    Vc, Fc = _grid(4, 4, 0.4, 0.4)
    write_obj(where / "components.obj", np.concatenate([V, Vc + [3.0, 0, 0], Vc + [0, 3.0, 0]]),
              np.concatenate([F, Fc + len(V), Fc + len(V) + len(Vc)]))
    write_obj(where / "strip_100_1.obj", *_grid(400, 4, 100.0, 1.0))
    write_obj(where / "coarse_30.obj", *coarse(rng))
    write_obj(where / "fine_250k.obj", *_grid(354, 354))
    write_obj(where / "offset_1e6.obj", V + 1e6, F)
    write_obj(where / "square_mm.obj", V * 1000.0, F)
    write_ply_big_endian(where / "square_be.ply", V, F)
    n = 17
    quads = "".join(f"v {x:.6f} {y:.6f} {0.15 * (x * x - y * y):.6f}\nvt {x:.3f} {y:.3f}\nvn 0 0 1\n"
                    for x in np.linspace(-1, 1, n) for y in np.linspace(-1, 1, n))
    quads += "".join(f"f {-(n * n) + n * i + j}/{1 + n * i + j} {-(n * n) + n * (i + 1) + j}/{1 + n * (i + 1) + j} "
                     f"{-(n * n) + n * (i + 1) + j + 1}/{1 + n * (i + 1) + j + 1}/1 {-(n * n) + n * i + j + 1}//1\n"
                     for i in range(n - 1) for j in range(n - 1))
    (where / "quads_uv_negative.obj").write_text(quads)
    t = np.linspace(0, 2 * np.pi, 13)[:-1]
    ring = "".join(f"v {np.cos(a):.6f} {np.sin(a):.6f} 0.1\n" for a in t) + "v 0 0 0.3\n"
    ring += "f " + " ".join(str(k + 1) for k in range(12)) + "\n"  # one 12-gon (fan-triangulated)
    (where / "ngon.obj").write_text(ring)
    pat = {"format": "smocknb-unit-pattern", "version": 1, "grid": [4, 2], "symmetry": 2, "family": "translational"}
    (where / "one_point_line.json").write_text(json.dumps({**pat, "name": "one_point",
                                                           "lines": [[[0, 1], [1, 0], [2, 1]], [[3, 1]]]}))
    (where / "repeated_point.json").write_text(json.dumps({**pat, "name": "repeat",
                                                           "lines": [[[0, 1], [1, 0], [1, 0], [2, 1]]]}))
    (where / "huge.json").write_text(json.dumps({**pat, "name": "huge", "grid": [400, 400], "lines": [
        [[x, y], [x + 1, y + 1]] for x in range(0, 400, 2) for y in range(0, 400, 2)]}))
    (where / "huge.usp").write_text("gridX 100000\ngridY 100000\nsl 0 100002\n")
    (where / "malformed.usp").write_text("gridX 4\ngridY 2\nsl 10 6 x\n")
    (where / "truncated.json").write_text(json.dumps({**pat, "name": "t", "lines": [[[0, 1], [1, 0]]]})[:-9])
    q = str(where / "square.obj")
    return [
        ("disk with a handle", [str(where / "handle.obj")], "ok"),  # a torus's seams, one hole
        ("STL triangle soup", [str(where / "soup.stl")], "ok"),
        ("sliver faces", [str(where / "slivers.obj")], "ok"),
        ("zero-area faces and isolated vertices", [str(where / "zero_area_isolated.obj")], "ok"),
        ("three components", [str(where / "components.obj")], "refused"),
        ("three components --largest-component", [str(where / "components.obj"), "--largest-component"], "ok"),
        ("100:1 strip at 300 lines", [str(where / "strip_100_1.obj"), "--lines", "300"], "refused"),
        ("100:1 strip at 2000 lines", [str(where / "strip_100_1.obj"), "--lines", "2000"], "ok"),
        ("30 faces", [str(where / "coarse_30.obj"), "--lines", "100"], "any"),
        ("250k faces", [str(where / "fine_250k.obj")], "refused"),
        ("250k faces --max-faces 300000", [str(where / "fine_250k.obj"), "--max-faces", "300000"], "ok"),
        ("offset by 1e6", [str(where / "offset_1e6.obj")], "ok"),
        ("millimetres --size 200", [str(where / "square_mm.obj"), "--size", "200"], "ok"),
        ("big-endian PLY", [str(where / "square_be.ply")], "ok"),
        ("OBJ quads, uv, normals, negative indices", [str(where / "quads_uv_negative.obj")], "ok"),
        ("OBJ one 12-gon", [str(where / "ngon.obj")], "ok"),  # fanned: 10 triangles, an unused centre
        ("--rotation 0", [q, "--rotation", "0"], "ok"),
        ("--rotation 45", [q, "--rotation", "45"], "ok"),
        ("--rotation 90", [q, "--rotation", "90"], "ok"),
        ("pattern with a one-point line", [q, "--pattern", str(where / "one_point_line.json")], "any"),
        ("pattern line repeating a point", [q, "--pattern", str(where / "repeated_point.json")], "refused"),
        ("huge pattern .json", [q, "--pattern", str(where / "huge.json")], "refused"),
        ("huge pattern .usp", [q, "--pattern", str(where / "huge.usp")], "refused"),
        ("malformed .usp", [q, "--pattern", str(where / "malformed.usp")], "refused"),
        ("truncated .json", [q, "--pattern", str(where / "truncated.json")], "refused"),
    ]


def review(work: Path, timeout: float, only: str = "") -> list[dict[str, Any]]:
    """Run :func:`review_cases` through the command line and the independent check: an 'ok' case must exit 0
    and pass the check, a 'refused' one must end in one error line (exit 2 or 3 with its files honest), an
    'any' case either; anything else is a FAIL."""
    recs = []
    where = work / "review"
    for name, args, expect in review_cases(where):
        if only and only not in name:
            continue
        out = work / "runs" / ("review_" + "".join(ch if ch.isalnum() else "_" for ch in name))
        if out.exists():
            shutil.rmtree(out)
        rc, text, sec = run_cli(["design", *args, "--out", str(out), "--no-preview"], timeout)
        rec: dict[str, Any] = {"mesh": "review", "pattern": name, "lines": 0, "rc": rc, "seconds": round(sec, 2),
                               "expected": expect, "text": text[-2000:]}
        mesh = Path(args[0])
        if rc in (0, 3):
            judge(rec, out, mesh, text)
        else:
            rec["status"], rec["message"] = classify_failure(rc, text)
        got = "ok" if rec["status"] == "ok" else ("refused" if rec["status"] in ("refused", "bare", "unconverged")
                                                  else "FAIL")
        if got == "FAIL" or (expect != "any" and got != expect):
            rec["status"] = "FAIL"
            rec["message"] = f"expected {expect}, got {got}: " + rec.get("message", "")
        recs.append(rec)
        c = rec.get("check", {})
        fig = (f"E {c['E_shape']:.1e} cov {c.get('coverage') or 0:.2f} ovl {c['overlap_frac']:.1e} "
               f"x {c['line_crossings']}/{c['line_edge_crossings']} " if c.get("E_shape") is not None else "")
        print(f"{rec['status']:8s} {name:42s} rc={rc:<4d} {sec:6.1f}s {fig}{rec.get('message', '')[:260]}", flush=True)
    turns = {r: work / "runs" / f"review___rotation_{r}" / "pattern.json" for r in (0, 45, 90)}
    if all(f.exists() for f in turns.values()):  # the tiling must turn by what was asked
        ph = {r: tiling_phase(json.loads(f.read_text())) for r, f in turns.items()}
        for r, k in ((45, 4), (90, 2)):  # a square lattice's edges repeat every 90 degrees, a rectangle's every 180
            period = 360 / k
            got = float(np.degrees(ph[r][k] - ph[0][k])) % period
            ok = min(abs(got - r % period), period - abs(got - r % period)) < 1.0
            recs.append({"mesh": "review", "pattern": f"tiling turned by --rotation {r}", "lines": 0, "rc": 0,
                         "status": "ok" if ok else "FAIL", "message": f"{got:.2f} deg (mod {period:g})"})
            print(f"{recs[-1]['status']:8s} {recs[-1]['pattern']:42s} measured {got:.2f} deg (mod {period:g}) from "
                  "the closed edges", flush=True)
    base = work / "runs" / "review___rotation_0" / "pattern.json"
    for name in ("millimetres --size 200", "offset by 1e6"):  # the same square: the same fabric, in mm
        f = work / "runs" / ("review_" + "".join(ch if ch.isalnum() else "_" for ch in name)) / "pattern.json"
        if base.exists() and f.exists():
            A, B = (np.asarray(json.loads(g.read_text())["fabric"]["vertices"]) for g in (base, f))
            dev = float(np.abs(A - B).max()) / float(np.ptp(A)) if A.shape == B.shape else float("inf")
            recs.append({"mesh": "review", "pattern": f"{name}: the square's fabric", "lines": 0, "rc": 0,
                         "status": "ok" if dev < 1e-6 else "FAIL", "message": f"largest difference {dev:.1e}"})
            print(f"{recs[-1]['status']:8s} {recs[-1]['pattern']:42s} largest difference {dev:.1e} of the fabric's "
                  "size", flush=True)
    return recs


def tiling_phase(data: dict[str, Any]) -> dict[int, float]:
    """{k: phase / k} of the closed underlay edges' directions in the xy plane, weighted by length, for k = 2
    and 4 (radians): how the tiling lies on a nearly flat surface, modulo 180 and 90 degrees."""
    C = np.asarray(data["closed"]["vertices"], dtype=np.float64)
    T = np.asarray(data["closed"]["faces"], dtype=np.int64)
    E = np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])
    d = C[E[:, 1], :2] - C[E[:, 0], :2]
    th, w = np.arctan2(d[:, 1], d[:, 0]), np.linalg.norm(d, axis=1)
    return {k: float(np.angle((w * np.exp(1j * k * th)).sum())) / k for k in (2, 4)}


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
    "narrow": [  # narrow shapes and rims at few lines: run with --follow-remedy
        (("strip", "long_strip", "ellipse", "holes", "wavy", "tube", "coarse"),
         ("arrow", "box", "leaf", "twisted_square"), (100,)),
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
    ap.add_argument("--follow-remedy", action="store_true",
                    help="run a design that exits 3 for low coverage again with the --lines it names")
    ap.add_argument("--review", action="store_true",
                    help="run the second outside review's inputs instead (topology, dirty files, extreme shapes, "
                         "file dialects, --rotation, user pattern files)")
    ap.add_argument("--only", default="", help="--hostile / --review: only the cases whose name contains this")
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
    elif a.review:
        recs = review(work, a.timeout, a.only)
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
                        todo = [n]
                        while todo:  # a design that leaves the surface bare is run again with its remedy
                            rec = design_run(surf[m], spec, todo.pop(), work, a.timeout)
                            recs.append(rec)
                            with (work / "runs.jsonl").open("a") as f:  # as it goes: a stopped sweep keeps its runs
                                f.write(json.dumps(rec, default=float) + "\n")
                            c = rec.get("check", {})
                            fig = (f"E {c['E_shape']:.1e} cov {c['coverage'] or 0:.2f} ovl {c['overlap_frac']:.1e} "
                                   f"x {c['line_crossings']}/{c['line_edge_crossings']}" if c else "")
                            print(f"{rec['status']:8s} {m:18s} {rec['pattern']:15s} {rec['lines']:5d} "
                                  f"{rec['seconds']:6.1f}s {fig} {rec['message']}", flush=True)
                            named = re.search(r"--lines (\d+)", rec.get("message", ""))
                            if rec["status"] == "refused" and named and "fits on the surface" in rec["message"]:
                                rec["remedy_lines"] = int(named.group(1))  # nothing fits: the count that does
                            if rec["status"] in ("bare", "refused") and a.follow_remedy and rec.get("remedy_lines"):
                                todo.append(int(rec["remedy_lines"]))
    if a.hostile or a.review:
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

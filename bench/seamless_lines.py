"""Seamless (RESCH) designs over a sweep of surfaces: the line count against ``--lines`` and the crossings of the
stitching lines as ``pattern.json`` writes them.

    OPENBLAS_NUM_THREADS=1 python bench/seamless_lines.py [WORK] [--cases icosphere torus ...] [--jobs 2]
                                                          [--against DIR] [--timeout 900]

Every case is one ``smocknb design MESH --pattern P --lines N --no-preview`` run (a child process; with
``--against DIR`` the same case runs on the checkout ``DIR`` as well, alternating, its figures in a second row).
The meshes are procedural (``tests/closed_surfaces.py``, ``bench/unseen_sweep.py``, ``bench/seamless.py``) and
written into ``WORK``; the decimated Stanford bunny is ``tests/data/bunny_1k.obj``; ``torus.stl`` and
``icosphere.obj`` of ``../shared/meshes`` join when that folder exists. Per run the table shows the exit
status, the lines asked and made (report.json's ``stitching_lines``), the file's ``converged``, the crossings
of the stitching lines counted by ``smocknb.validity.stitch_crossings`` on the file's fabric with the lines'
segments routed along their pleat faces, and by ``smocknb.seamless.crossings.straight_crossings`` with the
segments as written (straight between consecutive points; a RESCH-4 segment that is its pleat's straight
side read along the side, the written layout standing in for the rest layout; touches within 2 % of an end not
counted) (line–line / line–edge), the straight crossings ``bench/independent_check.py`` (numpy and
json only) counts, and the largest seam-pair length error; then the run's wall seconds (beside other jobs:
compare rows of one run only) and report.json's account of the line count
(``distortion.lattice_mesh.line_count``: asked, first, kept, rebuilds, why a rebuild was not kept).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "bench"))

import closed_surfaces as cs  # noqa: E402
import independent_check as ic  # noqa: E402


def _write_obj(path: Path, V: np.ndarray, F: np.ndarray) -> None:
    with path.open("w") as f:
        f.write("".join(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in V))
        f.write("".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in F))


def _uneven_sphere() -> tuple[np.ndarray, np.ndarray]:
    """The jittered cube sphere with its points pulled towards +x (``p + 0.8 e_x``, normalised): triangles about
    nine times smaller in area on one side than on the other."""
    V, F = cs.sphere(22, seed=3)
    V = V / np.linalg.norm(V, axis=1, keepdims=True)
    W = V + np.array([0.8, 0.0, 0.0])
    return W / np.linalg.norm(W, axis=1, keepdims=True), F


def _tube() -> tuple[np.ndarray, np.ndarray]:
    """An open cylinder (two boundary loops), radius 0.5, height 1.6, with a wavy radius and jittered points."""
    rng = np.random.default_rng(4)
    nu, nv = 56, 30
    u = (np.arange(nu) + rng.uniform(-0.25, 0.25, (nv + 1, nu))) * 2 * np.pi / nu
    z = np.repeat(np.linspace(0.0, 1.6, nv + 1)[:, None], nu, axis=1)
    z[1:-1] += rng.uniform(-0.2, 0.2, (nv - 1, nu)) * 1.6 / nv
    r = 0.5 * (1 + 0.1 * np.sin(3 * u) * np.sin(np.pi * z / 1.6))
    V = np.column_stack([(r * np.cos(u)).ravel(), (r * np.sin(u)).ravel(), z.ravel()])
    idx = np.arange((nv + 1) * nu).reshape(nv + 1, nu)
    a, b = idx[:-1], np.roll(idx[:-1], -1, axis=1)
    c, d = np.roll(idx[1:], -1, axis=1), idx[1:]
    flip = rng.random(a.shape) < 0.5
    F1 = np.where(flip[..., None], np.stack([a, b, c], -1), np.stack([a, b, d], -1)).reshape(-1, 3)
    F2 = np.where(flip[..., None], np.stack([a, c, d], -1), np.stack([b, c, d], -1)).reshape(-1, 3)
    return V, np.concatenate([F1, F2])


def build_meshes(work: Path) -> dict[str, Path]:
    """Write the sweep's surfaces into ``work``; returns name -> file."""
    import seamless as sb
    import unseen_sweep as us

    work.mkdir(parents=True, exist_ok=True)
    made = {
        "icosphere": lambda: cs.sphere(18, seed=1),
        "ellipsoid": lambda: (lambda V, F: (V * np.array([1.0, 0.7, 0.5]), F))(*cs.sphere(18, seed=2)),
        "uneven_sphere": _uneven_sphere,
        "noisy_sphere": lambda: sb.noisy_sphere(),
        "pancake": lambda: (lambda V, F: (V * np.array([1.0, 1.0, 0.3]), F))(*cs.sphere(18, seed=5)),
        "torus": lambda: cs.torus(48, 20, seed=2),
        "genus2": lambda: cs.genus2(),
        "heart": lambda: sb.heart(),
        "cloud": lambda: cs.blob(16, seed=4),
        "deep_shell": lambda: us.deep_cap(np.random.default_rng(7)),
        "tube": _tube,
    }
    out = {}
    for name, fn in made.items():
        p = work / f"{name}.obj"
        if not p.exists():
            V, F = fn()
            _write_obj(p, np.asarray(V, float), np.asarray(F, np.int64))
        out[name] = p
    out["bunny"] = ROOT / "tests" / "data" / "bunny_1k.obj"
    for name, file in (("torus_stl", "torus.stl"), ("icosphere_obj", "icosphere.obj")):
        if (SHARED / file).exists():  # the project's shared test meshes, when this checkout sits beside them
            out[name] = SHARED / file
    return out


# name, mesh, pattern, lines, extra CLI arguments
CASES = [
    ("icosphere", "icosphere", "resch_3", 300, []),
    ("icosphere4", "icosphere", "resch_4", 300, []),
    ("icosphere6", "icosphere", "resch_6", 300, []),
    ("ellipsoid", "ellipsoid", "resch_3", 400, []),
    ("uneven_sphere", "uneven_sphere", "resch_3", 600, []),
    ("uneven_sphere4", "uneven_sphere", "resch_4", 300, []),
    ("noisy_sphere", "noisy_sphere", "resch_3", 300, []),
    ("pancake", "pancake", "resch_4", 300, []),
    ("torus", "torus", "resch_3", 300, []),
    ("torus4", "torus", "resch_4", 300, []),
    ("genus2", "genus2", "resch_4", 400, []),
    ("heart", "heart", "resch_3", 300, []),
    ("cloud", "cloud", "resch_3", 250, []),
    ("bunny", "bunny", "resch_3", 300, []),
    ("bunny6", "bunny", "resch_6", 300, []),
    ("deep_shell", "deep_shell", "resch_3", 200, []),
    ("deep_shell4", "deep_shell", "resch_4", 200, []),
    ("deep_shell_1000", "deep_shell", "resch_3", 1000, []),
    ("tube", "tube", "resch_4", 300, []),
    ("sphere_sing", "icosphere", "resch_3", 300, ["--singularity", "1"]),
    ("disk_sing", "deep_shell", "resch_3", 300, ["--singularity", "-1"]),
    ("sphere_open", "icosphere", "resch_3", 300, ["--open", "top:fraction=0.1"]),
    ("torus_stl", "torus_stl", "resch_3", 300, []),
    ("torus_stl4", "torus_stl", "resch_4", 300, []),
    ("icosphere_obj_sing", "icosphere_obj", "resch_3", 300, ["--singularity", "1"]),
]


def straight_and_routed(out: Path) -> dict:
    """Crossings of the file's stitching lines (smocknb.validity), routed and straight, and the seam error."""
    from smocknb.seamless.crossings import straight_crossings
    from smocknb.validity import stitch_crossings

    d = json.loads((out / "pattern.json").read_text())
    fab = d["fabric"]
    Y = np.asarray(fab["vertices"], float)
    lines = [np.asarray(ln, np.int64) for ln in fab["stitching_lines"]]
    E = np.asarray(fab["underlay_edges"], np.int64).reshape(-1, 2)
    pleats = [np.asarray(f, np.int64) for f in fab.get("pleat_faces", [])]
    S = np.asarray(fab.get("seams", []), np.int64).reshape(-1, 2, 2)
    err = 0.0
    if len(S):
        a = np.linalg.norm(Y[S[:, 0, 1]] - Y[S[:, 0, 0]], axis=1)
        b = np.linalg.norm(Y[S[:, 1, 1]] - Y[S[:, 1, 0]], axis=1)
        err = float(np.max(np.abs(a - b) / np.maximum(np.maximum(a, b), 1e-300)))
    return {"converged": d.get("converged"), "lines": len(lines), "routed": stitch_crossings(Y, lines, E, pleats),
            # RESCH-4's sides read along them (the written layout standing in for the rest layout, which the file
            # does not hold); every other segment straight: a folded RESCH-3 hexagon brings its neighbour's corner
            # onto the chord, which the written layout would read as a side
            "straight": straight_crossings(Y, lines, E, pleats, Y if d.get("symmetry") == 4 else None),
            "seam_error": err}


def run_case(case: tuple, meshes: dict[str, Path], work: Path, root: Path, tag: str, timeout: float) -> dict:
    name, mesh, pat, lines, extra = case
    out = work / "runs" / f"{name}__{tag}"
    if out.exists():
        import shutil

        shutil.rmtree(out)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH=str(root))
    t0 = time.perf_counter()
    try:
        p = subprocess.run([sys.executable, "-m", "smocknb", "design", str(meshes[mesh]), "--pattern", pat, "--lines",
                            str(lines), "--out", str(out), "--no-preview", *extra], capture_output=True, text=True,
                           env=env, timeout=timeout, cwd=str(root))  # -m puts the working folder first
        rc, text = p.returncode, (p.stderr + p.stdout).strip()
    except subprocess.TimeoutExpired:
        rc, text = -999, "timeout"
    rec: dict = {"case": name, "tag": tag, "pattern": pat, "asked": lines, "extra": " ".join(extra), "rc": rc,
                 "s": time.perf_counter() - t0, "text": text.splitlines()[-1][:200] if text else ""}
    if (out / "pattern.json").exists() and rc in (0, 3):
        rec.update(straight_and_routed(out))
        try:
            chk = ic.check_folder(out, meshes[mesh])
            rec["ic"] = (chk.get("line_crossings"), chk.get("line_edge_crossings"))
        except Exception as exc:  # a folder the checker cannot read is a finding of its own
            rec["ic"] = f"checker: {exc!r}"
        rep = out / "report.json"
        if rep.exists():
            r = json.loads(rep.read_text())
            rec["lines"] = r.get("stitching_lines", rec["lines"])
            note = r.get("distortion", {}).get("lattice_mesh", {}).get("line_count", {})
            rec["lines_note"] = ", ".join(f"{k} {v}" for k, v in note.items() if k != "tolerance")
    return rec


def row(r: dict) -> str:
    if "lines" not in r:
        return (f"| {r['case']} | {r['tag']} | {r['pattern']} {r['extra']} | {r['asked']} | – | {r['rc']} | – | – | – "
                f"| – | – | {r['s']:.0f} | {r['text']} |")
    rl, rs = r["routed"], r["straight"]
    return (f"| {r['case']} | {r['tag']} | {r['pattern']} {r['extra']} | {r['asked']} | {r['lines']} | {r['rc']} | "
            f"{r['converged']} | {rl[0]} / {rl[1]} | {rs[0]} / {rs[1]} | {r['ic'][0]} / {r['ic'][1]} | "
            f"{r['seam_error']:.2%} | {r['s']:.0f} | {r.get('lines_note', '')} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("work", type=Path, nargs="?", default=None, help="folder for meshes and runs (default: a new "
                    "temporary one)")
    ap.add_argument("--cases", nargs="+", default=None, help="case names (default: all)")
    ap.add_argument("--against", type=Path, default=None, help="another checkout, run alternating with this one")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=900.0)
    a = ap.parse_args(argv)
    names = [c[0] for c in CASES]
    bad = [c for c in a.cases or [] if c not in names]
    if bad:
        ap.error(f"--cases {' '.join(bad)}: unknown (known: {' '.join(names)})")
    if a.work is None:
        import tempfile

        a.work = Path(tempfile.mkdtemp(prefix="seamless_lines_"))
    meshes = build_meshes(a.work)
    cases = [c for c in CASES if (a.cases is None or c[0] in a.cases) and c[1] in meshes]
    roots = [(ROOT, "this")] + ([(a.against.resolve(), "against")] if a.against else [])
    jobs = [(c, root, tag) for c in cases for root, tag in roots]
    print("| case | checkout | pattern | lines asked | lines | exit | converged | routed crossings (line / edge) | "
          "straight crossings (line / edge) | independent_check (line / edge) | seam error | s | note |")
    print("|---" * 13 + "|", flush=True)
    with ThreadPoolExecutor(a.jobs) as ex:
        for r in ex.map(lambda j: run_case(j[0], meshes, a.work, j[1], j[2], a.timeout), jobs):
            print(row(r), flush=True)
            with (a.work / "runs.jsonl").open("a") as f:
                f.write(json.dumps(r, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

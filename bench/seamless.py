"""Per-stage timing of the seamless half: N-field, cut graph, integer-grid map, Y^c.

    python bench/seamless.py [--runs 3] [--points 2000] [--N 4 6] [--iterations 0 5]
    python bench/seamless.py --folds
    python bench/seamless.py --folds --surfaces bunny noisy blob heart [--N 3 4 6] [--lines 200 300 400]
    python bench/seamless.py --folds --converge --suggested --surfaces bunny noisy blob --N 3 4 6 --lines 200 300
    python bench/seamless.py --design [--iterations 0 5]

``--folds [--iterations 0 5]`` measures the recovery from rounding that folds the map
(:mod:`smocknb.geometry.foldrepair`; ``--iterations``: Alg. 1 rounds of the field): small irregular
tori (tests/closed_surfaces.py, 4 seeds × 2 resolutions) with their smoothest 3-field at 150–250
lattice points (the lattice unit of ``--lines`` of a RESCH-3 design), one row per case that folds after
the rounding alone, and how many of them moving singularities repairs.

``--folds --surfaces ...`` measures the same recovery on closed surfaces with many cones: the Stanford bunny
``bunny_1k.obj`` of ``../shared/meshes`` (when it exists), a noisy icosphere-like sphere (radial noise of 2 %
of the radius on the jittered cube sphere), the lumpy ``blob`` of tests/closed_surfaces.py and a heart (the
implicit heart surface sampled along rays), each with its smoothest N-field at the lattice unit of
``--lines`` of a RESCH-N design (``build_yc``'s unit). One row per case: the cones (count, + and −, the
closest pair of one sign in lattice units), the map as given (flipped triangles, the nearest cone to them
and the most negative Jacobian determinant over the mean one), what
:func:`smocknb.geometry.foldrepair.fold_free_map` did (± pairs cancelled, cones spread, the scales kept,
singularities moved, maps computed, flipped triangles left, CPU s) and the ``Y^c`` the design's field stage
then builds (``build_yc``: closed, or its refusal).

With ``--converge`` the same surfaces run whole RESCH-N designs up to ``optimize``: lines, cones, the
recovery's edit, E_shape, seam mismatch, convergence and the independent check of ``pattern.json``
(``validity.check_seamless_pattern``), or the refusal. With ``--suggested`` too, a refusal that names a line
count (a folded map or a lattice with holes: the count measured to work, :mod:`smocknb.seamless.foldlines`)
is followed by the whole design at that count.

``--iterations`` lists the numbers of Alg. 1 curl/unit-norm rounds of the N-field to compare (one row each):
the columns "curl" (:func:`smocknb.geometry.nrosy.curl`, the relative RMS jump of the integrated 1-forms
across edges) and the integration's distortion — the area-weighted mean of the singular-value ratio
σmax/σmin of the map's Jacobian (1 = conformal) and of the symmetric Dirichlet energy
(σ1² + σ2² + σ1⁻² + σ2⁻²)/4 (1 = isometric, lattice unit taken as its 3D length).

``--design`` runs RESCH-3 designs up to ``optimize`` with ``field__rounds`` set to every number of
``--iterations`` (a bumpy sphere at 411 lines and the built-in Pringle with one −1/3 singularity at 135
lines, the surfaces of ``bench/seamless_design.py``): the field's curl, ``Y^c``'s edge-length spread and
angle deviation, its flipped faces, the singularities the fold recovery moved, E_shape and the optimizer's
outer iterations.

Meshes: procedural ~10K-face sphere, torus and genus-2 surface (tests/closed_surfaces.py) and, when
``../shared/meshes`` exists, its closed meshes. The lattice unit is chosen for about ``--points`` lattice
points. Stage times are CPU seconds of this process (``time.process_time``: on a shared machine the wall
clock counts the other jobs' time too), the last time column the wall clock of the whole; medians over
``--runs`` runs; compare rows of one run, not across runs. Run with ``OPENBLAS_NUM_THREADS=1`` (then the
CPU time is the single-core time).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from closed_surfaces import genus2, sphere, torus  # noqa: E402

from smocknb.geometry.cutgraph import cut_graph  # noqa: E402
from smocknb.geometry.field import face_frames  # noqa: E402
from smocknb.geometry.latticemesh import lattice_mesh  # noqa: E402
from smocknb.geometry.nrosy import curl, nfield  # noqa: E402
from smocknb.geometry.seamless import seamless_map  # noqa: E402


def meshes():
    yield "sphere (procedural)", sphere(29, seed=1)
    yield "torus (procedural)", torus(100, 50, seed=1)
    yield "genus 2 (procedural)", genus2(6, smooth=12)
    shared = ROOT.parent / "shared" / "meshes"
    if shared.exists():
        from smocknb.mesh import load_mesh

        for name in ("icosphere.obj", "torus.stl", "bunny_1k.obj"):
            p = shared / name
            if p.exists():
                try:
                    m = load_mesh(str(p))
                except Exception as exc:
                    print(f"# skipped {name}: {exc}")
                    continue
                yield name, (m.V, m.F)


def distortion(V, sm) -> tuple[float, float]:
    """Area-weighted mean singular-value ratio and symmetric Dirichlet energy of the map (lattice units × h)."""
    Fc = sm.corner_vertex
    fr = face_frames(V[sm.cut_to_vertex], Fc)
    m = len(Fc)
    uv = sm.uv * sm.h
    gu, gv = fr.G @ uv[:, 0], fr.G @ uv[:, 1]
    J = np.stack([np.stack([gu[:m], gu[m:]], 1), np.stack([gv[:m], gv[m:]], 1)], 1)  # (m, 2, 2)
    s = np.linalg.svd(J, compute_uv=False)
    s = np.maximum(s, 1e-12)
    w = fr.area / fr.area.sum()
    ratio = float((w * s[:, 0] / s[:, 1]).sum())
    dirichlet = float((w * ((s**2).sum(1) + (s**-2.0).sum(1)) / 4).sum())
    return ratio, dirichlet


def run(V, F, N, points, iterations=0):
    area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1).sum()
    h = float(np.sqrt(area / points))
    w0 = time.perf_counter()
    t0 = time.process_time()
    nf = nfield(V, F, N, iterations=iterations)
    t1 = time.process_time()
    cg = cut_graph(nf)
    t2 = time.process_time()
    sm = seamless_map(nf, cg, h)
    t3 = time.process_time()
    lm = lattice_mesh(nf, cg, sm)
    t4 = time.process_time()
    w1 = time.perf_counter()
    rep = lm.report(V, F)
    return [t1 - t0, t2 - t1, t3 - t2, t4 - t3, t4 - t0, w1 - w0], nf, sm, rep


def folds(rounds: int = 0) -> None:
    from smocknb.geometry.foldrepair import repaired_map
    from smocknb.geometry.seamless import lattice_unit

    print("| torus (nu × nv, seed) | faces | lines | singularities | flipped after rounding | moves | "
          "maps computed | flipped after recovery | CPU s |")
    print("|---|---|---|---|---|---|---|---|---|")
    cases = folded = repaired = 0
    for seed in (0, 1, 2, 3):
        for nu, nv in ((48, 20), (40, 16)):
            V, F = torus(nu, nv, seed=seed)
            nf = nfield(V, F, 3, iterations=rounds)
            cg = cut_graph(nf)
            for lines in range(150, 260, 20):
                cases += 1
                t = time.process_time()
                r = repaired_map(nf, cg, lattice_unit(V, F, 3, lines))
                t = time.process_time() - t
                if r.flipped_before == 0:
                    continue
                folded += 1
                repaired += r.sm.flipped == 0
                print(f"| {nu} × {nv}, {seed} | {len(F)} | {lines} | {len(nf.singularities)} | {r.flipped_before} | "
                      f"{len(r.moves)} | {r.evaluations} | {r.sm.flipped} | {t:.2f} |", flush=True)
    print(f"\n{rounds} rounds of Alg. 1: {folded} of {cases} maps fold after rounding; moving singularities "
          f"repairs {repaired} of them.")


def noisy_sphere(n: int = 14, noise: float = 0.02, seed: int = 2):
    """The jittered cube sphere with radial noise: a scan-like closed surface with many cones."""
    V, F = sphere(n, seed=seed)
    rng = np.random.default_rng(seed)
    d = V / np.linalg.norm(V, axis=1, keepdims=True)
    return d * (1.0 + noise * rng.standard_normal(len(V)))[:, None], F


def heart(n: int = 16, seed: int = 0):
    """The implicit heart ``(x² + 9/4 y² + z² − 1)³ = x² z³ + 9/80 y² z³`` sampled along the rays of the
    jittered cube sphere (bisection per vertex)."""
    V, F = sphere(n, seed=seed, jitter=0.3)
    d = V / np.linalg.norm(V, axis=1, keepdims=True)

    def f(r):
        x, y, z = (r[:, None] * d).T
        return (x * x + 2.25 * y * y + z * z - 1) ** 3 - x * x * z**3 - 9 / 80 * y * y * z**3

    lo, hi = np.zeros(len(d)), np.full(len(d), 2.0)
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        inside = f(mid) < 0
        lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
    return d * (0.5 * (lo + hi))[:, None], F


def closed_surfaces(which: list[str]):
    for name in which:
        if name == "bunny":
            p = ROOT.parent / "shared" / "meshes" / "bunny_1k.obj"
            if not p.exists():
                print("# skipped bunny: ../shared/meshes/bunny_1k.obj not found")
                continue
            from smocknb.mesh import load_mesh

            m = load_mesh(str(p))
            yield "bunny_1k", m.V, m.F
        elif name == "noisy":
            yield "noisy sphere", *noisy_sphere()
        elif name == "blob":
            from closed_surfaces import blob

            yield "blob", *blob(16, seed=4)
        elif name == "heart":
            yield "heart", *heart()


def folds_real(which: list[str], Ns: list[int], lines_list: list[int]) -> None:
    from smocknb.errors import MeshError
    from smocknb.geometry.foldrepair import fold_free_map
    from smocknb.geometry.meshops import triangle_areas
    from smocknb.seamless.design import build_yc, lattice_spacing

    print("| surface | V/F | N | lines | cones (+/−) | closest same-sign pair (h) | flipped as given | "
          "nearest cone to a fold (h) | min det J / mean | cancelled | spread moves | scales | moved | maps | "
          "flipped after | CPU s | Y^c (build_yc) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, V, F in closed_surfaces(which):
        for N in Ns:
            nf = nfield(V, F, N)
            s = nf.singularities
            for lines in lines_list:
                h = lattice_spacing(V, F, N, max(lines // 2, 1) if N == 6 else lines)
                t = time.process_time()
                ff = fold_free_map(nf, h)
                t = time.process_time() - t
                sm0 = seamless_map(nf, cut_graph(nf), h)
                det = sm0.face_orientation() / np.maximum(triangle_areas(V[sm0.cut_to_vertex],
                                                                         sm0.corner_vertex), 1e-300)
                bad = det <= 0
                if bad.any():
                    c = V[sm0.cut_to_vertex[sm0.corner_vertex[bad]]].mean(axis=1)
                    near = np.linalg.norm(V[s[:, 0]][:, None] - c[None], axis=2).min() / h
                    where = f"{near:.2f}"
                else:
                    where = "–"
                e, r = ff.edit, ff.repair
                P = V[s[:, 0]]
                D = np.linalg.norm(P[:, None] - P[None], axis=2)
                D[np.sign(s[:, 1])[:, None] != np.sign(s[:, 1])[None, :]] = np.inf
                np.fill_diagonal(D, np.inf)
                try:
                    b = build_yc(V, F, N, lines)
                    yc = f"closed, {len(b.yc.V)} V / {len(b.yc.F)} F"
                except MeshError as exc:
                    yc = "refused: " + str(exc).split(";")[0].split(":")[0][:70]
                print(f"| {name} | {len(V)}/{len(F)} | {N} | {lines} | {len(s)} ({(s[:, 1] > 0).sum()}/"
                      f"{(s[:, 1] < 0).sum()}) | {D.min() / h:.2f} | {ff.flipped_first} | {where} | "
                      f"{det.min() / np.abs(det).mean():.2f} | {e.cancelled if e else 0} | {e.spread if e else 0} | "
                      f"{ff.scales or '–'} | {len(r.moves)} | {ff.maps} | {r.sm.flipped} | {t:.1f} | {yc} |",
                      flush=True)


def converge_real(which: list[str], Ns: list[int], lines_list: list[int], suggested: bool = False) -> None:
    """RESCH-N designs to ``optimize`` on the surfaces of :func:`closed_surfaces`, with the independent check
    of their ``pattern.json`` (``validity.check_seamless_pattern``); with ``suggested``, a refusal that names a
    line count is followed by the whole design at that count."""
    import re
    import warnings

    from smocknb import Pipeline
    from smocknb.export import mm_per_unit, pattern_dict
    from smocknb.mesh import Mesh
    from smocknb.validity import check_seamless_pattern

    print("| surface | pattern | lines asked | lines | cones | cones edited (cancelled pairs / spread moves) | "
          "moved | E_shape | seam mismatch | converged | check | CPU s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")

    def row(name: str, mesh: Mesh, N: int, lines: int, asked: str) -> int | None:
        """One design's row; the line count its refusal names (None: no refusal, or it names none)."""
        t = time.process_time()
        p = Pipeline(mesh=mesh, pattern=f"resch_{N}", field__lines=lines)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                p.run(until="optimize")
        except Exception as exc:  # a refusal is a row too
            print(f"| {name} | resch_{N} | {asked} | refused: {str(exc)[:300]} | | | | | | | | "
                  f"{time.process_time() - t:.1f} |", flush=True)
            m = re.search(r"raise --lines to (\d+)", str(exc))
            return int(m.group(1)) if m else None
        f, o = p.field, p.optimize
        c = f.cones
        target = p.target()
        chk = check_seamless_pattern(pattern_dict(p, mm_per_unit(target.V, 200.0)), target.V, target.F)
        print(f"| {name} | resch_{N} | {asked} | {p.cut.n_lines} | {len(f.singularities)} | "
              f"{f'{c.cancelled} / {c.spread}' if c else '–'} | {len(f.moved)} | {o.E_shape:.2e} | "
              f"{o.seam_mismatch:.2%} | {o.converged} | {'ok' if chk['ok'] else 'FAILED'} | "
              f"{time.process_time() - t:.1f} |", flush=True)
        return None

    for name, V, F in closed_surfaces(which):
        mesh = Mesh(V, F, name=name)
        for N in Ns:
            for lines in lines_list:
                named = row(name, mesh, N, lines, str(lines))
                if named is not None and suggested:  # the count the refusal names, designed in full
                    row(name, mesh, N, named, f"{named} (named by the refusal at {lines})")


def design(rounds: list[int]) -> None:
    import warnings

    from smocknb import Pipeline
    from smocknb.mesh import Mesh, builtin_mesh

    V, F = sphere(18, seed=1)
    cases = [("bumpy sphere", Mesh(V, F, name="bumpy sphere"), 411, {}),
             ("Pringle, one singularity", builtin_mesh("saddle", 24), 135, {"field__singularity": -1})]
    print("| surface | rounds | curl | Y^c V/F | edge-length spread | angle deviation (°) | Y^c flips | "
          "moved singularities | E_shape | optimize iterations | converged | CPU s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, mesh, lines, kw in cases:
        for k in rounds:
            t = time.process_time()
            p = Pipeline(mesh=mesh, pattern="resch_3", field__lines=lines, field__rounds=k, **kw)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                try:
                    p.run(until="optimize")
                except Exception as e:  # a refusal is a row too
                    print(f"| {name} | {k} | failed: {type(e).__name__}: {e} |", flush=True)
                    continue
            f, o = p.field, p.optimize
            nf = nfield(mesh.V, mesh.F, 3, iterations=k)
            r = f.report
            print(f"| {name} | {k} | {curl(nf):.4f} | {len(f.yc.V)}/{len(f.yc.F)} | {r['edge_length_spread']:.4f} | "
                  f"{r['angle_deviation_deg']:.2f} | {r['flipped_faces']} | {len(f.moved)} | {o.E_shape:.2e} | "
                  f"{len(o.history)} | {o.converged} | {time.process_time() - t:.1f} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--points", type=int, default=2000)
    ap.add_argument("--N", type=int, nargs="+", default=[4, 6])
    ap.add_argument("--iterations", type=int, nargs="+", default=[0])
    ap.add_argument("--folds", action="store_true", help="measure the recovery from folding roundings")
    ap.add_argument("--design", action="store_true", help="RESCH-3 designs with field__rounds = --iterations")
    ap.add_argument("--surfaces", nargs="+", choices=["bunny", "noisy", "blob", "heart"],
                    help="with --folds: the recovery on these closed surfaces (N from --N, --lines)")
    ap.add_argument("--lines", type=int, nargs="+", default=[200, 300, 400])
    ap.add_argument("--converge", action="store_true",
                    help="with --folds --surfaces: whole RESCH-N designs to optimize and the independent check")
    ap.add_argument("--suggested", action="store_true",
                    help="with --converge: a refusal that names a line count is followed by the design at it")
    a = ap.parse_args()
    if a.design:
        design(a.iterations)
        return
    if a.folds and a.surfaces:
        if a.converge:
            converge_real(a.surfaces, a.N, a.lines, a.suggested)
        else:
            folds_real(a.surfaces, a.N, a.lines)
        return
    if a.folds:
        for k in a.iterations:
            folds(k)
        return
    print("| mesh | faces | N | rounds | singularities | field CPU s | cut CPU s | integrate CPU s | Y^c CPU s | "
          "total CPU s | wall s | "
          "param. flips | Y^c faces | Y^c flips | Y^c holes (boundary vertices) | curl | σ ratio | "
          "sym. Dirichlet |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, (V, F) in meshes():
        for N in a.N:
            for it in a.iterations:
                times = []
                for _ in range(a.runs):
                    t, nf, sm, rep = run(V, F, N, a.points, it)
                    times.append(t)
                med = [statistics.median(x) for x in zip(*times, strict=True)]
                ratio, dirichlet = distortion(V, sm)
                print(f"| {name} | {len(F)} | {N} | {it} | {len(nf.singularities)} | "
                      + " | ".join(f"{x:.2f}" for x in med)
                      + f" | {sm.flipped} | {rep['faces']} | {rep['flipped_faces']} | {rep['boundary_vertices']} | "
                      f"{curl(nf):.4f} | {ratio:.3f} | {dirichlet:.3f} |", flush=True)


if __name__ == "__main__":
    main()

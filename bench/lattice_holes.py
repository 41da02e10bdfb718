"""Holes in the lattice mesh ``Y^c`` and why the cells that would fill them were left out.

    python bench/lattice_holes.py [--quick] [--surfaces bunny ico3 ...] [--lines N ...] [--designs | --only-designs]

For every surface × symmetry N (3, 4, 6: the RESCH-3/4/6 lattices) × line count, ``Y^c`` is built as
``smocknb design`` builds it (``build_yc``'s steps: the N-field, its cut, the repaired integer-grid map, the
lattice cells) and the table prints its vertices and cells, the map's folds after rounding, the holes
(``smocknb.geometry.latticeholes.holes``: every rim loop on a closed surface, rim loops farther than 1.5
lattice units from the boundary on a surface with one), the vertices on them and the cones among them, and for
the holes' rim edges which filter dropped the candidate cells holding them (walk failure, corner not a lattice
point, degenerate, orientation, length, non-manifold; "none": no candidate holds the edge), every candidate
left out (holes or not), the cells dropped as turned over and taken back because they close a hole exactly,
and the cells still turned over after the relaxation next to cones (N = 3, 4; as ``build_yc`` runs it).

Surfaces: the Stanford bunny ``bunny_1k.obj`` (tests/data, 1,047 vertices, 26 cones for N = 3), an icosphere
(``trimesh.creation.icosphere(3)``), the torus, sphere and blob of ``tests/closed_surfaces.py`` (the small torus
of tests/test_seamless_design.py among them) and disks: the built-in hemisphere, the Pringle with one cone asked
(``saddle``, singularity −1), the shell with a hole and an annulus. ``--designs`` also runs designs to the
optimizer — the bunny's RESCH-3/4/6 at 300, 650 and 1,000 lines, the icosphere's RESCH-3 at 200 and the small
torus's (seed 2) at 100, which were refused for holes — and checks each ``pattern.json`` with
``smocknb.validity.check_seamless_pattern`` (as ``bench/seamless_design.py`` does); ``--only-designs`` skips
the table; the designs too are limited to ``--surfaces`` (bunny, ico3, torus) and run at ``--lines`` when given.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "bench"))

from closed_surfaces import annulus, blob, holed_shell, sphere, torus  # noqa: E402

from smocknb.errors import SmockError  # noqa: E402
from smocknb.geometry.latticeholes import hole_causes  # noqa: E402
from smocknb.geometry.latticemesh import DUPLICATE, KEPT, REASONS, lattice_cells  # noqa: E402
from smocknb.geometry.latticerelax import relax_near_cones  # noqa: E402
from smocknb.geometry.nrosy import nfield  # noqa: E402
from smocknb.mesh import Mesh, builtin_mesh, load_mesh  # noqa: E402
from smocknb.seamless.design import _map_lattice, singularity_constraint  # noqa: E402

BUNNY = ROOT / "tests" / "data" / "bunny_1k.obj"
PATTERNS = {3: "resch_3", 4: "resch_4", 6: "resch_6"}


def surfaces(which: list[str], quick: bool):
    """(name, V, F, singularity asked, line counts)."""
    full = (150, 300, 650, 1000) if not quick else (650, 1000)
    if "bunny" in which and BUNNY.exists():
        m = load_mesh(str(BUNNY))
        yield "bunny_1k", m.V, m.F, 0, full
    if "ico3" in which:
        import trimesh

        ico = trimesh.creation.icosphere(3)
        yield "icosphere-3", np.asarray(ico.vertices), np.asarray(ico.faces), 0, (150, 200, 300)
    if "torus" in which:
        yield "small torus (24×10, seed 2)", *torus(24, 10, seed=2), 0, (100,)
        yield "small torus (24×10, seed 5)", *torus(24, 10, seed=5), 0, (100,)
        yield "torus (48×20, seed 2)", *torus(48, 20, seed=2), 0, (250, 500)
    if "sphere" in which:
        yield "bumpy sphere (18, seed 1)", *sphere(18, seed=1), 0, (200, 411)
    if "blob" in which:
        yield "lumpy blob (16, seed 4)", *blob(16, seed=4), 0, (250, 500)
    if "disks" in which:
        h = builtin_mesh("hemisphere", 24)
        yield "hemisphere", h.V, h.F, 0, (200, 400)
        s = builtin_mesh("saddle", 24)
        yield "Pringle, one cone", s.V, s.F, -1, (135, 300)
        yield "shell with a hole", *holed_shell(24, seed=5), 0, (200, 400)
        yield "annulus", *annulus(), 0, (150, 300)


def cells(V: np.ndarray, F: np.ndarray, N: int, lines: int, singularity: int):
    """The map and the candidate cells as ``build_yc`` makes them (its fold-free rounding with cones moved, and
    for RESCH-6 its correction of the unit: ``smocknb.seamless.design._map_lattice``)."""
    cons = singularity_constraint(V, F, singularity / N) if singularity else None
    nf = nfield(V, F, N, constraints=cons, weight=10.0)
    rep, _, _, _ = _map_lattice(nf, V, F, N, lines)
    return rep, lattice_cells(rep.nf, rep.cg, rep.sm)


def table(which: list[str], quick: bool, lines_asked: list[int] | None = None) -> None:
    print("| surface | N | lines | Y^c V/F | cones | map folds | holes | vertices on holes (cones) | causes at the "
          "holes' rim edges | candidates left out | taken back | turned over after relaxing | CPU (s) |")
    print("|---" * 13 + "|")
    for name, V, F, sing, counts in surfaces(which, quick):
        for N in (3, 4, 6):
            for lines in lines_asked or counts:
                t0 = time.process_time()
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", RuntimeWarning)
                        rep, lc = cells(V, F, N, lines, sing)
                except (SmockError, ValueError) as err:
                    print(f"| {name} | {N} | {lines} | failed: {err} |", flush=True)
                    continue
                lm = lc.mesh()
                if N in (3, 4):  # as build_yc does
                    lm, _ = relax_near_cones(lm, V, F)
                turned = int((lm.orientation(V, F) <= 0).sum()) if len(lm.F) else 0
                hs = hole_causes(lc, V, F)
                causes: Counter[str] = Counter()
                for hole in hs:
                    causes.update(hole["causes"])  # type: ignore[arg-type]
                lost = Counter(REASONS[r] for r in lc.reason if r not in (KEPT, DUPLICATE))
                nv = sum(int(h["vertices"]) for h in hs)  # type: ignore[call-overload]
                nc = sum(int(h["cones"]) for h in hs)  # type: ignore[call-overload]
                print(f"| {name} | {N} | {lines} | {len(lm.V)}/{len(lm.F)} | {int(np.count_nonzero(lm.singular))} | "
                      f"{rep.sm.flipped} | {len(hs)} | {nv} ({nc}) | "
                      f"{', '.join(f'{k} {v}' for k, v in causes.items()) or '–'} | "
                      f"{', '.join(f'{k} {v}' for k, v in lost.items()) or '–'} | {lc.refilled} | {turned} | "
                      f"{time.process_time() - t0:.1f} |", flush=True)


def design_cases(which: list[str], lines_asked: list[int] | None = None):
    """(name, mesh, pattern, lines) of the designs run with ``--designs``: of the surfaces in ``which`` (bunny,
    ico3, torus), each at its own line counts or at ``lines_asked``."""
    if "bunny" in which and BUNNY.exists():
        bunny = load_mesh(str(BUNNY))
        for pat in ("resch_3", "resch_4", "resch_6"):
            for lines in lines_asked or (300, 650, 1000):
                yield "bunny_1k", bunny, pat, lines
    if "ico3" in which:
        import trimesh

        ico = trimesh.creation.icosphere(3)
        mesh = Mesh(np.asarray(ico.vertices), np.asarray(ico.faces), name="icosphere")
        for lines in lines_asked or (200,):
            yield "icosphere-3", mesh, "resch_3", lines
    if "torus" in which:
        for lines in lines_asked or (100,):
            yield "small torus (24×10, seed 2)", Mesh(*torus(24, 10, seed=2), name="torus"), "resch_3", lines


def designs(which: list[str], lines_asked: list[int] | None = None) -> None:
    from seamless_design import checked

    from smocknb.pipeline import Pipeline

    print("\n| design | pattern | lines | Y^c V/F | E_shape | converged | pattern.json check | CPU (s) |")
    print("|---" * 8 + "|")
    for name, mesh, pat, lines in design_cases(which, lines_asked):
        t0 = time.process_time()
        try:
            p = Pipeline(mesh=mesh, pattern=pat, field__lines=lines)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                p.run("optimize")
        except SmockError as err:
            print(f"| {name} | {pat} | {lines} | refused: {type(err).__name__}: {err} | | | | "
                  f"{time.process_time() - t0:.0f} |", flush=True)
            continue
        opt = p.optimize
        print(f"| {name} | {pat} | {lines} | {len(p.field.yc.V)}/{len(p.field.yc.F)} | {opt.E_shape:.2e} | "
              f"{opt.converged} | {checked(p)} | {time.process_time() - t0:.0f} |", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    names = ["bunny", "ico3", "torus", "sphere", "blob", "disks"]
    ap.add_argument("--surfaces", nargs="+", default=names, choices=names)
    ap.add_argument("--quick", action="store_true", help="the bunny at 650 and 1,000 lines only")
    ap.add_argument("--lines", type=int, nargs="+", help="these line counts on every surface (and design)")
    ap.add_argument("--designs", action="store_true", help="also run and check the designs")
    ap.add_argument("--only-designs", action="store_true", help="the designs only")
    args = ap.parse_args()
    if not args.only_designs:
        table(args.surfaces, args.quick, args.lines)
    if args.designs or args.only_designs:
        designs(args.surfaces, args.lines)


if __name__ == "__main__":
    main()

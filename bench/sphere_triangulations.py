"""RESCH designs on one sphere triangulated in the ways users bring it: which cones the N-field takes and
whether the design converges and passes the check from pattern.json alone.

    python bench/sphere_triangulations.py [--patterns resch_3 resch_4 resch_6] [--lines 200 411]

Spheres (unit radius): trimesh icospheres (3 and 4 subdivisions, the latter the DESIGN.md §4 reference
sphere's size, and one turned by a random rotation), a UV sphere (40 × 40), an icosphere with its vertices
jittered by 1 % and pushed back onto the sphere, and the cube-gridded bumpy sphere of the tests. The smoothest
N-field of a round sphere is not unique (its lowest eigenspace has 2N + 1 dimensions): a symmetric
triangulation used to pick a member with cones that are not simple.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import trimesh

import smocknb
from smocknb.export import mm_per_unit, pattern_dict
from smocknb.mesh import Mesh
from smocknb.validity import check_seamless_pattern

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from closed_surfaces import sphere


def spheres() -> list[tuple[str, Mesh]]:
    out = []
    for sub in (3, 4):
        b = trimesh.creation.icosphere(subdivisions=sub)
        out.append((f"icosphere {sub}", Mesh(np.asarray(b.vertices), np.asarray(b.faces), name=f"ico{sub}")))
    rng = np.random.default_rng(0)
    b = trimesh.creation.icosphere(subdivisions=3)
    b.apply_transform(trimesh.transformations.random_rotation_matrix(rng.random(3)))
    out.append(("icosphere 3, turned", Mesh(np.asarray(b.vertices), np.asarray(b.faces), name="ico3r")))
    b = trimesh.creation.uv_sphere(count=[40, 40])
    out.append(("UV sphere 40×40", Mesh(np.asarray(b.vertices), np.asarray(b.faces), name="uv")))
    b = trimesh.creation.icosphere(subdivisions=3)
    V = np.asarray(b.vertices) + 0.01 * rng.standard_normal(b.vertices.shape)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    out.append(("icosphere 3, jittered", Mesh(V, np.asarray(b.faces), name="ico3j")))
    V, F = sphere(18, seed=1)
    out.append(("cube-gridded bumpy", Mesh(V, F, name="bumpy")))
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--patterns", nargs="+", default=["resch_3", "resch_4", "resch_6"])
    ap.add_argument("--lines", nargs="+", type=int, default=[200])
    ap.add_argument("--surfaces", nargs="+", default=None, help="names (prefixes) of the spheres to run")
    args = ap.parse_args()
    print("| sphere | pattern | lines asked | lines | field cones | cones on the cut | E_shape | seam mismatch | "
          "converged | "
          "check | CPU (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, mesh in spheres():
        if args.surfaces and not any(name.startswith(s) for s in args.surfaces):
            continue
        for pattern in args.patterns:
            for lines in args.lines:
                c0 = time.process_time()
                p = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines)
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        p.run(until="optimize")
                except Exception as exc:  # a refusal is a result of this table
                    print(f"| {name} | {pattern} | {lines} | – | – | – | – | – | refused: {str(exc)[:90]} | – | "
                          f"{time.process_time() - c0:.1f} |", flush=True)
                    continue
                o = p.optimize
                kinds: dict[str, int] = {}
                for num in p.field.singularities[:, 1]:
                    key = f"{int(num):+d}/{p.field.symmetry}"
                    kinds[key] = kinds.get(key, 0) + 1
                n_cut = len(p.cut.design.cut.cones)
                target = p.target()
                check = check_seamless_pattern(pattern_dict(p, mm_per_unit(target.V, 200.0)), target.V, target.F)
                print(f"| {name} | {pattern} | {lines} | {p.cut.n_lines} | "
                      + ", ".join(f"{v}× {k}" for k, v in sorted(kinds.items()))
                      + f" | {n_cut} | {o.E_shape:.2e} | {o.seam_mismatch:.2%} | {o.converged} | "
                      f"{'ok' if check['ok'] else 'FAILED'} | {time.process_time() - c0:.1f} |", flush=True)


if __name__ == "__main__":
    main()

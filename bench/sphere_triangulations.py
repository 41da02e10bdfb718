"""RESCH designs on one sphere triangulated in the ways users bring it: which cones the N-field takes and
whether the design converges and passes the check from pattern.json alone.

    python bench/sphere_triangulations.py [--patterns resch_3 resch_4 resch_6] [--lines 200 411]
        [--surfaces NAME ...] [--jitter 0.005 0.01 0.02 --seeds 1 2 --subdivisions 3 4] [--seam-state]
        [--hold-weight W]

Spheres (unit radius): trimesh icospheres (3 and 4 subdivisions, the latter the DESIGN.md §4 reference
sphere's size, and one turned by a random rotation), a UV sphere (40 × 40), an icosphere with its vertices
jittered by 1 % and pushed back onto the sphere, and the cube-gridded bumpy sphere of the tests. The smoothest
N-field of a round sphere is not unique (its lowest eigenspace has 2N + 1 dimensions): a symmetric
triangulation used to pick a member with cones that are not simple.

``--jitter J ... --seeds S ... --subdivisions K ...`` add icospheres of K subdivisions whose vertices are moved
by J (a fraction of the radius) along a normal random vector of seed S and pushed back onto the sphere (named
"icosphere K, jittered J, seed S"). ``--seam-state`` prints under each row the seam chains whose twin edges
differ by more than 1 %: per twin edge pair its fabric edges, the kind of every end (``u``: a point of an
underlay edge; ``c``: a pleat's centre and ``m``: a pleat side's midpoint, both held by no rigid edge), both
lengths over the median rigid edge and their mismatch; then the trial steps of the optimizer and how many the
crossing guard and the flip guard refused. ``--hold-weight W`` sets the weight of the held lengths of the twin
seam edge pairs that no rigid edge reaches (``smocknb.stages.seamless_cut.W_HOLD``; 0: none, the rule before).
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
from smocknb.seamless.energy import seam_energy
from smocknb.stages import optimize as optimize_stage
from smocknb.stages import seamless_cut, seamless_optimize
from smocknb.validity import check_seamless_pattern

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from closed_surfaces import sphere


def jittered(sub: int, jitter: float, seed: int) -> tuple[str, Mesh]:
    """An icosphere of ``sub`` subdivisions, vertices moved by ``jitter`` (normal, seed ``seed``) and pushed back
    onto the unit sphere."""
    b = trimesh.creation.icosphere(subdivisions=sub)
    rng = np.random.default_rng(seed)
    V = np.asarray(b.vertices) + jitter * rng.standard_normal(b.vertices.shape)
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    return f"icosphere {sub}, jittered {jitter:.1%}, seed {seed}", Mesh(V, np.asarray(b.faces), name="ico-jitter")


class GuardCount:
    """Counts the optimizer's trial steps and those its flip guard and crossing guard refuse (wraps their tests),
    and the steps and crossing refusals of the first run (to E_shape's tolerance) apart from the polish rounds
    after it (``stages.seamless_optimize``)."""

    def __init__(self) -> None:
        self.steps = self.flips = self.crossings = 0
        self.first: tuple[int, int] | None = None
        self._t = optimize_stage.TangleGuard.tangles
        self._g = optimize_stage.CrossingGuard.grows
        self._o = seamless_optimize.optimize_tangram

    def __enter__(self) -> GuardCount:
        count = self

        def tangles(guard, Y, areas=None):  # type: ignore[no-untyped-def]
            count.steps += 1
            hit = count._t(guard, Y, areas)
            count.flips += bool(hit)
            return hit

        def grows(guard, Y):  # type: ignore[no-untyped-def]
            hit = count._g(guard, Y)
            count.crossings += bool(hit)
            return hit

        def run(inputs, params):  # type: ignore[no-untyped-def]
            res = count._o(inputs, params)
            if count.first is None:
                count.first = (count.steps, count.crossings)
            return res

        optimize_stage.TangleGuard.tangles = tangles  # type: ignore[method-assign]
        optimize_stage.CrossingGuard.grows = grows  # type: ignore[method-assign]
        seamless_optimize.optimize_tangram = run
        return self

    def __exit__(self, *exc: object) -> None:
        optimize_stage.TangleGuard.tangles = self._t  # type: ignore[method-assign]
        optimize_stage.CrossingGuard.grows = self._g  # type: ignore[method-assign]
        seamless_optimize.optimize_tangram = self._o


def seam_state(p: smocknb.Pipeline, guards: GuardCount) -> None:
    """Print the seam chains whose twin edges differ by more than 1 % (see the module's docstring)."""
    cut = p.cut
    Y = np.asarray(p.optimize.Y_open)
    n = len(Y)
    E = np.asarray(cut.tangram.rigid_edges)
    rigid = np.bincount(E.ravel(), minlength=n) > 0
    med = float(np.median(np.linalg.norm(Y[E[:, 1]] - Y[E[:, 0]], axis=1)))
    kind = np.asarray(cut.design.open.kind)
    P = np.asarray(cut.seams)
    sv = np.unique(P.ravel())
    la = np.linalg.norm(Y[P[:, 0, 1]] - Y[P[:, 0, 0]], axis=1) / med
    lb = np.linalg.norm(Y[P[:, 1, 1]] - Y[P[:, 1, 0]], axis=1) / med
    short = float(np.minimum(la, lb).min(initial=np.inf))
    held = len(cut.hold.pairs) if cut.hold is not None and seamless_cut.W_HOLD > 0 else 0
    print(f"    seam vertices {len(sv)}, on no rigid edge {int((~rigid[sv]).sum())}, pairs held {held}; shortest "
          f"seam edge {short:.4f} × the median rigid edge, {int((np.minimum(la, lb) < 0.05).sum())} of {len(P)} pairs "
          f"below 0.05 ×; trial steps {guards.steps}, refused by the crossing guard {guards.crossings}, by the "
          f"flip guard {guards.flips}")
    f_steps, f_cross = guards.first or (guards.steps, guards.crossings)
    print(f"    first run: {f_steps} trial steps, {f_cross} refused for crossings; polish rounds: "
          f"{guards.steps - f_steps} trial steps, {guards.crossings - f_cross} refused for crossings")
    # E_seam with the seam points on no rigid edge put back where the opened layout has them (rigid motion of
    # each side's points aside, the optimized underlay kept): zero when the twin correspondence is right and
    # every point of a chain is on no rigid edge (Eq. 4 then does not reach the underlay)
    X0 = np.asarray(p.open.X_open)
    Yb = Y.copy()
    loose = np.zeros(n, dtype=bool)
    loose[sv] = ~rigid[sv]
    Yb[loose] = X0[loose]
    print(f"    twin edges up to {p.optimize.edge_mismatch:.2%} apart; E_seam {seam_energy(Y, cut.terms):.3e}; with"
          f" the seam points on no rigid edge back at their opened places {seam_energy(Yb, cut.terms):.3e}")

    def tag(v: int) -> str:
        return "u" if rigid[v] else "cm"[min(max(int(kind[v]) - 1, 0), 1)] if v < len(kind) else "?"

    rel = np.abs(la - lb) / np.maximum(np.maximum(la, lb), 1e-300)
    cones = {c.vertex: c.index for c in cut.design.cut.cones}
    for c, ch in enumerate(cut.seam_data.chains):
        if rel[ch].max(initial=0.0) <= 0.01:
            continue
        s = cut.design.open.seams[c] if c < len(cut.design.open.seams) else None
        ends = "" if s is None else (f", ends at cones {cones.get(s.cone_start, '–')} / {cones.get(s.cone_end, '–')}, "
                                     f"rotation {s.rotation}×2π/{p.field.symmetry}")
        print(f"    chain {c}: {len(ch)} twin edge pairs{ends}; sides {la[ch].sum():.3f} / {lb[ch].sum():.3f}")
        for k in ch:
            (a, b), (x, y) = P[k]
            print(f"      {int(a)}{tag(a)}-{int(b)}{tag(b)} {la[k]:.3f}  ~  {int(x)}{tag(x)}-{int(y)}{tag(y)} "
                  f"{lb[k]:.3f}  {rel[k]:.2%}")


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
    ap.add_argument("--jitter", nargs="+", type=float, default=[], help="jittered icospheres to add (fractions)")
    ap.add_argument("--seeds", nargs="+", type=int, default=[1])
    ap.add_argument("--subdivisions", nargs="+", type=int, default=[3])
    ap.add_argument("--seam-state", action="store_true", help="print the seams left open and the guards' refusals")
    ap.add_argument("--hold-weight", type=float, default=None, help="weight of the loose seam pairs' held lengths")
    args = ap.parse_args()
    if args.hold_weight is not None:
        seamless_cut.W_HOLD = args.hold_weight
    extra = [jittered(k, j, s) for k in args.subdivisions for j in args.jitter for s in args.seeds]
    meshes = spheres() + extra
    unknown = [s for s in args.surfaces or [] if not any(name.startswith(s) for name, _ in meshes)]
    if unknown:
        ap.error(f"--surfaces {' '.join(unknown)}: no sphere's name starts so ({'; '.join(n for n, _ in meshes)})")
    print("| sphere | pattern | lines asked | lines | field cones | cones on the cut | E_shape | seam mismatch | "
          "converged | "
          "check | CPU (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, mesh in meshes:
        if args.surfaces and not any(name.startswith(s) for s in args.surfaces):
            continue
        for pattern in args.patterns:
            for lines in args.lines:
                c0 = time.process_time()
                p = smocknb.Pipeline(mesh=mesh, pattern=pattern, field__lines=lines)
                guards = GuardCount()
                try:
                    with warnings.catch_warnings(), guards:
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
                if args.seam_state:
                    seam_state(p, guards)


if __name__ == "__main__":
    main()

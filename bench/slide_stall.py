"""Where and why a translational design stalls while its closed points slide (README "Realistic surfaces").

    python bench/slide_stall.py monkey_saddle box
    python bench/slide_stall.py mixed brick --lines 300 --prox 1e-3

Runs one design on a realistic surface with the optimizer instrumented (nothing in the library changes) and
prints, for the rounds with sliding closed points: E_shape with the points still in their faces' tangent
planes (the model the step was computed for) against E_shape once they are back on the mesh, how far that
return moved them and how much it changed the chords; whether the walked or the closest-point return was
kept; the barrier residuals and the trial steps the flip / crossing guards rejected; and, at the end, where
the largest edge errors sit (distance to the rim, integrated |Gaussian curvature| around them). ``--prox``
sets the proximal weight of the sliding points (``smocknb.stages.optimize.PROX``) for this run.
"""

from __future__ import annotations

import argparse
import time
import warnings
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

import smocknb.geometry.barrier as barrier
import smocknb.stages.optimize as opt_mod
from smocknb.pipeline import Pipeline
from smocknb.surfaces import realistic_surface


def instrument() -> dict[str, Any]:
    log: dict[str, Any] = {"rounds": [], "tangle": 0, "cross": 0, "trials": 0, "barrier": {}}
    projected, tangles, grows = opt_mod._SlideState.projected, opt_mod.TangleGuard.tangles, opt_mod.CrossingGuard.grows
    inj, col = barrier.InjectivityBarrier.residuals, barrier.CollapseBarrier.residuals

    def proj(self: Any, shape_energy: Any = None) -> Any:
        new = projected(self, shape_energy)
        if shape_energy is not None:
            closest = self.walker.position(*self.walker.locate(self.Z))
            log["rounds"].append((shape_energy(self.Z), shape_energy(new.Z), self.Z.copy(), new.Z.copy(),
                                  bool(np.abs(closest - new.Z).max() > 1e-12)))
        return new

    def tg(self: Any, Y: np.ndarray) -> bool:
        log["trials"] += 1
        r = tangles(self, Y)
        log["tangle"] += int(r)
        return r

    def cg(self: Any, Y: np.ndarray) -> bool:
        r = grows(self, Y)
        log["cross"] += int(r)
        return r

    def ir(self: Any, Y: np.ndarray, n: int) -> Any:
        r, J = inj(self, Y, n)
        log["barrier"]["injectivity"] = (float(r @ r), len(r))
        return r, J

    def cr(self: Any, Y: np.ndarray, n: int) -> Any:
        r, J = col(self, Y, n)
        log["barrier"]["collapse"] = (float(r @ r), len(r))
        return r, J

    opt_mod._SlideState.projected = proj  # type: ignore[method-assign]
    opt_mod.TangleGuard.tangles = tg  # type: ignore[method-assign]
    opt_mod.CrossingGuard.grows = cg  # type: ignore[method-assign]
    barrier.InjectivityBarrier.residuals = ir  # type: ignore[method-assign]
    barrier.CollapseBarrier.residuals = cr  # type: ignore[method-assign]
    return log


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("surface")
    ap.add_argument("pattern")
    ap.add_argument("--lines", type=int, default=300)
    ap.add_argument("--vertices", type=int, default=1500)
    ap.add_argument("--prox", type=float, default=None)
    a = ap.parse_args()
    if a.prox is not None:
        opt_mod.PROX = a.prox
    log = instrument()
    mesh = realistic_surface(a.surface, n_vertices=a.vertices)
    pipe = Pipeline(mesh=mesh, pattern=a.pattern, field__lines=a.lines)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        pipe.run(until="optimize")
    opt, op, pt = pipe.optimize, pipe.open, pipe.cut.tangram
    ce = pt.vertex_line[op.rigid_edges]
    h = float(np.mean(op.targets))
    print(f"{a.surface} / {a.pattern}, {pipe.cut.n_lines} lines, PROX {opt_mod.PROX:g}: E_shape {opt.E_shape:.3e}, "
          f"{opt.iterations} rounds, converged {opt.converged}, {time.perf_counter() - t0:.1f} s")
    print(f"rigid edges {len(ce)}, free motions {2 * len(op.X_open) - 3}; trial steps {log['trials']}, rejected "
          f"for a flip {log['tangle']}, for a crossing {log['cross']}; last barrier residuals (sum r², active) "
          f"{log['barrier']}")
    rounds = log["rounds"]
    if rounds:
        walked = sum(r[4] for r in rounds)
        print(f"{len(rounds)} sliding rounds, the walked return kept in {walked}")
        print("| round | E_shape in the tangent planes | E_shape back on the mesh | largest return (h) | "
              "largest chord change |")
        print("|---|---|---|---|---|")
        first = opt.iterations - len(rounds)
        for k, (e_pre, e_post, Zt, Zm, _) in enumerate(rounds):
            if k % 5 and k != len(rounds) - 1:
                continue
            ct = np.linalg.norm(Zt[ce[:, 1]] - Zt[ce[:, 0]], axis=1)
            cm = np.linalg.norm(Zm[ce[:, 1]] - Zm[ce[:, 0]], axis=1)
            print(f"| {first + k} | {e_pre:.2e} | {e_post:.2e} | {np.linalg.norm(Zm - Zt, axis=1).max() / h:.1e} | "
                  f"{np.abs(cm / ct - 1).max():.1e} |")
    # where the largest edge errors are
    Zc, Y = opt.Y_closed, opt.Y_open
    r = np.linalg.norm(Y[op.rigid_edges[:, 1]] - Y[op.rigid_edges[:, 0]], axis=1) / np.linalg.norm(
        Zc[ce[:, 1]] - Zc[ce[:, 0]], axis=1) - 1
    mid = 0.5 * (Zc[ce[:, 0]] + Zc[ce[:, 1]])
    V, F = mesh.V, mesh.F
    rim = np.unique(mesh.boundary_edges.ravel())
    d_rim = cKDTree(V[rim]).query(mid)[0] / h
    ang = np.zeros(len(V))
    for k in range(3):
        u, w = V[F[:, (k + 1) % 3]] - V[F[:, k]], V[F[:, (k + 2) % 3]] - V[F[:, k]]
        c = np.sum(u * w, 1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1))
        ang += np.bincount(F[:, k], np.arccos(np.clip(c, -1, 1)), len(V))
    defect = 2 * np.pi - ang
    defect[rim] = 0.0
    # integrated Gaussian curvature within one cell length of the edge (signed sum: noise cancels)
    near = cKDTree(V).query_ball_point(mid, h)
    K_cell = np.abs(np.array([defect[n].sum() for n in near]))
    top = np.argsort(-np.abs(r))[: max(1, len(r) // 100)]
    print(f"rms relative edge error {np.sqrt(np.mean(r * r)):.2e}, largest {np.abs(r).max():.2e}; the top 1 % of "
          f"edges carry {np.sum(r[top] ** 2) / (r @ r):.0%} of E_shape")
    print(f"top 1 %: median distance to the rim {np.median(d_rim[top]):.2f} h (all edges {np.median(d_rim):.2f} h); "
          f"median |integrated K| within h {np.median(K_cell[top]):.3f} (all {np.median(K_cell):.3f}); "
          f"E_shape within 1 h of the rim {np.sum(r[d_rim < 1] ** 2) / (r @ r):.0%} "
          f"({np.mean(d_rim < 1):.0%} of the edges)")


if __name__ == "__main__":
    main()

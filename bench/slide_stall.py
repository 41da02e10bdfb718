"""Where and why a translational design stalls while its closed points slide (README "Realistic surfaces").

    python bench/slide_stall.py monkey_saddle box
    python bench/slide_stall.py mixed brick --lines 300 --prox 1e-3
    python bench/slide_stall.py monkey_saddle brick --walk-steps --noise 0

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
from smocknb.geometry.walk import SurfaceWalker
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


def walk_every_step() -> None:
    """The variant ``--walk-steps``: :meth:`_SlideState.moved` walks each trial step along the mesh
    (:class:`SurfaceWalker`) and re-bases the tangent planes there; :meth:`_SlideState.projected` keeps the
    points where they are. E_shape is then monotone on the mesh itself, but piecewise smooth only (the tangent
    plane jumps at every face edge a point crosses)."""

    def moved(self: Any, dt: np.ndarray) -> Any:
        new = object.__new__(opt_mod._SlideState)
        new.__dict__.update(self.__dict__)
        new._settle(*self.walker.walk(self.faces, self.bary, np.einsum("lkq,lq->lk", self.B, dt)))
        return new

    def projected(self: Any, shape_energy: Any = None) -> Any:
        return self

    opt_mod._SlideState.moved = moved  # type: ignore[method-assign]
    opt_mod._SlideState.projected = projected  # type: ignore[method-assign]


def first_order_reach(pipe: Pipeline, mesh: Any) -> None:
    """Which part of the final E_shape a Gauss–Newton step could remove at all: the SVD of the shape rows'
    Jacobian over the fabric positions alone (the paper's unknowns) and over fabric plus sliding closed points,
    and the share of the residual in the left singular directions whose singular value is small."""
    opt, op, pt = pipe.optimize, pipe.open, pipe.cut.tangram
    Y, Z = opt.Y_open, opt.Y_closed
    n, L = len(Y), len(Z)
    en = opt_mod.TangramEnergy(n, op.rigid_edges, op.targets, op.pleat_angles, op.pleat_rest, Y,
                               closed_edges=pt.vertex_line[op.rigid_edges], n_closed=L)
    faces = SurfaceWalker(mesh.V, mesh.F).locate(Z)[0]
    B = SurfaceWalker(mesh.V, mesh.F).tangent_basis(faces)
    r, J = en.residuals(Y, 1.0, 0.0, Z, B, 0.0, Z)
    m = en.n_shape
    r, J = r[:m], J.tocsr()[:m].toarray() * en.h  # columns in units of h: singular values comparable
    pairs = len(np.unique(np.sort(pt.vertex_line[op.rigid_edges], axis=1), axis=0))
    print(f"first-order reach of the final residual (E_shape {r @ r:.2e}): {m} rigid edges join {pairs} distinct "
          f"pairs of closed points ({m - pairs} edges must equal another's length whatever the points do); "
          f"{2 * n - 3} fabric motions, {2 * L} closed-point motions")
    print("| unknowns | columns | singular values < 1e-3 (< 1e-2) of the largest | share of E_shape there "
          "(< 1e-3, < 1e-2) | smallest |")
    print("|---|---|---|---|---|")
    steps: list[str] = []
    for name, cols in (("fabric only", slice(0, 2 * n)), ("fabric + sliding closed points", slice(0, 2 * n + 2 * L))):
        U, sv, Vt = np.linalg.svd(J[:, cols], full_matrices=True)
        full = np.zeros(m)
        full[: len(sv)] = sv
        ur = U.T @ r
        c = ur ** 2
        lo3, lo2 = full < 1e-3 * sv[0], full < 1e-2 * sv[0]
        # the least-norm first-order step that removes the residual where a step can (singular values above
        # 1e-9 of the largest), in units of h: the largest motion of one fabric vertex / closed point
        k = int(np.sum(sv > 1e-9 * sv[0]))
        dx = Vt[:k].T @ (ur[:k] / sv[:k])
        fab = np.linalg.norm(dx[: 2 * n].reshape(-1, 2), axis=1).max()
        pts = np.linalg.norm(dx[2 * n:].reshape(-1, 2), axis=1).max() if dx.size > 2 * n else 0.0
        steps.append(f"{name}: fabric {fab:.2g} h, closed points {pts:.2g} h")
        print(f"| {name} | {J[:, cols].shape[1]} | {int(lo3.sum())} ({int(lo2.sum())}) | "
              f"{c[lo3].sum() / c.sum():.0%}, {c[lo2].sum() / c.sum():.0%} | {full.min() / sv[0]:.1e} |")
    print("the least-norm Gauss–Newton step that would remove the rest to first order moves a point by up to: "
          + "; ".join(steps))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("surface")
    ap.add_argument("pattern")
    ap.add_argument("--lines", type=int, default=300)
    ap.add_argument("--vertices", type=int, default=1500)
    ap.add_argument("--prox", type=float, default=None)
    ap.add_argument("--noise", type=float, default=0.15, help="realistic_surface noise (0: no facet noise)")
    ap.add_argument("--walk-steps", action="store_true",
                    help="variant: every trial step of the sliding points walked along the mesh at once (the line "
                         "search judges points on the surface; nothing is put back at the end of a round)")
    a = ap.parse_args()
    if a.prox is not None:
        opt_mod.PROX = a.prox
    if a.walk_steps:
        walk_every_step()  # before instrument(), which wraps the return to the mesh
    log = instrument()
    mesh = realistic_surface(a.surface, n_vertices=a.vertices, noise=a.noise)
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
    first_order_reach(pipe, mesh)


if __name__ == "__main__":
    main()

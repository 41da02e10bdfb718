"""Where and why a translational design stalls while its closed points slide (README "Realistic surfaces").

    python bench/slide_stall.py monkey_saddle box
    python bench/slide_stall.py mixed brick --lines 300 --prox 1e-3
    python bench/slide_stall.py monkey_saddle brick --walk-steps --noise 0
    python bench/slide_stall.py monkey_saddle brick --chart-steps
    python bench/slide_stall.py monkey_saddle brick --lines 1000 --vertices 6000 --seed 2 --max-outer 200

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
from smocknb.geometry.chart import DiskChart
from smocknb.geometry.project import SurfaceProjector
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

    def tg(self: Any, Y: np.ndarray, areas: np.ndarray | None = None) -> bool:
        log["trials"] += 1
        r = tangles(self, Y, areas)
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


def chart_every_step() -> None:
    """The variant ``--chart-steps``: the sliding closed points are chart positions ``u`` of a one-to-one
    planar chart of the disk (:class:`smocknb.geometry.chart.DiskChart`, a Tutte map): ``Z = f(u)`` is on the
    mesh at every trial step and ``B = ∂f/∂u`` (constant per chart triangle) stands in for the tangent basis,
    so a step may cross any number of faces and nothing is put back at the end of a round."""
    charts: dict[int, tuple[DiskChart, SurfaceWalker]] = {}

    def init(self: Any, mesh: Any, Z: np.ndarray, walker: Any = None) -> None:
        key = id(mesh)
        if key not in charts:
            ch = DiskChart.build(mesh.V, mesh.F)
            if ch is None:
                raise SystemExit("--chart-steps needs a disk mesh")
            charts[key] = (ch, SurfaceWalker(mesh.V, mesh.F))
        self.chart, self.walker = charts[key]
        Zp, faces = SurfaceProjector(mesh.V, mesh.F).project(Z)
        b = np.clip(self.walker.barycentric(faces, Zp), 0.0, None)
        place(self, self.chart.chart_point(faces, b / b.sum(axis=1, keepdims=True)))

    def place(self: Any, u: np.ndarray) -> None:
        tri, bary = self.chart.locate(u)
        self.u = self.chart.chart_point(tri, bary)
        self.Z = self.chart.position(tri, bary)
        self.B = self.chart.grad[tri]

    def moved(self: Any, dt: np.ndarray) -> Any:
        new: Any = object.__new__(opt_mod._SlideState)
        new.chart, new.walker = self.chart, self.walker
        place(new, self.u + dt)
        return new

    def projected(self: Any, shape_energy: Any = None) -> Any:
        return self

    opt_mod._SlideState.__init__ = init  # type: ignore[method-assign]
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


def _fabric_terms(Y: np.ndarray, E: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, Any, Any]:
    """Relative edge errors ``r`` (e,), their Jacobian over the fabric (e, 2n) and ``Σ r_e ∇²r_e`` (2n, 2n),
    with ``∇²r_e = (I − u uᵀ) / (t_e |d_e|)`` per edge, for fixed targets ``t`` (e,)."""
    import scipy.sparse as sp

    n = len(Y)
    d = Y[E[:, 1]] - Y[E[:, 0]]
    ln = np.linalg.norm(d, axis=1)
    r = ln / t - 1
    u = d / ln[:, None]
    g = u / t[:, None]  # ∂r/∂y_j (and −g for y_i)
    cols = np.stack([2 * E[:, 0], 2 * E[:, 0] + 1, 2 * E[:, 1], 2 * E[:, 1] + 1], axis=1)
    J = sp.csr_matrix((np.concatenate([-g, g], axis=1).ravel(), (np.repeat(np.arange(len(E)), 4), cols.ravel())),
                      shape=(len(E), 2 * n))
    P = (np.eye(2)[None] - u[:, :, None] * u[:, None, :]) * (r / (t * ln))[:, None, None]
    rows, cs, vs = [], [], []
    for ka, sa in ((0, 1.0), (1, -1.0)):
        for kb, sb in ((0, 1.0), (1, -1.0)):
            for p in range(2):
                for q in range(2):
                    rows.append(2 * E[:, ka] + p)
                    cs.append(2 * E[:, kb] + q)
                    vs.append(sa * sb * P[:, p, q])
    S = sp.csr_matrix((np.concatenate(vs), (np.concatenate(rows), np.concatenate(cs))), shape=(2 * n, 2 * n))
    return r, J, S


def _curvature(Y: np.ndarray, E: np.ndarray, t: np.ndarray) -> str:
    r, J, S = _fabric_terms(Y, E, t)
    GN = (J.T @ J).toarray()
    lo = np.linalg.eigvalsh(GN + S.toarray())  # dense: thousands of unknowns, hundreds of eigenvalues near 0
    lo_gn = np.linalg.eigvalsh(GN)
    top = float(lo_gn[-1])
    return (f"E_shape {r @ r:.2e}: {int(np.sum(lo < -1e-9 * top))} negative eigenvalues of the full Hessian, "
            f"smallest / largest {lo[0] / top:.1e} (Gauss–Newton part: {int(np.sum(lo_gn < 1e-9 * top))} "
            f"below 1e-9 of the largest)")


def _polish(Y: np.ndarray, E: np.ndarray, t: np.ndarray, T: np.ndarray, iterations: int = 30) -> np.ndarray:
    """Levenberg–Marquardt on the fabric alone for fixed targets, rejecting steps that flip an underlay face."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    def signs(Y: np.ndarray) -> np.ndarray:
        P = Y[T]
        a, b = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
        return np.sign(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])

    s0, lam = signs(Y), 1e-6
    for _ in range(iterations):
        r, J, _ = _fabric_terms(Y, E, t)
        H = (J.T @ J).tocsc()
        g = J.T @ r
        D = H.diagonal() + 1e-12 * H.diagonal().max()
        for _ in range(20):
            Yn = Y + spla.spsolve((H + sp.diags(lam * D)).tocsc(), -g).reshape(-1, 2)
            rn = _fabric_terms(Yn, E, t)[0]
            if np.all(signs(Yn) == s0) and rn @ rn < r @ r:
                Y, lam = Yn, max(lam / 3, 1e-12)
                break
            lam *= 5
        else:
            break
    return Y


def second_order(pipe: Pipeline) -> None:
    """Is the end a saddle of E_shape that Gauss–Newton cannot see, or a minimum? (1) The share of E_shape that
    is the spread of the relative errors among rigid edges joining the same two closed points (no closed-point
    position changes it: only the fabric can). (2) The smallest eigenvalues of the *full* Hessian of E_shape over
    the fabric, closed points fixed where the run left them, ``2 (JᵀJ + Σ r_e ∇²r_e)`` — a negative one is a
    descent direction of second order (Gauss–Newton drops that term) — at the run's end and again after the
    fabric alone is polished by Levenberg–Marquardt for those targets (flip-free steps only)."""
    opt, op, pt = pipe.optimize, pipe.open, pipe.cut.tangram
    Y, Z = opt.Y_open, opt.Y_closed
    E = op.rigid_edges
    ce = np.sort(pt.vertex_line[E], axis=1)
    t = np.linalg.norm(Z[ce[:, 1]] - Z[ce[:, 0]], axis=1)
    r = _fabric_terms(Y, E, t)[0]
    _, grp = np.unique(ce, axis=0, return_inverse=True)
    grp = grp.ravel()
    mean = np.bincount(grp, r) / np.bincount(grp)
    within = float(np.sum((r - mean[grp]) ** 2))
    print(f"spread among edges that share their closed points: {within / (r @ r):.0%} of E_shape ({r @ r:.2e})")
    print(f"fabric at the end, closed points fixed: {_curvature(Y, E, t)}")
    Yp = _polish(Y, E, t, pt.underlay_triangles)
    print(f"after polishing the fabric alone: {_curvature(Yp, E, t)}")


def joint_polish(pipe: Pipeline, mesh: Any, rounds: int = 8, inner: int = 5) -> None:
    """From the run's end, Levenberg–Marquardt on fabric *and* sliding closed points together (the library's
    residuals and tangent-plane model, proximal weight PROX, flip-free steps, no barrier), ``inner`` steps per
    round and the closest-point return to the mesh after each round, until it stands still: how low the sliding
    model can go from there by local descent."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    opt, op, pt = pipe.optimize, pipe.open, pipe.cut.tangram
    Y, Z = np.array(opt.Y_open), np.array(opt.Y_closed)
    n, L = len(Y), len(Z)
    en = opt_mod.TangramEnergy(n, op.rigid_edges, op.targets, op.pleat_angles, op.pleat_rest, Y,
                               closed_edges=pt.vertex_line[op.rigid_edges], n_closed=L)
    proj = SurfaceProjector(mesh.V, mesh.F)
    T = pt.underlay_triangles

    def signs(Y: np.ndarray) -> np.ndarray:
        P = Y[T]
        a, b = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
        return np.sign(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])

    s0, lam, free = signs(Y), 1e-6, opt_mod.gauge_free_columns(Y)
    free = np.concatenate([free, 2 * n + np.arange(2 * L)])
    out = []
    for _ in range(rounds):
        Z, faces = proj.project(Z)
        B, Zs = proj.tangent_basis(faces), Z.copy()
        for _ in range(inner):
            r, J = en.residuals(Y, 1.0, 0.0, Z, B, opt_mod.PROX, Zs)
            Jf = sp.csc_matrix(J)[:, free]
            H = (Jf.T @ Jf).tocsc()
            g = Jf.T @ r
            D = H.diagonal() + 1e-12 * H.diagonal().max()
            for _ in range(20):
                dz = np.zeros(en.n_unknowns)
                dz[free] = spla.spsolve((H + sp.diags(lam * D)).tocsc(), -g)
                Yn = Y + dz[: 2 * n].reshape(-1, 2)
                Zn = Z + np.einsum("lkq,lq->lk", B, dz[2 * n:].reshape(-1, 2))
                rn = en.residuals(Yn, 1.0, 0.0, Zn, B, opt_mod.PROX, Zs)[0]
                if np.all(signs(Yn) == s0) and rn @ rn < r @ r:
                    Y, Z, lam = Yn, Zn, max(lam / 3, 1e-12)
                    break
                lam *= 5
            lam = min(lam, 1e-2)
        out.append(f"{en.energies(Y, proj.project(Z)[0])[0]:.2e}")
    print(f"joint descent of fabric and sliding closed points from the end ({rounds} rounds of {inner} steps), "
          f"E_shape back on the mesh per round: {', '.join(out)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("surface")
    ap.add_argument("pattern")
    ap.add_argument("--lines", type=int, default=300)
    ap.add_argument("--vertices", type=int, default=1500)
    ap.add_argument("--prox", type=float, default=None)
    ap.add_argument("--noise", type=float, default=0.15, help="realistic_surface noise (0: no facet noise)")
    ap.add_argument("--seed", type=int, default=0, help="realistic_surface seed")
    ap.add_argument("--max-outer", type=int, default=None,
                    help="schedule 'custom' (x0.8 per round) with this many rounds instead of the default schedule")
    ap.add_argument("--walk-steps", action="store_true",
                    help="variant: every trial step of the sliding points walked along the mesh at once (the line "
                         "search judges points on the surface; nothing is put back at the end of a round)")
    ap.add_argument("--chart-steps", action="store_true",
                    help="variant: the sliding points are positions in a planar chart of the disk, on the mesh at "
                         "every trial step (a step may cross many faces; nothing is put back)")
    ap.add_argument("--joint", action="store_true",
                    help="at the end, also run the joint descent of fabric and sliding closed points to a standstill")
    a = ap.parse_args()
    if a.chart_steps:
        chart_every_step()
    if a.prox is not None:
        opt_mod.PROX = a.prox
    if a.walk_steps:
        walk_every_step()  # before instrument(), which wraps the return to the mesh
    log = instrument()
    mesh = realistic_surface(a.surface, n_vertices=a.vertices, noise=a.noise, seed=a.seed)
    sched = {} if a.max_outer is None else {"optimize__schedule": "custom", "optimize__max_outer": a.max_outer}
    pipe = Pipeline(mesh=mesh, pattern=a.pattern, field__lines=a.lines, **sched)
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
    second_order(pipe)
    if a.joint:
        joint_polish(pipe, mesh)


if __name__ == "__main__":
    main()
